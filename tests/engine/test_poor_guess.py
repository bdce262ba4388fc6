"""Convergence from poor guesses (bounded iterations) and the small-system linear algebra.

Van der Pol mu = 5 from the mu = 1 cycle: damped Newton fails at once, the
trust-region phase stalls on a local minimum of |F|^2 and must hand over to the
fallback early; Kepler e = 0.5 from a circle converges by damped Newton alone.
"""
import numpy as np
import pytest
import scipy.sparse as sp

from shooting import solve_bvp
from shooting.engine import Status
from shooting.engine._linear import DENSE_MAX, DenseLU, LinearSolver, factored
from shooting.engine._newton import _stalled

import engine_problems as ex

VDP5_PERIOD = 11.6122307  # runs/bench_engine.py POOR_GUESSES (ours and scipy's at rtol 1e-10)


def test_van_der_pol_mu5_from_the_mu1_cycle():
    pr = ex.van_der_pol(5.0, m=20, period_guess=7.5)
    res = solve_bvp(**pr.args(True))
    assert res.status == Status.CONVERGED
    assert abs(res.p[0] - VDP5_PERIOD) < 1e-5
    assert np.all(res.rms_residuals <= 1e-3)
    assert res.fallback is not None and res.fallback["success"]
    # the stalled trust region hands over after about stall_window steps, not max_iter = 50
    before = next(i for i, h in enumerate(res.history) if h["n_nodes"] == res.fallback["nodes"])
    assert before <= 30
    attempt = res.fallback["attempts"][0]
    assert attempt["polish"]["niter"] <= 3  # hybr stopped at the first point meeting tol
    assert res.niter <= 150


def test_van_der_pol_mu5_hands_over_at_the_guess():
    """Damping fails at the guess itself (the Newton step takes T from 7.5 to -18): with a
    fallback to run, the solve hands over at once instead of crawling in the trust region;
    its first trial is step-capped like every other; hybr re-uses the evaluations it asks for again."""
    pr = ex.van_der_pol(5.0, m=20, period_guess=7.5)
    res = solve_bvp(**pr.args(True))
    assert res.status == Status.CONVERGED and abs(res.p[0] - VDP5_PERIOD) < 1e-5
    before = next(i for i, h in enumerate(res.history) if h["n_nodes"] == res.fallback["nodes"])
    assert before <= 5  # the guess with J and the trials of one damped step
    assert res.niter <= 100 and res.nfev <= 100
    # the full Newton step fails fast (step cap of the initial evaluation), not by step-size underflow
    assert res.history[1]["failure"] in ("max_steps", None)
    # the fallback never re-integrates a point for its residual alone
    fb = res.history[before:]
    assert not any(h["step_norm"] == 0 and not h["jacobian"] for h in fb[1:])


def test_van_der_pol_mu5_without_fallback_keeps_the_trust_region():
    pr = ex.van_der_pol(5.0, m=20, period_guess=7.5)
    res = solve_bvp(**pr.args(True), fallback=False, max_iter=8, early_stop=False)
    assert res.status == Status.MAX_ITER and res.niter == 8  # trust-region steps, no hand-over
    # with the early stop (the default) the crawl of those steps ends the solve sooner
    es = solve_bvp(**pr.args(True), fallback=False, max_iter=8)
    assert es.status == Status.MAX_ITER and es.niter < 8 and "trust-region steps reduce" in es.message


def test_kepler_from_a_circle():
    pr = ex.kepler(0.5, m=12)
    res = solve_bvp(**pr.args(True))
    assert res.status == Status.CONVERGED and res.fallback is None
    assert abs(res.p[0] - 2 * np.pi) < 1e-5
    assert res.niter <= 15


def test_stall_test():
    assert not _stalled([8.0] * 10, 10, 0.5)  # not enough steps yet
    assert _stalled([8.0] + [6.0] * 10, 10, 0.5)  # 8 -> 6 in 10 steps: stalled
    assert not _stalled([8.0] + [3.9] * 10, 10, 0.5)  # halved: progress
    assert not _stalled([8.0] * 30, 0, 0.5)  # disabled


def _tridiagonal(N, eps=0.0):
    main = np.full(N, 4.0)
    main[-1] = eps if eps else 4.0
    return sp.diags([np.ones(N - 1), main, np.ones(N - 1)], [-1, 0, 1], format="csc")


def test_dense_factorization_matches_the_sparse_one():
    A = _tridiagonal(12)
    b = np.arange(12.0)
    d, s = DenseLU(A), LinearSolver(A)
    np.testing.assert_allclose(d.solve(b), s.solve(b), rtol=1e-13)
    assert d.rcond == pytest.approx(s.rcond, rel=1e-6) and not d.singular
    assert isinstance(factored(A), DenseLU)
    assert isinstance(factored(_tridiagonal(DENSE_MAX + 1)), LinearSolver)


def test_dense_factorization_flags_singular():
    A = sp.csc_matrix(np.array([[1.0, 1.0], [1.0, 1.0]]))
    d = DenseLU(A)
    assert d.singular and d.rcond == 0.0
    np.testing.assert_allclose(d.solve(np.array([1.0, 1.0])), [0.5, 0.5], rtol=1e-10)
