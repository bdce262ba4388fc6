"""Arc-structure discovery from the relaxed throttle.

The relaxed problem's costate equation is checked against finite differences of its
minimized Hamiltonian (envelope theorem), then P1-P4 are solved from their own
parameterized seeds by the relaxed-throttle continuation and polished as bang-bang
problems: the structure found and the J reached are compared with the solutions of the
other routes (P1 from its seed, P2 from the stored continuation solution).
"""
import numpy as np
import pytest

from shooting.errors import InputError
from shooting.models import ModelConfig
from shooting.problems.cruise import RelaxedCruise, solve_case
from shooting.problems.cruise import CruiseOCP

from test_cruise_cases import STORED
from test_cruise_conditions import _states


def _relaxed_hamiltonian(prob, Y, p):
    """min over (alpha_0, alpha_1, s) of H_eps at states Y (n, m)."""
    ocp = prob.ocp
    s, a0, a1, _ = prob.controls(Y, p)
    H0 = ocp.hamiltonian(Y[:ocp.iJ], a0, 0.0, p)
    H1 = ocp.hamiltonian(Y[:ocp.iJ], a1, 1.0, p)
    ent = s * np.log(s) + (1.0 - s) * np.log1p(-s)
    return (1.0 - s) * H0 + s * H1 + prob.eps * ent


@pytest.mark.parametrize("mass_varying", [False, True])
def test_relaxed_costates_are_minus_dH_eps_dx(mass_varying):
    ocp = CruiseOCP(cfg=ModelConfig(atmosphere="smooth"), mass_varying=mass_varying, mean_mach=14.8,
                    throttle=(0.0,))
    p = np.array([0.2])
    Y = _states(ocp, seed=3)
    D = ocp.switching_function(Y, p)[0]
    prob = RelaxedCruise(ocp, eps=0.3 * float(np.max(np.abs(D))))  # intermediate throttles
    s = prob.controls(Y, p)[0]
    assert np.any((s > 0.05) & (s < 0.95))
    F = prob.rhs(Y, p)
    nx = ocp.nx
    for i in range(nx):
        d = 1e-6
        Yp, Ym = Y.copy(), Y.copy()
        Yp[i] += d
        Ym[i] -= d
        fd = (_relaxed_hamiltonian(prob, Yp, p) - _relaxed_hamiltonian(prob, Ym, p)) / (2 * d)
        np.testing.assert_allclose(F[nx + i], -fd, rtol=1e-6, atol=1e-8 * np.max(np.abs(fd)))
    # the state rates are the s-weighted mixture of the two flights
    F0 = ocp.rhs(Y, np.zeros(Y.shape[1]), p)
    F1 = ocp.rhs(Y, np.ones(Y.shape[1]), p)
    np.testing.assert_allclose(F[:nx], (1 - s) * F0[:nx] + s * F1[:nx], rtol=1e-12)


def test_bad_eps_and_free_range():
    ocp = CruiseOCP(cfg=ModelConfig(atmosphere="smooth"), mean_mach=14.8, throttle=(0.0,))
    with pytest.raises(InputError, match="eps"):
        RelaxedCruise(ocp, eps=0.0)
    with pytest.raises(InputError, match="free_range"):
        RelaxedCruise(CruiseOCP(cfg=ocp.cfg, mean_mach=14.8, free_range=True, mass_varying=True), eps=1e-3)
    with pytest.raises(InputError, match="route"):
        solve_case("damped-P5", route="relaxed")


_SEEDS = {}


@pytest.fixture(scope="module")
def p1_routes():
    relaxed = solve_case("periodic-P1", route="relaxed", both_atmospheres=False, seed_cache=_SEEDS)
    direct = solve_case("periodic-P1", route="seed", both_atmospheres=False, seed_cache=_SEEDS)
    return relaxed, direct


def test_p1_discovers_the_seed_structure(p1_routes):
    r, direct = p1_routes
    d = r.arc_discovery
    assert d["success"] and d["complete"] and not d["singular_arc"]
    assert d["throttle"] == (0.0, 1.0, 0.0)
    # the intermediate-throttle fraction shrinks about like eps (regular switches, no singular arc)
    fr = [s["intermediate_fraction"] for s in d["steps"]]
    assert all(b < a for a, b in zip(fr, fr[1:]))
    assert fr[-1] / fr[-2] < 0.5
    # the relaxed switching points are close to the exact ones (eps > 0 blurs them)
    np.testing.assert_allclose(d["structure"]["switches_tau"], np.array(direct.switches_m) / direct.r_f_m, atol=2e-3)
    assert r.status == 0 and r.periodicity_defect <= 1e-9
    assert r.J_kg_m == pytest.approx(direct.J_kg_m, rel=1e-9)
    np.testing.assert_allclose(r.switches_m, direct.switches_m, rtol=1e-6)


def test_p2_from_its_own_seed_reaches_the_continuation_solution():
    """P2 does not converge as a bang-bang problem from its seed (the optimum burns across the
    crest, the seed before it); the relaxed route finds that structure and the same J."""
    r = solve_case("periodic-P2", route="relaxed", both_atmospheres=False, seed_cache=_SEEDS)
    assert r.status == 0, r.message
    assert r.arc_discovery["throttle"] == (1.0, 0.0, 1.0)  # a burn across the crest at r = 0
    assert r.checks["switching_sign_ok"] and not r.checks["singular_arc"]
    assert r.periodicity_defect <= 1e-9
    assert r.J_kg_m == pytest.approx(STORED["periodic-P2"]["J_kg_m"], rel=1e-9)
    assert r.J_kg_m < r.seed_J_kg_m and r.J_kg_m < r.J_ss_kg_m


#: J of the relaxed route (phase gamma0) measured when the route was built; the default routes
#: (phase "switch", STORED) reach 0.0015856 and 0.0015183: for varying mass the phase matters
RELAXED_J = {"periodic-P3": 0.0015870569595696615, "periodic-P4": None}


@pytest.mark.parametrize("name", list(RELAXED_J))
def test_mass_varying_cases_from_their_own_seeds(name):
    """P3, and P4 at its seed's r_f (fixed: the free-r_f search is tested in test_cruise_cases)."""
    r = solve_case(name, route="relaxed", both_atmospheres=False, seed_cache=_SEEDS, free_range=False)
    assert r.status == 0, r.message
    assert r.arc_discovery["throttle"] == (1.0, 0.0, 1.0) and not r.arc_discovery["singular_arc"]
    assert r.phase == "gamma0" and r.periodicity_defect <= 1e-9
    if RELAXED_J[name] is not None:
        assert r.J_kg_m == pytest.approx(RELAXED_J[name], rel=1e-7)
        assert abs(r.J_kg_m / STORED[name]["J_kg_m"] - 1) < 3e-3
    assert r.J_kg_m < r.seed_J_kg_m and r.J_kg_m < r.J_ss_kg_m
    h = r.histories
    assert h["mass_kg"][-1] < h["mass_kg"][0] and abs(h["costates"][3][-1]) < 1e-9


def test_probe_from_a_solution_keeps_its_arcs(p1_routes):
    """The relaxed throttle started from a converged bang-bang solution (used where a
    continuation stalls): P1's arcs survive, and the intermediate throttle shrinks with eps."""
    from shooting.problems.cruise import periodic_bc, probe_structure

    _, direct = p1_routes
    pr = probe_structure(direct.ocp, direct.engine, lambda o: periodic_bc(o, "gamma0"))
    assert pr["success"] and pr["throttle"] == (0.0, 1.0, 0.0) and not pr["singular_arc"]
    fr = pr["intermediate_fraction"]
    assert fr[-1] < 0.05 and fr[-1] < 0.5 * fr[-2]
    np.testing.assert_allclose(pr["switches_tau"], np.array(direct.switches_m) / direct.r_f_m, atol=2e-3)
