"""Optimization of the spring-mass-damper's bang-on-bang-off force (Table 2), repair, ζ fit.

Minimizes J (Eq. 16) over the free switching times (and optionally x0) with SLSQP under the
variant's equality constraint(s) (:mod:`.model`).

Well-posedness (what the paper does not say)
--------------------------------------------
* The unforced motion satisfies Eq. (22) exactly: over one damped period the
  free flow maps ``(x, v) → e^{−2πa}(x, v)`` (Eq. 14).  So the minimum of the
  ``"energy_ratio"`` problem is **zero** (no force); the published point is not
  an optimum of its stated problem, and our optimizer says so.  (The same
  degeneracy as the vehicle's P5 zero-fuel glide.)
* In ``"x_periodic"`` the required impulse, and so J, scales with the
  amplitude x0: with x0 free, J → 0 as x0 → its lower bound.  The amplitude is
  the "energy level" and is held fixed by default (at the start value, the
  paper's x0); ``free=("x0", "tau_on", "tau_off")`` frees it within
  ``x0_bounds`` and the result reports the active bound.
* Eqs. (13)–(14) as printed are not the derivative of Eq. (6): the ζ term of
  the velocity has the wrong sign and the P.E. uses sin where Eq. (6) has cos.
  The property they illustrate (equal ratio at 0 and 2π for the free motion)
  holds either way; the tests use the correct expression.
* ``F_nd`` is held fixed (6.626e-3 in Table 2): to first order J depends on
  ``F_nd`` and Δτ only through the impulse ``F_nd·Δτ``, so freeing it has no
  interior optimum (it runs to the impulsive limit).
"""
from __future__ import annotations

import enum
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import OptimizeResult, brentq, lsq_linear, minimize

from ...engine.sinks import as_sink
from ...errors import InputError, check_range
from .model import (FREE_NAMES, TWO_PI, SMDParams, arcs, check_variant, check_zeta, constraint_values, cost,
                    damping_coefficients, defects, evaluate, propagate, trajectory)

__all__ = ["SMDStatus", "MESSAGES", "SMDResult", "X0_BOUNDS", "optimize", "repair", "fit_zeta"]

#: Default envelope of the amplitude when it is free (nondimensional).
X0_BOUNDS = (1e-4, 1e-2)


class SMDStatus(enum.IntEnum):
    """Status of :func:`optimize` (``SMDResult.status``): SLSQP's exit modes 0-9 and 10; :data:`MESSAGES`."""

    CONVERGED = 0
    FUNCTION_EVALUATION_FAILED = 1
    TOO_MANY_EQUALITY_CONSTRAINTS = 2
    LSQ_ITERATION_LIMIT = 3
    INCOMPATIBLE_INEQUALITIES = 4
    SINGULAR_E = 5
    SINGULAR_C = 6
    RANK_DEFICIENT_EQUALITIES = 7
    POSITIVE_DIRECTIONAL_DERIVATIVE = 8
    ITERATION_LIMIT = 9
    DEFECT_ABOVE_CTOL = 10

    @property
    def message(self) -> str:
        return MESSAGES[self]


#: SMDStatus -> what happened and what to try.
MESSAGES = {
    SMDStatus.CONVERGED: "converged: KKT conditions met to ftol and constraints satisfied",
    SMDStatus.FUNCTION_EVALUATION_FAILED: "function evaluation failed (NaN/inf): the start is outside the "
                                          "model's range; check x0 (|v| must stay below 2 on the on-arc)",
    SMDStatus.TOO_MANY_EQUALITY_CONSTRAINTS: "more equality constraints than free variables: free more of x0, "
                                             "tau_on, tau_off",
    SMDStatus.LSQ_ITERATION_LIMIT: "LSQ subproblem iteration limit: the problem is badly scaled or nearly "
                                   "infeasible at this zeta",
    SMDStatus.INCOMPATIBLE_INEQUALITIES: "inequality constraints incompatible: try a start closer to "
                                         "feasibility (see repair())",
    SMDStatus.SINGULAR_E: "singular matrix E in the LSQ subproblem: the constraint is degenerate here; try "
                          "another start",
    SMDStatus.SINGULAR_C: "singular matrix C in the LSQ subproblem: the constraint may be infeasible with F "
                          "fixed at this zeta (heavy damping: one pulse cannot restore x(0)); lower zeta or "
                          "raise F",
    SMDStatus.RANK_DEFICIENT_EQUALITIES: "rank-deficient equality constraints: the constraint is degenerate "
                                         "here; try another start",
    SMDStatus.POSITIVE_DIRECTIONAL_DERIVATIVE: "positive directional derivative in line search: try a "
                                               "feasible start (repair()) or a larger ftol",
    SMDStatus.ITERATION_LIMIT: "iteration limit reached: raise maxiter",
    SMDStatus.DEFECT_ABOVE_CTOL: "SLSQP stopped, but the constraint defect exceeds ctol: start from repair() "
                                 "or tighten ftol",
}


def _message_of(status: int, fallback: str) -> str:
    """The message of a status code (``fallback``, SLSQP's own text, for an unknown code)."""
    return MESSAGES[SMDStatus(status)] if status in SMDStatus._value2member_map_ else fallback


class SMDResult(OptimizeResult):
    """Result of :func:`optimize` (an :class:`scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    params : SMDParams
        The final parameter set.
    cost : float
        J of Eq. (16) at ``params``.
    defect : float
        :func:`variant_defect` at ``params``.
    defects : dict
        :func:`defects` at ``params``.
    success : bool
        SLSQP converged *and* ``defect <= ctol``.
    status : int
        :class:`SMDStatus`: SLSQP exit mode (0 converged, 9 iteration limit, ...), or 10
        when SLSQP reported success but the constraint defect exceeds ``ctol``.
    message : str
    nit, nfev : int
    kkt_residual : float
        ∞-norm of the Lagrangian gradient over the free variables off their
        bounds, in scaled units (J/(F/4π) ≈ Δτ in rad; x0/x0_start).
    active_bounds : list of str
        E.g. ``["x0 at lower bound 0.0001", "tau_off - tau_on >= 0 (no force)"]``.
    notes : list of str
        Plain-language remarks (degenerate optimum, bound-limited result).
    x : ndarray, shape (len(free),)
        The free variables at the solution, in the order of ``free``.
    free : tuple of str
    variant : str
    zeta : float
    """


def _make_problem(variant, start, zeta, free, x0_bounds):
    """Scaled objective/constraint functions over the free variables."""
    a, k = damping_coefficients(zeta)
    base = np.array([start.x0, start.tau_on, start.tau_off])
    idx = [FREE_NAMES.index(n) for n in free]
    xs = abs(start.x0)                      # amplitude scale
    scale = np.array([xs, 1.0, 1.0])[idx]
    jscale = start.F / (2.0 * TWO_PI)       # J/jscale ≈ Δτ in rad

    def full(z):
        """Unscaled (x0, tau_on, tau_off) for z of shape (nfree, ...)."""
        z = np.asarray(z, float)
        u = np.broadcast_to(base.reshape(3, *([1] * (z.ndim - 1))), (3, *z.shape[1:])).copy()
        u[idx] = z * scale.reshape(-1, *([1] * (z.ndim - 1)))
        return u

    def fun(z):
        x0, ton, toff = full(z)
        return cost(x0, start.v0, start.F, ton, toff, zeta) / jscale

    def eq(z):
        x0, ton, toff = full(z)
        _, _, (xf, vf) = arcs(x0, start.v0, start.F, ton, toff, a, k)
        c = constraint_values(variant, x0, start.v0, xf, vf)
        return c / (xs * xs if variant == "energy_ratio" else xs)

    bounds_full = [tuple(b / xs for b in x0_bounds), (0.0, TWO_PI), (0.0, TWO_PI)]
    bounds = [bounds_full[i] for i in idx]
    return full, fun, eq, bounds, base[idx] / scale


def _central_jac(f, h=1e-6):
    """Central-difference Jacobian, all 2n columns in one batched call of ``f``.

    ``f`` maps z of shape (n,) to () or (m,), and z of shape (n, B) to (B,) or (m, B).
    """
    def jac(z):
        z = np.asarray(z, float)
        n = z.size
        steps = h * np.maximum(1.0, np.abs(z))
        F = np.asarray(f(np.concatenate([z[:, None] + np.diag(steps), z[:, None] - np.diag(steps)], axis=1)))
        return (F[..., :n] - F[..., n:]) / (2.0 * steps)
    return jac


def _check_options(variant, zeta, free, x0_bounds):
    """Validated (zeta, free) of :func:`optimize` (InputError on a bad option)."""
    check_variant(variant)
    zeta = check_zeta(zeta)
    free = tuple(free)
    for n in free:
        if n not in FREE_NAMES:
            raise InputError("free", f"unknown design variable {n!r}", ", ".join(FREE_NAMES))
    if not free:
        raise InputError("free", "no design variable is free", ", ".join(FREE_NAMES))
    lo, hi = x0_bounds
    check_range("x0_bounds", np.array([lo, hi]), 0.0, None, lo_open=True)
    if not lo < hi:
        raise InputError("x0_bounds", f"lower bound {lo:g} is not below upper bound {hi:g}", "0 < lo < hi")
    return zeta, free


def _constraints(eq, full, free):
    """SLSQP's constraints: the variant's equalities and, with a free switching time, tau_off >= tau_on."""
    cons = [{"type": "eq", "fun": eq, "jac": _central_jac(eq)}]
    if "tau_on" in free or "tau_off" in free:   # tau_off - tau_on >= 0
        def ineq(z):
            _, ton, toff = full(z)
            return np.stack([toff - ton])
        cons.append({"type": "ineq", "fun": ineq, "jac": _central_jac(ineq)})
    return cons


def _start_info(variant, zeta, free, start, ftol, ctol, maxiter, x0_bounds) -> dict:
    """The telemetry ``start`` payload of one optimization."""
    return {
        "solver": "smd.optimize",
        "problem": {"name": f"smd.{variant}", "variant": variant, "zeta": zeta,
                    "free": list(free), "F": start.F, "v0": start.v0,
                    "start": start.as_dict()},
        "options": {"method": "SLSQP", "ftol": ftol, "ctol": ctol, "maxiter": maxiter,
                    "x0_bounds": [float(x0_bounds[0]), float(x0_bounds[1])]},
        "model": None, "state_names": ["x_nd", "v_nd"], "x_name": "tau_rad",
    }


def _iterate_callback(sink, fun, eq, full, start, t0):
    """SLSQP's callback: one telemetry ``iterate`` per iteration (J unscaled, |c| scaled)."""
    it = [0]

    def callback(zk):
        zk = np.asarray(getattr(zk, "x", zk))
        viol = float(np.max(np.abs(eq(zk))))
        J = float(fun(zk)) * start.F / (2.0 * TWO_PI)
        sink.iterate({"iteration": it[0], "residual_norm": J, "objective": J,
                      "constraint_violation": viol, "residual_norms": {"constraint": viol},
                      "step_norm": None, "wall_time_s": time.perf_counter() - t0,
                      "p": full(zk).astype(float)})
        it[0] += 1
    return callback


def _run_slsqp(fun, z0, bounds, cons, callback, ftol, maxiter):
    """SLSQP from z0: (status, message, SLSQP's result or None, final z).

    A start with a non-finite cost (or a failing evaluation) gives status 1 and z0.
    """
    try:
        if not np.isfinite(fun(z0)):
            raise ValueError("the cost at the start is not finite")
        with np.errstate(all="ignore"):
            res = minimize(fun, z0, jac=_central_jac(fun), method="SLSQP", bounds=bounds,
                           constraints=cons, callback=callback,
                           options={"ftol": ftol, "maxiter": maxiter})
    except (ValueError, FloatingPointError) as exc:   # e.g. nonfinite objective at the start
        failed = SMDStatus.FUNCTION_EVALUATION_FAILED
        return int(failed), f"{MESSAGES[failed]} ({exc})", None, z0
    status = int(res.status)
    return status, _message_of(status, str(res.message)), res, res.x


def optimize(variant: str, start: SMDParams, zeta: float = 0.10, *,
             free=("tau_on", "tau_off"), x0_bounds=X0_BOUNDS, ftol: float = 1e-14,
             ctol: float = 1e-10, maxiter: int = 200, sinks=None) -> SMDResult:
    """Minimize J (Eq. 16) over the free design variables with SLSQP.

    Parameters
    ----------
    variant : {"x_periodic", "state_periodic", "energy_ratio"}
        Which equality constraint(s) (:mod:`.model`).
    start : SMDParams
        Start point; its ``v0`` and ``F`` (and any non-free variable) are held.
    zeta : float
        Damping ratio, ``0 <= ζ < 1`` (default 0.10, docs/model.md,
        "Spring-mass-damper damping ratio").
    free : sequence of str
        Subset of ``("x0", "tau_on", "tau_off")``.  Default: x0 held (the
        amplitude sets the energy level; freeing it drives J to 0 with x0).
    x0_bounds : (float, float)
        Envelope of x0 when free.
    ftol, maxiter : SLSQP options.
    ctol : float
        Largest accepted :func:`.model.variant_defect` for ``success``.
    sinks : None, sink or list of sinks
        Telemetry (:mod:`shooting.engine.sinks`): ``start``, one ``iterate`` per SLSQP
        iteration (``objective`` = J, ``constraint_violation``), ``finish``.

    Returns
    -------
    SMDResult
        Never raises for a failed solve; see ``status``/``message``.
    """
    zeta, free = _check_options(variant, zeta, free, x0_bounds)
    sink = as_sink(sinks)
    full, fun, eq, bounds, z0 = _make_problem(variant, start, zeta, free, x0_bounds)
    z0 = np.clip(z0, [b[0] for b in bounds], [b[1] for b in bounds])
    cons = _constraints(eq, full, free)
    t0 = time.perf_counter()
    sink.start(_start_info(variant, zeta, free, start, ftol, ctol, maxiter, x0_bounds))
    callback = _iterate_callback(sink, fun, eq, full, start, t0)
    status, message, res, z = _run_slsqp(fun, z0, bounds, cons, callback, ftol, maxiter)
    x0, ton, toff = (float(v) for v in full(z))
    toff = max(toff, ton)
    p = replace(start, x0=x0, tau_on=ton, tau_off=min(toff, TWO_PI))
    ev = evaluate(p, zeta, variant)
    if status == SMDStatus.CONVERGED and not ev["defect"] <= ctol:
        status, message = int(SMDStatus.DEFECT_ABOVE_CTOL), MESSAGES[SMDStatus.DEFECT_ABOVE_CTOL]
    active, notes = _active_and_notes(variant, p, free, x0_bounds, ev)
    kkt = _kkt_residual(fun, cons, bounds, np.asarray(z, float)) if res is not None else np.nan
    result = SMDResult(
        params=p, cost=ev["cost"], defect=ev["defect"], defects={k: ev[k] for k in defects(p, zeta)},
        success=status == SMDStatus.CONVERGED, status=status, message=message,
        kkt_residual=kkt, nit=int(getattr(res, "nit", 0) or 0), nfev=int(getattr(res, "nfev", 0) or 0),
        active_bounds=active, notes=notes, free=free, variant=variant, zeta=zeta,
        x=np.array([getattr(p, n) for n in free]))
    tr = trajectory(p, zeta)
    sink.finish({"status": status, "success": result.success, "message": message,
                 "niter": result.nit, "objective": ev["cost"], "constraint_violation": ev["defect"],
                 "p": np.array([p.x0, p.tau_on, p.tau_off]),
                 "trajectory": {"x": tr["tau"], "y": np.vstack([tr["x"], tr["v"]])},
                 "wall_time_s": time.perf_counter() - t0})
    return result


def _kkt_residual(fun, cons, bounds, z):
    """∞-norm of ∇J − Aᵀλ over the free variables not on a bound (scaled units).

    λ is fitted by least squares (equality multipliers free, multipliers of
    active inequalities ≥ 0), so the residual does not depend on how SLSQP
    split them where constraint gradients are parallel (e.g. a zero-width pulse).
    The objective is scaled so that J/scale ≈ Δτ in rad, x0 by its start value.
    """
    rows, lo_l = [], []
    for c in cons:
        A = np.atleast_2d(c["jac"](z))
        if c["type"] == "ineq":
            A = A[np.atleast_1d(c["fun"](z)) <= 1e-10]
        rows.append(A)
        lo_l += [-np.inf if c["type"] == "eq" else 0.0] * A.shape[0]
    A = np.vstack(rows)
    lo, hi = np.array(bounds).T
    free = ~((z <= lo + 1e-9 * np.maximum(1, abs(lo))) | (z >= hi - 1e-9 * np.maximum(1, abs(hi))))
    g = np.asarray(_central_jac(fun)(z))[free]
    if not free.any():
        return 0.0
    At = A.T[free]
    lam = lsq_linear(At, g, bounds=(lo_l, np.inf)).x if A.shape[0] else np.zeros(0)
    return float(np.max(np.abs(g - At @ lam)))


def _active_and_notes(variant, p, free, x0_bounds, ev):
    """Active bounds and plain-language notes on an optimum."""
    active, notes = [], []
    tol = 1e-9
    if "x0" in free:
        if p.x0 <= x0_bounds[0] * (1 + 1e-6):
            active.append(f"x0 at lower bound {x0_bounds[0]:g}")
            notes.append("x0 sits on its lower bound: the required impulse, and so J, scales with the "
                         "amplitude; hold x0 fixed (the energy level) for a meaningful optimum")
        elif p.x0 >= x0_bounds[1] * (1 - 1e-6):
            active.append(f"x0 at upper bound {x0_bounds[1]:g}")
    if p.tau_off - p.tau_on <= tol:
        active.append("tau_off - tau_on >= 0 (no force)")
        if variant == "energy_ratio" and abs(ev["energy_ratio_defect"]) <= 1e-10:
            notes.append("degenerate optimum: the unforced motion satisfies Eq. 22 exactly (free decay "
                         "over one damped period scales (x, x') by exp(-2*pi*zeta/sqrt(1-zeta^2)), "
                         "Eq. 14), so the minimum cost is zero; the paper's point is not an optimum "
                         "of its stated problem")
    if p.tau_on <= tol:
        active.append("tau_on at lower bound 0")
    if p.tau_off >= TWO_PI - tol:
        active.append("tau_off at upper bound 2*pi")
    return active, notes


def _roots_near(f, s_lo, s_hi, s_ref, n=241):
    """Root of scalar ``f`` in [s_lo, s_hi] nearest to ``s_ref`` (None if no sign change)."""
    s = np.linspace(s_lo, s_hi, n)
    fs = np.array([f(si) for si in s])
    brackets = [(s[i], s[i + 1]) for i in range(n - 1) if np.sign(fs[i]) != np.sign(fs[i + 1])]
    if not brackets:
        return None
    roots = [brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
             for lo, hi in brackets]
    return min(roots, key=lambda r: abs(r - s_ref))


def repair(variant: str, p: SMDParams, zeta: float = 0.10) -> dict:
    """Smallest one-parameter change of a published set that satisfies ``variant``.

    ``x_periodic``: ``tau_off`` is adjusted (pulse width, i.e. impulse), x0 and
    ``tau_on`` held.  ``energy_ratio``: the pulse is shifted in τ with its width
    held (the root of the signed Eq. 22 residual nearest to the published
    timing).  ``state_periodic`` has two conditions and is not repaired by one
    parameter; use :func:`optimize`.

    Returns
    -------
    dict: ``ok`` (bool), ``params`` (SMDParams or None), ``changed`` (str) and
    ``message``.
    """
    check_variant(variant)
    zeta = check_zeta(zeta)
    a, k = damping_coefficients(zeta)
    if variant == "x_periodic":
        def f(toff):
            (_, _, (xf, _)) = arcs(p.x0, p.v0, p.F, p.tau_on, toff, a, k)
            return float(xf - p.x0)
        r = _roots_near(f, p.tau_on, TWO_PI, p.tau_off)
        changed, make = "tau_off", (lambda r: replace(p, tau_off=r))
    elif variant == "energy_ratio":
        w = p.tau_off - p.tau_on

        def f(ton):
            (_, _, (xf, vf)) = arcs(p.x0, p.v0, p.F, ton, ton + w, a, k)
            return float((vf * p.x0 - p.v0 * xf) / p.x0)
        r = _roots_near(f, 0.0, TWO_PI - w, p.tau_on)
        changed, make = "tau_on and tau_off (shifted, width held)", (lambda r: replace(p, tau_on=r, tau_off=r + w))
    else:
        return {"ok": False, "params": None, "changed": "",
                "message": "state_periodic needs two parameters: use optimize()"}
    if r is None:
        return {"ok": False, "params": None, "changed": changed,
                "message": f"no {changed} in range satisfies {variant} with the other parameters held"}
    return {"ok": True, "params": make(r), "changed": changed, "message": "repaired"}


def fit_zeta(p: SMDParams, lo: float = 0.01, hi: float = 0.5) -> float | None:
    """ζ at which the set closes ``x(2π) = x(0)`` exactly (None if not in [lo, hi])."""
    def f(z):
        return float(propagate(p.x0, p.v0, p.F, p.tau_on, p.tau_off, z)[0] - p.x0)
    return _roots_near(f, lo, hi, 0.1, n=50)
