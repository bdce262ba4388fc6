"""Steady-state cruise: trim residuals, the paper's steady rows, envelope optimum."""
import numpy as np
import pytest

from shooting.models.config import ModelConfig
from shooting.models.steady import (level_flight_residuals, optimal_altitude, optimize_envelope,
                                    steady_cruise_mass_varying, trim)
from shooting.problems.cases import case_config
from shooting.problems.paper import STEADY_TEXT, TABLE5
from shooting.problems.steady_reference import STEADY_TOLERANCES, steady_reference


@pytest.mark.parametrize("h,M", [(42_600.0, 14.419), (43_193.0, 14.8), (35_000.0, 10.0)])
def test_trim_residuals(h, M):
    cfg = ModelConfig()
    tr = trim(h, M, cfg)
    assert tr.feasible
    dV, dg = level_flight_residuals(tr, cfg)
    # relative to the scales g/V^2 (dV/dr ~ g/V) and g/V^2 (dgamma/dr)
    g = 9.80665
    assert abs(dV) / (g / tr.V_m_s) < 1e-10
    assert abs(dg) / (g / tr.V_m_s ** 2) < 1e-10
    assert tr.residual < 1e-10


def test_trim_vectorized_and_infeasible():
    tr = trim(np.array([43_193.0, 43_193.0, 80_000.0]), 14.8, ModelConfig(), mass_kg=[89_930.0, 3e5, 89_930.0])
    assert tr.feasible.tolist() == [True, False, False]
    assert np.isnan(tr.fuel_per_range_kg_m[1]) and np.isnan(tr.alpha_deg[2])
    assert "throttle" in tr.message[1] and "no trim" in tr.message[2]


@pytest.mark.parametrize("case", ["P1", "P2", "P3", "P4", "P5"])
def test_steady_rows_against_paper(case):
    ref = steady_reference(case)
    assert ref["feasible"]
    for row in ref["comparison"]:
        if row["tolerance"] is not None:
            assert row["within"], row
    tol = STEADY_TOLERANCES
    st = STEADY_TEXT[case]
    assert abs(ref["start"]["alpha_deg"] - st["alpha_deg"]) <= tol["alpha_deg"]
    assert abs(ref["start"]["lift_to_drag"] / st["lift_to_drag"] - 1) <= tol["lift_to_drag_rel"]
    assert abs(ref["start"]["heating_W_cm2"] / st["heating_W_cm2"] - 1) <= tol["heating_rel"]
    assert abs(ref["optimal_altitude_m"] - TABLE5[case]["h_m"]) <= tol["h_opt_m"]
    # J_ss: I_sp was backed out of the steady rows, so they agree closely (reported, 1 % sanity bound)
    assert abs(ref["J_ss_kg_m"] / TABLE5[case]["J_ss_kg_m"] - 1) < 0.01


def test_mass_varying_steady_cruise_lighter_is_cheaper():
    cfg = case_config("P3")
    sc = steady_cruise_mass_varying(43_193.0, 14.8, 1_194_041.0, cfg)
    J_const = trim(43_193.0, 14.8, cfg).fuel_per_range_kg_m
    assert sc.feasible
    assert sc.fuel_per_range_kg_m < J_const
    assert sc.mass0_kg - sc.mass_final_kg == pytest.approx(sc.fuel_per_range_kg_m * 1_194_041.0)
    assert sc.end.alpha_deg < sc.start.alpha_deg


def test_no_interior_optimum_in_mach():
    """docs/model.md, "No interior steady optimum in Mach": J_ss falls with Mach; the envelope
    optimum sits on the Mach bound."""
    cfg = ModelConfig()
    J = [optimal_altitude(M, cfg).fuel_per_range_kg_m for M in (10.0, 12.0, 14.0, 16.0)]
    assert np.all(np.diff(J) < 0)
    opt = optimize_envelope(cfg, mach_bounds=(6.0, 15.0))
    assert opt.mach == pytest.approx(15.0, abs=1e-3)
    assert any("mach at upper bound" in a for a in opt.active_bounds)
    assert "no interior optimum" in opt.message


def test_optimal_altitude_is_minimum():
    cfg = ModelConfig()
    opt = optimal_altitude(14.8, cfg)
    J0 = opt.fuel_per_range_kg_m
    for dh in (-200.0, 200.0):
        assert trim(opt.h_m + dh, 14.8, cfg).fuel_per_range_kg_m > J0
