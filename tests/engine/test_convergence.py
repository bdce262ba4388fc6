"""Problem families with exact solutions, each with and without analytic Jacobians."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shooting.engine import solve_bvp

import engine_problems as ex
from engine_support import max_error
from engine_support import legacy  # noqa: E402

solve_bvp = legacy(solve_bvp)  # these tests check the method at tight tolerances (LEGACY)

EXACT = [ex.linear_sin, ex.sturm_liouville, lambda: ex.bratu(1.0), lambda: ex.bratu(3.0), ex.nonlinear_bc]


@pytest.mark.parametrize("jac", [False, True], ids=["fd", "analytic"])
@pytest.mark.parametrize("make", EXACT, ids=["linear", "sturm_liouville", "bratu1", "bratu3", "nonlinear_bc"])
def test_exact_solutions(make, jac):
    pr = make()
    res = solve_bvp(**pr.args(jac))
    assert res.status == 0, res.message
    assert res.success
    assert max_error(res, pr) < 1e-8
    if pr.p_exact is not None:
        assert abs(res.p[0] - pr.p_exact[0]) < 1e-8
    # dense output and the nodes agree
    assert np.allclose(res.sol(res.x), res.y, atol=1e-10)
    assert res.sol(0.3).shape == (2,)
    assert res.continuity_norm < 1e-9 and res.boundary_norm < 1e-9


def test_sturm_liouville_eigenvalue():
    pr = ex.sturm_liouville(guess=8.0)
    res = solve_bvp(**pr.args(True))
    assert res.success
    assert res.p[0] == pytest.approx(np.pi ** 2, abs=1e-9)


@pytest.mark.parametrize("jac", [False, True], ids=["fd", "analytic"])
def test_van_der_pol_period(jac):
    pr = ex.van_der_pol(1.0)
    res = solve_bvp(**pr.args(jac))
    assert res.success, res.message
    assert abs(res.p[0] - ex.VDP_PERIOD_MU1) < 1e-9
    # the dense output is an orbit of the ODE over the whole period
    t = np.linspace(0, 1, 7)
    ref = solve_ivp(lambda s, y: pr.fun(np.atleast_1d(s), y[:, None], res.p)[:, 0], [0, 1], res.y[:, 0],
                    t_eval=t, rtol=1e-12, atol=1e-12)
    assert np.abs(res.sol(t) - ref.y).max() < 1e-8


@pytest.mark.parametrize("jac", [False, True], ids=["fd", "analytic"])
@pytest.mark.parametrize("e", [0.0, 0.5])
def test_kepler_period(e, jac):
    pr = ex.kepler(e)
    res = solve_bvp(**pr.args(jac))
    assert res.success, res.message
    assert abs(res.p[0] - 2 * np.pi) < 1e-8
    # periodic: back at perihelion after one period
    assert np.abs(res.y[:, -1] - res.y[:, 0]).max() < 1e-8
    assert res.y[0, 0] == pytest.approx(1 - e, abs=1e-12)


def _unstable(k=10.0):
    """``y'' = k^2 y`` on [0, 1], ``y(0) = y(1) = 1``: ``y = cosh(k (x - 1/2)) / cosh(k / 2)``."""
    def fun(x, y):
        return np.vstack([y[1], k * k * y[0]])

    def bc(ya, yb):
        return np.array([ya[0] - 1, yb[0] - 1])

    def exact(x):
        return np.vstack([np.cosh(k * (x - 0.5)), k * np.sinh(k * (x - 0.5))]) / np.cosh(k / 2)
    return fun, bc, exact


def test_ill_conditioned_segments_are_split():
    fun, bc, exact = _unstable(12.0)
    x = np.array([0.0, 1.0])  # one segment: ||Phi|| ~ e^12 > max_growth
    res = solve_bvp(fun, bc, x, np.ones((2, 2)), steps_per_segment=None)
    assert res.success, res.message
    assert res.x.size > 2
    xx = np.linspace(0, 1, 101)
    assert np.abs(res.sol(xx) - exact(xx)).max() < 1e-8


def test_refine_false_keeps_the_nodes():
    fun, bc, exact = _unstable(3.0)
    x = np.linspace(0, 1, 4)
    res = solve_bvp(fun, bc, x, np.ones((2, 4)), refine=False)
    assert res.success
    assert np.array_equal(res.x, x)
    assert np.abs(res.sol(x) - exact(x)).max() < 1e-9
