"""Progress tests of the Newton iteration (``_newton``): whether its observed rate can still reach
the tolerance within the budget (the early stop), and whether the trust-region steps have stalled.
Pure functions of the recorded correction and residual norms."""
from __future__ import annotations

import numpy as np


def _hopeless(d, tol, left, count, rate_min, slack):
    """Whether the scaled corrections ``d`` (oldest first) of successive full steps show a linear
    rate too slow to reach ``tol`` in ``left`` iterations: ``(iterations needed, rate)`` or None.

    Only a steady linear phase is judged: each of the last ``count`` ratios ``d[i+1] / d[i]`` in
    ``[rate_min, 1)`` (a correction that grows is no rate: far from the solution, where the
    residual may still fall).  The rate is the fastest of them (the optimistic one: a Newton
    iteration that turns quadratic only gets faster); no stop when the iterations it needs,
    ``log(tol / d[-1]) / log(rate)``, are at most ``slack * left``.
    """
    if len(d) <= count or left <= 0 or d[-1] <= tol:
        return None
    last = np.asarray(d[-count - 1:], float)
    if np.any(last[:-1] <= 0):
        return None
    rates = last[1:] / last[:-1]
    rate = float(np.min(rates))
    if rate < rate_min or np.max(rates) >= 1.0:
        return None
    need = float(np.log(tol / last[-1]) / np.log(rate))
    return (need, rate) if need > slack * left else None


def _crawl(norms, target, left, count, rate_min, slack):
    """Whether the residual norms ``norms`` of the trust-region steps (oldest first) fall too
    slowly to reach ``target`` in ``left`` iterations: ``(iterations needed, rate)`` or None.

    The rate is the mean factor per step over the last ``count`` steps; judged only when it is
    at least ``rate_min`` (a crawl; a faster fall is heading for the Newton phase), and a stop
    when ``log(target / norms[-1]) / log(rate)`` exceeds ``slack * left`` (a rate of 1 or more:
    no progress at all).
    """
    if len(norms) <= count or left <= 0 or norms[-1] <= target or norms[-1 - count] <= 0:
        return None
    rate = float((norms[-1] / norms[-1 - count]) ** (1.0 / count))
    if rate < rate_min:
        return None
    need = np.inf if rate >= 1.0 else float(np.log(target / norms[-1]) / np.log(rate))
    return (need, rate) if need > slack * left else None


def _stalled(norms, window, factor):
    """Whether the residual norms ``norms`` of the trust-region steps (oldest first) decreased by
    less than ``factor`` over the last ``window`` steps (a local minimum of ``|F|^2``, or a crawl)."""
    return bool(window) and len(norms) > window and norms[-1] > factor * norms[-1 - window]
