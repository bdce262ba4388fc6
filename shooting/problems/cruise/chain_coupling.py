"""K-period chains from K copies of one period: continuation in the coupling of the periods.

The Eq. (42) seed continued over K periods does not converge for K > 1, and neither do K copies
of a converged period put straight into the chain: a period's end satisfies its own
transversality (lam_gamma = lam_m = 0, no multiplier), the chain's boundary the continuity of the
costates up to a jump mu_k grad psi_k, and the copies' costates differ there by 0.1-0.6.  So the
chain is reached by the coupling homotopy of :class:`~.chain.ChainProblem` (``couple`` u, module
docstring there): at u = 0 the K periods are independent copies of one period from x0 to the
chain's final energy, solved exactly by the copies; u is continued to 1
(:func:`~shooting.engine.continuation`), every step one engine solve.

**Arcs that vanish on the way.**  Along the path an arc's length can shrink through zero (at
K = 2, zero drawdown: the first burn of period 1 at u ~ 0.2, a coast of period 1 near u ~ 0.8, the
last burn of period 2 near u = 1): the engine converges to a root with a negative length, which is
no trajectory.  Such a step is solved again at the same u with the arc merged away
(:func:`~.damped.drop_negative_arcs`), and the path goes on in the new structure.  Arcs are only
dropped here; arcs that should appear are found by the switching-function restructuring of
:func:`~.damped.solve_chain_problem` after u = 1.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ...engine import continuation
from .chain import ChainProblem
from .chain_solve import engine_solve_chain

__all__ = ["copies_guess", "couple_periods", "COUPLE_STEP", "COUPLE_MAX_SOLVES"]

#: first step of the coupling continuation (in u)
COUPLE_STEP = 0.1
#: budget of engine solves of one coupling continuation (negative-arc re-solves included)
COUPLE_MAX_SOLVES = 80
#: Newton iterations per continuation step (a failed step halves the step)
_STEP_MAX_ITER = 12


def copies_guess(prob1: ChainProblem, res1, K: int):
    """The K-period problem (``couple`` = 0) and its exact solution: K copies of the one-period
    engine result ``res1`` of ``prob1`` (stacked states repeated, lengths repeated, mu = 0).

    Returns ``(prob, x (m,), y (n, m), p (k,))``.
    """
    if prob1.K != 1:
        raise ValueError("copies_guess takes a one-period problem")
    A1 = prob1.A
    per = tuple(k for k in range(K) for _ in range(A1))
    prob = dataclasses.replace(prob1, throttles=tuple(prob1.throttles) * K, period_of_arc=per,
                               ocp=dataclasses.replace(prob1.ocp, throttle=tuple(prob1.throttles) * K),
                               period_lengths_m=None if prob1.period_lengths_m is None else tuple(prob1.period_lengths_m) * K,
                               total_range_m=K * prob1.total_range_m, couple=0.0)
    y = np.concatenate([np.asarray(res1.y, float)] * K, axis=0)
    p = np.concatenate([np.tile(np.asarray(res1.p, float)[:A1], K), np.zeros(K - 1)])
    return prob, np.asarray(res1.x, float), y, p


def couple_periods(prob1: ChainProblem, res1, K: int, sinks=None, log=None, name: str = "chain coupling",
                   step: float = COUPLE_STEP, max_solves: int = COUPLE_MAX_SOLVES) -> dict:
    """Continue K copies of the one-period solution ``res1`` (of ``prob1``) from u = 0 to the
    coupled chain u = 1, merging arcs whose length turns negative.

    Returns a dict: ``success``, ``message``, ``prob`` (the chain problem at u = 1, in the last
    structure), ``result`` (the engine result at u = 1, or None), ``solves``, ``dropped`` (one
    ``(u, throttles before, throttles after)`` per merge).
    """
    from .damped import drop_negative_arcs

    prob0, x, y, p = copies_guess(prob1, res1, K)
    state = dict(prob=prob0)
    dropped = []

    def one(u, seed):
        q = dataclasses.replace(state["prob"], couple=float(u))
        xx, yy, pp = seed.x, seed.y, seed.p
        for _ in range(3):
            r = engine_solve_chain(q, xx, yy, pp, max_iter=_STEP_MAX_ITER, sinks=sinks, name=f"{name} u={u:.4g}")
            neg = r.success and np.min(q.lengths_m(r.p)) < 0.0
            if log:
                log(f"{name}: u {u:.4g}, arcs {q.throttles}: {'converged' if r.success else 'failed'} in {r.niter} "
                    f"iterations{' (an arc of negative length: merged)' if neg else ''}")
            if not r.success:
                return r
            if not neg:
                state["prob"] = q  # the structure of the accepted point
                return r
            before = q.throttles
            q, xx, yy, pp = drop_negative_arcs(q, r)
            dropped.append((float(u), list(before), list(q.throttles)))
        r.success = False  # still negative after three merges
        return r

    path = continuation(one, 0.0, 1.0, dict(x=x, y=y, p=p), step=step, min_step=1e-3, max_solves=max_solves,
                        predictor="none")
    ok = bool(path.success)
    return dict(success=ok, message=path.message, prob=dataclasses.replace(state["prob"], couple=1.0),
                result=path.last if ok else None, solves=int(path.nsolve), dropped=dropped)
