"""Natural-parameter continuation with step halving.

``continuation(solve, start, stop, guess)`` steps a problem parameter ``lam``
from ``start`` to ``stop``.  Each solve is seeded with the last converged
result (optionally extrapolated linearly from the last two: the secant
predictor); a failed solve halves the step and retries from the last
converged point; easy solves let the step grow.  The same helper continues a
smoothing parameter toward the exact problem, e.g. ``eps`` of a relaxed
bang-bang control ``u = tanh(-lam_V / eps)`` from 1 down to 1e-6 with
``scale="log"``, seeding each solve with the smoother one.

Hooks for problem-specific paths: ``accept(lam, result)`` rejects a converged step (it then
counts as a failure, e.g. one that needed too many iterations), ``step_rule(h, h_eff, result)``
replaces the step adaptation, ``callback(lam, result)`` returning True stops the path (e.g. at a
sign change of a monitored quantity), and ``skip_start=True`` takes ``guess`` as the converged
result at ``start`` (no first solve).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import OptimizeResult

from ..errors import InputError

__all__ = ["continuation", "ContinuationResult", "Seed"]

CONTINUATION_MESSAGES = {
    0: "Continuation reached the end value.",
    1: "The step fell below min_step at lam = {lam:.6g} (last converged). Try: a smaller min_step, a "
       "better-conditioned formulation (more nodes, a smoothing parameter), or a different path.",
    2: "max_solves reached at lam = {lam:.6g} (last converged). Try: a larger max_solves or max_step.",
    3: "The first solve (lam = {lam:.6g}) failed: {message} Try: a better initial guess or another start value.",
    4: "Stopped by the callback at lam = {lam:.6g} (last converged).",
}


class Seed(OptimizeResult):
    """What ``solve(lam, seed)`` receives: ``x``, ``y``, ``p`` (and ``sol``, ``result``).

    For the first solve it wraps the user's ``guess``; afterwards the last
    converged result, or with ``predictor="secant"`` its linear extrapolation
    (``y`` at the last result's nodes, ``p``) with ``result`` the last converged
    result itself.  ``first`` is True for the solve at ``start``.
    """


class ContinuationResult(OptimizeResult):
    """Result of :func:`continuation`.

    Attributes
    ----------
    lam_values : list of float
        The parameter values solved successfully, in order.
    results : list
        The corresponding solve results.
    last : object
        The last converged result (None if the first solve failed).
    lam : float
        The last converged parameter value (nan if none).
    status : int
        0 reached ``stop``, 1 step below ``min_step``, 2 ``max_solves``
        reached, 3 the first solve failed, 4 stopped by ``callback``.
    success : bool
    message : str
    nsolve, nfail : int
        Solves attempted and failed.
    """


def _seed(obj, result=None, first=False):
    if isinstance(obj, dict):
        s = Seed(obj)
    else:
        s = Seed(x=getattr(obj, "x", None), y=getattr(obj, "y", None), p=getattr(obj, "p", None),
                 sol=getattr(obj, "sol", None))
    s.result = obj if result is None else result
    s.first = first
    return s


def _default_step_rule(grow, easy_iterations):
    """Grow the step after an easy solve (``niter <= easy_iterations``), halve the step
    taken after a failure."""

    def rule(h, h_eff, res):
        if not res.success:
            return 0.5 * h_eff
        return h * grow if getattr(res, "niter", easy_iterations) <= easy_iterations else h

    return rule


def _extrapolate(prev, last, r):
    """Secant prediction at ``last``'s nodes: ``last + r (last - prev)``, r = step ratio."""
    x = np.asarray(last.x, float)
    try:
        y_prev = np.asarray(prev.sol(x), float)
    except Exception:  # noqa: BLE001 - a result without usable dense output: no prediction
        return _seed(last)
    if y_prev.shape != np.shape(last.y) or not np.all(np.isfinite(y_prev)):
        return _seed(last)
    seed = _seed(last)
    seed.y = last.y + r * (last.y - y_prev)
    if last.p is not None and prev.p is not None and np.shape(last.p) == np.shape(prev.p):
        seed.p = last.p + r * (last.p - prev.p)
    return seed


def continuation(solve, start, stop, guess, *, step=None, min_step=None, max_step=None, grow=2.0,
                 easy_iterations=6, max_solves=200, scale="linear", predictor="secant", callback=None,
                 accept=None, step_rule=None, skip_start=False):
    """Continue ``solve`` in a parameter from ``start`` to ``stop``.

    Parameters
    ----------
    solve : callable
        ``solve(lam, seed) -> result`` with ``result.success`` (and, for the
        secant predictor, ``x``, ``y``, ``p``, ``sol`` and ``niter``), e.g.
        ``lambda lam, s: solve_bvp(make_fun(lam), bc, s.x, s.y, s.p)``.
    start, stop : float
        Parameter range; ``start`` is solved first (seeded by ``guess``).
    guess : object
        Seed of the first solve: a result or any object/dict with ``x``, ``y``, ``p``.
    step : float, optional
        First step (in ``lam``, or in ``log10(lam)`` with ``scale="log"``);
        default a tenth of the range.
    min_step, max_step : float, optional
        Bounds of the step size (default range/1e4 and the whole range).
    grow : float
        Step growth factor after an easy solve (``niter <= easy_iterations``).
    max_solves : int
        Budget of solves (successful or not).
    scale : {"linear", "log"}
        Step in ``lam`` or in ``log10(lam)`` (for smoothing parameters).
    predictor : {"secant", "none"}
        Seed each solve with the linear extrapolation of the last two results.
    callback : callable, optional
        ``callback(lam, result)`` after every accepted solve; a return value of True stops
        the path there (status 4).
    accept : callable, optional
        ``accept(lam, result) -> bool`` for a converged result; a rejected one counts as a
        failed solve (the step shrinks).  Default: every converged result is accepted.
    step_rule : callable, optional
        ``step_rule(h, h_eff, result) -> h_new``: the next step after an attempt (``h`` the
        current step, ``h_eff`` the step just tried, at most the remaining distance;
        ``result.success`` is False for a failed or rejected solve), then clipped to
        ``max_step``.  Default: ``grow`` times ``h`` after an easy solve, ``h`` after another
        converged one, ``h_eff / 2`` after a failure.
    skip_start : bool
        ``guess`` is already the converged result at ``start``: it is taken as the first
        point without a solve (``callback`` is not called for it).

    Returns
    -------
    ContinuationResult
    """
    if scale not in ("linear", "log"):
        raise InputError("scale", f"got {scale!r}", "'linear' or 'log'")
    if predictor not in ("secant", "none"):
        raise InputError("predictor", f"got {predictor!r}", "'secant' or 'none'")
    if scale == "log" and (start <= 0 or stop <= 0):
        raise InputError("start/stop", "must be positive with scale='log'", "(0, inf)")
    fwd, inv = (np.log10, lambda s: 10.0 ** s) if scale == "log" else (float, float)
    s0, s1 = float(fwd(start)), float(fwd(stop))
    span = abs(s1 - s0)
    direction = 1.0 if s1 >= s0 else -1.0
    h = float(step) if step is not None else span / 10.0
    hmin = float(min_step) if min_step is not None else span / 1e4
    hmax = float(max_step) if max_step is not None else max(span, h)
    if not (h > 0 and hmin > 0 and hmax >= hmin):
        raise InputError("step/min_step/max_step", f"got {h}, {hmin}, {hmax}",
                         "0 < min_step <= step, max_step >= min_step")

    rule = step_rule if step_rule is not None else _default_step_rule(grow, easy_iterations)
    out = ContinuationResult(lam_values=[], results=[], last=None, lam=float("nan"), nsolve=0, nfail=0)
    if skip_start:
        res = guess
    else:
        res = solve(inv(s0), _seed(guess, first=True))
        out.nsolve += 1
        if not res.success:
            out.update(status=3, success=False, nfail=1,
                       message=CONTINUATION_MESSAGES[3].format(lam=inv(s0), message=getattr(res, "message", "")),
                       last_failure=res)
            return out
    out.lam_values.append(inv(s0))
    out.results.append(res)
    s, last, prev, h_prev = s0, res, None, None
    status = 4 if (not skip_start and callback is not None and callback(inv(s0), res)) else 0
    while status == 0 and direction * (s1 - s) > 1e-12 * max(1.0, span):
        if out.nsolve >= max_solves:
            status = 2
            break
        h_eff = min(h, abs(s1 - s))
        s_new = s + direction * h_eff
        if abs(s1 - s_new) < 1e-12 * max(1.0, span):
            s_new = s1
        if predictor == "secant" and prev is not None:
            seed = _extrapolate(prev, last, h_eff / h_prev)
        else:
            seed = _seed(last)
        res = solve(inv(s_new), seed)
        out.nsolve += 1
        ok = bool(res.success) and (accept is None or bool(accept(inv(s_new), res)))
        h = min(hmax, rule(h, h_eff, res if ok or not res.success else _Rejected(res)))
        if ok:
            prev, last, h_prev, s = last, res, h_eff, s_new
            out.lam_values.append(inv(s))
            out.results.append(res)
            if callback is not None and callback(inv(s), res):
                status = 4
            continue
        out.nfail += 1
        out.last_failure = res
        if h < hmin:
            status = 1
            break
    out.update(status=status, success=status in (0, 4), last=last, lam=inv(s),
               message=CONTINUATION_MESSAGES[status].format(lam=inv(s)))
    return out


class _Rejected:
    """A converged result that ``accept`` rejected, seen by the step rule as a failure."""

    success = False

    def __init__(self, res):
        self.result = res
        self.niter = getattr(res, "niter", None)
