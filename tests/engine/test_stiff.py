"""Stiff problems: the lockstep Radau IIA integrator and ``integrator="auto"``."""
import numpy as np
import pytest
from scipy.special import erf

from shooting.engine import _implicit, solve_bvp
from shooting.errors import InputError


def shock(eps):
    """scipy's shock layer ``eps y'' + x y' = -eps pi^2 cos(pi x) - pi x sin(pi x)``, exact solution."""
    def fun(x, y):
        return np.vstack((y[1], -(x * y[1] + eps * np.pi ** 2 * np.cos(np.pi * x)
                                  + np.pi * x * np.sin(np.pi * x)) / eps))

    def jac(x, y):
        J = np.zeros((2, 2, x.size))
        J[0, 1] = 1.0
        J[1, 1] = -x / eps
        return J

    def exact(x):
        k = np.sqrt(2 * eps)
        return np.cos(np.pi * x) + erf(x / k) / erf(1 / k)
    return fun, jac, exact


def shock_bc(ya, yb):
    return np.array([ya[0] + 2, yb[0]])


def layer(eps):
    """``eps y'' = y``, ``y(0) = 1``, ``y(1) = 0``: a boundary layer of width sqrt(eps) at x = 0."""
    def fun(x, y):
        return np.vstack([y[1], y[0] / eps])

    def jac(x, y):
        J = np.zeros((2, 2, x.size))
        J[0, 1] = 1.0
        J[1, 0] = 1.0 / eps
        return J

    k = 1.0 / np.sqrt(eps)

    def exact(x):
        return np.exp(-k * x) * (1 - np.exp(-2 * k * (1 - x))) / (1 - np.exp(-2 * k))
    return fun, jac, exact


def layer_bc(ya, yb):
    return np.array([ya[0] - 1.0, yb[0]])


def test_shock_layer_auto_switches_and_matches_the_exact_solution():
    fun, jac, exact = shock(1e-3)
    x = np.linspace(-1, 1, 5)
    res = solve_bvp(fun, shock_bc, x, np.zeros((2, 5)), fun_jac=jac, integrator="auto")
    assert res.success
    assert res.integrator == "auto" and res.implicit_segments > 0
    xt = np.linspace(-1, 1, 801)
    assert np.abs(res.sol(xt)[0] - exact(xt)).max() < 1e-5
    assert np.all(res.rms_residuals <= 1e-3)


@pytest.mark.parametrize("with_jac", [True])  # without: the boundary layer below (seconds here)
def test_shock_layer_radau(with_jac):
    fun, jac, exact = shock(1e-2)
    x = np.linspace(-1, 1, 5)
    res = solve_bvp(fun, shock_bc, x, np.zeros((2, 5)), fun_jac=jac if with_jac else None,
                    integrator="radau")
    assert res.success
    xt = np.linspace(-1, 1, 801)
    assert np.abs(res.sol(xt)[0] - exact(xt)).max() < 1e-5


@pytest.mark.parametrize("integrator", ["radau", "auto"])
@pytest.mark.parametrize("with_jac", [True, False])
def test_boundary_layer(integrator, with_jac):
    fun, jac, exact = layer(1e-4)
    x = np.linspace(0, 1, 5)
    res = solve_bvp(fun, layer_bc, x, np.zeros((2, 5)), fun_jac=jac if with_jac else None,
                    integrator=integrator)
    assert res.success
    xt = np.linspace(0, 1, 801)
    assert np.abs(res.sol(xt)[0] - exact(xt)).max() < 1e-5
    # sol(x, 1) is the derivative of the dense output: it agrees with fun on the solution
    d = res.sol(xt, 1)
    f = fun(xt, res.sol(xt))
    assert np.all(np.abs(d - f) <= 2e-2 * (1 + np.abs(f)))
    np.testing.assert_allclose(res.sol(res.x, 1), res.yp, rtol=1e-10, atol=1e-10)


def _normalized(eps, a, h):
    fun, jac, _ = shock(eps)

    def f(tau, Y, idx):
        return fun(a[idx] + tau * h[idx], Y.T).T * h[idx][:, None]

    def fj(tau, Y, idx):
        xq = a[idx] + tau * h[idx]
        return (fun(xq, Y.T).T * h[idx][:, None], np.moveaxis(jac(xq, Y.T), 2, 0) * h[idx][:, None, None],
                np.zeros((idx.size, 2, 0)))
    return f, fj


def test_radau_sensitivity_is_the_derivative_of_the_flow():
    a, h = np.array([0.0, 0.5, -0.1]), np.array([0.1, 0.2, 0.1])  # layer, stiff, growing
    f, fj = _normalized(1e-3, a, h)
    y0 = np.array([[0.3, 2.0], [0.1, -1.0], [0.5, 3.0]])
    z0 = np.hstack([y0, np.tile(np.eye(2).ravel(), (3, 1))])
    opts = dict(rtol=1e-8, atol=1e-10)
    res = _implicit.integrate_radau(f, fj, z0, 2, sens=True, **opts)
    assert res.failure == 0 and res.method == "radau"
    Phi = res.z[:, 2:].reshape(3, 2, 2)
    d = 1e-5
    for j in range(2):
        yp, ym = y0.copy(), y0.copy()
        yp[:, j] += d
        ym[:, j] -= d
        fd = (_implicit.integrate_radau(f, fj, yp, 2, **opts).z - _implicit.integrate_radau(f, fj, ym, 2, **opts).z)
        np.testing.assert_allclose(Phi[:, :, j], fd / (2 * d), rtol=1e-5, atol=1e-6)
    assert abs(Phi[2, 1, 1] - np.exp((0.1 ** 2) / 2e-3)) < 1e-4 * np.exp(5.0)  # y' ~ exp(-x^2 / 2 eps)


def test_auto_leaves_a_non_stiff_problem_on_dop853_bit_for_bit():
    def fun(x, y, p):
        return np.vstack([y[1], -p[0] ** 2 * y[0]])

    def bc(ya, yb, p):
        return np.array([ya[0], yb[0], ya[1] - p[0]])
    def fun_jac(x, y, p):  # analytic: without it "auto" differences the flow instead (FlowDifferences)
        J = np.zeros((2, 2, x.size))
        J[0, 1], J[1, 0] = 1.0, -p[0] ** 2
        return J, np.vstack([np.zeros_like(x), -2.0 * p[0] * y[0]])[:, None, :]
    x = np.linspace(0, 1, 5)
    y = np.vstack([np.sin(3 * x), 3 * np.cos(3 * x)])
    ra = solve_bvp(fun, bc, x, y, p=[3.0], fun_jac=fun_jac, integrator="auto")
    rd = solve_bvp(fun, bc, x, y, p=[3.0], fun_jac=fun_jac, integrator="dop853")
    assert ra.implicit_segments == 0
    assert np.array_equal(ra.p, rd.p) and np.array_equal(ra.y, rd.y) and ra.nfun == rd.nfun


def test_unknown_integrator_is_an_input_error():
    fun, jac, _ = layer(1e-2)
    with pytest.raises(InputError) as info:
        solve_bvp(fun, layer_bc, np.linspace(0, 1, 3), np.zeros((2, 3)), integrator="bogus")
    text = str(info.value)
    assert "integrator" in text and "bogus" in text and "dop853" in text and "radau" in text


def test_radau_result_equals_the_dop853_one_on_a_mildly_stiff_problem():
    fun, jac, exact = layer(1e-2)
    x = np.linspace(0, 1, 5)
    rr = solve_bvp(fun, layer_bc, x, np.zeros((2, 5)), fun_jac=jac, integrator="radau")
    rd = solve_bvp(fun, layer_bc, x, np.zeros((2, 5)), fun_jac=jac, integrator="dop853")
    assert rr.success and rd.success and rr.implicit_segments == rr.x.size - 1
    assert rr.x.size == rd.x.size
    np.testing.assert_allclose(rr.y, rd.y, rtol=0, atol=1e-6)
    xt = np.linspace(0, 1, 401)
    assert np.abs(rr.sol(xt)[0] - rd.sol(xt)[0]).max() < 2e-6
    assert np.abs(rr.sol(xt)[0] - exact(xt)).max() < 1e-6


def _shock_segments(sens, a=(0.0, 0.5), h=(0.5, 0.5)):
    """The stiff half of the shock layer (eps 1e-3) as two segments from the exact states."""
    a, h = np.asarray(a), np.asarray(h)
    f, fj = _normalized(1e-3, a, h)
    _, _, exact = shock(1e-3)
    d = 1e-6
    y0 = np.stack([exact(a), (exact(a + d) - exact(a - d)) / (2 * d)], axis=1)
    z0 = np.hstack([y0, np.tile(np.eye(2).ravel(), (a.size, 1))]) if sens else y0
    calls = [0]

    def counted(*args):
        calls[0] += 1
        return f(*args)
    res = _implicit.integrate_radau(counted, fj, z0, 2, rtol=1e-6, atol=1e-8, sens=sens)
    assert res.failure == 0
    xe = a + h
    err = np.abs(res.z[:, 0] - exact(xe)).max()
    return res, calls[0], err


@pytest.mark.parametrize("sens", [False, True])
def test_radau_newton_starts_from_the_last_polynomial(sens):
    # scipy's Radau needs ~2 Newton iterations per step with its extrapolated start; a zero start
    # takes 3-4 (4.2-4.8 calls of fun and 5.3-5.8 vectorized calls per step before).  Per
    # accepted lockstep step: the Newton iterations, rejected steps, one fun_jac call
    res, calls, err = _shock_segments(sens)
    rounds = res.n_steps.max()
    assert calls <= 3.0 * rounds  # calls of fun (Newton iterations, error estimates)
    assert res.n_stages <= 4.0 * rounds  # and of fun_jac
    assert err < 1e-6


def test_radau_sensitivity_error_does_not_resolve_a_decaying_transient_to_atol():
    # [0.5, 1] decays at rate x / eps: Phi starts at I and its fast column decays through 30
    # orders of magnitude; only its size relative to the column matters (the steps stay close
    # to those of the state alone), while a growing mode stays resolved (test above: exp(5))
    plain, _, err = _shock_segments(False, a=(0.5,), h=(0.5,))
    with_phi, _, err_phi = _shock_segments(True, a=(0.5,), h=(0.5,))
    assert with_phi.n_steps[0] <= 2 * plain.n_steps[0]
    assert err < 1e-6 and err_phi < 1e-6
    Phi = with_phi.z[0, 2:].reshape(2, 2)
    np.testing.assert_allclose(Phi[0], [1.0, 1e-3 / 0.5 * (1 - 1e-3 / 0.25)], rtol=1e-3)  # y(1) wrt y(.5), y'(.5)
    assert abs(Phi[1, 1]) < 1e-20 and Phi[1, 0] == 0.0


# -- the growing segment of a first pass: stopped, predicted, cut once ------------------------
def test_lockstep_growth_limit_stops_only_the_growing_segment():
    from shooting.engine import _rk
    rates = np.array([20.0, 1.0, -3.0])  # y' = r y with its sensitivity: ||Phi|| = e^(r tau)

    def rhs(tau, Z, idx):
        return Z * rates[idx][:, None]
    z0 = np.tile([1.0, 1.0], (3, 1))
    opts = dict(rtol=1e-8, atol=1e-10)
    free = _rk.integrate_lockstep(rhs, z0, 1, **opts)
    limit = 1e4

    def measure(Z, idx):
        return np.abs(Z[:, 1])
    cut = _rk.integrate_lockstep(rhs, z0, 1, growth=(measure, limit), **opts)
    assert free.failure == _rk.OK and cut.failure == _rk.GROWN and cut.failed_segment == 0
    # the others finish with the very same numbers
    assert np.array_equal(cut.z[1:], free.z[1:]) and np.array_equal(cut.n_steps[1:], free.n_steps[1:])
    assert np.isnan(cut.grown_tau[1:]).all()
    tau, g = cut.grown_tau[0], cut.grown_value[0]
    assert 0 < tau < 0.7 and g > limit and cut.n_steps[0] < free.n_steps[0]
    assert abs(np.log(g) - 20.0 * tau) < 1e-6  # where it stopped, what it had grown
    assert cut.z[0, 1] == pytest.approx(g)


def test_shock_layer_first_pass_stops_the_growing_segments_and_cuts_once():
    # the transition matrix grows by e^375 on [-1, -0.5] and e^125 on [-0.5, 0]: the first pass
    # stops both segments at ||Phi|| > max_growth^2 instead of integrating them whole, the
    # logarithmic norm of f_y predicts the rest, and one cut into pieces of equal predicted
    # growth suffices (the uniform cuts needed a second one: 5 -> 86 -> 91 nodes)
    fun, jac, exact = shock(1e-3)
    x = np.linspace(-1, 1, 5)
    calls = [0]

    def counted(x_, y_):
        calls[0] += 1
        return fun(x_, y_)
    res = solve_bvp(counted, shock_bc, x, np.zeros((2, 5)), fun_jac=jac)
    assert res.success
    h = res.history
    assert h[0]["failure"] == "growth" and h[0]["n_nodes"] == 5
    assert all(e["failure"] == "" and e["n_nodes"] == res.x.size for e in h[1:])
    assert 60 < res.x.size < 110
    assert len(h) <= 4
    xt = np.linspace(-1, 1, 801)
    assert np.abs(res.sol(xt)[0] - exact(xt)).max() < 1e-5
    assert np.all(res.rms_residuals <= 1e-3)
    assert calls[0] < 2500  # 4667 with the whole first pass and the second cut


def test_growth_prediction_from_the_logarithmic_norm():
    # y'' = -x y' / eps (the shock layer's homogeneous part): ||Phi||_inf grows by about
    # exp((x0^2 - x1^2) / 2 eps); stopped a fifth of the way, the prediction is the whole growth
    from shooting.engine._model import BoundaryConditions, UserModel
    from shooting.engine._shooting import Geometry, Shooting
    fun, jac, _ = shock(1e-3)
    model = UserModel(fun, jac, 2, 0)
    sh = Shooting(model, BoundaryConditions(shock_bc, None, 2, 0), Geometry.single([-1.0, -0.5, 0.0]),
                  2, 0, 1e-6, 1e-8)
    Y, x = np.zeros((2, 3)), np.array([-1.0, -0.5, 0.0])
    segs = np.array([0, 1])
    tau_s = np.array([0.2, 0.2])
    exact_log = lambda a, b: (a * a - b * b) / 2e-3  # noqa: E731
    g_s = np.exp([exact_log(-1.0, -0.9), exact_log(-0.5, -0.4)])
    total, prof = sh.predicted_growth(Y, np.zeros(0), x, segs, tau_s, g_s)
    np.testing.assert_allclose(np.log(total), [exact_log(-1.0, -0.5), exact_log(-0.5, 0.0)], rtol=0.02)
    tau, cum = prof[1]
    assert np.all(np.diff(cum) >= 0) and cum[-1] == pytest.approx(np.log(total[1]))


def test_polishing_steps_take_the_newton_error_below_the_integrators():
    # Butler-Volmer boundary conditions (scipy's test problem), exact solution y = a + b x from
    # the two boundary equations solved to 40 digits (scipy's test data round b to 8 digits,
    # an error of 8e-8 at x = 0.1): the Newton iteration used to stop at |bc| 2.9e-7
    from scipy.integrate.tests import test_bvp as sp
    a, b = -0.13426437448537159358, -1.1308716060662070661
    x = np.linspace(0, 0.1, 5)
    res = solve_bvp(sp.nonlin_bc_fun, sp.nonlin_bc_bc, x, np.zeros((2, 5)))
    assert res.success
    xt = np.linspace(0, 0.1, 201)
    assert np.abs(res.sol(xt)[0] - (a + b * xt)).max() < 1e-9  # 3.4e-9 before, scipy 8.4e-8
    assert res.max_bc_residual < 1e-7


def test_verbose_table_says_the_first_pass_stopped(capsys):
    """verbose=2: the row of a first pass stopped by growth says so instead of printing NaN residuals."""
    fun, jac, _ = shock(1e-3)
    res = solve_bvp(fun, shock_bc, np.linspace(-1, 1, 5), np.zeros((2, 5)), fun_jac=jac, verbose=2)
    out = capsys.readouterr().out
    assert res.success and "(stopped: growth)" in out and "nan" not in out.lower()
