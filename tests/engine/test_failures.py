"""Status codes of failed solves, input validation and the scipy.optimize.root methods."""
import numpy as np
import pytest

from shooting.engine import MESSAGES, Status, solve_bvp
from shooting.errors import InputError

import engine_problems as ex
from engine_support import legacy  # noqa: E402

solve_bvp = legacy(solve_bvp)  # these tests check the method at tight tolerances (LEGACY)


def _harmonic(x, y):
    return np.vstack([y[1], -y[0]])


def test_singular_problem_reports_singular_jacobian():
    # y'' = -y, y(0) = 0, y(pi) = 1 has no solution: the linear system is singular
    # (the variational equations: which outcome the iteration through a singular system reaches
    # is decided by rounding, and the other Jacobians of integrator="auto" round differently)
    x = np.linspace(0, np.pi, 6)
    res = solve_bvp(_harmonic, lambda ya, yb: np.array([ya[0], yb[0] - 1.0]), x, np.zeros((2, 6)),
                    integrator="dop853")
    assert not res.success
    assert res.status == Status.SINGULAR
    assert "singular" in res.message.lower() and "Try" in res.message


def test_max_iter_status():
    pr = ex.kepler(0.5)
    res = solve_bvp(**pr.args(True), max_iter=2, fallback=False)  # (the fallback's lm on the given nodes converges)
    assert res.status == Status.MAX_ITER and not res.success
    assert res.niter == 2
    assert "max_iter" in res.message


def test_exception_in_fun_returns_result():
    calls = {"n": 0}

    def fun(x, y):
        calls["n"] += 1
        if calls["n"] > 3:
            raise ZeroDivisionError("boom")
        return _harmonic(x, y)

    x = np.linspace(0, 1, 4)
    res = solve_bvp(fun, lambda ya, yb: np.array([ya[0], yb[0] - 1.0]), x, np.zeros((2, 4)))
    assert res.status == Status.EXCEPTION and not res.success
    assert "ZeroDivisionError" in res.message and "boom" in res.message
    assert callable(res.sol)


def test_nonfinite_values_status():
    def fun(x, y):
        return np.vstack([y[1], np.sqrt(y[0] - 10.0)])  # NaN everywhere near the guess

    x = np.linspace(0, 1, 4)
    res = solve_bvp(fun, lambda ya, yb: np.array([ya[0], yb[0] - 1.0]), x, np.zeros((2, 4)))
    assert res.status == Status.NONFINITE, res.message


def test_blow_up_is_an_integration_failure():
    # y' = y^2 from y(0) = 2 on [0, 1] blows up at x = 1/2 (single segment, no refinement)
    x = np.array([0.0, 1.0])
    res = solve_bvp(lambda x, y: y ** 2, lambda ya, yb: np.array([ya[0] - 2.0]), x, np.full((1, 2), 2.0),
                    refine=False, max_steps=500)
    assert res.status in (Status.INTEGRATION_FAILED, Status.NONFINITE)
    assert not res.success


@pytest.mark.parametrize("kwargs, field", [
    (dict(x=[0.0, 0.0, 1.0]), "x"),
    (dict(x=[0.0]), "x"),
    (dict(y=np.zeros((2, 3))), "y"),
    (dict(p=[[1.0]]), "p"),
    (dict(tol=-1.0), "tol"),
    (dict(tol="1e-6"), "tol"),
    (dict(rtol=-1.0), "rtol"),
    (dict(method="nope"), "method"),
    (dict(max_iter=0), "max_iter"),
    (dict(S=np.eye(3)), "S"),
])
def test_invalid_input_raises(kwargs, field):
    args = dict(fun=_harmonic, bc=lambda ya, yb: np.array([ya[0], yb[0] - 1.0]),
                x=np.linspace(0, 1, 4), y=np.zeros((2, 4)))
    args.update(kwargs)
    with pytest.raises(InputError) as info:
        solve_bvp(**args)
    assert info.value.field == field


def test_wrong_number_of_boundary_conditions():
    with pytest.raises(InputError, match="n \\+ k"):
        solve_bvp(_harmonic, lambda ya, yb: np.array([ya[0]]), np.linspace(0, 1, 4), np.zeros((2, 4)))
    with pytest.raises(InputError, match="fun"):
        solve_bvp(lambda x, y: y[:1], lambda ya, yb: ya, np.linspace(0, 1, 4), np.zeros((2, 4)))


@pytest.mark.parametrize("method", ["hybr", "lm", "krylov"])
def test_root_methods(method, sink):
    pr = ex.van_der_pol(1.0)
    res = solve_bvp(**pr.args(True), method=method, sinks=sink)
    assert res.success, res.message
    assert abs(res.p[0] - ex.VDP_PERIOD_MU1) < 1e-9
    assert len(sink.of("iterate")) == res.nfev  # every residual evaluation recorded


def test_message_table_says_what_to_try():
    for status, (name, text) in MESSAGES.items():
        assert name
        if status:
            assert "Try" in text
