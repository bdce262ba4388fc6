"""Continuations of periodic cruise extremals: in the mean Mach number, in r_f, to the free-r_f optimum.

Every path is a :func:`shooting.engine.continuation` with the step rule of the cruise problems
(steps grow after easy solves, halve after a failed one; continuation steps get a short
iteration budget, 15, so that a too-long step fails fast).  Each attempt is recorded in the
returned ``steps`` (converged or not).  The free-r_f optimum is found where the slope
R = dJ~/d ln r_f of the fixed-r_f extremals (:func:`range_transversality`) changes sign, and
checked to be a minimum over r_f (:func:`r_f_second_order`).

Every step seeds its solve with the secant prediction from the last two converged steps
(:func:`secant_guess`; in M_bar for the mean-Mach paths, in ln r_f for the r_f paths), or with
the last converged solution (module switches :data:`MEAN_MACH_PREDICTOR`, :data:`RANGE_PREDICTOR`).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ...engine import continuation
from .conditions import periodic_bc
from .ocp import R_REF_M, CruiseOCP, arc_nodes
from .relaxed import probe_structure
from .result import CruiseResult
from .shoot import J_of, engine_solve, resampled_guess, strip_switch_nodes

__all__ = ["continuation_mean_mach", "range_transversality", "continuation_free_range", "continuation_to_range",
           "continuation_to_level", "r_f_second_order", "ensure_minimum_in_range", "secant_guess", "RANGE_BOUNDS",
           "STEP_MAX_ITER", "STEP_FALLBACK", "STEP_CORRECTOR", "MEAN_MACH_PREDICTOR", "RANGE_PREDICTOR"]

#: iteration budget of a continuation step: a step converges in ~5 iterations or is too long
STEP_MAX_ITER = 15
#: the engine's last-resort fallback in a continuation step (mean Mach, r_f): off, because a
#: failed step is halved anyway (the continuation's own globalization), and a step that only the
#: fallback converged was rejected (more than 20 iterations in all).  Measured on P4's r_f paths
#: (docs/profile.md): the fallback ran after each of the 5 failing steps, 71 s in all, and never
#: converged.  True: the fallback after a failed step, as before
STEP_FALLBACK = False
#: a continuation step is solved as a corrector (``solve_bvp(..., corrector=True)``): it fails at
#: once, and is halved, when damped Newton shows that it will not converge from the last solution
#: (a damping failure, or damping factors falling geometrically), instead of the engine's restart
#: on the given nodes and trust-region steps (docs/engine.md, "Continuation correctors").  Measured
#: on the main job's logs (docs/profile.md): the failing steps near the stalls of P4's and P1's r_f
#: paths took 20-30 evaluations each, the restart replaying the same damped steps; no converged
#: step of the job needed the restart or the trust region.  False: the engine's full globalization
STEP_CORRECTOR = True
#: bounds of the r_f continuation toward the free-r_f optimum, relative to the seed's r_f
RANGE_BOUNDS = (0.4, 2.5)
#: a huge budget of solves: the cruise paths end by their step bounds
_MAX_SOLVES = 10 ** 6
#: the guess of a mean-Mach step: "secant" (:func:`secant_guess` from the last two converged
#: steps) or "none" (the last converged solution, resampled)
MEAN_MACH_PREDICTOR = "secant"
#: the guess of an r_f step (:func:`continuation_free_range`, :func:`continuation_to_range`):
#: "secant" (:func:`secant_guess` in ln r_f from the last two converged steps, see
#: :class:`_RangeSteps`) or "none" (the last converged solution, resampled).  "none" by default:
#: measured side by side (docs/profile.md), the secant saves iterations on the smooth part of
#: P1's free-r_f path only, and there the time goes to the failing steps near its stall (which
#: the secant moves from 1,639 to 1,702 km, at a higher cost); P2, P3 and P4 take the same solves
RANGE_PREDICTOR = "none"
#: the free-r_f path's step aimed at the zero of R = dJ~/d ln r_f (secant on the last two R, with
#: the secant predictor only): a step that would pass the estimated zero by more than this factor
#: of its distance is shortened to it (the sign change is still bracketed by two solutions)
RANGE_AIM_OVERSHOOT = 1.25
#: nodes per arc of a continuation step's guess (as :func:`~.shoot.resampled_guess`)
_PER_ARC = 12


def _step_options() -> dict:
    """The engine options of a continuation step (not of a path's first solve)."""
    return dict(fallback=STEP_FALLBACK, corrector=STEP_CORRECTOR)


class _Path:
    """The attempts of one continuation: the problem of every result, and the last attempt."""

    def __init__(self):
        self.ocp_of = {}
        self.last_attempt = None

    def record(self, ocp, res):
        self.ocp_of[id(res)] = ocp
        self.last_attempt = (ocp, res)
        return res


def _guess(seed, ns: int):
    """Nodes and states of a continuation step: the start guess as given, then resampled."""
    if seed.first or not hasattr(seed.result, "sol"):
        return seed.x, seed.y, np.asarray(seed.p, float)
    return (*resampled_guess(seed.result, ns), np.asarray(seed.result.p, float))


def _in_arcs(res, ns: int, frac_nodes, switches):
    """States of an engine result ``res`` at the nodes ``frac_nodes`` (m,) placed between the
    switching points ``switches`` (ns,), mapped arc by arc onto the result's own arcs (the same
    fraction of the same arc), (n, m)."""
    new = np.concatenate([[0.0], switches, [1.0]])
    own = np.concatenate([[0.0], np.asarray(res.p[:ns], float), [1.0]])
    arc = np.clip(np.searchsorted(new, frac_nodes, side="right") - 1, 0, ns)
    theta = (frac_nodes - new[arc]) / (new[arc + 1] - new[arc])
    return np.asarray(res.sol(own[arc] + theta * (own[arc + 1] - own[arc])), float)


def secant_guess(prev, last, r: float, ns: int, per_arc: int = _PER_ARC):
    """The secant prediction ``last + r (last - prev)`` of a continuation step from the last two
    converged engine results (``r``: the step ratio).  Switching points and parameters are
    extrapolated; the states at the same fraction of the same arc, so that a moving switching
    point does not mix the arcs.

    Returns nodes (m,), node states (n, m), parameters (k,).
    """
    p_last, p_prev = np.asarray(last.p, float), np.asarray(prev.p, float)
    p = p_last + r * (p_last - p_prev)
    sw = p[:ns]
    if ns and (np.any(np.diff(sw) <= 0) or sw[0] <= 0 or sw[-1] >= 1):  # the arcs would not fit: no prediction
        return (*resampled_guess(last, ns, per_arc), p_last)
    x = arc_nodes(sw, per_arc)
    y_last, y_prev = _in_arcs(last, ns, x, sw), _in_arcs(prev, ns, x, sw)
    return x, y_last + r * (y_last - y_prev), p


class _RangeSteps:
    """The converged steps ``(ln r_f, engine result)`` of an r_f path, in order, and the solve of
    the next step: with the secant predictor from the extrapolation of the last two in ln r_f
    (:func:`secant_guess`), else (or with fewer than two steps) from the engine's seed (the last
    converged solution).

    The secant is given up for the rest of the path at its first failure: near a change of the
    extremals' structure (a singular-arc candidate, P1 beyond ~1,590 km) the extrapolated states
    are not even integrable, although closer to the solution than the last one, and the engine
    may spend minutes splitting segments before it says so; the last converged solution still
    converges there.  A failed secant attempt is solved once more from the last solution when the
    halved step would end the path (below ``min_step``), so that the path stalls only where the
    plain seed fails too.  Secant attempts run without the engine's fallback (the plain seed is
    the fallback)."""

    def __init__(self, predictor: str | None, ns: int, min_step: float):
        predictor = RANGE_PREDICTOR if predictor is None else predictor
        if predictor not in ("secant", "none"):
            raise ValueError(f"r_f predictor {predictor!r}: 'secant' or 'none'")
        self.secant, self.ns, self.min_step, self.done = predictor == "secant", ns, min_step, []
        self.failed = False  # the secant failed once: the plain seed from then on

    def add(self, lam: float, res):
        if getattr(res, "sol", None) is not None:
            self.done.append((float(lam), res))

    @property
    def active(self) -> bool:
        return self.secant and not self.failed and len(self.done) >= 2

    def solve(self, lam: float, seed, run, ok=lambda r: r.success):
        """``run(x, y, p, guess, **engine_options)`` -> engine result at ``lam`` (``guess``:
        "secant" or "last"); ``ok``: is a result accepted."""
        if self.active and not seed.first:
            (l0, r0), (l1, r1) = self.done[-2], self.done[-1]
            r = run(*secant_guess(r0, r1, (float(lam) - l1) / (l1 - l0), self.ns), "secant", fallback=False)
            if ok(r):
                return r
            self.failed = True
            if abs(float(lam) - l1) / 2.0 >= self.min_step:
                return r  # the step is halved, from the last solution
        return run(*_guess(seed, self.ns), "last")


class _Fixed:
    """A free-r_f engine result seen as the fixed-r_f one at its r_f (``p`` without r_f)."""

    def __init__(self, res, p):
        self.p, self.sol = p, getattr(res, "sol", None)


def continuation_mean_mach(ocp: CruiseOCP, phase: str, x, y, p, target: float, tol: float, max_iter: int,
                           step: float = 0.2, min_step: float = 0.005, verbose: int = 0, log=None,
                           method: str = "newton", predictor: str | None = None):
    """Solve at mean Mach ``ocp.mean_mach`` from nodes ``x`` (m,), states ``y`` (n, m) and
    parameters ``p`` (k,), then step it to ``target`` (steps x1.5 after a solve in <= 5
    iterations, halved after a failure, down to ``min_step``); ``method``: the engine's root solver;
    ``predictor`` (default :data:`MEAN_MACH_PREDICTOR`): "secant" seeds a step with the linear
    extrapolation of the last two converged steps (:func:`secant_guess`), "none" with the last one.

    Returns ``(ocp, engine result, steps)``: the last problem solved (or attempted, on
    failure) and its result; ``steps`` lists (M_bar, success, iterations) of every attempt.
    """
    steps, path = [], _Path()
    predictor = MEAN_MACH_PREDICTOR if predictor is None else predictor
    done = []  # (M_bar, engine result) of the converged solves, in order

    def solve(M, seed):
        o = ocp if seed.first else dataclasses.replace(ocp, mean_mach=float(M))
        if predictor == "secant" and not seed.first and len(done) >= 2:
            (M0, r0), (M1, r1) = done[-2], done[-1]
            xx, yy, pp = secant_guess(r0, r1, (float(M) - M1) / (M1 - M0), o.n_switch)
        else:
            xx, yy, pp = _guess(seed, o.n_switch)
        r = engine_solve(o, periodic_bc(o, phase), xx, yy, pp, tol,
                         max_iter if seed.first else min(max_iter, STEP_MAX_ITER), None, "continuation", verbose,
                         method=method, **({} if seed.first else _step_options()))
        steps.append((o.mean_mach if seed.first else float(M), bool(r.success), int(r.niter)))
        if r.success:
            done.append((o.mean_mach, r))
        if log and not seed.first:
            log(f"continuation: mean Mach {M:.4f}: {'ok' if r.success else 'failed'} ({r.niter} iterations)")
        return path.record(o, r)

    def rule(h, h_eff, r):
        return (h * 1.5 if r.niter <= 5 else h) if r.success else h / 2.0

    c = continuation(solve, ocp.mean_mach, target, dict(x=x, y=y, p=p), step=step, min_step=min_step,
                     max_step=np.inf, predictor="none", step_rule=rule, max_solves=_MAX_SOLVES)
    if not c.success:
        o, r = path.last_attempt
        return o, r, steps
    return path.ocp_of[id(c.last)], c.last, steps


def range_transversality(ocp: CruiseOCP, y0, y_end, p) -> float:
    """R = H~(0) - J~ - nu M_bar, the derivative dJ~/d(ln r_f) of a fixed-r_f periodic extremal.

    With x~' = r_f f and the mean Mach number held, dJ~/dr_f = int lam~^T f dtau
    = (H~ - J~ - nu M_bar) / r_f (H~ is constant); R = 0 is the transversality condition of
    the free-r_f problem.  R < 0: a longer period lowers J.  ``y0``, ``y_end``: (n,).
    """
    H0 = ocp.hamiltonian_value(np.asarray(y0, float)[:, None], ocp.throttle[0], p)[0]
    return float(H0 - y_end[ocp.iJ] - ocp.nu(p) * ocp.mean_mach)


def _r_f_rule(h, h_eff, r):
    """Steps in ln r_f: x1.5 (at most ln 1.25) after <= 6 iterations, /1.5 after > 10, /2 after a failure."""
    if not r.success:
        return h / 2.0
    if r.niter <= 6:
        return min(1.5 * h, np.log(1.25))
    return h / 1.5 if r.niter > 10 else h


def continuation_free_range(prev: CruiseResult, tol: float = 1e-10, max_iter: int = 30, factor: float = 1.1,
                            bounds=RANGE_BOUNDS, verbose: int = 0, log=None, sinks=None, method: str = "newton",
                            predictor: str | None = None):
    """From a converged fixed-r_f periodic solution to the free-r_f one.

    r_f is stepped (first by ``factor``, in ln r_f) in the direction that lowers J (the sign of
    :func:`range_transversality`), each step a fixed-r_f solve, until R changes sign; the
    free-r_f problem (transversality H~ = J~ + nu M_bar) is then solved from the bracketing
    solution at the secant estimate of r_f.  If R keeps its sign up to ``bounds`` (times the
    starting r_f), J has no interior minimum in r_f there and no free-r_f optimum is returned.
    A step that fails (the engine's fallback off: :data:`STEP_FALLBACK`), or converges only by
    the engine's fallback when it is on (> 20 iterations), is halved;
    below 0.5 % the path has stalled and the relaxed throttle probes the arcs there.  Every
    solve of the path (fixed-r_f steps, the free-r_f solve) is streamed to ``sinks``; ``method``
    is the engine's root solver of every solve.  ``predictor`` (default :data:`RANGE_PREDICTOR`):
    "secant" seeds a step with the extrapolation of the last two converged steps in ln r_f, limits
    it to :data:`RANGE_AIM_OVERSHOOT` times the distance to the secant zero of R, and seeds the
    free-r_f solve with the interpolation of the bracketing solutions at the estimated r_f (after
    a failure of the secant, the rest of the path as "none": see :class:`_RangeSteps`); "none"
    seeds every solve with the last converged solution (the free-r_f solve with the nearer
    bracketing one).

    Returns
    -------
    ocp : CruiseOCP   (free_range=True on success)
    res : engine result or None
    steps : list of dict   r_f_m, success, iterations, J_kg_m, transversality
    message : str
    """
    o0, phase = prev["ocp"], prev["phase"]
    x, y = strip_switch_nodes(prev.engine.x, prev.engine.y, prev["p"], o0.n_switch)
    p = np.asarray(prev["p"], float)
    r_f0 = o0.r_f(p)
    R0 = range_transversality(o0, y[:, 0], prev.engine.y[:, -1], p)
    steps = [dict(r_f_m=r_f0, success=True, iterations=0, J_kg_m=float(prev["J_kg_m"]), transversality=R0)]
    direction = 1.0 if R0 < 0 else -1.0
    bound = (bounds[1] if direction > 0 else bounds[0]) * r_f0
    path = _Path()
    start = dict(x=x, y=y, p=p, sol=None)
    path.ocp_of[id(start)] = o0
    min_step = np.log(1.005)
    seq = _RangeSteps(predictor, o0.n_switch, min_step)
    seq.add(0.0, prev.engine)
    R_of = {}  # id(engine result) -> R of a converged step
    # the bracket of the sign change: (ocp, x, y, p, R, engine result) of the accepted solutions
    bracket = [(o0, x, y, p, R0, prev.engine)]

    def accept(lam, r):
        return r.niter <= 20  # more: converged only by the engine's fallback

    def solve(lam, seed):
        on = dataclasses.replace(o0, r_f_m=float(r_f0 * np.exp(lam)))

        def run(xx, yy, pp, guess, **options):
            r = engine_solve(on, periodic_bc(on, phase), xx, yy, pp, tol, min(max_iter, STEP_MAX_ITER), sinks,
                             f"{prev['case']} (r_f continuation, {on.r_f_m:.0f} m)", verbose, method=method,
                             **{**_step_options(), **options})
            steps.append(dict(r_f_m=on.r_f_m, success=bool(r.success), iterations=int(r.niter), guess=guess))
            return r

        r = seq.solve(lam, seed, run, lambda r: r.success and accept(lam, r))
        if r.success:
            R_of[id(r)] = range_transversality(on, r.y[:, 0], r.y[:, -1], r.p)
        return path.record(on, r)

    def rule(h, h_eff, r):
        h_new = _r_f_rule(h, h_eff, r)
        if not (seq.secant and r.success):
            return h_new
        # aim: the secant zero of R from the last accepted solution and this one
        Rn, ln = R_of[id(r)], np.log(path.ocp_of[id(r)].r_f_m / r_f0)
        ob, Rb = bracket[-1][0], bracket[-1][4]
        lb = np.log(ob.r_f_m / r_f0)
        if np.sign(Rn) != np.sign(Rb) or abs(Rn) >= abs(Rb) or ln == lb:
            return h_new  # bracketed (the path stops), or R not falling toward 0: no estimate
        dist = abs(Rn * (ln - lb) / (Rn - Rb))
        return min(h_new, max(RANGE_AIM_OVERSHOOT * dist, 2.0 * min_step))

    def sign_changed(lam, r):
        on = path.ocp_of[id(r)]
        Rn = R_of[id(r)]
        steps[-1].update(J_kg_m=J_of(on, r), transversality=Rn)
        if log:
            log(f"range continuation: r_f {on.r_f_m:.0f} m, dJ~/dln r_f {Rn:+.3e} ({r.niter} iterations)")
        seq.add(lam, r)
        bracket.append((on, *resampled_guess(r, on.n_switch), np.asarray(r.p, float), Rn, r))
        return bool(np.sign(Rn) != np.sign(bracket[-2][4]))

    c = continuation(solve, 0.0, np.log(bound / r_f0), start, step=np.log(factor), min_step=min_step,
                     max_step=np.inf, predictor="none", step_rule=rule, accept=accept, callback=sign_changed,
                     skip_start=True, max_solves=_MAX_SOLVES)
    o = path.ocp_of[id(c.last)]
    if c.status == 0:
        return o, None, steps, (f"dJ/dr_f of the fixed-r_f extremal keeps its sign from r_f = {r_f0:.0f} m "
                                f"to the bound {o.r_f_m:.0f} m ({bounds} x r_f): no interior minimum in r_f there "
                                f"(J {steps[0]['J_kg_m']:.7f} -> {steps[-1]['J_kg_m']:.7f} kg/m)")
    if c.status != 4:
        return o, None, steps, _stalled(o, c.last if c.last is not start else prev.engine, phase, steps,
                                        direction, path.last_attempt[1], method)
    # secant estimate of the zero of R in ln r_f, then the free-r_f problem from the nearer solution
    # (with the secant predictor: from the two bracketing solutions interpolated at that r_f)
    (o1, x1, y1, p1, R1, res1), (o2, x2, y2, p2, R2, res2) = bracket[-2], bracket[-1]
    l1, l2 = np.log(o1.r_f_m), np.log(o2.r_f_m)
    r_est = float(np.exp(l2 - R2 * (l2 - l1) / (R2 - R1)))
    o, x, y, p = (o1, x1, y1, p1) if abs(R1) < abs(R2) else (o2, x2, y2, p2)
    of = dataclasses.replace(o, free_range=True, r_f_m=r_est)
    r = None
    if seq.secant and not seq.failed and getattr(res1, "sol", None) is not None:
        xi, yi, pi = secant_guess(res1, res2, (np.log(r_est) - l2) / (l2 - l1), o.n_switch)
        r = engine_solve(of, periodic_bc(of, phase), xi, yi, np.concatenate([pi, [r_est / R_REF_M]]), tol, max_iter,
                         sinks, f"{prev['case']} (free r_f)", verbose, method=method, fallback=False)
        if not r.success:
            steps.append(dict(r_f_m=r_est, success=False, iterations=int(r.niter), free=True, guess="secant"))
    if r is None or not r.success:
        r = engine_solve(of, periodic_bc(of, phase), x, y, np.concatenate([p, [r_est / R_REF_M]]), tol, max_iter,
                         sinks, f"{prev['case']} (free r_f)", verbose, method=method)
    steps.append(dict(r_f_m=float(of.r_f(r.p)) if r.success else r_est, success=bool(r.success),
                      iterations=int(r.niter), free=True))
    if not r.success:
        return of, None, steps, f"the free-r_f solve from r_f = {r_est:.0f} m failed: {r.message}"
    n_fixed = sum(not st.get("free") for st in steps[1:])
    return of, r, steps, f"free r_f reached by continuation in r_f ({n_fixed} fixed-r_f steps)"


def _stalled(o: CruiseOCP, last_res, phase: str, steps: list, direction: float, failed, method="newton") -> str:
    """The message of an r_f continuation whose steps no longer converge, with the relaxed-throttle
    probe of the arc structure at the last converged solution (appended to ``steps``)."""
    J_last = [st["J_kg_m"] for st in steps if "J_kg_m" in st][-1]
    # the relaxed problem has no switching point to pin the phase on
    probe = probe_structure(o, last_res, lambda oo: periodic_bc(oo, "gamma0" if phase == "switch" else phase),
                            method=method)
    steps.append(dict(r_f_m=o.r_f_m, probe=probe))
    return (f"the continuation in r_f stalled at r_f = {o.r_f_m:.0f} m (J {J_last:.7f} kg/m, still decreasing "
            f"toward {'longer' if direction > 0 else 'shorter'} periods): steps of 0.5 % in r_f no longer converge "
            f"directly (last: {failed.niter} iterations); " + probe["message"])


def continuation_to_range(ocp: CruiseOCP, phase: str, res, target_m: float, tol: float = 1e-10,
                          max_iter: int = 30, max_step: float = 0.05, min_step: float = 0.002,
                          method: str = "newton", predictor: str | None = None):
    """A free-r_f solution ``res`` of ``ocp`` with r_f then held fixed and stepped to ``target_m``
    (steps in ln r_f of at most ``max_step``, halved on failure, down to ``min_step``; each seeded
    as ``predictor`` says, default :data:`RANGE_PREDICTOR`: "secant" from the last two converged
    steps in ln r_f, "none" from the last one).

    Returns ``(ocp_fixed, engine result or None, steps)``; ``steps`` lists r_f_m, success and
    iterations of every attempt.
    """
    p = np.asarray(res.p, float)
    rf = float(ocp.r_f(p))
    o = dataclasses.replace(ocp, free_range=False, r_f_m=rf) if ocp.free_range else ocp
    x, y = resampled_guess(res, ocp.n_switch)
    start = dict(x=x, y=y, p=p[:-1] if ocp.free_range else p, sol=None)
    steps, path = [], _Path()
    path.ocp_of[id(start)] = o
    seq = _RangeSteps(predictor, o.n_switch, min_step)
    seq.add(0.0, _Fixed(res, start["p"]))
    at_target = abs(np.log(target_m / rf)) < 1e-12  # then one solve there

    def solve(lam, seed):
        on = dataclasses.replace(o, r_f_m=float(rf * np.exp(lam)))

        def run(xx, yy, pp, guess, **options):
            r = engine_solve(on, periodic_bc(on, phase), xx, yy, pp, tol, min(max_iter, STEP_MAX_ITER), None,
                             f"r_f continuation to {target_m:.0f} m", 0, method=method,
                             **{**_step_options(), **options})
            steps.append(dict(r_f_m=on.r_f_m, success=bool(r.success), iterations=int(r.niter), guess=guess))
            return r

        r = seq.solve(lam, seed, run)
        if r.success and not seed.first:
            seq.add(lam, r)
        return path.record(on, r)

    def rule(h, h_eff, r):
        return h if r.success else h / 2.0

    c = continuation(solve, 0.0, np.log(target_m / rf), start, step=max_step, min_step=min_step, max_step=max_step,
                     predictor="none", step_rule=rule, skip_start=not at_target, max_solves=_MAX_SOLVES)
    ok = c.success and c.last is not start
    return path.ocp_of[id(c.last)] if c.last is not None else o, c.last if ok else None, steps


def continuation_to_level(ocp: CruiseOCP, phase: str, res, mean_mach: float | None = None,
                          range_m: float | None = None, tol: float = 1e-10, max_iter: int = 30, log=None,
                          method: str = "newton"):
    """A converged periodic solution ``res`` of ``ocp`` continued to another energy level and period:
    first the mean Mach number to ``mean_mach`` (r_f as it is, :func:`continuation_mean_mach`),
    then r_f held fixed and stepped to ``range_m`` (m, :func:`continuation_to_range`).  None keeps
    the solution's own value (a free r_f stays free).

    Returns ``(ocp, engine result, steps, message)``: the last problem solved or attempted and its
    result (``res.success`` False when a continuation stalled, the message says where); ``steps``
    lists every attempt (``kind`` "mean_mach" or "r_f", the value, success, iterations).
    """
    steps, o, r = [], ocp, res
    if mean_mach is not None and abs(mean_mach - o.mean_mach) > 1e-12:
        x, y = resampled_guess(r, o.n_switch)
        M0 = o.mean_mach
        o, r, st = continuation_mean_mach(o, phase, x, y, np.asarray(r.p, float), float(mean_mach), tol, max_iter,
                                          log=log, method=method)
        steps += [dict(kind="mean_mach", mean_mach=a, success=b, iterations=c) for a, b, c in st]
        if not r.success:
            done = [st_["mean_mach"] for st_ in steps if st_["success"]]
            return o, r, steps, (f"the continuation in mean Mach from {M0:.4f} to {mean_mach:.4f} stalled at "
                                 f"{done[-1] if done else M0:.4f}: {r.message}")
    if range_m is not None and (o.free_range or abs(np.log(range_m / o.r_f(np.asarray(r.p, float)))) > 1e-12):
        rf0 = float(o.r_f(np.asarray(r.p, float)))
        o2, r2, st = continuation_to_range(o, phase, r, float(range_m), tol, max_iter, method=method)
        steps += [dict(kind="r_f", **d) for d in st]
        if r2 is None:
            done = [d["r_f_m"] for d in st if d["success"]]
            last = path_last_failure(st)
            return o2, _Failed(last), steps, (f"the continuation in r_f from {rf0:.0f} m to {range_m:.0f} m stalled "
                                              f"at {done[-1] if done else rf0:.0f} m")
        o, r = o2, r2
    return o, r, steps, "reached by continuation"


def path_last_failure(steps) -> str:
    """The last failed step of an r_f path, as text."""
    bad = [d for d in steps if not d["success"]]
    return f"r_f {bad[-1]['r_f_m']:.0f} m failed ({bad[-1]['iterations']} iterations)" if bad else "no step converged"


class _Failed:
    """Stands in for the engine result of a continuation that stalled (``success`` False)."""

    success = False
    niter = 0
    nfev = 0
    residual_norm = float("nan")

    def __init__(self, message: str):
        self.message = message


def r_f_second_order(ocp: CruiseOCP, res, phase: str, tol: float = 1e-10, rel: float = 0.03, name: str = "",
                     method: str = "newton") -> dict:
    """Is a free-r_f extremal a minimum of J over r_f?  The slope R = dJ~/d ln r_f
    (:func:`range_transversality`) of the fixed-r_f extremals at r_f e^{-rel} and r_f e^{+rel}:
    R_minus < 0 < R_plus is a minimum, R_minus > 0 > R_plus a maximum.

    Returns a dict with ``kind`` ("minimum", "maximum" or "inconclusive"), ``R_minus``,
    ``R_plus``, ``J_minus_kg_m``, ``J_plus_kg_m`` and ``sides`` (the two (ocp, engine result)
    pairs, for a continuation from them; not JSON).
    """
    p = np.asarray(res.p, float)
    rf = ocp.r_f(p)
    x, y = resampled_guess(res, ocp.n_switch)
    out, sides = dict(rel=rel, r_f_m=float(rf)), []
    for sgn, key in ((-1, "minus"), (1, "plus")):
        on = dataclasses.replace(ocp, free_range=False, r_f_m=float(rf * np.exp(sgn * rel)))
        r = engine_solve(on, periodic_bc(on, phase), x, y, p[:-1], tol, STEP_MAX_ITER, None,
                         f"{name} (fixed r_f {on.r_f_m:.0f} m, second-order check)", 0, method=method)
        if not r.success:
            out.update(kind="inconclusive", message=f"the fixed-r_f solve at {on.r_f_m:.0f} m failed: {r.message}")
            out["sides"] = sides
            return out
        out[f"R_{key}"] = range_transversality(on, r.y[:, 0], r.y[:, -1], r.p)
        out[f"J_{key}_kg_m"] = J_of(on, r)
        sides.append((on, r))
    Rm, Rp = out["R_minus"], out["R_plus"]
    out["kind"] = "minimum" if Rm < 0 < Rp else "maximum" if Rm > 0 > Rp else "inconclusive"
    out["sides"] = sides
    return out


def ensure_minimum_in_range(ocp: CruiseOCP, res, phase: str, name: str, tol: float, max_iter: int, sinks=None,
                            log=None, method: str = "newton"):
    """A free-r_f extremal checked by :func:`r_f_second_order`; at a maximum of J, the continuation
    in r_f (:func:`continuation_free_range`) is run from both sides and the lower minimum taken.

    Returns ``(ocp, res, check)``; ``check`` is JSON-able, with ``kind`` of the returned extremal.
    """
    chk = r_f_second_order(ocp, res, phase, tol, name=name, method=method)
    sides = chk.pop("sides")
    if chk["kind"] != "maximum":
        return ocp, res, chk
    if log:
        log(f"{name}: the free-r_f extremal at r_f = {chk['r_f_m']:.0f} m is a maximum of J over r_f; "
            "continuation in r_f from both sides")
    best, tried = None, []
    for on, r in sides:
        prev = CruiseResult(ocp=on, phase=phase, engine=r, p=np.asarray(r.p, float), case=name, J_kg_m=J_of(on, r))
        o2, r2, steps, msg = continuation_free_range(prev, tol, max_iter, log=log, sinks=sinks, method=method)
        tried.append(dict(start_r_f_m=on.r_f_m, message=msg, steps=steps))
        if r2 is not None:
            J2 = J_of(o2, r2)
            if best is None or J2 < best[2]:
                best = (o2, r2, J2)
    chk["maximum_at"] = dict(r_f_m=chk["r_f_m"], J_kg_m=J_of(ocp, res))
    chk["continuations"] = tried
    if best is None:
        chk["message"] = "; ".join(t["message"] for t in tried)
        return ocp, res, chk
    o2, r2, _ = best
    chk2 = r_f_second_order(o2, r2, phase, tol, name=name, method=method)
    chk2.pop("sides")
    chk.update({k: chk2[k] for k in ("kind", "r_f_m", "R_minus", "R_plus", "J_minus_kg_m", "J_plus_kg_m")
                if k in chk2})
    return o2, r2, chk
