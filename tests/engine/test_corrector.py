"""``solve_bvp(..., corrector=True)``: the Newton solve of a continuation step.

A corrector starts from a predicted guess; when Newton shows it will not converge from there it
stops with ``CORRECTOR_STOPPED`` (the cure is a shorter step) instead of restarting, taking
trust-region steps and running the fallback.  Where Newton converges it changes nothing.
Bratu's problem ``y'' + lam e^y = 0``, ``y(0) = y(1) = 0`` has its fold at lam* = 3.51383:
beyond it there is no solution.
"""
from types import SimpleNamespace

import numpy as np
import pytest

from shooting.engine import MESSAGES, Status, solve_bvp
from shooting.engine._newton import NewtonOptions, _Newton

import engine_problems as ex

LAM_FOLD = 3.513830719


def _bratu(lam):
    def fun(x, y):
        return np.vstack([y[1], -lam * np.exp(y[0])])

    def bc(a, b):
        return np.array([a[0], b[0]])

    return fun, bc


@pytest.fixture(scope="module")
def near_fold():
    """The lower-branch solution at lam = 3.5, just below the fold."""
    fun, bc = _bratu(3.5)
    x = np.linspace(0.0, 1.0, 6)
    y = np.vstack([0.8 * np.sin(np.pi * x), 0.8 * np.pi * np.cos(np.pi * x)])
    r = solve_bvp(fun, bc, x, y, tol=1e-8)
    assert r.success
    return r


@pytest.mark.parametrize("lam", [3.52, 3.6, 4.0])
def test_a_step_past_the_fold_stops_the_corrector_sooner(near_fold, lam):
    """Past the fold both fail; the corrector says so in fewer residual evaluations, with its status
    and the advice to shorten the step."""
    assert lam > LAM_FOLD
    fun, bc = _bratu(lam)
    plain = solve_bvp(fun, bc, near_fold.x, near_fold.y, tol=1e-8, fallback=False)
    corr = solve_bvp(fun, bc, near_fold.x, near_fold.y, tol=1e-8, corrector=True)
    assert not plain.success and not corr.success
    assert corr.status == Status.CORRECTOR_STOPPED == 9 and corr.status_name == "corrector_stopped"
    assert "shorter continuation step" in corr.message
    assert corr.nfev < plain.nfev
    assert corr.fallback is None or not corr.fallback  # the corrector never runs the fallback


@pytest.mark.parametrize("with_jac", [True, False])
def test_a_converging_step_is_the_same_with_and_without_the_corrector(near_fold, with_jac):
    """lam 3.5 -> 3.3 (the same branch): the corrector takes Newton's own steps, bit for bit."""
    pr = ex.bratu(3.3)
    args = pr.args(with_jac)
    args.update(x=near_fold.x, y=near_fold.y)
    a = solve_bvp(**args, tol=1e-8)
    b = solve_bvp(**args, tol=1e-8, corrector=True)
    assert a.success and b.success and a.niter == b.niter and a.nfev == b.nfev
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_allclose(b.sol(b.x)[0], pr.exact(b.x)[0], atol=1e-6)


def _stub(**opts):
    """A stand-in of the solver state for :meth:`_Newton.corrector_stop` (its outcome reporter)."""
    return SimpleNamespace(opts=NewtonOptions(corrector=True, **opts), damping=[], niter=3,
                           z=None, ev=None, out=lambda status, detail, z, ev: (status, detail))


def test_falling_damping_factors_stop_the_corrector():
    """Two drops in a row by at least half with theta above 0.8: stop (the damping pattern seen
    on the cruise paths near their stalls).  Damping that grows back, or contracts, does not."""
    s = _stub()
    assert _Newton.corrector_stop(s, 0.377, 0.09) is None
    assert _Newton.corrector_stop(s, 0.0945, 0.913) is None
    status, detail = _Newton.corrector_stop(s, 0.00893, 0.991)
    assert status == Status.CORRECTOR_STOPPED and "lam 0.38, 0.095, 0.0089" in detail
    for seq in ([(0.1, 0.69), (0.4, 0.62), (1.0, 0.8)],  # a converging step damped at first
                [(0.5, 0.9), (0.2, 0.5), (0.05, 0.95)],  # the middle step contracts well
                [(1.0, 1.36), (0.539, 0.461), (0.116, 0.884)]):  # 0.539 is not below half of 1
        s = _stub()
        assert all(_Newton.corrector_stop(s, lam, th) is None for lam, th in seq)


def test_corrector_status_has_a_message_saying_what_to_try():
    name, text = MESSAGES[Status.CORRECTOR_STOPPED]
    assert name == "corrector_stopped" and "Try:" in text and "corrector=False" in text


def test_continuation_to_the_fold_with_correctors():
    """The engine's continuation in lam toward 3.6: it ends at the fold (the step falls below
    min_step) either way, after the same solves at the same lam values; with correctors in fewer
    residual evaluations (109 against 160 when written)."""
    from shooting.engine import continuation

    x = np.linspace(0.0, 1.0, 6)
    guess = dict(x=x, y=np.zeros((2, x.size)), p=None)

    def run(corr):
        calls = []

        def solve(lam, seed):
            fun, bc = _bratu(lam)
            r = solve_bvp(fun, bc, seed.x, seed.y, tol=1e-8, fallback=False, corrector=corr and not seed.first)
            calls.append(r.nfev)
            return r

        c = continuation(solve, 1.0, 3.6, guess, step=0.5, min_step=0.01, predictor="none")
        return c, sum(calls)

    (plain, n_plain), (corr, n_corr) = run(False), run(True)
    assert plain.status == corr.status == 1 and not corr.success
    assert 3.4 < corr.lam < LAM_FOLD and corr.lam == plain.lam and corr.nsolve == plain.nsolve
    assert n_corr < n_plain
