"""The choice of the segment integrator (``solve_bvp(integrator=...)``) and its ``"auto"`` mode."""
from __future__ import annotations

import numpy as np

from . import _rk

__all__ = ["INTEGRATORS", "IntegratorChoice", "auto_flow"]

#: the values of ``solve_bvp(integrator=...)``
INTEGRATORS = ("auto", "dop853", "radau")


class IntegratorChoice:
    """The integrator of one solve, shared by every :class:`Shooting` derived from the first.

    ``name`` is ``"dop853"``, ``"radau"`` or ``"auto"``.  ``"auto"`` decides per
    segment: a segment inside an interval already found stiff goes to Radau IIA
    (:mod:`._implicit`); every other segment is integrated by DOP853 with its
    stiffness estimate on (``_rk.integrate_lockstep(stiffness=True, stiff_abort=True)``),
    and one that takes ``_rk.STIFF_STEPS`` stability-limited steps (``|h lambda| >
    _rk.STIFF_H_LAMBDA``) is stopped, integrated again by Radau, and its interval is
    remembered (``stiff_ranges``) for the rest of the solve (node insertion, restarts
    and the fallback share this object).  A problem that DOP853 integrates without
    stability-limited steps never leaves the DOP853 code path.
    """

    def __init__(self, name="dop853"):
        self.name = name
        self.stiff_ranges = np.zeros((0, 2))  # (r, 2): intervals [x0, x1] found stiff

    @property
    def switched(self):
        """Some segment was integrated by the implicit method under ``"auto"``."""
        return self.stiff_ranges.shape[0] > 0

    def remember(self, x0, x1):
        """Intervals ``[x0, x1]`` (arrays) found stiff."""
        self.stiff_ranges = np.concatenate([self.stiff_ranges, np.stack([x0, x1], axis=1)])

    def known_stiff(self, x0, x1):
        """(M,) bool: each segment lies inside an interval found stiff."""
        r = self.stiff_ranges
        if not r.shape[0]:
            return np.zeros(np.size(x0), bool)
        slack = 1e-12 * (1.0 + np.abs(r))
        return np.any((x0[:, None] >= r[None, :, 0] - slack[None, :, 0]) &
                      (x1[:, None] <= r[None, :, 1] + slack[None, :, 1]), axis=1)


def _merged(M, n_cols, parts):
    """One :class:`~._rk.LockstepResult` of the segments from results of subsets.

    ``parts``: list of ``(segments, result)`` with ``segments`` (K,) int indices into the M
    segments, the explicit (DOP853) part first.
    """
    out = _rk.LockstepResult(np.zeros((M, n_cols)), first_step=np.ones(M), n_steps=np.zeros(M, int))
    methods = []
    for segs, r in parts:
        out.z[segs] = r.z
        out.first_step[segs] = r.first_step if r.first_step is not None else 1.0
        out.n_steps[segs] = r.n_steps if r.n_steps is not None else 0
        out.n_stages += r.n_stages
        out.kept += [(segs[k[0]],) + tuple(k[1:]) for k in r.kept]
        if r.method == "dop853":
            out.n_explicit_kept = len(out.kept)
        if out.failure == _rk.OK and r.failure != _rk.OK:
            out.failure, out.failed_segment = r.failure, int(segs[r.failed_segment])
        methods.append(r.method)
    out.method = methods[0] if len(set(methods)) == 1 else "mixed"
    return out


def _grown(choice, M, n_cols, ex, res, x0, x1):
    """The result of a pass in which some explicit segment was stopped by its growth
    (``_rk.GROWN``): the evaluation is only there to learn where to cut, so the segments found
    stiff are remembered (``choice``) but not integrated by Radau, and those known stiff are
    skipped; their rows (zeros) report no growth.  ``ex``: the explicit segments of ``res``."""
    if np.any(res.stiff):
        choice.remember(x0[ex[res.stiff]], x1[ex[res.stiff]])
        res.z[res.stiff] = 0.0
    out = _rk.LockstepResult(np.zeros((M, n_cols)), failure=_rk.GROWN, n_steps=np.zeros(M, int),
                             grown_tau=np.full(M, np.nan), grown_value=np.full(M, np.nan))
    out.z[ex], out.n_steps[ex], out.n_stages = res.z, res.n_steps, res.n_stages
    out.grown_tau[ex], out.grown_value[ex] = res.grown_tau, res.grown_value
    out.failed_segment = int(ex[res.failed_segment])
    return out


def auto_flow(self, Z0, x0, x1, h, p, arc, sens, warm, max_steps):
    """``integrator="auto"`` for :meth:`Shooting.flow <._shooting.Shooting.flow>` of ``self``:
    DOP853 where it is not stiff, Radau IIA elsewhere (:class:`IntegratorChoice`)."""
    M = Z0.shape[0]
    implicit = self.choice.known_stiff(x0, x1)
    ex = np.flatnonzero(~implicit)
    parts = []
    if ex.size:
        whole = ex.size == M
        sub = slice(None) if whole else ex
        res = self._explicit(Z0[sub], x0[sub], h[sub], p, arc[sub], sens, None if warm is None else warm[sub],
                             max_steps, stiffness=True, stiff_abort=True)
        if res.failure == _rk.GROWN:  # a partial first pass: see _grown
            return _grown(self.choice, M, Z0.shape[1], ex, res, x0, x1)
        if whole and not np.any(res.stiff):
            return res  # the DOP853 result itself
        if np.any(res.stiff):
            new = ex[res.stiff]
            self.choice.remember(x0[new], x1[new])
            implicit[new] = True
            keep = ~res.stiff
            res.kept = [(k[0][keep[k[0]]],) + tuple(v[keep[k[0]]] for v in k[1:5]) +
                        (k[5][:, keep[k[0]]], k[6][keep[k[0]]]) for k in res.kept]
            res.kept = [k for k in res.kept if k[0].size]
            remap = np.cumsum(keep) - 1  # index among the explicit segments that finished
            res.kept = [(remap[k[0]],) + tuple(k[1:]) for k in res.kept]
            ex_ok = ex[keep]
            res.z, res.n_steps, res.first_step = res.z[keep], res.n_steps[keep], res.first_step[keep]
            if res.failure != _rk.OK:
                res.failed_segment = int(remap[res.failed_segment]) if keep[res.failed_segment] else None
                if res.failed_segment is None:
                    res.failure = _rk.OK
            ex = ex_ok
        if ex.size:
            parts.append((ex, res))
    im = np.flatnonzero(implicit)
    wi = None
    if warm is not None:  # a warm step from DOP853 says nothing about Radau's
        wi = np.where(self.choice.known_stiff(x0[im], x1[im]), warm[im], np.nan)
        wi = None if np.any(np.isnan(wi)) else wi
    parts.append((im, self._radau(Z0[im], x0[im], h[im], p, arc[im], sens, wi, max_steps)))
    return _merged(M, Z0.shape[1], parts)

