"""Multi-arc problems: a bang-bang optimal control solved through its necessary conditions."""
import numpy as np
import pytest

from shooting.engine import solve_bvp

from engine_problems import Problem
from test_jacobian import _system, fd_check
from engine_support import legacy  # noqa: E402

solve_bvp = legacy(solve_bvp)  # these tests check the method at tight tolerances (LEGACY)


def min_time_double_integrator(m=6):
    """Minimum-time transfer of ``x'' = u``, ``|u| <= 1``, from (1, 0) to the origin.

    States ``(x, v, lam_x, lam_v)`` in normalized time, ``p = [T, s]``: u = -1 on
    arc 0, +1 on arc 1 (``u = -sign(lam_v)``), switch at ``s`` where ``lam_v = 0``,
    free final time ``H(T) = 1 + lam_x v + lam_v u = 0``.  Exact: T = 2, s = 1/2,
    ``lam_x = 1``, ``lam_v(t) = 1 - t``.
    """
    def fun(x, y, p, arc):
        u = np.where(arc == 0, -1.0, 1.0)
        return p[0] * np.vstack([y[1], u, np.zeros_like(y[0]), -y[2]])

    def fun_jac(x, y, p, arc):
        J = np.zeros((4, 4, x.size))
        J[0, 1] = p[0]
        J[3, 2] = -p[0]
        u = np.where(arc == 0, -1.0, 1.0)
        Jp = np.zeros((4, 2, x.size))
        Jp[:, 0, :] = np.vstack([y[1], u, np.zeros_like(y[0]), -y[2]])
        return J, Jp

    def bc(ya, yb, p, ys):
        return np.array([ya[0] - 1, ya[1], yb[0], yb[1], ys[3, 0], 1 + yb[2] * yb[1] + yb[3]])

    def bc_jac(ya, yb, p, ys):
        dya = np.zeros((6, 4))
        dya[0, 0] = dya[1, 1] = 1
        dyb = np.zeros((6, 4))
        dyb[2, 0] = dyb[3, 1] = 1
        dyb[5, 1], dyb[5, 2], dyb[5, 3] = yb[2], yb[1], 1.0
        dys = np.zeros((6, 4, 1))
        dys[4, 3, 0] = 1.0
        return dya, dyb, np.zeros((6, 2)), dys

    x = np.linspace(0, 1, m)
    y = np.vstack([1 - x, -x * (1 - x) * 2, np.full_like(x, 0.8), 1 - 1.5 * x])
    return Problem("min_time", fun, bc, x, y, np.array([2.5, 0.4]), fun_jac, bc_jac)


@pytest.mark.parametrize("jac", [False, True], ids=["fd", "analytic"])
def test_bang_bang_minimum_time(jac, sink):
    pr = min_time_double_integrator()
    res = solve_bvp(**pr.args(jac), switches=[1], sinks=sink)
    assert res.success, res.message
    assert res.p == pytest.approx([2.0, 0.5], abs=1e-10)
    assert res.switch_points == pytest.approx([0.5], abs=1e-10)
    # states at the switching point: x = 1/2, v = -1, lam_v = 0
    assert res.ys[:, 0] == pytest.approx([0.5, -1.0, 1.0, 0.0], abs=1e-10)
    # the switching point is a node, and the dense output is continuous there
    assert np.min(np.abs(res.x - 0.5)) < 1e-10
    assert np.allclose(res.sol(0.5 - 1e-12), res.sol(0.5), atol=1e-9)
    tt = np.linspace(0, 1, 41)
    v = res.sol(tt)[1]
    assert np.allclose(v, np.where(tt <= 0.5, -2 * tt, -2 + 2 * tt), atol=1e-9)
    assert np.min(np.abs(sink.of("iterate")[-1]["nodes"]["x"] - 0.5)) < 1e-9


@pytest.mark.parametrize("jac", [False, True], ids=["fd", "analytic"])
def test_multiarc_jacobian_matches_finite_differences(jac):
    pr = min_time_double_integrator()
    pr.x = np.array([0.0, 0.2, 0.4, 0.7, 1.0])  # 0.4 is the switching node
    pr.y = pr.y[:, :5]
    sh, z = _system(pr, jac, switches=[1])
    z = z + 0.01 * np.cos(np.arange(z.size))
    assert fd_check(sh, z) < 1e-6


def test_switch_points_must_be_inside_and_ordered():
    from shooting.errors import InputError

    pr = min_time_double_integrator()
    with pytest.raises(InputError, match="switches"):
        solve_bvp(pr.fun, pr.bc, pr.x, pr.y, [2.0, 1.5], switches=[1])
    with pytest.raises(InputError, match="switches"):
        solve_bvp(pr.fun, pr.bc, pr.x, pr.y, [2.0, 0.5], switches=[2])


def test_switch_point_inserted_as_node():
    pr = min_time_double_integrator(m=5)  # nodes 0, .25, .5, .75, 1 ; switch guess 0.4 in between
    res = solve_bvp(**pr.args(True), switches=[1], steps_per_segment=None)
    assert res.success
    assert res.x.size == 6 and np.min(np.abs(res.x - 0.5)) < 1e-10


def test_periodic_two_switches_time_scaled():
    """Triangle wave: x' = +1, -1, +1 on three arcs, switching at x = 1 and x = -1.

    The structure of a periodic bang-bang problem: free period (time scaling),
    periodicity, a phase condition, two switching points with their conditions.
    Exact: T = 4, switches at 1/4 and 3/4 of the period.
    """
    from shooting.engine import time_scaled

    def fun(t, y, p, arc):
        return np.where(arc == 1, -1.0, 1.0)[None, :] * np.ones_like(y)

    fun_s, _ = time_scaled(fun)  # q = [s1, s2, T]: switching points in normalized time, T last

    def bc(ya, yb, q, ys):
        return np.array([ya[0] - yb[0], ya[0], ys[0, 0] - 1.0, ys[0, 1] + 1.0])

    x = np.linspace(0, 1, 7)
    y = np.interp(x, [0, 0.3, 0.7, 1.0], [0, 0.8, -0.8, 0])[None, :]
    res = solve_bvp(fun_s, bc, x, y, p=[0.3, 0.7, 3.0], switches=[0, 1])
    assert res.success, res.message
    assert res.p == pytest.approx([0.25, 0.75, 4.0], abs=1e-10)
    assert res.ys[0] == pytest.approx([1.0, -1.0], abs=1e-10)
    tt = np.linspace(0, 1, 33)
    tri = np.interp(tt, [0, 0.25, 0.75, 1.0], [0, 1, -1, 0])
    assert np.abs(res.sol(tt)[0] - tri).max() < 1e-9


def test_smoothing_continuation_then_exact_switching():
    """Relaxed control u = -tanh(lam_v / eps) continued to eps = 1e-3, then the exact two-arc problem."""
    from shooting.engine import continuation

    def make(eps):
        def fun(x, y, p):
            return p[0] * np.vstack([y[1], -np.tanh(y[3] / eps), np.zeros_like(y[0]), -y[2]])

        def bc(ya, yb, p):
            return np.array([ya[0] - 1, ya[1], yb[0], yb[1], 1 + yb[2] * yb[1] - yb[3] * np.tanh(yb[3] / eps)])
        return fun, bc

    def solve(eps, seed):
        fun, bc = make(eps)
        return solve_bvp(fun, bc, seed.x, seed.y, seed.p, rtol=1e-8, tol=1e-8)

    pr = min_time_double_integrator()
    c = continuation(solve, 1.0, 1e-3, dict(x=pr.x, y=pr.y, p=[2.5]), step=0.5, scale="log")
    assert c.success, c.message
    assert c.lam_values[-1] == pytest.approx(1e-3)
    smooth = c.last
    assert smooth.p[0] == pytest.approx(2.0, abs=1e-4)
    # seed the exact problem: the switching point where lam_v changes sign
    tt = np.linspace(0, 1, 2001)
    lam_v = smooth.sol(tt)[3]
    s = tt[np.flatnonzero(np.diff(np.sign(lam_v)))[0]]
    res = solve_bvp(pr.fun, pr.bc, smooth.x, smooth.y, [smooth.p[0], s], switches=[1])
    assert res.success, res.message
    assert res.p == pytest.approx([2.0, 0.5], abs=1e-10)
