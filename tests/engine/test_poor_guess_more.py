"""Poor guesses, continued: trial integrations that blow up, and the Newton polish after the fallback.

The interior shock ``eps y'' + y y' - y = 0``, ``y(0) = -1``, ``y(1) = 1`` (the layer at x = 1/2)
from the straight line ``y = 2x - 1`` on 11 nodes: the full and the damped Newton trials run away
inside the segments left of the layer (finite-time blow-up of ``y'``).  Damping them down to
``lam`` of 1e-4 took steps that barely moved; the segments are now cut by the rate bound of
``f_y`` and the iteration converges on the cut system.  The measles problem (seasonally forced
SIR, periodic) reaches the fallback; its polish from hybr's point takes full Newton steps.
"""
import re

import numpy as np
import pytest
from scipy.integrate import solve_bvp as scipy_solve_bvp

from shooting import solve_bvp
from shooting.engine import Status
from shooting.engine._growth import rate_profiles as _rate_profiles
from shooting.engine._damping import THETA_LOCAL, _monotone
from shooting.engine._newton import NewtonOptions

from engine_problems import interior_shock as shock
from engine_problems import measles
from engine_support import RecordingSink

LAM_SWITCH = NewtonOptions().lam_switch
XT = np.linspace(0.0, 1.0, 401)
_STEP = re.compile(r"iteration (\d+): lam ([0-9.e+-]+), theta [^,]+, \|F\| [^,]+, (accepted|rejected)")


def scaled_error(res, ref):
    """``max |sol - ref| / (1 + |ref|)`` over 401 points and both states."""
    r = ref.sol(XT)
    return float(np.max(np.abs(res.sol(XT) - r) / (1.0 + np.abs(r))))


def damped_steps(sink):
    """``(iteration, lam, accepted)`` of every damped or full step the sink was told of."""
    return [(int(m[1]), float(m[2]), m[3] == "accepted")
            for level, text in sink.of("log") for m in [_STEP.search(text)] if m]


@pytest.fixture(scope="module")
def shock_reference():
    """scipy at tol 1e-8 from the same guess (with its Jacobian): 0.1 s each."""
    out = {}
    for eps in (1e-2, 3e-3):
        fun, fun_jac, bc, _, x, y = shock(eps)
        ref = scipy_solve_bvp(fun, bc, x, y, fun_jac=fun_jac, tol=1e-8, max_nodes=100000)
        assert ref.status == 0
        out[eps] = ref
    return out


@pytest.mark.parametrize("eps", [1e-2, 3e-3])
def test_shock_from_the_straight_line_converges(eps, shock_reference):
    fun, _, bc, _, x, y = shock(eps)
    ours = solve_bvp(fun, bc, x, y)
    theirs = scipy_solve_bvp(fun, bc, x, y)
    assert theirs.status == 0 and ours.status == Status.CONVERGED
    assert np.all(ours.rms_residuals <= 1e-3)
    ref = shock_reference[eps]
    assert scaled_error(ours, ref) <= scaled_error(theirs, ref)


def test_shock_trials_that_blow_up_cut_the_segments(sink):
    """eps = 3e-3: the trials of the second iteration blow up in the first segment; no step below
    lam_switch is taken, the segments are cut instead and Newton converges without the fallback."""
    fun, _, bc, _, x, y = shock(3e-3)
    res = solve_bvp(fun, bc, x, y, sinks=sink)
    assert res.status == Status.CONVERGED and res.fallback is None
    steps = damped_steps(sink)
    assert steps and all(lam >= LAM_SWITCH for _, lam, accepted in steps if accepted)
    cuts = [t for level, t in sink.of("log") if "trial integration failed in segment" in t]
    assert len(cuts) == 1 and res.x.size > 100
    assert res.niter <= 20  # the crawl took 27 steps of lam <= 0.004 and ended with status 4


def test_shock_with_jacobian_trial_stopped_by_the_step_cap(sink, shock_reference):
    """With fun_jac the runaway trials end at the trial step cap rather than in non-finite values:
    after an accepted step they lead to the same cuts."""
    fun, fun_jac, bc, bc_jac, x, y = shock(3e-3)
    res = solve_bvp(fun, bc, x, y, fun_jac=fun_jac, bc_jac=bc_jac, tol=1e-6, sinks=sink)
    assert res.status == Status.CONVERGED and res.fallback is None
    assert any("too many steps" in t for level, t in sink.of("log"))
    assert any("trial integration failed in segment" in t for level, t in sink.of("log"))
    assert scaled_error(res, shock_reference[3e-3]) < 1e-6



def test_polish_after_the_fallback_takes_full_steps(sink):
    """hybr stops at a point with small defects (|F| ~ 2e-6) but a Newton correction of ~4e-3 (the
    periodic system is ill-conditioned, rcond ~1e-6): the polish's full step contracts (theta ~0.45)
    while |F| grows 30-fold, which the residual guard used to reject (9 damped iterations)."""
    fun, bc, x, y = measles()
    res = solve_bvp(fun, bc, x, y, sinks=sink)
    assert res.status == Status.CONVERGED and res.fallback["success"]
    polish = res.fallback["attempts"][0]["polish"]
    assert polish["status"] == 0 and polish["niter"] <= 4
    logs = sink.of("log")
    start = next(i for i, (level, t) in enumerate(logs) if "Newton polish" in t)
    after = RecordingSink()
    after.events = [("log", e) for e in logs[start:]]
    steps = damped_steps(after)
    assert steps and all(lam == 1.0 and accepted for _, lam, accepted in steps)


def test_full_step_in_the_local_region_is_accepted_when_the_residual_grows():
    # a full step that contracts (theta <= THETA_LOCAL) is accepted even if |F| grows 30-fold ...
    assert _monotone(0.45, 1.0, 30.0, 1.0, 2.0)
    assert THETA_LOCAL == 0.5
    # ... a damped one, or a full step outside the region, still is not
    assert not _monotone(0.45, 0.5, 30.0, 1.0, 2.0)
    assert not _monotone(0.6, 1.0, 30.0, 1.0, 2.0)
    # and the residual test is unchanged
    assert _monotone(0.99, 1.0, 0.5, 1.0, 2.0) and not _monotone(3.0, 1.0, 0.5, 1.0, 2.0)


def test_rate_profile_of_a_linear_growth():
    """``y' = a y``: the rate bound is ``a`` itself, the growth over a segment ``exp(a h)``."""
    from shooting.engine._model import BoundaryConditions, UserModel
    from shooting.engine._shooting import Geometry, Shooting

    a = np.array([3.0, -1.0])
    model = UserModel(lambda x, y: a[:, None] * y, None, 2, 0)
    bcs = BoundaryConditions(lambda ya, yb: np.array([ya[0] - 1.0, yb[1] - 1.0]), None, 2, 0)
    x = np.array([0.0, 0.5, 2.0])
    sh = Shooting(model, bcs, Geometry.single(x), 2, 0, 1e-8, 1e-10)
    Y = np.ones((2, 3))
    growth, profiles = _rate_profiles(sh, Y, np.zeros(0), x, np.arange(2))
    assert np.allclose(growth, np.exp(3.0 * np.diff(x)), rtol=1e-6)
    tau, cum = profiles[1]
    assert np.allclose(cum, 3.0 * 1.5 * tau, rtol=1e-6)  # uniform along the segment


def test_falkner_skan_from_the_fsbvp_guess_converges_by_the_fallback():
    """Falkner-Skan ``f''' + f f'' + beta (1 - f'^2) = 0``, beta = 0.5 on [0, 6], ``f(0) = f'(0) = 0``,
    ``f'(6) = 1``, from MATLAB fsbvp's guess (f = f' = 0, f'' = 1 on 5 nodes): damped Newton and the
    trust region end in a local minimum of |F|^2, hybr on the re-seeded grid fails, lm on the given
    nodes converges (the default fallback's last attempt), at scipy's defaults; f''(0) against scipy's
    at tight tol."""
    beta = 0.5

    def fun(x, y):
        return np.vstack([y[1], y[2], -y[0] * y[2] - beta * (1 - y[1] ** 2)])

    def bc(ya, yb):
        return np.array([ya[0], ya[1], yb[1] - 1.0])
    x = np.linspace(0.0, 6.0, 5)
    y = np.vstack([np.zeros(5), np.zeros(5), np.ones(5)])
    res = solve_bvp(fun, bc, x, y)
    assert res.status == 0, res.message
    assert [a["method"] for a in res.fallback["attempts"]] == ["hybr", "lm-given-nodes"]
    first = scipy_solve_bvp(fun, bc, x, y)  # scipy from the same guess, then tightened from its solution
    ref = scipy_solve_bvp(fun, bc, first.x, first.y, tol=1e-10, max_nodes=100000)
    assert ref.status == 0
    assert abs(res.y[2, 0] - ref.y[2, 0]) < 1e-6
    off = solve_bvp(fun, bc, x, y, fallback="hybr")  # hybr alone (no lm on the given nodes): fails
    assert off.status != 0
