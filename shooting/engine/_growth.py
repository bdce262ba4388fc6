"""Growth of the transition matrix: the logarithmic norm of ``f_y``, the growth predicted for a
segment whose first-pass integration was stopped by the growth limit, and the cut points that
share a predicted growth equally (docs/engine.md, "Growing segments")."""
from __future__ import annotations

import numpy as np

from ._model import UserFunctionError

#: points per segment at which the logarithmic norm of ``f_y`` is sampled to predict the growth
#: of a segment stopped by the growth limit (:func:`predicted_growth`)
GROWTH_SAMPLES = 64
#: weight of a uniform part in the cut profile of :func:`equal_growth` (below 0.5, so that a piece
#: still grows by less than ``max_growth``): keeps the pieces where the bound sees little growth from
#: getting long (shock layer: 3 % fewer calls of ``fun`` than without it)
GROWTH_BLEND = 0.25


def log_norm(J):
    """Logarithmic infinity-norm ``max_i (J_ii + sum_{j != i} |J_ij|)`` of each matrix, (M,).

    ``J`` (M, n, n).  ``d ||Phi||_inf / dx <= mu(f_y) ||Phi||_inf`` along the flow.
    """
    d = np.diagonal(J, axis1=1, axis2=2)
    return (np.abs(J).sum(axis=2) - np.abs(d) + d).max(axis=1)


def equal_growth(pieces, profile):
    """The interior cut points (pieces - 1,) in (0, 1) of a segment cut into ``pieces`` pieces:
    equal ones without a ``profile``, else of equal parts of ``profile = (tau, cumulative log
    growth)`` normalized to 1 plus ``GROWTH_BLEND tau`` (which also keeps the cuts distinct where
    the profile is flat)."""
    uniform = np.arange(1, pieces) / pieces
    if profile is None:
        return uniform
    tau, cum = profile
    if not (np.all(np.isfinite(cum)) and cum[-1] > 0):
        return uniform
    cum = cum / cum[-1] + (GROWTH_BLEND + 1e-6) * tau
    cuts = np.interp(uniform * cum[-1], cum, tau)
    return cuts if np.all(np.diff(np.concatenate([[0.0], cuts, [1.0]])) > 1e-9) else uniform


def predicted_growth(model, seg_arc, Y, p, x, segs, tau_s, g_s, samples=GROWTH_SAMPLES):
    """Growth of segments stopped early, predicted from the logarithmic norm of ``f_y``.

    ``model``: the wrapped user model (``f_jac``); ``seg_arc`` (m - 1,) the arc of
    each segment.  Segment ``segs[j]`` reached ``||Phi||_inf = g_s[j]`` at its normalized ``tau_s[j]``.
    The rate bound ``mu(f_y)`` (:func:`log_norm`, clipped at 0) is sampled at ``samples``
    midpoints along the straight line between the node states and scaled so that its
    integral up to ``tau_s`` is the observed ``log g_s``: the segment's predicted log growth
    is that integral up to 1.  When the bound sees no growth where there was some, the
    observed rate is extrapolated uniformly.

    Parameters
    ----------
    Y : (n, m) ndarray
        Node states.
    p : (k,) ndarray
    x : (m,) ndarray
        Node positions.
    segs : (K,) int ndarray
    tau_s, g_s : (K,) ndarray

    Returns
    -------
    total : (K,) ndarray
        Predicted ``||Phi||_inf`` over each whole segment (at least ``g_s``).
    profiles : dict
        ``{segment: (tau (samples + 1,), cumulative log growth (samples + 1,))}``, the
        predicted growth profile (:meth:`Shooting.split_by_growth` cuts it into equal parts).
    """
    K, Q = segs.size, samples
    if not K:
        return np.zeros(0), {}
    grid = np.linspace(0.0, 1.0, Q + 1)
    t = (np.arange(Q) + 0.5) / Q
    y0, y1 = Y[:, segs], Y[:, segs + 1]
    h = x[segs + 1] - x[segs]
    xq = (x[segs][:, None] + t * h[:, None]).reshape(-1)
    yq = (y0[:, :, None] + t * (y1 - y0)[:, :, None]).reshape(Y.shape[0], K * Q)
    log_g = np.log(np.maximum(g_s, 1.0))
    try:
        with np.errstate(all="ignore"):
            _, J, _ = model.f_jac(xq, yq, p, np.repeat(seg_arc[segs], Q))
            rate = np.maximum(log_norm(J), 0.0).reshape(K, Q) * np.abs(h)[:, None]
    except UserFunctionError:
        rate = np.full((K, Q), np.nan)
    cum = np.concatenate([np.zeros((K, 1)), np.cumsum(rate, axis=1) / Q], axis=1)
    seen = np.array([np.interp(ts, grid, c) for ts, c in zip(tau_s, cum)])
    informative = np.isfinite(cum[:, -1]) & (seen > 0)
    with np.errstate(all="ignore"):
        cum = np.where(informative[:, None], cum * (log_g / np.where(informative, seen, 1.0))[:, None],
                       grid * (log_g / np.maximum(tau_s, 1e-12))[:, None])
    total = np.exp(np.maximum(cum[:, -1], log_g))
    return total, {int(i): (grid, c) for i, c in zip(segs, cum)}
