"""The cheaper paths of ``integrator="auto"`` without ``fun_jac``: sensitivities by central
differences of the flow (``FlowDifferences``), speculative sensitivities served to the next
Jacobian at the same point, the end stage of the last steps left to the dense output
(``lazy_fsal``), and a bare ``NullSink`` that gets no payloads."""
import numpy as np
import pytest
from scipy.integrate import solve_bvp as scipy_solve_bvp
from scipy.integrate.tests import test_bvp as sp

from shooting.engine import _rk, solve_bvp
from shooting.engine._model import BoundaryConditions, FlowDifferences, UserModel
from shooting.engine._shooting import Geometry, Shooting
from shooting.engine._wrappers import SingularTerm, singular_term

import engine_problems as ex
from engine_support import RecordingSink


def _system(fun, bc, x, n, k, rtol=1e-8, flow=False, fun_jac=None, p_free=None, switches=None):
    multi = switches is not None
    model = UserModel(fun, fun_jac, n, k, multiarc=multi, p_free=p_free)
    bcs = BoundaryConditions(bc, None, n, k, n_switch=len(switches) if multi else None)
    geom = Geometry.multiarc(x, np.array([0.5]), switches) if multi else Geometry.single(x)
    sh = Shooting(model, bcs, geom, n, k, rtol, 1e-2 * rtol)
    sh.flow_differences = flow
    return sh


def _vdp(x, y, p):
    return np.vstack([y[1], p[0] * (1 - y[0] ** 2) * y[1] - y[0]])


def _vdp_bc(ya, yb, p):
    return np.array([ya[0] - 1.0, yb[0] + 0.5, ya[1] - 0.2])


@pytest.mark.parametrize("case", ["bratu", "van_der_pol_with_parameter", "kepler"])
def test_flow_differences_equal_the_variational_equations(case):
    """Both approximate the Jacobian of the same discrete flow map (central differences, of
    the flow and of ``f`` at each stage): they agree to ~1e-9, far below the integrator
    tolerance, and the state itself is the same integration."""
    if case == "kepler":
        pr = ex.kepler(0.5, m=12)
        fun, bc, x, y, p = pr.fun, pr.bc, pr.x, pr.y, pr.p
    elif case == "bratu":
        pr = ex.bratu(3.0, m=6)
        fun, bc, x, y, p = pr.fun, pr.bc, pr.x, pr.y + 0.3 * np.sin(np.pi * pr.x), None
    else:
        fun, bc, x = _vdp, _vdp_bc, np.linspace(0.0, 2.0, 6)
        y, p = np.vstack([np.cos(x), -np.sin(x)]), np.array([1.5])
    n, k = y.shape[0], 0 if p is None else len(p)
    evs = []
    for flow in (False, True):
        sh = _system(fun, bc, x, n, k, flow=flow)
        z = sh.pack(y, [] if p is None else p)
        evs.append(sh.evaluate(z, jac=True))
    var, fd = evs
    assert var.ok and fd.ok
    np.testing.assert_allclose(fd.F, var.F, rtol=0, atol=1e-12 * (1 + np.abs(var.F).max()))
    Jv, Jf = var.J.toarray(), fd.J.toarray()
    assert np.abs(Jf - Jv).max() <= 1e-8 * np.abs(Jv).max()
    assert not np.array_equal(Jf, Jv)  # really the other construction


def test_flow_differences_with_the_singular_term_projection():
    """A segment starting at ``x = a`` starts from ``B y`` (its copies from ``B (y +- d e_j)``):
    ``Phi`` of the first segment has ``B`` as its right factor, as with the variational equations."""
    S = np.array([[0.0, 0.0], [0.0, -2.0]])
    term = SingularTerm(S, 0.0, 2)
    fun_s, _ = singular_term(sp.emden_fun, None, term, 0)
    x = np.linspace(0, 1, 6)
    y = np.vstack([np.full(6, 0.85), -0.1 * x])
    Js = []
    for flow in (False, True):
        sh = _system(fun_s, sp.emden_bc, x, 2, 0, flow=flow)
        sh.start_projection = term.B
        ev = sh.evaluate(sh.pack(y, []), jac=True)
        assert ev.ok
        Js.append(ev.J.toarray())
    assert np.abs(Js[1] - Js[0]).max() <= 1e-7 * np.abs(Js[0]).max()
    Phi0 = Js[1][:2, :2]
    np.testing.assert_allclose(Phi0 @ (np.eye(2) - term.B), 0.0, atol=1e-12)


def test_flow_differences_of_a_multiarc_problem():
    """Parameters outside ``p_free`` (switching points) get no copies; their columns come from
    the switching-point sensitivity, as before."""
    def fun(x, y, p, arc):
        return np.vstack([y[1], np.where(arc == 0, -1.0, 1.0) + 0.1 * y[0] * y[1]])

    def bc(ya, yb, p, ys):
        return np.array([ya[0], yb[0] - 0.1, ys[1, 0]])

    x = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    Js = []
    for flow in (False, True):
        sh = _system(fun, bc, x, 2, 1, flow=flow, p_free=[], switches=[0])
        ev = sh.evaluate(sh.pack(np.vstack([np.sin(x), np.cos(x)]), [0.5]), jac=True)
        assert ev.ok
        Js.append(ev.J.toarray())
    assert np.abs(Js[1] - Js[0]).max() <= 1e-8 * np.abs(Js[0]).max()
    assert np.abs(Js[1][:, -1]).max() > 0.1  # the switching-point column is there


def test_flow_differences_layout_round_trip():
    """``start`` then ``sensitivities`` of unintegrated copies gives back ``S0`` (to the rounding
    of ``y0 +- d s``, ``eps |y0| / d`` ~ 1e-10)."""
    model = UserModel(lambda x, y, p: y, None, 3, 2)
    fd = FlowDifferences(model, np.array([0.5, -2.0]), [0, 1])
    M = 4
    rng = np.random.default_rng(3)
    S0 = rng.standard_normal((M, 3, 5))
    S0[:, :, 3:] = 0.0  # G0 = 0: the parameter copies start at the state
    Z0 = np.concatenate([rng.standard_normal((M, 3)), S0.reshape(M, -1)], axis=1)
    back = fd.sensitivities(fd.start(Z0))
    assert fd.g == 1 + 2 * (3 + 2)
    np.testing.assert_array_equal(back[:, :3], Z0[:, :3])
    np.testing.assert_allclose(back[:, 3:].reshape(M, 3, 5)[:, :, :3], S0[:, :, :3], rtol=1e-8, atol=1e-9)
    np.testing.assert_array_equal(back[:, 3:].reshape(M, 3, 5)[:, :, 3:], 0.0)


SCIPY_PROBLEMS = {
    "exp": (dict(fun=sp.exp_fun, bc=sp.exp_bc, x=np.linspace(0, 1, 5), y=np.zeros((2, 5))),
            lambda r, xx: np.abs(r.sol(xx)[0] - sp.exp_sol(xx)).max()),
    "sturm_liouville": (dict(fun=sp.sl_fun, bc=sp.sl_bc, x=np.linspace(0, np.pi, 5), y=np.ones((2, 5)), p=[0.5]),
                        lambda r, xx: np.abs(r.sol(xx)[0] - sp.sl_sol(xx, [1.0])).max()),
    "emden": (dict(fun=sp.emden_fun, bc=sp.emden_bc, x=np.linspace(0, 1, 10),
                   y=np.vstack([np.full(10, (3 / 4) ** 0.5), np.full(10, 1e-4)]),
                   S=np.array([[0.0, 0.0], [0.0, -2.0]])),
              lambda r, xx: np.abs(r.sol(xx)[0] - sp.emden_sol(xx)).max()),
    "big_with_parameters": (dict(fun=sp.big_fun_with_parameters, bc=sp.big_bc_with_parameters,
                                 x=np.linspace(0, np.pi, 5), y=np.ones((60, 5)), p=[0.5, 0.5]),
                            lambda r, xx: np.abs(r.sol(xx)[::2][:2] -
                                                 sp.big_sol_with_parameters(xx, [1.0, 1.0])).max()),
}


@pytest.mark.parametrize("name", list(SCIPY_PROBLEMS))
def test_auto_without_fun_jac_matches_dop853_and_beats_scipys_error(name):
    """scipy's test problems at the defaults: ``auto`` (flow differences) converges to the
    solution ``dop853`` (variational equations) finds, with no more calls of ``fun``, and
    both are more accurate than scipy's own solve."""
    kw, error = SCIPY_PROBLEMS[name]
    auto = solve_bvp(**kw)
    var = solve_bvp(**kw, integrator="dop853")
    ref = scipy_solve_bvp(**kw)
    assert auto.status == var.status == 0 and ref.status == 0
    xx = np.linspace(kw["x"][0], kw["x"][-1], 201)
    assert np.abs(auto.sol(xx) - var.sol(xx)).max() <= 1e-5
    assert auto.nfun <= var.nfun
    assert np.all(auto.rms_residuals <= 1e-3)
    assert error(auto, xx) <= error(ref, xx)


def test_speculative_sensitivities_serve_the_next_jacobian():
    """A state-only evaluation integrates the copies too; the Jacobian asked for next at the
    same point is assembled from them (no integration), equal to a fresh one, and a Jacobian
    at another point, or after another evaluation, is integrated afresh."""
    pr = ex.bratu(2.0, m=6)
    sh = _system(pr.fun, pr.bc, pr.x, 2, 0, rtol=1e-6, flow=True)
    sh.speculative = True
    z = sh.pack(pr.y + 0.2 * np.sin(np.pi * pr.x), [])
    sh.evaluate(z, jac=True)  # warm steps, as in a solve
    ev0 = sh.evaluate(z, jac=False)
    assert ev0.J is None and ev0.pending is not None
    calls = sh.model.ncalls
    ev1 = sh.evaluate(z.copy(), jac=True)
    assert sh.model.ncalls == calls  # served from the speculative integration
    assert ev1 is not ev0 and ev1.pending is None and ev1.J is not None and ev1.growth is not None
    np.testing.assert_array_equal(ev1.F, ev0.F)
    sh.warm = None
    fresh = _system(pr.fun, pr.bc, pr.x, 2, 0, rtol=1e-6, flow=True)
    fresh.warm = None
    fresh.evaluate(z, jac=True)
    ref = fresh.evaluate(z, jac=True)
    np.testing.assert_allclose(ev1.J.toarray(), ref.J.toarray(), rtol=1e-7, atol=1e-9)
    # not served: another point, or the same point after an evaluation elsewhere
    sh.evaluate(z, jac=False)
    sh.evaluate(z + 1e-3, jac=False)
    calls = sh.model.ncalls
    sh.evaluate(z, jac=True)
    assert sh.model.ncalls > calls


def test_lazy_end_stage_gives_the_same_integration_and_dense_output():
    """``lazy_fsal`` leaves out ``f(z_new)`` of rounds where every segment ends (its error weight
    is zero): the same steps, states and, once the dense output computes the stage, the same
    interpolant; one call fewer per such round."""
    pr = ex.van_der_pol(1.0, m=8)
    model = UserModel(pr.fun, None, 2, 1)
    sh = Shooting(model, BoundaryConditions(pr.bc, None, 2, 1), Geometry.single(pr.x), 2, 1, 1e-8, 1e-10)
    Y, p = pr.y, np.asarray(pr.p, float)
    x = sh.geom.x(p)
    h = np.diff(x)
    rhs = sh._rhs(x[:-1], h, p, sh.geom.seg_arc, False)
    z0 = np.ascontiguousarray(Y[:, :-1].T)
    out = [_rk.integrate_lockstep(rhs, z0, 2, rtol=1e-8, atol=1e-10, lazy_fsal=lazy) for lazy in (False, True)]
    eager, lazy = out
    assert np.array_equal(eager.z, lazy.z) and np.array_equal(eager.n_steps, lazy.n_steps)
    assert lazy.n_stages == eager.n_stages - 1  # the last round: every segment ends there
    assert np.isnan(lazy.kept[-1][5][-1]).all() and not np.isnan(eager.kept[-1][5][-1]).any()

    def rhs_at(seg, tau, y):
        return model.f(x[:-1][seg] + tau * h[seg], y.T, p, sh.geom.seg_arc[seg]).T * h[seg][:, None]
    d_eager, d_lazy = (_rk.dense_from_kept(rhs_at, r.kept, 2) for r in out)
    assert np.array_equal(d_eager.F, d_lazy.F)


def test_a_null_sink_gets_no_payloads_and_the_history_is_unchanged():
    kw = dict(fun=sp.exp_fun, bc=sp.exp_bc, x=np.linspace(0, 1, 5), y=np.zeros((2, 5)))
    quiet = solve_bvp(**kw)
    sink = RecordingSink()
    loud = solve_bvp(**kw, sinks=sink)
    assert len(quiet.history) == len(loud.history) == len(sink.of("iterate")) and sink.of("finish")
    for a, b in zip(quiet.history, loud.history):
        assert {k: v for k, v in a.items() if k != "wall_time_s"} == \
            {k: v for k, v in b.items() if k != "wall_time_s"}
    assert np.array_equal(quiet.y, loud.y)
