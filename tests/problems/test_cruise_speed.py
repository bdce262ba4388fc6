"""The speed kernels of the cruise necessary conditions give the values of the slower ways.

* the assembled Jacobian of the right-hand side (:mod:`shooting.problems.cruise.jacobian`)
  against the engine's central differences, with f bit for bit the right-hand side;
* the real-arithmetic alpha* iterations against the complex step of dH/dalpha;
* the secant predictor of the mean-Mach continuation, exact on a family linear in the parameter.

States from the stored P2 / P4 restarts of test_cruise_cases (no seed is prepared: cheap).
"""
import dataclasses

import numpy as np
import pytest

from shooting.engine._model import fd_jacobian
from shooting.models.config import DEFAULT
from shooting.models.dynamics import flight_point
from shooting.problems.cruise import ocp as ocp_module
from shooting.problems.cruise.continuation import secant_guess
from shooting.problems.cruise.jacobian import CruiseJacobian, rhs_and_jacobian
from shooting.problems.cruise.ocp import CruiseOCP, arc_nodes

CFG = DEFAULT.replace(atmosphere="smooth")
Y_P2 = [3.9014357258795425, 4.721285969729168, 0.17145275975802532, -0.09223215255725842, -4.488368662362461,
        -0.2539560348181612, 0.0, 0.0]
Y_P4 = [3.8850401813256203, 4.844023772176126, 0.05987406337054696, 8.993, -0.10677279810482669,
        -4.540179173978741, -0.2820416042360127, 0.17841711222215365, 0.0, 0.0]
PROBLEMS = {
    "constant mass": (CruiseOCP(cfg=CFG, mean_mach=14.93, throttle=(1.0, 0.0)), Y_P2,
                      np.array([0.5107, 0.26732])),
    "varying mass, free r_f": (CruiseOCP(cfg=CFG, mass_varying=True, free_range=True, mean_mach=15.25,
                                         r_f_m=1_173_226.0, throttle=(1.0, 0.0)), Y_P4,
                               np.array([0.43477, 0.24132, 1.15329])),
}


def _columns(y0, m=9):
    """``m`` states around ``y0`` (n, m): h, V, gamma and the costates varied by a few per cent."""
    y0 = np.asarray(y0, float)
    w = np.linspace(-1.0, 1.0, m)
    Y = np.repeat(y0[:, None], m, axis=1)
    nx = (y0.size - 2) // 2
    Y[0] += 0.02 * w
    Y[1] -= 0.03 * w
    Y[2] += 0.05 * w * np.abs(y0[2])
    Y[nx:2 * nx] *= 1.0 + 0.02 * w
    Y[-2:] = np.outer([0.5, 7.0], 1 + 0.1 * w)
    return Y


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_assembled_jacobian_matches_central_differences(name):
    ocp, y0, p = PROBLEMS[name]
    Y = _columns(y0)
    arc = np.array([0, 0, 0, 0, 1, 1, 1, 1, 1])  # burn, then coast
    x = np.linspace(0.0, 1.0, Y.shape[1])
    alpha = ocp.alpha_star(Y, ocp.arc_throttle(arc), p)[0]
    assert np.all((alpha > 0.5) & (alpha < 15.0))  # interior: alpha* moves with the states
    free = [q for q in (ocp.i_nu, ocp.i_rf) if q is not None]
    f_fd, J_fd, P_fd = fd_jacobian(ocp.fun, x, Y, p, arc, free)
    f, J, P = CruiseJacobian(ocp).f_and_jac(x, Y, p, arc)
    assert np.array_equal(f, ocp.fun(x, Y, p, arc))  # the residuals of a solve do not change
    scale = np.maximum(np.abs(J_fd).max(axis=1, keepdims=True), 1e-12)  # a coast has dL/dY = 0
    assert np.max(np.abs(J - J_fd) / scale) < 1e-6
    assert np.abs(J_fd[ocp.nx:2 * ocp.nx, :ocp.nx]).max() > 1e-3  # the second-derivative block is there
    assert np.max(np.abs(P - P_fd)) <= 1e-6 * np.abs(P_fd).max()
    assert np.all(P[:, :ocp.n_switch] == 0.0)
    dfdy, dfdp = CruiseJacobian(ocp)(x, Y, p, arc)
    assert np.array_equal(dfdy, J) and np.array_equal(dfdp, P)


def test_bounded_alpha_does_not_move():
    """Where alpha* sits on a bound, dalpha*/dY is zero: the Jacobian is g_Y alone."""
    ocp, y0, p = PROBLEMS["constant mass"]
    Y = _columns(y0, 3)
    Y[ocp.nx + 2] *= 40.0  # a huge lam_gamma: alpha* pinned at a bound
    s = np.zeros(3)
    alpha = ocp.alpha_star(Y, s, p)[0]
    assert np.all((alpha == ocp_module.ALPHA_MIN_DEG) | (alpha == ocp_module.ALPHA_MAX_DEG))
    _, J_fd, _ = fd_jacobian(lambda x, y, q, a: ocp.rhs(y, 0.0, q), np.zeros(3), Y, p, None, [])
    _, J, _ = rhs_and_jacobian(ocp, Y, s, p)
    assert np.max(np.abs(J - J_fd) / np.maximum(np.abs(J_fd).max(axis=1, keepdims=True), 1e-12)) < 1e-6


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_real_alpha_iterations_match_complex_step(name, monkeypatch):
    ocp, y0, p = PROBLEMS[name]
    Y = _columns(y0)
    nx = ocp.nx
    h, V, g, m = ocp.physical(Y[:nx])
    fp = flight_point(h, V, g, m, 0.0, 0.0, CFG, check=False)
    coef = ocp._alpha_coefficients(fp, Y[nx:2 * nx], p)
    for s in (0.0, 1.0):
        al = np.linspace(1.0, 9.0, Y.shape[1])
        z = ocp.dH_dalpha(fp, coef, al + 1e-20j, s)
        Ha, Haa = ocp.alpha_newton_derivatives(fp, coef, s)(al)
        np.testing.assert_allclose(Ha, z.real, rtol=1e-11, atol=1e-12 * np.abs(z.real).max())
        np.testing.assert_allclose(Haa, z.imag / 1e-20, rtol=1e-11)
        fast = ocp.alpha_star(Y, s, p)
        monkeypatch.setattr(ocp_module, "ALPHA_NEWTON", "complex")
        slow = ocp.alpha_star(Y, s, p)
        monkeypatch.setattr(ocp_module, "ALPHA_NEWTON", "real")
        np.testing.assert_allclose(fast[0], slow[0], rtol=1e-13, atol=1e-13)
        assert np.array_equal(fast[2], slow[2])


class _Family:
    """A stand-in engine result: states linear in M at each fraction of each arc."""

    def __init__(self, M):
        self.p = np.array([0.3 + 0.1 * M, 0.6 + 0.05 * M, 2.0 * M])
        self.M = M

    def sol(self, x):
        edges = np.concatenate([[0.0], self.p[:2], [1.0]])
        arc = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, 2)
        theta = (x - edges[arc]) / (edges[arc + 1] - edges[arc])
        return np.vstack([arc + theta * (1 + self.M), np.sin(3 * theta) * self.M + arc])


def test_secant_guess_is_exact_on_a_linear_family():
    r0, r1, r2 = _Family(0.0), _Family(0.5), _Family(1.25)
    x, y, p = secant_guess(r0, r1, (1.25 - 0.5) / 0.5, 2, per_arc=6)
    np.testing.assert_allclose(p, r2.p, rtol=1e-14)
    np.testing.assert_allclose(x, arc_nodes(r2.p[:2], 6), rtol=1e-14)
    inner = (x > 0) & (x < 1)
    np.testing.assert_allclose(y[:, inner], r2.sol(x[inner]), rtol=1e-12, atol=1e-12)


def test_secant_guess_falls_back_when_the_arcs_would_cross():
    class Crossing(_Family):
        def __init__(self, M):
            super().__init__(M)
            self.p = np.array([0.3 + 0.4 * M, 0.6, 2.0])
            self.x = np.linspace(0, 1, 5)

    r0, r1 = Crossing(0.0), Crossing(0.5)
    x, y, p = secant_guess(r0, r1, 1.0, 2, per_arc=6)  # the first switch would pass the second
    np.testing.assert_array_equal(p, r1.p)
    np.testing.assert_allclose(x, arc_nodes(r1.p[:2], 6))
    assert dataclasses.is_dataclass(PROBLEMS["constant mass"][0])


def test_exact_stage_takes_the_floquet_multipliers_off_the_chain(monkeypatch):
    """The chain's task solves without Floquet multipliers; the finish task (beside the chain) adds them."""
    from shooting.study import exact

    calls = {}
    monkeypatch.setattr(exact, "solve_case", lambda name, cfg, **kw: calls.setdefault("case", kw) and {"case": name})
    monkeypatch.setattr(exact, "finish_case", lambda res, cfg, opts, **kw: calls.setdefault("finish", kw) and res)
    exact.task_case("periodic-P1", DEFAULT, None, None, False)
    exact.task_finish({"case": "periodic-P1", "success": True, "ocp": None}, DEFAULT, None, False)
    assert calls["case"]["floquet"] is False
    assert calls["finish"]["floquet"] is True and calls["finish"]["both_atmospheres"] is True


def _p2_stored():
    """P2 re-converged from its stored solution (test_cruise_cases), without preparing its seed:
    (ocp, phase, engine result)."""
    from shooting.problems.cases import case_config
    from shooting.problems.cruise import CASES
    from shooting.problems.cruise.conditions import integrate_solution, periodic_bc
    from shooting.problems.cruise.shoot import engine_solve, strip_switch_nodes

    case, rs = CASES["periodic-P2"], P2_RESTART
    cfg = case_config(case.seed_case, DEFAULT).replace(atmosphere="smooth")
    ocp = CruiseOCP(cfg=cfg, mass_varying=case.mass_varying, mass0_kg=cfg.vehicle.mass0_kg, r_f_m=rs["r_f_m"],
                    throttle=tuple(rs["throttle"]), mean_mach=rs["mean_mach"])
    y0, p = np.asarray(rs["y0"], float), np.asarray(rs["p"], float)
    tr = integrate_solution(ocp, y0, p, per_arc=12)
    x, idx = np.unique(np.round(tr["tau"], 13), return_index=True)
    x, y = strip_switch_nodes(x, tr["Y"][:, idx], p, ocp.n_switch)
    res = engine_solve(ocp, periodic_bc(ocp, rs["phase"]), x, y, p, 1e-10, 20, None, "periodic-P2")
    assert res.success
    return ocp, rs["phase"], res


#: the stored P2 solution of test_cruise_cases (its J: 0.00161610793061793 kg/m)
P2_RESTART = dict(y0=Y_P2, p=[0.510709858114401, 0.26731999840802834], throttle=[1.0, 0.0],
                  mean_mach=14.928486597849313, r_f_m=1194041.0, phase="switch")


def test_range_secant_predictor_reaches_the_same_solution_in_fewer_iterations():
    """The r_f path of P2 (fixed r_f stepped down by 2 x 2 % from the stored solution): seeded by the
    secant in ln r_f (its second step) it ends at the same extremal as seeded by the last solution,
    in fewer Newton iterations (8 + 5 against 8 + 9)."""
    from shooting.problems.cruise import continuation as cont
    from shooting.problems.cruise.shoot import J_of

    ocp, phase, res = _p2_stored()
    assert J_of(ocp, res) == pytest.approx(0.00161610793061793, rel=1e-8)
    target = ocp.r_f_m * np.exp(-0.04)
    out = {}
    for pred in ("none", "secant"):
        o, r, steps = cont.continuation_to_range(ocp, phase, res, target, max_step=0.02, predictor=pred)
        assert r is not None and r.success and all(st["success"] for st in steps)
        assert o.r_f_m == pytest.approx(target, rel=1e-12)
        out[pred] = (J_of(o, r), sum(st["iterations"] for st in steps), steps, r)
    assert [st["guess"] for st in out["secant"][2]] == ["last", "secant"]
    assert out["secant"][0] == pytest.approx(out["none"][0], rel=1e-9)
    np.testing.assert_allclose(out["secant"][3].p, out["none"][3].p, rtol=1e-7)
    assert out["secant"][1] < out["none"][1]


def test_exact_stage_priorities_chain_then_finish_then_extras(monkeypatch, tmp_path):
    """On Dask the chain's tasks have the highest priority, then the finishes, then the relaxed and
    free-r_f extras; the serial client (jobs=1) gets no priority and runs the same graph."""
    from contextlib import contextmanager

    from shooting.study import exact
    from shooting.study.cluster import Done

    monkeypatch.setattr(exact, "task_case", lambda name, *a, **k: {"case": name, "success": True})
    monkeypatch.setattr(exact, "task_finish", lambda res, *a, **k: res)
    monkeypatch.setattr(exact, "task_relaxed", lambda name, *a, **k: {"case": name, "success": True})
    monkeypatch.setattr(exact, "task_free_range", lambda name, *a, **k: {"case": name, "success": True})
    monkeypatch.setattr(exact, "write_outputs", lambda res, d: None)
    results, found = exact.run_exact(out_dir=str(tmp_path), jobs=1)  # SerialClient: priority ignored
    assert set(found["relaxed"]) and set(found["free_range"]) and all(r["success"] for r in results.values())

    seen = []

    class Recording:  # a Dask-like client: takes priority=, evaluates at once
        scheduler = "recording"

        def submit(self, fn, *args, key=None, priority=0):
            seen.append((key, priority))
            return Done(key, fn(*[a.result() if isinstance(a, Done) else a for a in args]))

    @contextmanager
    def client(scheduler, jobs):
        yield Recording()

    monkeypatch.setattr(exact, "open_client", client)
    exact.run_exact(out_dir=str(tmp_path), jobs=2)
    prio = {}
    for key, p in seen:
        prio.setdefault(next(k for k in ("case", "finish", "relaxed", "free-range") if key.startswith(k)), set()).add(p)
    assert min(prio["case"]) > max(prio["finish"]) > max(prio["relaxed"] | prio["free-range"])
    chain = [k for k, _ in seen if k.startswith("case")]
    assert [k for k, _ in seen[:len(chain)]] == chain  # the chain submitted first


@pytest.mark.parametrize("step_fallback", [False, True])
def test_continuation_steps_run_without_the_engine_fallback(monkeypatch, step_fallback):
    """A continuation step is halved when it fails (the path's own globalization), so by default
    (``STEP_FALLBACK = False``) the engine's last-resort fallback does not run in it; switched on,
    every step passes ``fallback=True`` to the engine.  Every step is solved as a continuation
    corrector (``STEP_CORRECTOR``).  P2's stored solution, one 1 % r_f step."""
    from shooting.problems.cruise import continuation as cont
    from shooting.problems.cruise.shoot import J_of

    seen, correctors = [], []
    real = cont.engine_solve

    def recording(*a, **kw):
        seen.append(kw.get("fallback", "engine default"))
        correctors.append(kw.get("corrector", False))
        return real(*a, **kw)

    monkeypatch.setattr(cont, "engine_solve", recording)
    monkeypatch.setattr(cont, "STEP_FALLBACK", step_fallback)
    ocp, phase, res = _p2_stored()
    o, r, steps = cont.continuation_to_range(ocp, phase, res, ocp.r_f_m * np.exp(-0.01), max_step=0.02)
    assert r is not None and r.success and len(steps) == len(seen) == 1
    assert seen == [step_fallback] and correctors == [True]
    assert J_of(o, r) == pytest.approx(0.00161610793061793, rel=0.05)
