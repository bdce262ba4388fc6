"""Periodic orbits with solve_periodic, time scaling, and continuation."""
import numpy as np
import pytest

from shooting.engine import Status, solve_bvp
from shooting.engine.continuation import continuation
from shooting.engine.periodic import solve_periodic, time_scaled
from shooting.errors import InputError

import engine_problems as ex
from engine_support import legacy  # noqa: E402

solve_bvp = legacy(solve_bvp)  # these tests check the method at tight tolerances (LEGACY)
solve_periodic = legacy(solve_periodic)  # these tests check the method at tight tolerances (LEGACY)


def vdp(mu):
    def fun(t, y):
        return np.vstack([y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]])

    def jac(t, y):
        J = np.zeros((2, 2, y.shape[1]))
        J[0, 1] = 1
        J[1, 0] = -2 * mu * y[0] * y[1] - 1
        J[1, 1] = mu * (1 - y[0] ** 2)
        return J
    return fun, jac


@pytest.mark.parametrize("phase", [None, ("extremum", 0), lambda ya, p: ya[1]], ids=["plane", "extremum", "callable"])
@pytest.mark.parametrize("jac", [False, True], ids=["fd", "analytic"])
def test_solve_periodic_van_der_pol(phase, jac):
    fun, fj = vdp(1.0)
    g = ex.van_der_pol(1.0)
    res = solve_periodic(fun, 6.5 * g.x, g.y, fun_jac=fj if jac else None, phase=phase)
    assert res.success, res.message
    assert res.period == pytest.approx(ex.VDP_PERIOD_MU1, abs=1e-9)
    assert res.p is None
    assert res.x[-1] == pytest.approx(res.period)
    assert np.allclose(res.sol(res.period), res.y[:, 0], atol=1e-9)
    assert np.allclose(res.yp, fun(0, res.y), atol=1e-9)


def test_periodic_with_a_parameter():
    # find mu of the Van der Pol oscillator whose limit cycle has the period of mu = 2
    fun2, _ = vdp(2.0)
    g = ex.van_der_pol(1.0)
    T2 = solve_periodic(fun2, 6.6 * g.x, g.y).period

    def fun(t, y, p):
        return np.vstack([y[1], p[0] * (1 - y[0] ** 2) * y[1] - y[0]])

    res = solve_periodic(fun, 6.6 * g.x, g.y, p=[1.5], phase=("extremum", 0),
                         bc=lambda ya, yb, p, T: np.array([T - T2]))
    assert res.success, res.message
    assert res.period == pytest.approx(T2, abs=1e-10)
    assert res.p[0] == pytest.approx(2.0, abs=1e-8)


def test_solve_periodic_input_errors():
    fun, _ = vdp(1.0)
    g = ex.van_der_pol(1.0)
    with pytest.raises(InputError):
        solve_periodic(fun, g.x, g.y, phase="bad")
    with pytest.raises(InputError, match="bc"):
        solve_periodic(lambda t, y, p: fun(t, y), g.x, g.y, p=[1.0])
    with pytest.raises(InputError, match="equilibrium"):
        solve_periodic(fun, g.x, np.zeros_like(g.y))


def test_time_scaled_free_final_time():
    # y' = 1 on [0, T] from y(0) = 0 with y(T) = 2.5: T = 2.5 (a free interval length)
    fun_s, jac_s = time_scaled(lambda t, y: np.ones_like(y), lambda t, y: np.zeros((1, 1, y.shape[1])))
    res = solve_bvp(fun_s, lambda ya, yb, q: np.array([ya[0], yb[0] - 2.5]), np.linspace(0, 1, 4),
                    np.zeros((1, 4)), p=[1.0], fun_jac=jac_s)
    assert res.success and res.p[0] == pytest.approx(2.5, abs=1e-9)


def test_time_scaled_nonautonomous_jacobian():
    # y' = t y: d/dT of T f(T tau, y) includes tau T f_t
    fun = lambda t, y: t * y  # noqa: E731
    jac = lambda t, y: t[None, None, :] * np.ones((1, 1, t.size))  # noqa: E731
    fun_s, jac_s = time_scaled(fun, jac, autonomous=False)
    tau, y, q = np.array([0.3, 0.7]), np.array([[1.0, 2.0]]), np.array([1.5])
    _, dq = jac_s(tau, y, q)
    d = 1e-6
    fd = (fun_s(tau, y, q + d) - fun_s(tau, y, q - d)) / (2 * d)
    assert np.allclose(dq[:, 0, :], fd, rtol=1e-7)


def test_time_scaled_fd_jacobian_matches_analytic():
    def fun(t, y, p):
        return np.vstack([y[1], p[0] * (1 - y[0] ** 2) * y[1] - y[0]])

    def jac(t, y, p):
        J = np.zeros((2, 2, y.shape[1]))
        J[0, 1] = 1
        J[1, 0] = -2 * p[0] * y[0] * y[1] - 1
        J[1, 1] = p[0] * (1 - y[0] ** 2)
        return J, np.vstack([np.zeros_like(y[0]), (1 - y[0] ** 2) * y[1]])[:, None, :]

    tau = np.linspace(0, 1, 5)
    y = np.vstack([np.cos(tau), np.sin(3 * tau)])
    q = np.array([1.3, 6.5])
    _, ja = time_scaled(fun, jac)
    _, jf = time_scaled(fun)
    for a, b in zip(ja(tau, y, q), jf(tau, y, q)):
        assert np.allclose(a, b, rtol=1e-8, atol=1e-9)
    f, J, Jq = jf.f_and_jac(tau, y, q)
    assert np.allclose(f, 6.5 * fun(tau, y, q[:1]))


def test_continuation_van_der_pol_to_mu_10():
    g = ex.van_der_pol(1.0)

    def solve(mu, seed):
        pr = ex.van_der_pol(mu, m=2)  # only fun/bc are used
        return solve_bvp(pr.fun, pr.bc, seed.x, seed.y, seed.p, fun_jac=pr.fun_jac, rtol=1e-8, tol=1e-8)

    seen = []
    c = continuation(solve, 1.0, 10.0, dict(x=g.x, y=g.y, p=g.p), step=1.5, callback=lambda m, r: seen.append(m))
    assert c.success, c.message
    assert c.lam_values[0] == 1.0 and c.lam_values[-1] == 10.0 and seen == c.lam_values
    # period of the mu = 10 relaxation oscillation (known value 19.0784)
    assert c.last.p[0] == pytest.approx(19.0784, abs=2e-4)


def test_continuation_halves_the_step_on_failure():
    calls = []

    def solve(lam, seed):
        calls.append(lam)
        ok = not (len(calls) == 2)  # the first step fails once
        from scipy.optimize import OptimizeResult
        return OptimizeResult(success=ok, x=np.zeros(2), y=np.zeros((1, 2)), p=None, niter=1, sol=None,
                              message="")

    c = continuation(solve, 0.0, 1.0, dict(x=None, y=None, p=None), step=0.5, predictor="none")
    assert c.success
    assert calls[:3] == [0.0, 0.5, 0.25]
    assert c.nfail == 1 and c.lam_values[-1] == 1.0


def test_continuation_log_scale_and_min_step():
    from scipy.optimize import OptimizeResult

    def solve(eps, seed):  # fails below eps = 1e-3: the continuation stops there
        return OptimizeResult(success=eps >= 1e-3 - 1e-15, x=None, y=None, p=None, niter=1, message="")

    c = continuation(solve, 1.0, 1e-6, {}, step=1.0, min_step=0.1, scale="log", predictor="none")
    assert c.status == 1 and not c.success
    assert c.lam == pytest.approx(1e-3)
    assert "min_step" in c.message


def test_van_der_pol_mu2_from_the_mu1_cycle():
    # a poor guess (the mu = 1 cycle and period) that scipy's solve_bvp also solves
    from scipy.integrate import solve_bvp as scipy_solve_bvp

    g = ex.van_der_pol(1.0)
    pr = ex.van_der_pol(2.0, m=2)
    res = solve_bvp(pr.fun, pr.bc, g.x, g.y, [ex.VDP_PERIOD_MU1], fun_jac=pr.fun_jac)
    ref = scipy_solve_bvp(pr.fun, pr.bc, g.x, g.y, [ex.VDP_PERIOD_MU1], fun_jac=pr.fun_jac, tol=1e-8,
                          max_nodes=100000)
    assert res.success, res.message
    assert ref.success
    assert res.p[0] == pytest.approx(ref.p[0], abs=1e-7)
    assert res.p[0] == pytest.approx(7.6298744, abs=1e-6)


@pytest.mark.parametrize("jac", [True, False])
def test_van_der_pol_mu3_from_the_mu1_cycle_like_scipy(jac):
    """Damping fails on the nodes placed for speed; the restart on the given 20 nodes converges."""
    from scipy.integrate import solve_bvp as scipy_solve_bvp

    pr = ex.van_der_pol(3.0, m=20, guess_mu=1.0, period_guess=8.9)
    ref = scipy_solve_bvp(pr.fun, pr.bc, pr.x, pr.y, pr.p, tol=1e-6, max_nodes=100000)
    assert ref.success and ref.p[0] == pytest.approx(8.8591, abs=1e-3)
    res = solve_bvp(**pr.args(jac), max_iter=150)
    assert res.success, res.message
    assert res.p[0] == pytest.approx(8.85909550, abs=1e-7)
    assert res.p[0] == pytest.approx(ref.p[0], abs=1e-5)


@pytest.mark.parametrize("jac", [True, False])
def test_van_der_pol_mu5_from_the_mu1_cycle_like_scipy(jac):
    """Newton fails (max_iter); the hybr fallback on 6x uniform nodes from the guess converges."""
    from scipy.integrate import solve_bvp as scipy_solve_bvp

    pr = ex.van_der_pol(5.0, m=20, guess_mu=1.0, period_guess=7.5)
    ref = scipy_solve_bvp(pr.fun, pr.bc, pr.x, pr.y, pr.p, tol=1e-6, max_nodes=100000)
    assert ref.success and ref.p[0] == pytest.approx(11.6122, abs=1e-3)
    res = solve_bvp(**pr.args(jac), max_iter=40)
    assert res.success, res.message
    assert res.p[0] == pytest.approx(11.6122307, abs=1e-7)
    assert res.p[0] == pytest.approx(ref.p[0], abs=1e-5)
    # the default method failed first, the fallback did the work (recorded in the result)
    assert res.fallback["success"] and res.fallback["nodes"] == 115
    assert [a["method"] for a in res.fallback["attempts"]] == ["hybr"]
    assert res.niter > 40 and res.nfev == len(res.history)
    # converged: the dense solution is periodic and satisfies the ODE at the nodes
    assert np.allclose(res.sol(1.0), res.sol(0.0), atol=1e-8)


def test_fallback_disabled_keeps_the_failure():
    pr = ex.van_der_pol(5.0, m=20, guess_mu=1.0, period_guess=7.5)
    res = solve_bvp(**pr.args(True), max_iter=10, fallback=False)
    assert not res.success and res.status == Status.MAX_ITER and res.fallback is None
    # the budget ran out, or would have at the observed rate (the early stop says so)
    assert res.niter == 10 or (res.niter < 10 and "stopped early" in res.message)


def test_fallback_that_fails_reports_the_first_failure():
    # from T0 = 10 neither Newton nor hybr finds the mu = 5 cycle (scipy's solve_bvp neither)
    pr = ex.van_der_pol(5.0, m=20, guess_mu=1.0, period_guess=10.0)
    res = solve_bvp(**pr.args(True), max_iter=10)
    # damping fails at the guess itself: Newton hands over to the fallback at once
    assert not res.success and res.status == Status.NO_PROGRESS
    assert "damped Newton failed at the initial guess" in res.message
    assert res.fallback["success"] is False and res.fallback["attempts"][0]["status"] != 0
    assert "fallback on 115 nodes: hybr" in res.message
    assert res.x.size < 115 and res.niter <= 2  # the result is the default method's last iterate
    assert res.nfev == len(res.history) > sum(h["n_nodes"] == 115 for h in res.history) > 0


def test_fallback_option_errors():
    pr = ex.van_der_pol(1.0, m=5)
    for bad in ("krylov", (), ("hybr", 3)):
        with pytest.raises(InputError, match="fallback"):
            solve_bvp(**pr.args(True), fallback=bad)
