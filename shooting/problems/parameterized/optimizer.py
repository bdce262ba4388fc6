"""Parameter optimization of the profiles P1-P5 (SLSQP over an explicit flight envelope).

The paper minimizes J (Eq. 39) over (h_a, h_b, h_c, M0, r_u, r_d) [+ r_f for P4, + r_f and
eta for P5] subject to periodicity M(r_f) = M0 (P1-P4) or the energy ratio
K.E./P.E.(r_f) = K.E./P.E.(0) (P5), with Mach >= 6 along the path.  In this model the
problem has no interior optimum (docs/model.md, "Table 5 sets are not optima": J falls
with the energy level, so an unbounded search runs to h_c ~ 100 km, M0 ~ 30); the
optimization therefore runs inside an explicit envelope of bounds on the design variables
(:data:`.envelope.DEFAULT_ENVELOPE`, printed by every command that uses it), or with M0
held at the paper's value (``fixed=("M0",)``).

SLSQP runs on the scaled problem of :mod:`.problem` in chunks, each followed by the KKT
polish (:mod:`.polish`); the result reports iterations, constraint violation, the KKT
residual (:mod:`.optimality`) and the active bounds.
"""
from __future__ import annotations

import enum
import time

import numpy as np
from scipy.optimize import OptimizeResult, minimize

from ...engine.sinks import as_sink
from ...errors import InputError
from ...models.config import DEFAULT, ModelConfig
from ..cases import case_config, case_spec
from .envelope import DEFAULT_ENVELOPE, envelope_for
from .evaluation import trajectory
from .optimality import kink_test, kkt
from .params import FREE, NAMES, STATE_NAMES, as_params, params_dict, published_params
from .polish import polish_candidates
from .problem import Problem

__all__ = ["ParamOptStatus", "MESSAGES", "ParamOptResult", "optimize"]


class ParamOptStatus(enum.IntEnum):
    """Status of :func:`optimize` (``ParamOptResult.status`` and the telemetry ``finish``).

    0-9 are SLSQP's exit modes (scipy.optimize's SLSQP), 10 and -1 this module's; the
    messages are :data:`MESSAGES`.
    """

    INTERRUPTED = -1
    CONVERGED = 0
    FUNCTION_EVALUATION_REQUIRED = 1
    TOO_MANY_EQUALITY_CONSTRAINTS = 2
    LSQ_ITERATION_LIMIT = 3
    INCOMPATIBLE_INEQUALITIES = 4
    SINGULAR_E = 5
    SINGULAR_C = 6
    RANK_DEFICIENT_EQUALITIES = 7
    POSITIVE_DIRECTIONAL_DERIVATIVE = 8
    ITERATION_LIMIT = 9
    WORSE_THAN_START = 10

    @property
    def message(self) -> str:
        return MESSAGES[self]


#: ParamOptStatus -> short meaning (the SLSQP exit modes as scipy names them).
MESSAGES = {
    ParamOptStatus.INTERRUPTED: "interrupted",
    ParamOptStatus.CONVERGED: "optimization terminated successfully",
    ParamOptStatus.FUNCTION_EVALUATION_REQUIRED: "function evaluation required",
    ParamOptStatus.TOO_MANY_EQUALITY_CONSTRAINTS: "more equality constraints than independent variables",
    ParamOptStatus.LSQ_ITERATION_LIMIT: "more than 3*n iterations in the LSQ subproblem",
    ParamOptStatus.INCOMPATIBLE_INEQUALITIES: "inequality constraints incompatible",
    ParamOptStatus.SINGULAR_E: "singular matrix E in LSQ subproblem",
    ParamOptStatus.SINGULAR_C: "singular matrix C in LSQ subproblem",
    ParamOptStatus.RANK_DEFICIENT_EQUALITIES: "rank-deficient equality constraint subproblem HFTI",
    ParamOptStatus.POSITIVE_DIRECTIONAL_DERIVATIVE: "positive directional derivative for linesearch",
    ParamOptStatus.ITERATION_LIMIT: "iteration limit reached",
    ParamOptStatus.WORSE_THAN_START: "the optimizer found no feasible point better than the (feasible) "
                                     "start; the start is returned",
}


class ParamOptResult(OptimizeResult):
    """Result of :func:`optimize` (an ``OptimizeResult``; attribute access).

    Attributes
    ----------
    params : dict
        The optimum, all :data:`.params.NAMES`.
    J_kg_m, constraint : float
        Objective and signed equality-constraint value at the optimum.
    success : bool
        SLSQP converged, the constraints hold (|c| <= ``ctol``, Mach >= 6) and the KKT
        residual is below ``kkt_tol``.
    status : int
        :class:`ParamOptStatus`: SLSQP's exit mode (0 = converged); 10 if SLSQP stopped at
        a point worse than the start (the start is returned).
    message : str
    nit, nfev : int
        SLSQP iterations; trajectory evaluations (every batch member counts).
    constraint_violation : float
        max(|c|, Mach deficit, throttle-order deficit).
    kkt_residual : float
        inf-norm of the Lagrangian gradient (scaled variables, J in g/m).
    multipliers : dict
    active_bounds : list of str
        Envelope bounds and inequality constraints active at the optimum, in words.
    free, fixed : tuple of str
    envelope : dict
    notes : list of str
        Plain-language remarks (envelope bound active, zero-fuel glide, ...).
    evaluation : dict
        :meth:`.evaluation.BatchEvaluation.row` at the optimum.
    wall_time_s : float
    """


def _record(pb, x, it, t0):
    """The telemetry ``iterate`` record of the scaled point x."""
    ev = pb.values(x)
    J = float(ev.J_kg_m[0])
    c = float(ev.constraint[0])
    return dict(iteration=it, residual_norm=J, objective=J, constraint_violation=abs(c),
                residual_norms={"objective_J_kg_m": J, "constraint": abs(c)}, step_norm=None,
                wall_time_s=time.perf_counter() - t0, p=pb.params(x)[0].copy())


def _slsqp_functions(pb: Problem):
    """Objective (J in g/m), its gradient and the constraints of SLSQP on the scaled problem.

    NaN (a point outside the model) is mapped to a large J and violated constraints.
    """
    def fun(x):
        return float(np.nan_to_num(pb.values(x).J_kg_m[0] * 1e3, nan=1e3))

    def jac(x):
        return np.nan_to_num(pb.gradients(x)[0])

    def ceq(x):
        return np.array([np.nan_to_num(pb.values(x).constraint[0], nan=1.0)])

    def ceq_jac(x):
        return np.nan_to_num(pb.gradients(x)[1:2])

    def cmach(x):
        return np.array([np.nan_to_num(pb.values(x).mach_min[0] - pb.mach_min, nan=-1.0)])

    def cmach_jac(x):
        return np.nan_to_num(pb.gradients(x)[2:3])

    def calpha(x):
        return np.array([np.nan_to_num(pb.values(x).alpha_margin_deg[0], nan=-1.0)])

    def calpha_jac(x):
        return np.nan_to_num(pb.gradients(x)[3:4])

    cons = [dict(type="eq", fun=ceq, jac=ceq_jac), dict(type="ineq", fun=cmach, jac=cmach_jac),
            dict(type="ineq", fun=calpha, jac=calpha_jac)]
    return fun, jac, cons


def _feasible(pb: Problem, ev, tol) -> bool:
    """|constraint| <= tol, Mach >= its minimum and alpha inside its range."""
    return (abs(ev.constraint[0]) <= tol and ev.mach_min[0] >= pb.mach_min
            and ev.alpha_margin_deg[0] >= 0.0)


class _BestFeasible:
    """The lowest-J iterate feasible to 1e-6 (ties go to the smaller |c|); SLSQP may wander
    off at the end."""

    def __init__(self, pb: Problem):
        self.pb, self.x, self.key = pb, None, (np.inf, np.inf)

    def track(self, x):
        ev = self.pb.values(x)
        key = (float(ev.J_kg_m[0]), abs(float(ev.constraint[0])))
        if _feasible(self.pb, ev, 1e-6) and key < self.key:
            self.x, self.key = x.copy(), key


def _run(pb, x0, fun, jac, cons, callback, best, maxiter, ftol, polish, chunk_iter, kink_band_m):
    """SLSQP in chunks (each restart resets its quasi-Newton model); after each chunk the KKT
    polish, which converges fast once SLSQP is near the optimum.

    Returns
    -------
    x (the polished point, else the best feasible iterate, else SLSQP's), mode (SLSQP's exit
    mode), SLSQP's message, nit, the polish result (or None), kink (bool), polished (bool)
    """
    xs, nit, pol, kink = x0, 0, None, False
    while True:
        chunk = min(chunk_iter, maxiter - nit) if polish else maxiter
        res = minimize(fun, xs, jac=jac, method="SLSQP", bounds=[(0.0, 1.0)] * x0.size,
                       constraints=cons, callback=callback, options=dict(maxiter=chunk, ftol=ftol))
        mode, smsg = int(res.status), str(res.message)
        nit += int(res.nit)
        xs = np.clip(res.x, 0.0, 1.0)
        best.track(xs)
        if polish:
            pol, kink = polish_candidates(pb, [xs] + ([best.x] if best.x is not None else []), kink_band_m)
            if pol["ok"]:
                break
        if not polish or nit >= maxiter or mode not in (ParamOptStatus.CONVERGED, ParamOptStatus.ITERATION_LIMIT) \
                or res.nit == 0:
            break
    polished = pol is not None and pol["ok"]
    x = pol["x"] if polished else (best.x if best.x is not None else xs)
    return x, mode, smsg, nit, pol, kink, polished


def _kink_note(pb, x, K):
    """The note on an optimum with h(0) on a layer boundary; updates ``K["sign_ok"]``."""
    kt = kink_test(pb, x)
    hk, _ = pb.nearest_kink(x)
    K["sign_ok"] = K["sign_ok"] and kt["ok"]
    return (f"h(0) = {hk:.1f} m sits on a layer boundary of the 1976 atmosphere, where a(h) and "
            f"so V0 = M0 a(h(0)) have a kink (docs/model.md, \"Atmosphere\"); the KKT conditions are those "
            f"of the plane h(0) = {hk:.1f} m, and moving h(0) by -2/+2 m raises J by "
            f"{kt['dJ_kg_m'][0]:.2e}/{kt['dJ_kg_m'][1]:.2e} kg/m "
            + ("(a minimum on the kink)" if kt["ok"] else "(NOT a minimum on the kink)"))


def _optimum_notes(active, p_opt) -> list:
    """Plain-language notes on the optimum's active bounds and burn."""
    notes = []
    for a in active:
        if a.startswith(tuple(DEFAULT_ENVELOPE)):
            notes.append(f"the optimum sits on the envelope bound {a} (no interior optimum there: "
                         "docs/model.md, \"Table 5 sets are not optima\", J falls with the energy level)")
    if "r_u_m >= 0" in active:
        notes.append("the burn starts at r = 0 (r_u = 0 is a bound of the parameterization: the burn "
                     "cannot wrap around the start of the period); with M(0) = M0 the start is then "
                     "the slowest point of the period")
    if p_opt["r_d_m"] - p_opt["r_u_m"] <= 1e-6 * p_opt["r_f_m"]:
        notes.append("zero-fuel glide: the engine is never on (r_u = r_d) and the constraint is met "
                     "by the unpowered trajectory alone; 'minimum fuel' is then zero and only the "
                     "energy-corrected fuel per range is meaningful (docs/model.md, \"P5 is degenerate\")")
    return notes


def _failure_message(mode, smsg, viol, ctol, K, kkt_tol) -> str:
    """Why an optimization did not converge, with what to try."""
    why = []
    if mode != ParamOptStatus.CONVERGED:
        slsqp_mode = ParamOptStatus.CONVERGED <= mode <= ParamOptStatus.ITERATION_LIMIT
        why.append(f"SLSQP: {MESSAGES[ParamOptStatus(mode)] if slsqp_mode else smsg}")
    if viol > ctol:
        why.append(f"constraint violation {viol:.2e} > {ctol:g}")
    if K["residual"] > kkt_tol:
        why.append(f"KKT residual {K['residual']:.2e} > {kkt_tol:g} (raise maxiter, or the "
                   "FD gradient is too noisy: adjust fd_step)")
    if not K["sign_ok"]:
        why.append("a multiplier of an active inequality has the wrong sign")
    return "not converged: " + "; ".join(why)


def _start_info(spec, free, held, env, mcfg, maxiter, ftol, fd_step, ctol, eval_options) -> dict:
    """The telemetry ``start`` payload of one optimization."""
    fixed = [n for n in FREE[spec.name] if n not in free]  # held at the start beyond the case's own
    run_name = f"{spec.name} optimum" + (f", {', '.join(fixed)} fixed" if fixed else "")
    return dict(solver=f"parameterized.{spec.name}", problem=dict(
        name=run_name, case=spec.name, description=spec.description, free=list(free), fixed=list(held),
        envelope={k: list(v) for k, v in env.items()}),
        options=dict(method="SLSQP", maxiter=maxiter, ftol=ftol, fd_step=fd_step, ctol=ctol,
                     residual_norm="objective J_kg_m", **eval_options),
        model=mcfg.as_dict(), state_names=list(STATE_NAMES), x_name="range_m")


def optimize(case: str, start: dict | None = None, cfg: ModelConfig | None = None, *,
             fixed=(), envelope: dict | None = None, maxiter: int = 100, ftol: float = 1e-12,
             fd_step: float = 1e-5, ctol: float = 1e-10, kkt_tol: float = 1e-6, polish: bool = True,
             kink_band_m: float = 300.0, chunk_iter: int = 20, sinks=None,
             **eval_options) -> ParamOptResult:
    """Minimize J of ``case`` with SLSQP over the envelope, from ``start``.

    Parameters
    ----------
    case : {"P1", ..., "P5"}
    start : dict, optional
        Starting set (default the published set); variables not free in the case are held
        at its values (r_f for P1-P3, eta for P1-P4).
    fixed : sequence of str
        Further variables held at their start values, e.g. ``("M0",)`` (fixed-M0 mode).
    envelope : dict, optional
        Overrides of :data:`.envelope.DEFAULT_ENVELOPE`.
    maxiter, ftol : SLSQP options (ftol on J in g/m).
    fd_step : float
        Finite-difference step in the scaled variables (1e-5 of the envelope width).
    ctol, kkt_tol : float
        Acceptance: |constraint| and KKT residual (inf-norm, scaled variables, J in g/m).
    polish : bool
        After SLSQP, Newton steps on the KKT conditions of the active set with a
        finite-difference Hessian (:func:`.polish.polish`).  SLSQP's quasi-Newton model
        converges slowly here (the reduced Hessian is ill-conditioned); the polish makes the
        optimum exact to the evaluation's precision.
    chunk_iter : int
        SLSQP runs in chunks of this many iterations (restarted from where it stopped) with a
        polish attempt after each, until one converges or ``maxiter`` iterations are spent.
    kink_band_m : float
        If the plain polish fails and h(0) is within this distance of a layer boundary of
        the atmosphere, polish again with h(0) held on the boundary (an optimum on the kink
        of a(h); the result says so and tests both sides, :func:`.optimality.kink_test`).
    sinks : telemetry sink(s) (:mod:`shooting.engine.sinks`); events ``start``, ``iterate``
        (one per SLSQP iteration; ``residual_norm`` is the objective J in kg/m,
        ``constraint_violation`` the |constraint|), ``finish`` (with the optimum's trajectory).
    **eval_options
        Passed to :func:`.evaluation.evaluate_batch`.

    Returns
    -------
    ParamOptResult
    """
    spec = case_spec(case)
    t0 = time.perf_counter()
    start = dict(published_params(spec.name) if start is None else start)
    for f in fixed:
        if f not in NAMES:
            raise InputError("fixed", f"unknown variable {f!r}", ", ".join(NAMES))
    free = tuple(n for n in FREE[spec.name] if n not in fixed)
    env = envelope_for(spec.name, start, envelope)
    mcfg = case_config(spec.name, DEFAULT if cfg is None else cfg)
    pb = Problem(spec.name, start, free, env, cfg, eval_options, fd_step)
    sink = as_sink(sinks)
    held = tuple(n for n in NAMES if n not in free)
    x0 = pb.x_of(as_params(start)[0])
    outside = [n for n, v in zip(free, x0) if v < -1e-12 or v > 1 + 1e-12]
    sink.start(_start_info(spec, free, held, env, mcfg, maxiter, ftol, fd_step, ctol, eval_options))
    x0 = np.clip(x0, 0.0, 1.0)
    if outside:
        sink.log("warning", f"start outside the envelope in {outside}: clipped")
    fun, jac, cons = _slsqp_functions(pb)
    it = [0]
    best = _BestFeasible(pb)
    best.track(x0)
    sink.iterate(_record(pb, x0, 0, t0))

    def callback(xk):
        it[0] += 1
        best.track(xk)
        sink.iterate(_record(pb, xk, it[0], t0))

    try:
        x, mode, smsg, nit, pol, kink, polished = _run(pb, x0, fun, jac, cons, callback, best, maxiter, ftol,
                                                       polish, chunk_iter, kink_band_m)
        if polished:
            it[0] += 1
            sink.iterate(_record(pb, x, it[0], t0))
    except KeyboardInterrupt:
        sink.finish(dict(status=int(ParamOptStatus.INTERRUPTED), success=False,
                         message=MESSAGES[ParamOptStatus.INTERRUPTED], niter=it[0]))
        raise
    notes = [] if pol is None else [pol["message"]]
    # never worse than a feasible start
    e0, e1 = pb.values(x0), pb.values(x)
    if _feasible(pb, e0, ctol) and not (e1.J_kg_m[0] <= e0.J_kg_m[0] and _feasible(pb, e1, ctol)):
        notes.insert(0, MESSAGES[ParamOptStatus.WORSE_THAN_START])
        x, mode = x0, ParamOptStatus.WORSE_THAN_START
        e1 = e0
    K = kkt(pb, x, kink=kink)
    if kink:
        notes.append(_kink_note(pb, x, K))
    viol = max(abs(e1.constraint[0]), max(0.0, pb.mach_min - e1.mach_min[0]),
               max(0.0, -e1.alpha_margin_deg[0]))
    p_opt = params_dict(pb.params(x)[0])
    active = K["active"]
    notes += _optimum_notes(active, p_opt)
    worse = mode == ParamOptStatus.WORSE_THAN_START
    success = bool(not worse and viol <= ctol and K["residual"] <= kkt_tol and K["sign_ok"])
    if success:
        msg, mode = "converged: constraints and KKT conditions hold within the envelope", ParamOptStatus.CONVERGED
    elif worse:
        msg = notes[0]
    else:
        msg = _failure_message(mode, smsg, viol, ctol, K, kkt_tol)
    mode = int(mode)
    tr = None
    try:
        tr = trajectory(p_opt, spec.name, cfg, **eval_options)
    except InputError:
        pass
    out = ParamOptResult(
        params=p_opt, x=x, J_kg_m=float(e1.J_kg_m[0]), constraint=float(e1.constraint[0]),
        success=success, status=mode, message=msg, nit=nit, nfev=pb.nfev,
        constraint_violation=float(viol), kkt_residual=K["residual"], kkt_grad_norm=K["grad_norm"],
        multipliers=K["multipliers"], kkt_sign_ok=K["sign_ok"], active_bounds=active,
        free=free, fixed=held, envelope=env, notes=notes, evaluation=pb.values(x).row(0),
        start=dict(start), slsqp_message=smsg, wall_time_s=time.perf_counter() - t0, trajectory=tr)
    final = dict(status=mode, success=success, message=msg, niter=nit, p=pb.params(x)[0].copy(),
                 objective=out.J_kg_m, constraint_violation=out.constraint_violation,
                 kkt_residual=out.kkt_residual)
    if tr is not None:
        final["trajectory"] = tr.as_telemetry()
    sink.finish(final)
    return out
