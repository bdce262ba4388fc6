"""Trajectory evaluation along prescribed profiles (P1-P5): discretizations, batching, energy."""
import numpy as np
import pytest

from shooting.errors import InputError
from shooting.models.config import ModelConfig
from shooting.models.dynamics import inverse_dynamics, rates_on_profile
from shooting.problems import parameterized as pe
from shooting.problems.cases import case_config
from shooting.problems.paper import TABLE5
from shooting.problems.profiles import harmonic_profile

CASES = ["P1", "P2", "P3", "P4", "P5"]


@pytest.mark.parametrize("case", CASES)
def test_fast_method_matches_rk4_reference(case):
    """Chebyshev-Picard against the paper's RK4 at 150 m: J to 1e-8 relative."""
    p = pe.published_params(case)
    fast = pe.evaluate_batch(p, case)
    ref = pe.evaluate_batch(p, case, method="rk4", step_m=150.0)
    assert fast.status[0] == ref.status[0] == 0
    assert fast.J_kg_m[0] == pytest.approx(ref.J_kg_m[0], rel=1e-8)
    assert fast.constraint[0] == pytest.approx(ref.constraint[0], rel=1e-7, abs=1e-9)
    assert fast.energy_corrected_J_kg_m[0] == pytest.approx(ref.energy_corrected_J_kg_m[0], rel=1e-8)


@pytest.mark.parametrize("case", ["P3", "P5"])
def test_rk4_step_converged(case):
    p = pe.published_params(case)
    J150 = pe.evaluate_batch(p, case, method="rk4", step_m=150.0).J_kg_m[0]
    J75 = pe.evaluate_batch(p, case, method="rk4", step_m=75.0).J_kg_m[0]
    assert J150 == pytest.approx(J75, rel=1e-6)


def test_sweep_solved_rk4_is_sequential_rk4():
    """The grid-parallel fixed point reproduces the step-by-step recursion to rounding."""
    P = pe.as_params([pe.published_params("P3"), pe.published_params("P4")])
    J_seq, V_seq = pe.rk4_sequential(P, "P3", step_m=6000.0)
    ev = pe.evaluate_batch(P, "P3", method="rk4", step_m=6000.0)
    assert np.allclose(ev.J_kg_m, J_seq, rtol=1e-13, atol=0)
    assert np.allclose(ev.V_f_m_s, V_seq, rtol=1e-13, atol=0)


@pytest.mark.parametrize("method", ["chebyshev", "rk4"])
def test_batch_equals_one_by_one_exactly(method):
    P = np.repeat(pe.as_params(pe.published_params("P5")), 5, axis=0)
    P[:, pe.NAMES.index("eta")] = [0.0, 0.8, 1.809, 2.5, 3.0]  # members converge after different sweeps
    P[:, pe.NAMES.index("r_d_m")] += np.linspace(-20e3, 20e3, 5)
    kw = {} if method == "chebyshev" else {"step_m": 1000.0}
    batch = pe.evaluate_batch(P, "P5", method=method, **kw)
    assert len(set(batch.sweeps.tolist())) > 1
    for b in range(P.shape[0]):
        one = pe.evaluate_batch(P[b], "P5", method=method, **kw)
        for key in ("J_kg_m", "constraint", "energy_corrected_J_kg_m", "mach_min", "heating_max_W_cm2"):
            assert getattr(one, key)[0] == getattr(batch, key)[b], key


def test_kernel_agrees_with_model_inverse_dynamics():
    """The evaluation's right-hand side equals the model's inverse dynamics + rates."""
    p = pe.published_params("P3")
    tr = pe.trajectory(p, "P3")
    cfg = case_config("P3")
    h, dh, d2h = harmonic_profile(tr.r_m, p["h_a_m"], p["h_b_m"], p["h_c_m"], p["r_f_m"])
    al, gam, _, ok, fp = inverse_dynamics(h, dh, d2h, tr.V_m_s, tr.mass_kg, tr.throttle, cfg)
    assert ok.all()
    assert np.allclose(al, tr.alpha_deg, rtol=0, atol=1e-9)
    assert np.allclose(gam, tr.gamma_rad, rtol=0, atol=1e-15)
    assert np.allclose(fp.D_N, tr.drag_N, rtol=1e-11)
    dV, dm = rates_on_profile(fp, cfg)
    # dm/dr integrates to the fuel: check the burn rate is zero off the burn and positive on it
    assert np.all(dm[tr.throttle == 0] == 0) and np.all(dm[tr.throttle == 1] < 0)


@pytest.mark.parametrize("case", ["P1", "P2", "P3", "P4"])
def test_published_sets_nearly_periodic_and_J_close(case):
    ev = pe.evaluate_batch(pe.published_params(case), case)
    assert ev.status[0] == 0
    assert abs(ev.mach_defect[0]) < 0.1
    assert ev.J_kg_m[0] == pytest.approx(TABLE5[case]["J_p_kg_m"], rel=0.08)


def test_published_p5_violates_energy_ratio_and_loses_energy():
    """docs/model.md, "P5 is degenerate": the published P5 set misses K.E./P.E. equality by ~10 %
    and draws down the initial energy, so its energy-corrected fuel is far above its J."""
    ev = pe.evaluate_batch(pe.published_params("P5"), "P5")
    assert ev.status[0] == 0
    assert 0.05 < ev.periodicity_defect[0] < 0.2
    assert ev.delta_e_J_kg[0] > 0 and ev.fuel_equivalent_kg[0] > 0
    assert ev.energy_corrected_J_kg_m[0] > 2 * ev.J_kg_m[0]
    assert ev.J_kg_m[0] == pytest.approx(TABLE5["P5"]["J_p_kg_m"], rel=0.10)


def test_glide_energy_loss_is_drag_work():
    """Engine off (r_u = r_d): e(0) - e(r_f) = integral of D (1 + h/R0) / (m cos gamma) dr."""
    p = dict(pe.published_params("P3"), r_u_m=600e3, r_d_m=600e3)
    tr = pe.trajectory(p, "P3", method="rk4", step_m=150.0)
    cfg = case_config("P3")
    ev = tr.summary
    assert ev["J_kg_m"] == 0.0 and ev["delta_e_J_kg"] > 0
    w = tr.drag_N * (1 + tr.h_m / cfg.R0_m) / (tr.mass_kg * np.cos(tr.gamma_rad))
    work = np.trapezoid(w, tr.r_m)
    assert ev["delta_e_J_kg"] == pytest.approx(work, rel=1e-6)
    assert ev["energy_corrected_J_kg_m"] > 0


def test_trajectory_dense_arrays():
    p = pe.published_params("P2")
    tr = pe.trajectory(p, "P2")
    assert np.all(np.diff(tr.r_m) >= 0)
    on = tr.throttle == 1
    assert tr.r_m[on].min() == p["r_u_m"] and tr.r_m[on].max() == p["r_d_m"]
    h = harmonic_profile(tr.r_m, p["h_a_m"], p["h_b_m"], p["h_c_m"], p["r_f_m"])[0]
    assert np.allclose(h, tr.h_m, rtol=0, atol=1e-8)
    tel = tr.as_telemetry()
    assert tel["y"].shape == (len(pe.STATE_NAMES), tr.r_m.size)
    assert tr.mass_kg.min() == tr.mass_kg.max()  # P2: constant mass
    assert tr.summary["fuel_kg"] > 0


def test_mach_equation_option():
    """'printed' Eq. (25) changes P2 (a varies) but not P1 (a constant)."""
    pr = ModelConfig(mach_equation="printed")
    for case, changes in (("P1", False), ("P2", True)):
        p = pe.published_params(case)
        a = pe.evaluate_batch(p, case).mach_f[0]
        b = pe.evaluate_batch(p, case, pr).mach_f[0]
        assert (abs(a - b) > 1e-3) == changes


def test_bad_input_raises():
    p = pe.published_params("P1")
    with pytest.raises(InputError):
        pe.evaluate_batch(dict(p, r_d_m=p["r_u_m"] - 1.0), "P1")
    with pytest.raises(InputError):
        pe.evaluate_batch(p, "P1", method="euler")
    with pytest.raises(InputError):
        pe.evaluate_batch(dict(p, bogus=1.0), "P1")
    with pytest.raises(InputError):
        pe.evaluate_batch(p, "P9")


def test_unflyable_profile_is_reported_not_raised():
    p = dict(pe.published_params("P2"), h_a_m=20000.0, h_b_m=-9000.0)
    ev = pe.evaluate_batch(p, "P2")
    assert ev.status[0] != 0 and np.isnan(ev.J_kg_m[0]) and "cannot fly" in ev.message[0]
