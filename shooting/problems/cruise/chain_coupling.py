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
K = 2, zero drawdown, from the (burn, coast, burn, coast) period: 8 arcs to 6 near u = 0.77, to 4
near u = 0.96): the engine converges to a root with a negative length, which is
no trajectory.  Such a step is solved again at the same u with the arc merged away
(:func:`~.damped.drop_negative_arcs`), and the path goes on in the new structure (the steps are
:class:`MergingSteps`, shared with the relaxation of :func:`~.baselines.unconstrained_optimum`;
its *predictive* merge, an arc merged ahead when a step fails and the lengths of the last two points
put its zero crossing before the value tried, is off here by default,
:data:`COUPLE_PREDICTIVE_MERGE`, so that the measured paths stay as they were).  Arcs are only
dropped here; arcs that should appear are found by the switching-function restructuring of
:func:`~.damped.solve_chain_problem` after u = 1 (K = 4, zero drawdown: a coast inside period 2's
burn, where Delta turns positive between u = 0.90 and 0.95; one restructuring at u = 1 adds it).

**Predictor and step.**  Each step is seeded (:data:`COUPLE_PREDICTOR`) by the secant through the
last two converged points (the engine's ``predictor="secant"``: stacked node states at the last
point's nodes and the parameters, extrapolated linearly in u), or by the last point alone
(``"none"``).  After a merge the last two points have different arcs (the shapes of y and p
differ), and the engine's extrapolation falls back to the last point, the only one in the new
structure; the secant resumes one step later.  The step (:data:`COUPLE_STEP_RULE`) grows x1.5
after an easy step, shrinks /1.5 after a hard converged one and halves on a failure
(``"adaptive"``), or (``"halving"``, the engine's default) doubles after an easy step and only
halves on a failure.  The defaults stay "none" / "halving": side by side (``runs/bench_chains.py``,
docs/damped.md section 5) the secant seed starts Newton at a 2-5x smaller residual, but the paths take nearly
the same Newton iterations (K = 2: 120 against 122, K = 3: 185 against 199) to the same chain; the time of
the path is its failed 12-iteration steps and the slow Newton above u ~ 0.95 after the last merge,
which neither variant avoids.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ...engine import continuation
from .chain import ChainProblem
from .chain_solve import engine_solve_chain

__all__ = ["copies_guess", "couple_periods", "MergingSteps", "COUPLE_PREDICTIVE_MERGE", "COUPLE_STEP",
           "COUPLE_MAX_SOLVES", "COUPLE_PREDICTOR", "STEP_CORRECTOR",
           "COUPLE_STEP_RULE", "adaptive_step_rule"]

#: first step of the coupling continuation (in u)
COUPLE_STEP = 0.1
#: budget of engine solves of one coupling continuation (negative-arc re-solves included)
COUPLE_MAX_SOLVES = 80
#: Newton iterations per continuation step (a failed step halves the step)
_STEP_MAX_ITER = 12
#: seed of every step: "secant" (linear extrapolation in u of the last two converged points, the last
#: point alone right after a merge) or "none" (the last converged point)
COUPLE_PREDICTOR = "none"
#: merge an arc predicted to vanish when a step fails (:class:`MergingSteps`); off by default, so that
#: the paths of K = 2 .. 5 stay those measured (docs/damped.md section 5)
COUPLE_PREDICTIVE_MERGE = False
#: the solve of a continuation step of :class:`MergingSteps` from the last point (not the path's first
#: solve, nor the re-solves after a merge or a restructuring, whose guesses change the arcs) is a
#: continuation corrector without the engine's fallback (``solve_bvp(..., corrector=True,
#: fallback=False)``): a step that will not converge fails at once and is halved.  Measured on the main
#: job's K = 4 chain (its log): 27 of its 72 solves failed, every one after the fallback had run (481 s
#: of the 875 s in solves); a merge re-solve of K = 2 converges only through the fallback
#: (docs/damped.md).  False: the engine's full globalization in every solve, as before
STEP_CORRECTOR = True
#: step adaptation: "adaptive" (:func:`adaptive_step_rule`) or "halving" (the engine's default: x2
#: after <= 6 iterations, /2 on a failure)
COUPLE_STEP_RULE = "halving"
#: :func:`adaptive_step_rule`: grow after at most ``EASY`` iterations, shrink after more than ``HARD``
_EASY_ITER, _HARD_ITER = 5, 8


def adaptive_step_rule(h, h_eff, res):
    """Next step in u: /2 after a failure, x1.5 after <= 5 Newton iterations, /1.5 (of the step just
    taken) after more than 8, else unchanged (:func:`~shooting.engine.continuation` ``step_rule``)."""
    if not res.success:
        return 0.5 * h_eff
    n = getattr(res, "niter", _EASY_ITER)
    if n <= _EASY_ITER:
        return 1.5 * h
    if n > _HARD_ITER:
        return h_eff / 1.5
    return h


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
                   step: float = COUPLE_STEP, max_solves: int = COUPLE_MAX_SOLVES, predictor: str | None = None,
                   step_rule: str | None = None, u_stop: float = 1.0, predictive_merge: bool | None = None) -> dict:
    """Continue K copies of the one-period solution ``res1`` (of ``prob1``) from u = 0 to the
    coupled chain u = ``u_stop`` (1), merging arcs whose length turns negative.

    ``predictor`` / ``step_rule`` / ``predictive_merge``: None for :data:`COUPLE_PREDICTOR` /
    :data:`COUPLE_STEP_RULE` / :data:`COUPLE_PREDICTIVE_MERGE` (the steps: :class:`MergingSteps`).
    Returns a dict: ``success``, ``message``, ``prob`` (the chain problem at u = ``u_stop``, in the
    last structure), ``result`` (the engine result there, or None), ``solves`` (continuation steps),
    ``dropped`` (one ``(u, throttles before, throttles after)`` per merge of an accepted step),
    ``merge_kinds`` (``"negative"`` or ``"predicted"``, one per entry of ``dropped``),
    ``engine_solves``, ``failed_solves`` and ``iterations`` (every engine solve, merge re-solves included), ``steps``
    (one dict per engine solve: ``u``, ``niter``, ``success``, ``merged``, ``seed_defect`` and
    ``seed_defect_rms`` (the largest and the rms change of the node states and parameters from the
    seed to the converged point, None when the shapes differ or the solve failed), ``predicted``
    (the seed was extrapolated), ``residuals`` (the engine's residual norm at every evaluation, the
    seed's first)), ``predictor``,
    ``step_rule``, and ``lam_values`` / ``results`` (the accepted points and their engine results).
    """
    predictor = COUPLE_PREDICTOR if predictor is None else predictor
    rule_name = COUPLE_STEP_RULE if step_rule is None else step_rule
    if predictor not in ("secant", "none") or rule_name not in ("adaptive", "halving"):
        raise ValueError(f"predictor {predictor!r} ('secant' | 'none'), step_rule {rule_name!r} "
                         "('adaptive' | 'halving')")
    prob0, x, y, p = copies_guess(prob1, res1, K)
    steps_of = MergingSteps(prob0, "couple", name, sinks=sinks, log=log, max_iter=_STEP_MAX_ITER, key="u",
                            predictive=COUPLE_PREDICTIVE_MERGE if predictive_merge is None else predictive_merge)
    path = continuation(steps_of, 0.0, float(u_stop), dict(x=x, y=y, p=p), step=step, min_step=1e-3,
                        max_solves=max_solves, predictor=predictor,
                        step_rule=adaptive_step_rule if rule_name == "adaptive" else None)
    ok = bool(path.success)
    steps = steps_of.steps
    return dict(success=ok, message=path.message, prob=dataclasses.replace(steps_of.prob, couple=float(u_stop)),
                result=path.last if ok else None, solves=int(path.nsolve), dropped=[d[:3] for d in steps_of.dropped],
                merge_kinds=[d[3] for d in steps_of.dropped],
                engine_solves=len(steps), failed_solves=sum(not st["success"] for st in steps),
                iterations=sum(st["niter"] for st in steps), steps=steps, predictor=predictor, step_rule=rule_name,
                lam_values=[float(v) for v in path.lam_values], results=list(path.results))


class MergingSteps:
    """The ``solve(value, seed)`` callback of a :func:`~shooting.engine.continuation` of a chain
    problem in one of its parameters (``field``: ``"couple"`` or ``"relax"``; or any parameter with
    ``at(prob, value)`` giving the problem at a value, e.g. the total range), aware of arcs that
    vanish on the way.  Shared by the coupling homotopy and the relaxation to the unconstrained
    problem (:func:`~.baselines.unconstrained_optimum`).

    Every step is one engine solve of the problem in the structure of the last accepted point.
    *Negative merge*: a step converged to a root with a negative arc length (no trajectory) is
    solved again at the same value with that arc merged into its neighbours
    (:func:`~.damped.drop_negative_arcs`), at most twice.  *Predictive merge* (``predictive``): a
    step that failed, where the lengths of the last two accepted points (same structure),
    extrapolated linearly, put an arc's zero crossing at or before the value tried, is solved again
    from the last accepted point with that arc merged away; an arc shorter than ``vanish_m`` at the
    only accepted point of its structure counts as vanishing too.  The merges of an accepted step
    are kept in ``dropped`` (``(value, throttles before, throttles after, kind)``, kind
    ``"negative"`` or ``"predicted"``); ``steps`` holds one dict per engine solve (``key``: the
    value, ``niter``, ``success``, ``merged``, ``predicted``, ``seed_defect``, ``seed_defect_rms``,
    ``residuals``, and ``merge`` for a predictive re-solve); ``prob`` / ``last`` are the structure
    and result of the last accepted point.  ``restructure(q, r)``, if given, is asked after every
    converged step for another structure, ``(q', x, y, p)`` or None; a converged re-solve in it
    replaces the step (kind ``"restructured"``).
    """

    def __init__(self, prob: ChainProblem, field: str, name: str, sinks=None, log=None, max_iter: int = _STEP_MAX_ITER,
                 key: str | None = None, predictive: bool = False, vanish_m: float = 2e3, at=None, restructure=None):
        self.prob, self.field, self.name, self.sinks, self.log = prob, field, name, sinks, log
        self._at, self.restructure = at, restructure
        self.max_iter, self.key, self.predictive, self.vanish_m = max_iter, key or field, predictive, vanish_m
        self.last, self.last_value = None, None
        self.history = []  # (value, lengths m) of the accepted points of the current structure
        self.dropped, self.steps = [], []
        self.first = False  # the step being solved is the path's first solve (full globalization)

    def start(self, value: float, x, y, p) -> None:
        """Record the converged start point (nodes ``x`` (m,), stacked states ``y`` (n, m),
        parameters ``p`` (k,)) of a path begun with ``skip_start``."""
        self.last, self.last_value = _Point(x, y, p), float(value)
        self.history = [(float(value), self.prob.lengths_m(p))]

    def at(self, prob: ChainProblem, value: float) -> ChainProblem:
        """``prob`` at the parameter ``value`` (``at(prob, value)`` if given, else its ``field``)."""
        if self._at is not None:
            return self._at(prob, float(value))
        return dataclasses.replace(prob, **{self.field: float(value)})

    def solve(self, q, value, x, y, p, predicted=False, what="", step=False):
        """One engine solve of ``q`` at ``value``: ``(result, has a negative arc)``, recorded; ``step``:
        the continuation step from the last point (a corrector, :data:`STEP_CORRECTOR`)."""
        step = dict(corrector=True, fallback=False) if STEP_CORRECTOR and step and not self.first else {}
        r = engine_solve_chain(q, x, y, p, max_iter=self.max_iter, sinks=self.sinks,
                               name=f"{self.name} {self.key}={value:.4g}", **step)
        neg = r.success and np.min(q.lengths_m(r.p)) < 0.0
        self.steps.append({self.key: float(value), "niter": int(r.niter), "success": bool(r.success),
                           "merged": bool(neg), "predicted": bool(predicted), **_defect(x, y, p, r),
                           "residuals": [float(h.get("residual_norm", np.nan))
                                         for h in (getattr(r, "history", None) or [])]})
        if self.log:
            self.log(f"{self.name}: {self.key} {value:.4g}, arcs {q.throttles}{what}: "
                     f"{'converged' if r.success else 'failed'} in {r.niter} iterations"
                     f"{' (an arc of negative length: merged)' if neg else ''}")
        return r, neg

    def _settle(self, q, value, r, neg, merges):
        """Merge negative arcs of a converged root and re-solve (twice at most): ``(q, r)``."""
        from .damped import drop_negative_arcs

        for attempt in range(3):
            if not r.success or not neg:
                return q, r
            if attempt == 2:
                break
            before = q.throttles
            q, xx, yy, pp = drop_negative_arcs(q, r)
            merges.append((float(value), list(before), list(q.throttles), "negative"))
            r, neg = self.solve(q, value, xx, yy, pp, what=" (merged)")
        r.success = False  # still negative after two merges
        return q, r

    def vanishing_arc(self, value: float):
        """Index of the arc of the last accepted point predicted to vanish at or before ``value``
        (the earliest zero crossing of the lengths extrapolated from the last two accepted points),
        or None."""
        if not self.history:
            return None
        v2, L2 = self.history[-1]
        if len(self.history) < 2:
            j = int(np.argmin(L2))
            return j if L2[j] < self.vanish_m else None
        v1, L1 = self.history[-2]
        rate = (L2 - L1) / (v2 - v1)  # m per unit of the parameter
        shrinking = rate * (value - v2) < 0.0  # shorter in the direction of the path
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = np.where(shrinking, v2 - L2 / rate, np.inf)
        cross = np.where(shrinking & (L2 < self.vanish_m), v2, cross)
        ahead = (value - v2) * (cross - v2) >= 0.0  # the crossing lies on the way
        reach = np.abs(cross - v2) <= abs(value - v2)
        cand = np.flatnonzero(ahead & reach)
        return None if cand.size == 0 else int(cand[np.argmin(np.abs(cross[cand] - v2))])

    def __call__(self, value, seed):
        from .damped import drop_negative_arcs

        q = self.at(self.prob, value)
        self.first = bool(getattr(seed, "first", False))
        last = self.last
        predicted = last is not None and not (seed.y is last.y and seed.p is last.p)
        r, neg = self.solve(q, value, seed.x, seed.y, seed.p, predicted, step=True)
        merges = []  # the merges of this step, kept only if the step is accepted
        q, r = self._settle(q, value, r, neg, merges)
        if not r.success and self.predictive and self.last_value is not None:
            j = self.vanishing_arc(value)
            base = self.last
            if j is not None and base is not None:
                before = self.prob.throttles
                try:
                    q2, xx, yy, pp = drop_negative_arcs(self.at(self.prob, self.last_value), base, drop=[j])
                except ValueError:  # the arc was a whole period: nothing to merge into
                    q2 = None
                if q2 is not None:
                    q2 = self.at(q2, value)
                    merges = [(float(value), list(before), list(q2.throttles), "predicted")]  # the failed ones gone
                    r, neg = self.solve(q2, value, xx, yy, pp, what=f" (arc {j + 1} merged ahead)")
                    self.steps[-1]["merge"] = "predicted"
                    q, r = self._settle(q2, value, r, neg, merges)
        if r.success and self.restructure is not None:
            alt = self.restructure(q, r)  # a structure the converged point's switching function asks for
            if alt is not None:
                before = q.throttles
                q2, xx, yy, pp = alt
                r2, neg = self.solve(q2, value, xx, yy, pp, what=" (restructured)")
                self.steps[-1]["merge"] = "restructured"
                more = [(float(value), list(before), list(q2.throttles), "restructured")]
                q2, r2 = self._settle(q2, value, r2, neg, more)
                if r2.success:
                    merges += more
                    q, r = q2, r2
        if r.success:
            if q.throttles != self.prob.throttles or q.period_of_arc != self.prob.period_of_arc:
                self.history = []
            self.prob, self.last, self.last_value = q, r, float(value)  # the structure of the accepted point
            self.history = (self.history + [(float(value), q.lengths_m(r.p))])[-2:]
            self.dropped.extend(merges)
        return r


class _Point:
    """A converged point given as nodes, node states and parameters (the start of a path begun with
    ``skip_start``), with the linear interpolant as ``sol``."""

    success = True

    def __init__(self, x, y, p):
        self.x, self.y, self.p = np.asarray(x, float), np.asarray(y, float), np.asarray(p, float)

    def sol(self, xx):
        xx = np.asarray(xx, float)
        out = np.array([np.interp(np.ravel(xx), self.x, row) for row in self.y])
        return out if xx.ndim else out[:, 0]


def _defect(x, y, p, r) -> dict:
    """``seed_defect`` (largest |converged - seed| over the node states, the seed interpolated to the
    converged nodes, and the parameters) and ``seed_defect_rms`` (rms over both), None when the solve
    failed or the shapes differ."""
    none = dict(seed_defect=None, seed_defect_rms=None)
    if not r.success:
        return none
    x, y = np.asarray(x, float), np.asarray(y, float)
    if y.shape[0] != np.shape(r.y)[0] or np.shape(p) != np.shape(r.p):
        return none
    rx = np.asarray(r.x, float)
    ys = y if (x.shape == rx.shape and np.array_equal(x, rx)) else np.array([np.interp(rx, x, row) for row in y])
    d = np.concatenate([np.ravel(np.asarray(r.y, float) - ys), np.asarray(r.p, float) - p])
    return dict(seed_defect=float(np.max(np.abs(d))), seed_defect_rms=float(np.sqrt(np.mean(d ** 2))))
