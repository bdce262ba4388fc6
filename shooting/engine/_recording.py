"""Telemetry of a solve: the payloads for the sinks and the history of every evaluation.

The event order and the payload keys are those of :mod:`shooting.engine.sinks`:
``start`` (:func:`start_info`), one ``iterate`` per residual evaluation
(:class:`Recorder`), ``finish`` on every path (:func:`final_record`, or
:func:`abort_record` when an exception propagates).
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..errors import InputError
from ._result import STATUS_NAMES, Status
from .sinks import NullSink, Telemetry

__all__ = ["Recorder", "resolve_telemetry", "start_info", "final_record", "abort_record", "dense_samples",
           "SOLVER_NAME", "listens"]

SOLVER_NAME = "shooting.solve_bvp"

#: the deprecated telemetry keywords of ``solve_bvp`` -> the field of :class:`Telemetry`
LEGACY_KEYWORDS = {"trajectory": "trajectory", "state_names": "state_names", "x_name": "x_name",
                   "name": "name", "problem_info": "problem", "model": "model"}
_LEGACY_DEFAULTS = {"trajectory": False, "state_names": None, "x_name": "x", "name": None,
                    "problem_info": None, "model": None}


def resolve_telemetry(telemetry, sinks, legacy):
    """One :class:`Telemetry` from ``telemetry=``, ``sinks=`` and the deprecated keywords.

    ``legacy``: the values of :data:`LEGACY_KEYWORDS` as passed.  Keywords that
    differ from their defaults, and ``sinks`` when not None, replace the fields of
    ``telemetry``.
    """
    if telemetry is None:
        telemetry = Telemetry()
    elif not isinstance(telemetry, Telemetry):
        raise InputError("telemetry", f"got {type(telemetry).__name__}", "shooting.engine.Telemetry or None")
    given = {LEGACY_KEYWORDS[kw]: v for kw, v in legacy.items() if not _is_default(v, _LEGACY_DEFAULTS[kw])}
    return replace(telemetry.with_sinks(sinks), **given)


def listens(sink):
    """Whether ``sink`` does anything with its events (a bare :class:`~.sinks.NullSink` does not:
    its payloads, copies of the nodes and a dense trajectory, are not built)."""
    return type(sink) is not NullSink


def _is_default(v, default):
    if default is None:
        return v is None
    return type(v) is type(default) and v == default


def start_info(tel, fun, n, k, geom, ns, x, options):
    """The payload of ``start``: solver, problem (name, n, k, m, n_switch, a, b + ``tel.problem``)."""
    problem = {"name": tel.name or getattr(fun, "__name__", "bvp"), "n": n, "k": k, "m": int(geom.m),
               "n_switch": ns, "a": float(x[0]), "b": float(x[-1])}
    problem.update(tel.problem or {})
    names = list(tel.state_names) if tel.state_names is not None else [f"y{i}" for i in range(n)]
    return {"solver": SOLVER_NAME, "problem": problem, "options": options, "model": tel.model,
            "state_names": names, "x_name": tel.x_name}


def options_info(settings, fun_jac, bc_jac):
    """The ``options`` of the ``start`` payload (JSON-able)."""
    s = settings
    return {"method": s.method, "tol": s.tol, "bc_tol": s.bc_tol, "rtol": s.rtol, "atol": s.atol,
            "max_iter": s.max_iter, "max_nodes": s.max_nodes, "max_steps": s.max_steps,
            "refine": s.refine, "max_growth": s.max_growth, "steps_per_segment": s.steps_per_segment,
            "reuse_jacobian": s.reuse_jacobian, "fallback": list(s.fallback), "early_stop": s.early_stop, "corrector": s.corrector,
            "fun_jac": fun_jac is not None, "bc_jac": bc_jac is not None}


class Recorder:
    """Evaluates the shooting system and reports every evaluation (sink + history).

    Called as ``record(sh, z, jac) -> Evaluation`` by the solvers; ``history``
    collects one dict per evaluation (``BVPResult.history``), ``count`` their number.
    """

    def __init__(self, sink, verbose, trajectory):
        self.sink = sink
        self.verbose = verbose
        self.trajectory = trajectory
        self.t0 = time.perf_counter()
        self.history = []
        self.count = 0
        self.last_z = None
        self.last_m = None
        self.niter = 0

    def __call__(self, sh, z, jac):
        ev = sh.evaluate(z, jac=jac)
        step = None
        if self.last_z is not None and self.last_z.shape == z.shape:
            step = float(np.linalg.norm(z - self.last_z))
        self.last_z = z
        if listens(self.sink):
            rec = self.iterate_record(sh, z, ev, jac, step)
            self.sink.iterate(rec)
            nc, nb = rec["residual_norms"]["continuity"], rec["residual_norms"]["boundary"]
            nr, wall = rec["residual_norm"], rec["wall_time_s"]
        else:  # only the history
            nc, nb, nr = residual_norms(ev)
            wall = time.perf_counter() - self.t0
        self.history.append({
            "iteration": self.count, "residual_norm": nr, "continuity": nc, "boundary": nb,
            "step_norm": step, "jacobian": bool(jac), "n_nodes": int(sh.m), "failure": ev.failure or "",
            "wall_time_s": wall,
        })
        if self.verbose >= 2:
            if self.count == 0:
                print(iteration_header())
            if ev.failure == "growth":  # a first pass stopped by growth: no residuals (the log says where)
                print(f"{self.count:^15}{'(stopped: growth)':^30}{sh.m:^15}{sh.m - (self.last_m or sh.m):^15}")
            else:
                print(iteration_row(self.count, *max_residuals(sh, ev), sh.m, sh.m - (self.last_m or sh.m)))
        self.last_m = sh.m
        self.count += 1
        return ev

    def iterate_record(self, sh, z, ev, jac, step):
        """The payload of ``iterate`` for the evaluation ``ev`` of ``z``."""
        Y, p = sh.unpack(z)
        x = sh.geom.x(p)
        nc, nb, nr = residual_norms(ev)
        rec = {
            "iteration": self.count,
            "residual_norm": nr,
            "residual_norms": {"continuity": nc, "boundary": nb},
            "step_norm": step,
            "wall_time_s": time.perf_counter() - self.t0,
            "nodes": {"x": np.array(x, float), "y": np.array(Y, float)},
            "jacobian": bool(jac),
            "n_nodes": int(sh.m),
            "failure": ev.failure or "",
        }
        if sh.k:
            rec["p"] = np.array(p, float)
        if self.trajectory and ev.ok:
            rec["trajectory"] = sh.trajectory(ev)
        return rec

    def log(self, level, text):
        self.sink.log(level, text)
        if self.verbose >= 2:
            print(f"  [{level}] {text}")


def iteration_header():
    """The header of the ``verbose=2`` table (scipy's columns, 15 characters each)."""
    return (f"{'Iteration':^15}{'Max residual':^15}{'Max BC residual':^15}"
            f"{'Total nodes':^15}{'Nodes added':^15}")


def iteration_row(iteration, residual, bc_residual, total_nodes, nodes_added):
    """One row of the ``verbose=2`` table: one residual evaluation."""
    return (f"{iteration:^15}{residual:^15.2e}{bc_residual:^15.2e}"
            f"{total_nodes:^15}{nodes_added:^15}")


def max_residuals(sh, ev):
    """``(max scaled continuity defect |c_i| / (1 + |y_{i+1}|), max |bc|)`` of an evaluation (NaN if failed)."""
    if ev.F is None:
        return float("nan"), float("nan")
    Y, _ = sh.unpack(ev.z)
    with np.errstate(all="ignore"):
        c = np.abs(ev.cont) / (1.0 + np.abs(Y[:, 1:].T))
    return (float(c.max()) if c.size else 0.0), (float(np.abs(ev.bcres).max()) if ev.bcres.size else 0.0)


_REPORTS = {
    Status.CONVERGED: "Solved in {niter} iterations, number of nodes {m}. ",
    Status.MAX_NODES: "Number of nodes is exceeded after iteration {niter}. ",
    Status.SINGULAR: "Singular Jacobian encountered when solving the shooting system on iteration {niter}. ",
    Status.BC_NOT_SATISFIED: "The solver was unable to satisfy boundary conditions tolerance on iteration "
                             "{niter}. ",
}


def termination_report(result):
    """The ``verbose >= 1`` report of a result, in scipy's format for its statuses 0-3.

    The engine's other outcomes print their name and message in the same layout.
    """
    st = Status(result.status)
    head = _REPORTS.get(st)
    if head is None:
        head = f"Stopped ({STATUS_NAMES[st]}) on iteration {{niter}}, number of nodes {{m}}: {result.message} "
    rms = np.asarray(result.get("rms_residuals", []), float)
    max_rms = float(np.nanmax(rms)) if rms.size and np.any(np.isfinite(rms)) else float("nan")
    return (head.format(niter=result.niter, m=result.x.size) + "\n"
            f"Maximum relative residual: {max_rms:.2e} \n"
            f"Maximum boundary residual: {result.get('max_bc_residual', float('nan')):.2e}")


def residual_norms(ev):
    """2-norms ``(continuity, boundary, whole)`` of an evaluation's residual (NaN when it failed)."""
    if ev.F is None:
        nan = float("nan")
        return nan, nan, nan
    nc = float(np.linalg.norm(ev.cont))
    nb = float(np.linalg.norm(ev.bcres))
    return nc, nb, float(np.hypot(nc, nb))


def final_record(result):
    """The payload of ``finish`` for a result (``fallback`` when it ran, a dense ``trajectory``)."""
    final = {"status": int(result.status), "success": result.success, "message": result.message,
             "niter": result.niter, "nfev": result.nfev, "residual_norm": result.residual_norm,
             "continuity_norm": result.continuity_norm, "boundary_norm": result.boundary_norm,
             "nodes": {"x": result.x, "y": real_rows(result.y)}}
    if result.p is not None:
        final["p"] = real_rows(result.p)
    if result.fallback is not None:
        final["fallback"] = result.fallback
    if result.sol is not None:
        final["trajectory"] = dense_samples(result)
    return final


def abort_record(exc, niter):
    """The payload of ``finish`` when ``exc`` propagates: :attr:`Status.INTERRUPTED` for
    ``KeyboardInterrupt`` / ``SystemExit`` (SIGINT, SIGTERM), else :attr:`Status.INTERNAL_ERROR`."""
    if isinstance(exc, (KeyboardInterrupt, SystemExit)):
        return {"status": int(Status.INTERRUPTED), "success": False,
                "message": f"interrupted ({type(exc).__name__})", "niter": niter}
    return {"status": int(Status.INTERNAL_ERROR), "success": False, "message": f"internal error: {exc!r}",
            "niter": 0}


def dense_samples(result, per_segment=8):
    """Dense trajectory for telemetry: the nodes plus ``per_segment`` points in each segment.

    Returns ``{"x": (K,), "y": (n, K)}`` with ``K = per_segment (m - 1) + 1``.
    """
    x = result.x
    t = np.linspace(0.0, 1.0, per_segment + 1)[:-1]
    xx = np.concatenate([(x[:-1, None] + t[None, :] * np.diff(x)[:, None]).ravel(), x[-1:]])
    return {"x": xx, "y": real_rows(result.sol(xx))}


def real_rows(v):
    """``v`` as floats; a complex ``v`` as the real pairs ``[Re v; Im v]`` the iterates carry."""
    v = np.asarray(v)
    if np.iscomplexobj(v):
        return np.concatenate([v.real, v.imag], axis=0)
    return v.astype(float)
