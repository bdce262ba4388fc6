"""The early stop of the Newton iteration: a solve whose observed rate cannot reach tol within
max_iter ends at once with MAX_ITER (and a message saying so); a solve that can, converges exactly
as without it."""
import numpy as np
import pytest

from shooting import solve_bvp
from shooting.engine import Status
from shooting.engine._newton import _crawl, _hopeless


def bratu(x, y):
    return np.vstack([y[1], -np.exp(y[0])])


def bratu_bc(ya, yb):
    return np.array([ya[0], yb[0]])


def inexact_jac(x, y):
    """Three times the true d(-exp y)/dy: Newton converges linearly (rate ~0.35 from zero)."""
    J = np.zeros((2, 2, x.size))
    J[0, 1] = 1.0
    J[1, 0] = -3.0 * np.exp(y[0])
    return J


def _solve(**kw):
    x = np.linspace(0, 1, 5)
    return solve_bvp(bratu, bratu_bc, x, np.zeros((2, 5)), fun_jac=inexact_jac, fallback=False, tol=1e-10, **kw)


def test_rate_test_needs_a_steady_linear_phase():
    d = [1e-1, 5e-2, 2.5e-2, 1.25e-2]  # rate 0.5: 27 more steps to 1e-10
    assert _hopeless(d, 1e-10, 10, 3, 0.3, 1.5) == (pytest.approx(np.log(1e-8 / 1.25) / np.log(0.5)), 0.5)
    assert _hopeless(d, 1e-10, 30, 3, 0.3, 1.5) is None  # enough budget
    assert _hopeless(d[1:], 1e-10, 10, 3, 0.3, 1.5) is None  # too few steps to judge
    assert _hopeless([1e-1, 1e-2, 1e-4, 1e-8], 1e-10, 2, 3, 0.3, 1.5) is None  # quadratic: fast
    assert _hopeless([1e-1, 2e-1, 1e-1, 5e-2], 1e-10, 2, 3, 0.3, 1.5) is None  # a growing correction
    assert _hopeless(d, 1e-1, 1, 3, 0.3, 1.5) is None  # already within tol


def test_crawl_test():
    norms = [1.0, 0.99, 0.98, 0.97]
    need, rate = _crawl(norms, 1e-8, 10, 3, 0.8, 1.5)
    assert rate == pytest.approx(0.97 ** (1 / 3)) and need > 15
    assert _crawl([1.0, 0.5, 0.25, 0.125], 1e-8, 10, 3, 0.8, 1.5) is None  # falling fast
    assert _crawl([1.0, 1.0, 1.0, 1.0], 1e-8, 10, 3, 0.8, 1.5)[0] == np.inf  # no progress
    assert _crawl(norms[:3], 1e-8, 10, 3, 0.8, 1.5) is None


def test_linear_convergence_stops_early_within_a_short_budget():
    res = _solve(max_iter=8)
    assert res.status == Status.MAX_ITER and not res.success
    assert res.niter < 8 and "stopped early" in res.message and "converging linearly" in res.message
    full = _solve(max_iter=8, early_stop=False)
    assert full.status == Status.MAX_ITER and full.niter == 8


def test_enough_budget_converges_as_without_the_early_stop():
    a, b = _solve(max_iter=50), _solve(max_iter=50, early_stop=False)
    assert a.status == b.status == Status.CONVERGED
    assert a.niter == b.niter > 8  # the linear phase is long, and the budget suffices
    np.testing.assert_array_equal(a.y, b.y)


def test_option_is_recorded_and_checked():
    from shooting.engine import _recording, _validation
    from shooting.engine.solver import ROOT_METHODS
    from shooting.engine._fallback import fallback_methods

    s = _validation.check_options(method="newton", root_methods=ROOT_METHODS, tol=1e-3, bc_tol=None, rtol=None,
                                  atol=None, max_growth=1e4, max_iter=50, max_steps=10000, max_nodes=1000,
                                  fallback=True, verbose=0, refine=True, steps_per_segment=None,
                                  reuse_jacobian=True, root_options=None, fallback_methods=fallback_methods,
                                  early_stop=False)
    assert s.early_stop is False and _recording.options_info(s, None, None)["early_stop"] is False
