"""damped-P5: the zero-fuel glide meets the K.E./P.E. end conditions (the problem is degenerate)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shooting.models.dynamics import eom_range_V
from shooting.models.energy import ke_pe_ratio
from shooting.problems.cruise import solve_case


@pytest.fixture(scope="module")
def p5():
    return solve_case("damped-P5")


def test_glide_meets_end_conditions(p5):
    assert p5.status == 4 and p5.success, p5.message
    assert p5.J_kg_m == 0.0
    assert p5.periodicity_defect < 1e-9
    h = p5.histories
    assert np.all(h["throttle"] == 0.0)
    sp = p5.seed_params
    ratio0 = ke_pe_ratio(h["h_m"][0], h["V_m_s"][0], p5_cfg(p5))
    assert ke_pe_ratio(h["h_m"][-1], h["V_m_s"][-1], p5_cfg(p5)) == pytest.approx(ratio0, rel=1e-9)
    assert h["h_m"][0] == pytest.approx(sp["h_a_m"] + sp["h_b_m"] + sp["h_c_m"], rel=1e-12)
    assert h["h_m"][-1] == pytest.approx(np.exp(-sp["eta"]) * (sp["h_a_m"] + sp["h_b_m"]) + sp["h_c_m"], rel=1e-9)


def test_glide_steady_reference_at_its_range_mean_mach(p5):
    from shooting.problems.averages import range_mean

    h = p5.histories
    assert p5.mean_mach == pytest.approx(range_mean(h["r_m"], h["mach"]), abs=1e-12)
    assert p5.steady["mach"] == p5.mean_mach


def p5_cfg(res):
    from shooting.models import ModelConfig

    return ModelConfig.from_dict(res["model"])


def test_glide_integrated_independently(p5):
    """The alpha law integrated by solve_ivp lands on the same end state."""
    cfg = p5_cfg(p5)
    q = p5.glide_alpha_law_deg
    h = p5.histories
    r_f = p5.r_f_m

    def f(r, x):
        t = r / r_f
        al = q["a_deg"] + q["b_deg"] * t + q["c_deg"] * np.sin(np.pi * t)
        return np.array(eom_range_V(x[0], x[1], x[2], x[3], al, 0.0, cfg))

    x0 = [h["h_m"][0], h["V_m_s"][0], h["gamma_rad"][0], h["mass_kg"][0]]
    sol = solve_ivp(f, (0, r_f), x0, method="DOP853", rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose(sol.y[:3, -1], [h["h_m"][-1], h["V_m_s"][-1], h["gamma_rad"][-1]], rtol=1e-7)


def test_energy_accounting(p5):
    e = p5.energy
    assert e["delta_e_J_kg"] > 0  # the damped end state has less energy
    assert p5.energy_corrected_J_kg_m > 0
    # energy-corrected, neither the glide nor the published P5 set beats steady cruise
    assert p5.energy_corrected_J_kg_m > p5.J_ss_kg_m
    assert p5.seed["energy"]["energy_corrected_J_kg_m"] > p5.J_ss_kg_m
    assert p5.seed["ke_pe_end_over_start"] > 1.05  # the published set misses the ratio constraint
