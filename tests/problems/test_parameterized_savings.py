"""The two savings references of Table 5 rows (the paper's steady point, and steady cruise at the mean Mach)."""
import pytest

from shooting.models.steady import optimal_altitude, steady_cruise_mass_varying
from shooting.problems.cases import case_config
from shooting.problems.parameterized import row_summary, steady_at_mach


def _row(case, J, mach_mean, r_f):
    keep = dict(mach_defect=0.0, energy_ratio_defect=None, delta_e_J_kg=0.0, fuel_equivalent_kg=0.0,
                fuel_kg=J * r_f, mass_final_kg=None, mach0=mach_mean, mach_f=mach_mean, mach_min=mach_mean,
                mach_mean=mach_mean, V_mean_m_s=None, alpha_min_deg=0.0, alpha_max_deg=0.0,
                alpha_margin_deg=1.0, load_factor_max=1.0, heating_max_W_cm2=1.0, status=0, message="ok")
    return dict(case=case, params={"r_f_m": r_f}, J_kg_m=J, periodicity_defect=0.0,
                energy_corrected_J_kg_m=J, **keep)


def test_steady_at_mach_constant_mass_is_optimal_altitude_trim():
    ref = steady_at_mach("P2", 14.8, 1.2e6)
    opt = optimal_altitude(14.8, case_config("P2"))
    assert ref["feasible"] and ref["J_kg_m"] == pytest.approx(opt.fuel_per_range_kg_m, rel=1e-12)
    assert ref["h_m"] == pytest.approx(opt.h_m)


def test_steady_at_mach_mass_varying_uses_range():
    ref = steady_at_mach("P3", 14.8, 1.2e6)
    opt = optimal_altitude(14.8, case_config("P3"))
    sc = steady_cruise_mass_varying(opt.h_m, 14.8, 1.2e6, case_config("P3"))
    assert ref["J_kg_m"] == pytest.approx(sc.fuel_per_range_kg_m, rel=1e-12)
    assert ref["J_kg_m"] < opt.fuel_per_range_kg_m  # lighter on average than at the start


def test_row_savings_against_both_references():
    J, J_ss, M = 1.5e-3, 1.6e-3, 15.0
    out = row_summary(_row("P2", J, M, 1.2e6), J_ss)
    assert out["savings_pct"] == pytest.approx(100 * (1 - J / J_ss), rel=1e-12)
    J2 = steady_at_mach("P2", M, 1.2e6)["J_kg_m"]
    assert out["savings_vs_mean_mach_pct"] == pytest.approx(100 * (1 - J / J2), rel=1e-12)
    assert out["steady_at_mean_mach"]["mach"] == M
