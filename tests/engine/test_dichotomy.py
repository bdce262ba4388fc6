"""Exponentially dichotomic problems: a turning point whose transition matrix grows like
``exp(1 / 2 eps)``, far beyond the floating-point range for small ``eps``.

``eps y'' + x y' = 0`` on [-1, 1], ``y(-1) = -1``, ``y(1) = 1``: ``y = erf(x / sqrt(2 eps)) /
erf(1 / sqrt(2 eps))``; on [-1, 0] ``y'`` grows by ``exp(1 / 2 eps)`` (e^5000 at eps = 1e-4,
e^10000 at 5e-5), so the segments must be cut into about ``log ||Phi|| / log max_growth`` pieces.
"""
import re
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_bvp as scipy_solve_bvp

from shooting.engine import Status, solve_bvp
from shooting.engine import _fallback, _growth

from engine_problems import turning_point


XT = np.linspace(-1.0, 1.0, 801)


def error(res, exact):
    return float(np.abs(res.sol(XT)[0] - exact(XT)).max())


def solve_without_warnings(*args, **options):
    """``solve_bvp``, failing on any RuntimeWarning that reaches the caller."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        return solve_bvp(*args, **options)


@pytest.mark.parametrize("eps", [1e-3, 1e-4])
def test_converges_to_the_erf_solution_at_tight_tol(eps):
    fun, bc, x, y, exact = turning_point(eps)
    res = solve_without_warnings(fun, bc, x, y, tol=1e-6)
    assert res.status == Status.CONVERGED, res.message
    assert error(res, exact) <= 1e-6
    assert res.x.size <= 1000


@pytest.mark.parametrize("eps", [1e-3, 1e-4])
def test_at_the_defaults_no_worse_than_scipy(eps):
    fun, bc, x, y, exact = turning_point(eps)
    res = solve_without_warnings(fun, bc, x, y)
    ref = scipy_solve_bvp(fun, bc, x, y)
    assert res.status == Status.CONVERGED and ref.status == 0
    assert error(res, exact) <= error(ref, exact)


def test_one_cut_by_the_predicted_growth():
    # e^5000 over [-1, 0]: the overflowing prediction used to cap each segment at 64 pieces and
    # need three passes (915 nodes); the log growth cuts them once, ~1.5 * 5000 / log(1e4) pieces
    fun, bc, x, y, exact = turning_point(1e-4)
    res = solve_without_warnings(fun, bc, x, y)
    assert res.success
    growth_passes = [h for h in res.history if h["failure"] == "growth"]
    assert len(growth_passes) == 1 and growth_passes[0]["n_nodes"] == 11
    assert res.history[1]["n_nodes"] == res.x.size
    assert 1.5 * 5000 / np.log(1e4) < res.x.size < 1.5 * 5000 / np.log(1e4) + 20


def test_growth_beyond_max_nodes_ends_quickly_with_max_nodes():
    fun, bc, x, y, exact = turning_point(5e-5)
    res = solve_without_warnings(fun, bc, x, y)
    assert res.status == Status.MAX_NODES and not res.success
    assert "max_nodes" in res.message
    needed = int(re.search(r"needs at least (\d+) nodes", res.message).group(1))
    assert 1000 < needed < 1200  # 1e4 / log(1e4) pieces on [-1, 0] and the other nodes
    assert res.nfev < 20
    # the fallback cannot help (its re-seed has fewer nodes, each growing more): skipped, and why
    assert res.fallback is not None and res.fallback["success"] is False
    assert "max_nodes" in res.fallback["skipped"] and res.fallback["attempts"] == []


def test_growth_beyond_max_nodes_converges_with_more_nodes():
    fun, bc, x, y, exact = turning_point(5e-5)
    res = solve_without_warnings(fun, bc, x, y, max_nodes=5000)
    assert res.status == Status.CONVERGED, res.message
    assert error(res, exact) <= error(scipy_solve_bvp(fun, bc, x, y), exact)
    assert res.nfev < 20


def test_cut_fits_a_max_nodes_below_the_margin():
    # eps = 1e-4 needs ~552 nodes at the least, 823 with the margin: 600 allowed, the margin shrinks
    fun, bc, x, y, exact = turning_point(1e-4)
    res = solve_without_warnings(fun, bc, x, y, max_nodes=600)
    assert res.status == Status.CONVERGED, res.message
    assert res.x.size <= 600
    assert error(res, exact) <= 1e-5


def test_huge_log_growth_gives_finite_piece_counts():
    from shooting.engine._model import BoundaryConditions, UserModel
    from shooting.engine._shooting import Geometry, Shooting
    eps = 1e-4
    fun, bc, *_ = turning_point(eps)

    def jac(x, y):
        J = np.zeros((2, 2, x.size))
        J[0, 1] = 1.0
        J[1, 1] = -x / eps
        return J
    nodes = np.array([-1.0, -0.8, 0.0])
    sh = Shooting(UserModel(fun, jac, 2, 0), BoundaryConditions(bc, None, 2, 0), Geometry.single(nodes),
                  2, 0, 1e-6, 1e-8)
    Y = np.vstack([nodes, np.ones(3)])
    segs, tau_s = np.array([0, 1]), np.array([0.01, 0.05])
    exact_log = lambda a, b: (a * a - b * b) / (2 * eps)  # noqa: E731
    g_s = np.exp([exact_log(-1.0, -0.998), exact_log(-0.8, -0.76)])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        total, profiles = sh.predicted_growth(Y, np.zeros(0), nodes, segs, tau_s, g_s)
        log_total, _ = _growth.predicted_log_growth(sh.model, sh.geom.seg_arc, Y, np.zeros(0), nodes, segs,
                                                    tau_s, g_s)
        np.testing.assert_allclose(log_total, [exact_log(-1.0, -0.8), exact_log(-0.8, 0.0)], rtol=0.02)
        assert np.all(np.isinf(total))  # e^1800 and e^3200: beyond the floating-point range
        assert [profiles[i][1][-1] for i in (0, 1)] == pytest.approx(log_total)
        new, z = sh.split_by_growth(sh.pack(Y, np.zeros(0)), segs, np.full(3, np.inf), 1e4, profiles=profiles,
                                    max_nodes=1000)
    want = np.ceil(1.5 * log_total / np.log(1e4))  # 293 and 522 pieces, not 64
    assert new.m == 3 + int(np.sum(want - 1))
    assert np.all(np.diff(new.geom.x(np.zeros(0))) > 0) and np.all(np.isfinite(z))
    # a smaller max_nodes lowers the margin; below the least cut there is no split but a reason
    fitted, _ = sh.split_by_growth(sh.pack(Y, np.zeros(0)), segs, np.full(3, np.inf), 1e4, profiles=profiles,
                                   max_nodes=600)
    assert np.ceil(log_total / np.log(1e4)).sum() + 1 <= fitted.m <= 600
    none, why = sh.split_by_growth(sh.pack(Y, np.zeros(0)), segs, np.full(3, np.inf), 1e4, profiles=profiles,
                                   max_nodes=300)
    assert none is None and why.startswith(_growth.GROWTH_NODES_DETAIL) and "max_nodes=300" in why


def test_fit_pieces():
    ratio = np.array([1e300, 2.0])
    pieces, least, wanted = _growth.fit_pieces(ratio, 1.5, 1000)
    assert pieces is None and np.isfinite(least) and least > 1e299
    pieces, least, wanted = _growth.fit_pieces(np.array([100.0, np.nan]), 1.5, 1000)
    assert pieces.tolist() == [150, 64] and least == 99 + 1 and wanted == 149 + 63
    pieces, _, _ = _growth.fit_pieces(np.array([100.0, 10.0]), 1.5, 120)
    assert np.all(pieces >= [100, 10]) and np.sum(pieces - 1) <= 120 and pieces.dtype.kind == "i"


class _Ev:
    def __init__(self, ok, F=(0.0,)):
        self.ok, self.F, self.z = ok, np.array(F), np.zeros(1)


def test_guarded_root_method_stops_after_hopeless_evaluations_in_a_row():
    seq = iter([_Ev(True), _Ev(False), _Ev(True), _Ev(False), _Ev(False), _Ev(False), _Ev(True)])
    calls = []

    class Record:
        count = 0

        def __call__(self, sh, z, jac):
            calls.append(z)
            return next(seq)
    guarded = _fallback._Guarded(Record(), 3)
    for _ in range(5):
        guarded(None, 0, False)
    with pytest.raises(_fallback._FailedInARow):
        guarded(None, 0, False)
    assert len(calls) == 6 and guarded.count == 0
    assert _fallback.hopeless_evaluation(_Ev(True, [1e200, 1.0]))  # |F|^2 overflows
    first = _fallback._Guarded(lambda sh, z, jac: _Ev(True, [np.inf]), 3)
    with pytest.raises(_fallback._FailedInARow):
        first(None, 0, False)  # a hopeless start: at once


def test_fallback_on_overflowing_segments_stops_at_once(monkeypatch):
    # were the fallback to run after the growth outcome, its 61 uniform nodes grow by e^650 each:
    # the residual norm overflows at the re-seed (it used to take ~50 evaluations of 1-2 s)
    monkeypatch.setattr(_fallback, "growth_bound", lambda out: False)
    fun, bc, x, y, exact = turning_point(5e-5)
    res = solve_without_warnings(fun, bc, x, y)
    assert res.status == Status.MAX_NODES
    attempt = res.fallback["attempts"][0]
    assert attempt["status"] == Status.NONFINITE and attempt["nfev"] <= _fallback.FALLBACK_FAILURES
    assert "fallback on 61 nodes: hybr nonfinite" in res.message
    assert res.nfev < 10
