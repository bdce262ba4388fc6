"""The hooks of ``shooting.engine.continuation`` the cruise continuations use: a rejected step,
a custom step rule, a stop by the callback, a converged start taken as given."""
import numpy as np
import pytest
from scipy.optimize import OptimizeResult

from shooting.engine import continuation


def _solver(fail_above=np.inf, niter=3):
    """A stand-in solve: converges for lam <= fail_above, records every lam it is asked for."""
    calls = []

    def solve(lam, seed):
        calls.append((lam, bool(seed.first)))
        return OptimizeResult(success=lam <= fail_above, niter=niter, x=np.zeros(2), y=np.zeros((1, 2)), p=None,
                              sol=None, lam=lam)

    return solve, calls


def test_step_rule_replaces_the_adaptation():
    solve, calls = _solver()
    c = continuation(solve, 0.0, 1.0, {}, step=0.25, predictor="none", step_rule=lambda h, h_eff, r: h)
    assert c.status == 0 and c.success
    np.testing.assert_allclose(c.lam_values, [0.0, 0.25, 0.5, 0.75, 1.0])
    assert calls[0] == (0.0, True) and not any(first for _, first in calls[1:])


def test_a_rejected_step_shrinks_like_a_failure():
    solve, calls = _solver(niter=9)
    c = continuation(solve, 0.0, 1.0, {}, step=0.5, min_step=0.1, predictor="none",
                     accept=lambda lam, r: lam < 0.3, step_rule=lambda h, h_eff, r: h if r.success else h / 2)
    assert c.status == 1 and not c.success
    assert c.lam_values == [0.0, 0.25]
    assert c.nfail == 3 and c.lam == 0.25  # rejected at 0.5, then at 0.5 and 0.375 from 0.25


def test_callback_stops_the_path_and_skip_start_solves_nothing_at_start():
    solve, calls = _solver()
    start = OptimizeResult(success=True, niter=0, x=np.zeros(2), y=np.zeros((1, 2)), p=None, sol=None, lam=0.0)
    c = continuation(solve, 0.0, 1.0, start, step=0.1, predictor="none", skip_start=True, max_step=0.1,
                     callback=lambda lam, r: lam > 0.25)
    assert c.status == 4 and c.success
    assert c.results[0] is start and c.nsolve == 3
    assert [lam for lam, _ in calls] == pytest.approx([0.1, 0.2, 0.3])
