"""Multi-period damped chains: the coupling homotopy's start is exact, and the K = 2 and K = 4 chains
(solved again from their stored restarts, tests/problems/data/chain_K2_phi0_restart.json, written
from ``shooting solve --case damped-P5 --periods 2 --drawdown 0``, and chain_K4_phi0_restart.json,
the coupling's u = 1 point restructured once, the chain ``runs/bench_chains.py --periods 4`` reaches,
6724.0447 kg) hold every cycle-boundary condition to 1e-9.
The restructuring reads a converged chain's own arcs off its switching function, period by period,
and seeds a period's first arc with that period's own costates.  The continuation itself (minutes
to half an hour per K) runs in the main job."""
import dataclasses
import json
import os
from types import SimpleNamespace

import numpy as np
import pytest

from shooting.problems.cruise import chain_coupling as cc
from shooting.problems.cruise.chain_coupling import copies_guess
from shooting.problems.cruise.chain_seed import stacked_guess
from shooting.problems.cruise.chain_solve import chain_report, integrate_chain
from shooting.problems.cruise.damped import (arcs_from_switching, chain_problem, damped_setup, restructured_guess,
                                             solve_chain_problem, status_of, trajectory_of)
from shooting.problems.cruise.damped_result import DampedStatus

DATA = os.path.join(os.path.dirname(__file__), "data")


def _load(name):
    with open(os.path.join(DATA, name)) as f:
        rs = json.load(f)
    return rs, tuple(np.asarray(rs[k], float) for k in ("x", "y", "p"))


@pytest.fixture(scope="module")
def setup():
    return damped_setup()


@pytest.mark.parametrize("K", [2, 3, 4])
def test_copies_solve_the_uncoupled_chain_exactly(setup, K):
    rs, (x, y, p) = _load("damped_phi0_restart.json")
    prob1 = chain_problem(setup, 1, setup.e0_J_kg, per_period=tuple(rs["throttles"]))
    res1 = SimpleNamespace(x=x, y=y, p=p)
    assert np.max(np.abs(prob1.bc(y[:, 0], y[:, -1], p))) < 1e-9  # the stored period itself
    prob, xs, ys, ps = copies_guess(prob1, res1, K)
    assert prob.K == K and prob.couple == 0.0 and prob.A == K * prob1.A and ps.size == prob.k
    assert prob.total_range_m == pytest.approx(K * prob1.total_range_m)
    assert np.max(np.abs(prob.bc(ys[:, 0], ys[:, -1], ps))) < 1e-9
    coupled = dataclasses.replace(prob, couple=1.0)
    assert np.max(np.abs(coupled.bc(ys[:, 0], ys[:, -1], ps))) > 1e-2  # the copies are not a chain


def _per_period(rs):
    thr, per = rs["throttles"], rs["period_of_arc"]
    return [tuple(t for t, k in zip(thr, per) if k == kk) for kk in range(max(per) + 1)]


def _stored_chain(setup, name):
    """The stored chain ``name``: its record, problem, restart (x, y, p), integration and report."""
    rs, guess = _load(name)
    prob = chain_problem(setup, int(rs["periods"]), setup.e0_J_kg, per_period=_per_period(rs))
    tr = integrate_chain(prob, guess[1][:, 0], guess[2])
    return rs, prob, guess, tr, chain_report(prob, tr, guess[2])


def test_two_period_chain_holds_its_cycle_conditions(setup):
    rs, guess = _load("chain_K2_phi0_restart.json")
    prob = chain_problem(setup, 2, setup.e0_J_kg, per_period=_per_period(rs))
    prob, res, rep, steps = solve_chain_problem(setup, prob, guess=guess, max_restructure=0)
    assert res.success and res.niter <= 3
    assert rep["checks"]["passed"] and rep["checks"]["switching_sign_ok"]
    assert rep["bc_residual_max"] < 1e-9
    assert max(abs(v) for v in rep["cycle_ratio_residuals"]) < 1e-9
    c1, c2 = rep["cycles"]
    for c in (c1, c2):
        assert c["ke_pe_end"] == pytest.approx(c["ke_pe_start"], rel=1e-9)
    assert c1["r_end_m"] == pytest.approx(c2["r_start_m"]) == pytest.approx(setup.r_f_m, rel=1e-12)
    assert c2["specific_energy_end_J_kg"] == pytest.approx(setup.e0_J_kg, rel=1e-9)
    assert abs(rep["mu"][0]) > 1e-3  # the interior condition is active: the costates jump
    assert min(rep["lengths_m"]) > 0.0
    assert rep["fuel_kg"] == pytest.approx(rs["fuel_kg"], rel=1e-6)
    assert status_of(rep)[0] == DampedStatus.OPTIMAL


def test_four_period_chain_holds_its_cycle_conditions(setup):
    """K = 4 at zero drawdown (BC | BCBC | BC | BCBC): re-solved from its restart in a few iterations,
    every check passed, the ratio matched at every boundary, every multiplier active."""
    rs, guess = _load("chain_K4_phi0_restart.json")
    prob = chain_problem(setup, 4, setup.e0_J_kg, per_period=_per_period(rs))
    assert [len(q) for q in _per_period(rs)] == [2, 4, 2, 4]
    prob, res, rep, steps = solve_chain_problem(setup, prob, guess=guess, max_restructure=0)
    assert res.success and res.niter <= 3
    assert status_of(rep)[0] == DampedStatus.OPTIMAL
    assert rep["bc_residual_max"] < 1e-9 and max(abs(v) for v in rep["cycle_ratio_residuals"]) < 1e-9
    assert min(rep["lengths_m"]) > 0.0 and min(abs(v) for v in rep["mu"]) > 1e-2
    assert rep["cycles"][-1]["specific_energy_end_J_kg"] == pytest.approx(setup.e0_J_kg, rel=1e-9)
    assert rep["fuel_kg"] == pytest.approx(rs["fuel_kg"], rel=1e-6)


@pytest.mark.parametrize("name", ["chain_K2_phi0_restart.json", "chain_K4_phi0_restart.json"])
def test_switching_function_proposes_a_chains_own_arcs(setup, name):
    """An optimal chain's switching function gives back its own arcs and switching points: every
    period read from its own samples (its first one after the costate jump, where Delta has the
    sign of the period's first arc, not the previous period's last), a sign change at a duplicated
    junction sample counted."""
    rs, prob, _, tr, rep = _stored_chain(setup, name)
    per_thr, edges = arcs_from_switching(prob, rep)
    assert per_thr == _per_period(rs)
    L = prob.lengths_m(_load(name)[1][2])
    np.testing.assert_allclose(edges, np.concatenate([[0.0], np.cumsum(L)]), rtol=0, atol=1e-6 * L.sum())


def test_restructured_guess_keeps_the_costate_jumps(setup):
    """The restructuring's seed of a chain in its own arcs is that chain (every boundary condition
    but the interpolation's, 1e-8; 1e-11 measured), while the range-interpolated seed starts every period after the
    first with the previous period's end costates (defects of the size of the jumps, 0.24 measured)."""
    rs, prob, guess, tr, rep = _stored_chain(setup, "chain_K2_phi0_restart.json")
    per_thr, edges = arcs_from_switching(prob, rep)
    x, y, L = restructured_guess(prob, tr, per_thr, edges)
    p = np.concatenate([L, prob.mu(guess[2])])
    tr2 = integrate_chain(prob, y[:, 0], p)
    assert np.max(np.abs(prob.bc(tr2["starts"], tr2["ends"], p))) < 1e-8
    r, Y = trajectory_of(prob, tr)
    _, y_old, _ = stacked_guess(r, Y, edges, prob.r_ref)
    tr3 = integrate_chain(prob, y_old[:, 0], p)
    assert np.max(np.abs(prob.bc(tr3["starts"], tr3["ends"], p))) > 0.1


def test_assembled_blocks_match_central_differences(setup, monkeypatch):
    """The chain's Jacobian blocks from :mod:`~shooting.problems.cruise.jacobian` agree with central
    differences of the right-hand side, and f is the right-hand side bit for bit."""
    from shooting.problems.cruise import chain as ch

    rs, (x, y, p) = _load("chain_K2_phi0_restart.json")
    thr, per = rs["throttles"], rs["period_of_arc"]
    prob = chain_problem(setup, 2, setup.e0_J_kg,
                         per_period=[tuple(t for t, k in zip(thr, per) if k == kk) for kk in range(2)])
    monkeypatch.setattr(ch, "CHAIN_JACOBIAN", "fd")
    f0, J0, P0 = prob.f_and_jac(x, y, p)
    monkeypatch.setattr(ch, "CHAIN_JACOBIAN", "assembled")
    f, J, P = prob.f_and_jac(x, y, p)
    assert np.array_equal(f, prob.fun(x, y, p))
    scale = np.maximum(np.abs(J0).max(axis=1, keepdims=True), 1e-12)
    assert np.max(np.abs(J - J0) / scale) < 1e-6
    assert np.abs(J0).max() > 1.0
    np.testing.assert_allclose(P, P0, rtol=0, atol=1e-12 * np.abs(P0).max())


def test_adaptive_step_rule():
    ok = lambda n: SimpleNamespace(success=True, niter=n)  # noqa: E731
    assert cc.adaptive_step_rule(0.1, 0.1, ok(4)) == pytest.approx(0.15)
    assert cc.adaptive_step_rule(0.1, 0.1, ok(7)) == pytest.approx(0.1)
    assert cc.adaptive_step_rule(0.1, 0.06, ok(11)) == pytest.approx(0.04)
    assert cc.adaptive_step_rule(0.1, 0.06, SimpleNamespace(success=False, niter=12)) == pytest.approx(0.03)


def test_secant_falls_back_to_the_last_point_after_a_merge():
    """After a merge the last two points have different arcs (y and p change shape): the engine's
    secant then seeds with the last point itself, which is the only point in the new structure."""
    from shooting.engine.continuation import _extrapolate

    x = np.linspace(0.0, 1.0, 5)
    prev = SimpleNamespace(x=x, y=np.ones((30, 5)), p=np.ones(4), sol=lambda xx: np.ones((30, np.size(xx))))
    last = SimpleNamespace(x=x, y=2 * np.ones((20, 5)), p=2 * np.ones(3), sol=None)
    seed = _extrapolate(prev, last, 1.0)
    assert seed.y is last.y and seed.p is last.p
    same = SimpleNamespace(x=x, y=2 * np.ones((30, 5)), p=2 * np.ones(4), sol=None)
    seed = _extrapolate(prev, same, 0.5)  # same structure: extrapolated
    np.testing.assert_allclose(seed.y, 2.5)
    np.testing.assert_allclose(seed.p, 2.5)


def test_coupling_secant_seed_is_closer(setup):
    """A short K = 2 coupling path (u = 0, 0.1, 0.2) from the stored period: at u = 0.2 the secant
    seed is nearer the converged point than the last point (residual norm at the seed about 4.5x
    smaller, node states about 2x nearer in rms) and Newton needs no more iterations (both 4: the
    engine's tolerance 1e-10 takes that many from either seed; the gain is the larger steps the
    predictor affords).  The plain seed's solve at u = 0.2 is made here from the path's point at
    u = 0.1 (seeded alike by both predictors: no secant before two points)."""
    from shooting.problems.cruise.chain_solve import engine_solve_chain

    rs, (x, y, p) = _load("damped_phi0_restart.json")
    prob1 = chain_problem(setup, 1, setup.e0_J_kg, per_period=tuple(rs["throttles"]))
    cp = cc.couple_periods(prob1, SimpleNamespace(x=x, y=y, p=p), 2, step=0.1, u_stop=0.2, predictor="secant",
                           step_rule="adaptive")
    assert cp["success"] and cp["lam_values"] == pytest.approx([0.0, 0.1, 0.2])
    assert cp["predictor"] == "secant" and cp["failed_solves"] == 0 and not cp["dropped"]
    assert [st["predicted"] for st in cp["steps"]] == [False, False, True]
    sec = cp["steps"][-1]
    last = cp["results"][1]
    q = dataclasses.replace(cp["prob"], couple=0.2)
    r = engine_solve_chain(q, last.x, last.y, last.p, max_iter=cc._STEP_MAX_ITER)
    assert r.success
    plain = dict(residual=r.history[0]["residual_norm"], niter=r.niter, **cc._defect(last.x, last.y, last.p, r))
    assert sec["residuals"][0] < 0.4 * plain["residual"]
    assert sec["seed_defect_rms"] < 0.6 * plain["seed_defect_rms"]
    assert sec["niter"] <= plain["niter"]
    np.testing.assert_allclose(cp["result"].p, r.p, rtol=0, atol=1e-8)


def test_a_stored_chain_solved_again_from_its_restart(setup):
    """``solve_chain_from_restart``: the stored K = 2 chain in its own arcs, the same fuel, the
    DampedResult keys of ``shooting solve --periods``; a file that is no chain is an InputError."""
    from shooting.errors import InputError
    from shooting.study.damped import solve_chain_from_restart

    rs, _ = _load("chain_K2_phi0_restart.json")
    out = solve_chain_from_restart(rs, setup=setup, baselines=False)
    assert out["success"] and out["periods"] == 2 and int(out["status"]) == DampedStatus.OPTIMAL
    assert out["fuel_kg"] == pytest.approx(rs["fuel_kg"], rel=1e-9)
    assert out["savings_pct"]["steady"] is not None and out["baselines"]["unconstrained"]["status"] == "not_computed"
    with pytest.raises(InputError, match="restart"):
        solve_chain_from_restart({"periods": 2}, setup=setup)


@pytest.mark.parametrize("corrector", [True, False])
def test_coupling_steps_are_continuation_correctors(setup, monkeypatch, corrector):
    """A short K = 2 coupling path (u = 0, 0.1, 0.2): the path's first solve has the engine's full
    globalization; the steps after it are continuation correctors without the fallback
    (``STEP_CORRECTOR``), or, switched off, the full globalization as well; the same path either way."""
    from shooting.problems.cruise.chain_solve import engine_solve_chain

    seen = []

    def recording(*a, **kw):
        seen.append((kw.get("corrector", False), kw.get("fallback", "engine default")))
        return engine_solve_chain(*a, **kw)

    monkeypatch.setattr(cc, "engine_solve_chain", recording)
    monkeypatch.setattr(cc, "STEP_CORRECTOR", corrector)
    rs, (x, y, p) = _load("damped_phi0_restart.json")
    prob1 = chain_problem(setup, 1, setup.e0_J_kg, per_period=tuple(rs["throttles"]))
    cp = cc.couple_periods(prob1, SimpleNamespace(x=x, y=y, p=p), 2, step=0.1, u_stop=0.2)
    assert cp["success"] and cp["lam_values"] == pytest.approx([0.0, 0.1, 0.2])
    step = (True, False) if corrector else (False, "engine default")
    assert seen == [(False, "engine default"), step, step]
