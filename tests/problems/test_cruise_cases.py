"""Exact P2-P4 re-converged from stored solutions: necessary conditions and the results of the exact TPBVP.

The stored initial states come from the continuation routes of ``solve_case`` (P1 -> P2 -> P3 -> P4,
about 30 s on 2 cores); ``polish`` re-converges them in a few Newton iterations.  Set
SHOOTING_SLOW_TESTS=1 to run the full routes from the seeds as well.
"""
import os

import numpy as np
import pytest

from shooting.problems.cruise import polish, solve_case

#: summary()["restart"] and J of each converged case (default model)
STORED = {
    "periodic-P2": dict(
        restart=dict(y0=[3.9014357258795425, 4.721285969729168, 0.17145275975802532, -0.09223215255725842, -4.488368662362461, -0.2539560348181612, 0.0, 0.0],
                     p=[0.510709858114401, 0.26731999840802834],
                     throttle=[1.0, 0.0], mean_mach=14.928486597849313, r_f_m=1194041.0,
                     phase='switch'),
        J_kg_m=0.00161610793061793),
    "periodic-P3": dict(
        restart=dict(y0=[3.9206086282509722, 4.739828568633019, 0.1500418962501866, 8.993, -0.09125555854010277, -4.385624829001386, -0.2514969654769808, 0.18903466613669617, 0.0, 0.0],
                     p=[0.49858090613741857, 0.25866234508408414],
                     throttle=[1.0, 0.0], mean_mach=14.970889086632246, r_f_m=1194041.0,
                     phase='switch'),
        J_kg_m=0.0015856302545461632),
    "periodic-P4": dict(  # the minimum over r_f (1,153 km); the extremal at 1,428 km is a maximum
        restart=dict(y0=[3.8850401813256203, 4.844023772176126, 0.05987406337054696, 8.993, -0.10677279810482669, -4.540179173978741, -0.2820416042360127, 0.17841711222215365, 0.0, 0.0],
                     p=[0.43476862310887116, 0.24131614429110712, 1.1532928615781066],
                     throttle=[1.0, 0.0], mean_mach=15.251292907138229, r_f_m=1173225.9709238503,
                     phase='switch'),
        J_kg_m=0.001513993567876422),
}

_SEEDS = {}


@pytest.fixture(scope="module", params=list(STORED))
def solved(request):
    name = request.param
    return name, polish(name, STORED[name]["restart"], seed_cache=_SEEDS)


def test_converges_with_tight_defect(solved):
    name, r = solved
    assert r.status == 0 and r.success, r.message
    assert r.periodicity_defect <= 1e-9
    assert r.iterations <= 8
    assert r.J_kg_m == pytest.approx(STORED[name]["J_kg_m"], rel=1e-8)


def test_necessary_conditions(solved):
    _, r = solved
    c = r.checks
    assert c["dH_dalpha_max_deg"] < 1e-10 and c["alpha_minimum"]
    assert c["switching_sign_ok"] and c["switching_wrong_sign_max"] < 1e-7
    assert c["hamiltonian_relative_variation"] < 1e-9
    assert not c["singular_arc"]


def test_beats_seed_and_steady(solved):
    name, r = solved
    assert r.J_kg_m < r.seed_J_kg_m  # the repaired parameterized seed, same mean Mach and r_f
    assert r.J_kg_m < r.J_ss_kg_m  # steady cruise at the same mean Mach
    # the stored levels are those of the DOP853 seeds; the default Chebyshev seeds differ by ~2e-10
    assert abs(r.mean_mach - r.seed["mean_mach"]) < 1e-9
    if name != "periodic-P2":  # mass varies: m not periodic, lam_m(r_f) = 0
        h = r.histories
        assert h["mass_kg"][0] == pytest.approx(89_930.0, rel=1e-12)
        assert h["mass_kg"][-1] < h["mass_kg"][0]
        assert abs(h["costates"][3][-1]) < 1e-9
    if name == "periodic-P4":  # r_f free: transversality H = J + nu M_bar
        assert r.r_f_m != pytest.approx(1_271_072.0, rel=1e-3)
        H0 = r.histories["hamiltonian"][0]
        assert H0 == pytest.approx(r.J_kg_m / 1e-3 + r.nu * r.mean_mach, rel=1e-9)


@pytest.mark.skipif(not os.environ.get("SHOOTING_SLOW_TESTS"),
                    reason="about 30 s (the default continuation routes; the relaxed routes from the seeds "
                           "are tested fast): set SHOOTING_SLOW_TESTS=1")
def test_routes_from_the_seeds_reach_the_stored_solutions():
    seeds, sols = {}, {}
    for name in STORED:
        r = solve_case(name, both_atmospheres=False, seed_cache=seeds, solution_cache=sols)
        assert r.success, r.message
        assert r.J_kg_m == pytest.approx(STORED[name]["J_kg_m"], rel=1e-8)


def test_p2_free_range_by_continuation_in_r_f():
    """P2 with r_f free: dJ/dr_f > 0 at the fixed r_f, so the continuation shortens the period
    until the transversality condition holds; J falls below the fixed-r_f optimum."""
    from shooting.problems.cruise import range_transversality, solve_free_range

    fixed = polish("periodic-P2", STORED["periodic-P2"]["restart"], seed_cache=_SEEDS)
    R0 = range_transversality(fixed.ocp, fixed.y0, fixed.engine.y[:, -1], fixed.p)
    assert R0 > 0  # a shorter period lowers J
    r = solve_free_range("periodic-P2", prev=fixed)
    assert r.status == 0, r.message
    steps = r.range_continuation["steps"]
    assert steps[-1]["free"] and all(st["r_f_m"] < 1_194_041.0 for st in steps[1:])
    assert r.r_f_m == pytest.approx(1_097_379.0, rel=1e-3)
    assert r.J_kg_m < fixed.J_kg_m * (1 - 1e-3)
    H0 = r.histories["hamiltonian"][0]
    assert H0 == pytest.approx(r.J_kg_m / 1e-3 + r.nu * r.mean_mach, rel=1e-9)  # transversality
    assert r.checks["switching_sign_ok"] and r.periodicity_defect <= 1e-9


def test_p2_not_worse_than_the_parameterized_optimum_in_one_model():
    """In the smooth atmosphere: the parameterized P2 optimum (M0 held) re-optimized
    there, the exact solution continued to its mean Mach: the optimum cannot lose."""
    from shooting.models.config import DEFAULT
    from shooting.problems.cruise import CASES
    from shooting.problems.cruise.compare import compare_in_smooth_model
    from shooting.problems.parameterized import parameterized_optimum

    fixed = polish("periodic-P2", STORED["periodic-P2"]["restart"], seed_cache=_SEEDS)
    params76 = parameterized_optimum("P2", "fixed_M0")["params"]
    d = compare_in_smooth_model(CASES["periodic-P2"], DEFAULT, "fixed_M0", fixed.ocp, fixed.engine, "switch",
                                 1e-10, 30, params76)
    assert d["success"], d.get("message")
    assert d["mean_mach"] > fixed.mean_mach + 0.2  # the parameterized optimum flies faster than the seed
    assert d["not_worse"] and d["J_exact_kg_m"] < d["J_parameterized_kg_m"]
    assert d["savings_vs_parameterized_pct"] == pytest.approx(1.70, abs=0.05)


#: the free-r_f P4 extremal the engine reaches first (transversality holds): a MAXIMUM of J over r_f
P4_MAXIMUM = dict(y0=[4.210989463082124, 4.8406363377843205, 0.061532066278421775, 8.993, -0.0703685058182393,
                      -3.647757611958729, -0.2209466767703952, 0.18529367199391866, 0.0, 0.0],
                  p=[0.5132062524845088, 0.2548283393164061, 1.4281221316842903],
                  throttle=[1.0, 0.0], mean_mach=15.251292831350854, r_f_m=1194041.0, phase='switch')


@pytest.mark.parametrize("restart, kind", [(P4_MAXIMUM, "maximum"), (STORED["periodic-P4"]["restart"], "minimum")])
def test_p4_second_order_condition_in_r_f(restart, kind):
    """The transversality condition holds at any stationary point of J(r_f): the fixed-r_f slopes on
    either side tell a minimum from a maximum."""
    from shooting.problems.cruise import r_f_second_order

    r = polish("periodic-P4", restart, seed_cache=_SEEDS)
    assert r.status == 0  # first-order conditions hold at both
    chk = r_f_second_order(r.ocp, r.engine, r.phase)
    assert chk["kind"] == kind
    J = r.J_kg_m
    if kind == "minimum":
        assert J < chk["J_minus_kg_m"] and J < chk["J_plus_kg_m"]
    else:
        assert J > chk["J_minus_kg_m"] and J > chk["J_plus_kg_m"]
