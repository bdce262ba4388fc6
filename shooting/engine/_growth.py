"""Growth of the transition matrix: the logarithmic norm of ``f_y``, the (log) growth predicted for
a segment whose first-pass integration was stopped by the growth limit, the piece counts of a cut
within ``max_nodes`` (in log space: no overflow), and the cut points that share a predicted growth
equally (docs/engine.md, "Growing segments")."""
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


def equal_growth(pieces, profile, blend=GROWTH_BLEND):
    """The interior cut points (pieces - 1,) in (0, 1) of a segment cut into ``pieces`` pieces:
    equal ones without a ``profile``, else of equal parts of ``profile = (tau, cumulative log
    growth)`` normalized to 1 plus ``blend tau`` (which also keeps the cuts distinct where
    the profile is flat)."""
    uniform = np.arange(1, pieces) / pieces
    if profile is None:
        return uniform
    tau, cum = profile
    if not (np.all(np.isfinite(cum)) and cum[-1] > 0):
        return uniform
    cum = cum / cum[-1] + (blend + 1e-6) * tau
    cuts = np.interp(uniform * cum[-1], cum, tau)
    return cuts if np.all(np.diff(np.concatenate([[0.0], cuts, [1.0]])) > 1e-9) else uniform


def growth_ratio(log_growth, max_growth):
    """``log g / log max_growth`` (K,) of segments with log growth ``log_growth`` (K,), at least
    ``1.0001``-fold (the segments cut are those beyond ``max_growth``); NaN where the log growth
    is not finite (unknown: the transition matrix overflowed without a prediction)."""
    ratio = np.asarray(log_growth, float) / np.log(max_growth)
    return np.where(np.isfinite(ratio), np.maximum(ratio, 1.0001), np.nan)


def fit_pieces(ratio, safety=1.5, room=np.inf, unknown_pieces=64):
    """Pieces per segment (K,) int for the growth ratios ``ratio`` (K,) (:func:`growth_ratio`)
    with at most ``room`` new nodes in all, or None when even the least cut does not fit.

    The wanted cut is ``ceil(safety ratio)`` pieces (each grows by about
    ``max_growth^(1/safety)``), ``unknown_pieces`` for an unknown ratio (NaN); the least cut
    ``ceil(ratio)`` pieces (each grows by ``max_growth`` at most), 2 for an unknown ratio.  When
    the wanted cut needs more than ``room`` new nodes, the margin ``s`` of ``ceil(s ratio)``
    is lowered from ``safety`` towards 1 (bisection) to the largest that fits.  No overflow for
    huge ratios: the counts are compared as floats before any conversion.

    Returns
    -------
    pieces : (K,) int ndarray or None
    least, wanted : float
        New nodes of the least cut, ``sum(ceil(ratio) - 1)``, and of the wanted one.
    """
    ratio = np.asarray(ratio, float)
    known = np.isfinite(ratio)
    r = np.where(known, ratio, 1.0)
    least_pieces = np.where(known, np.maximum(np.ceil(r), 2.0), 2.0)
    least = float(np.sum(least_pieces - 1.0))

    def at(s):  # the cut at margin s: ceil(s ratio), or the share s / safety of unknown_pieces
        return np.maximum(least_pieces, np.where(known, np.ceil(s * r), np.ceil(s / safety * unknown_pieces)))
    wanted = float(np.sum(at(safety) - 1.0))
    if least > room:
        return None, least, wanted
    if wanted <= room:
        return at(safety).astype(int), least, wanted
    lo, hi = 0.0, safety  # at(0) is the least cut, which fits
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sum(at(mid) - 1.0) <= room else (lo, mid)
    return at(lo).astype(int), least, wanted


def fitted_blend(pieces, ratio):
    """The uniform share of :func:`equal_growth` (K,) for cuts of ``pieces`` (K,) pieces of
    segments of growth ratio ``ratio`` (K,): ``GROWTH_BLEND``, lowered where the cut has less
    margin than ``1 + GROWTH_BLEND`` (a piece of a profile cut with share ``b`` grows by at most
    ``(1 + b) / pieces`` of the log growth, so ``b <= pieces / ratio - 1`` keeps every piece
    within ``max_growth``)."""
    with np.errstate(invalid="ignore"):
        room = np.asarray(pieces, float) / np.asarray(ratio, float) - 1.0
    return np.where(np.isfinite(room), np.clip(room, 0.0, GROWTH_BLEND), GROWTH_BLEND)


#: the start of the detail of a ``MAX_NODES`` outcome caused by growth (the fallback skips those)
GROWTH_NODES_DETAIL = "the growth of the transition matrix needs"


def growth_nodes_detail(m, least, wanted, max_nodes):
    """The detail of the ``MAX_NODES`` outcome when cutting the growing segments of a system of
    ``m`` nodes needs ``least`` (at least) or ``wanted`` (with the margin) new nodes."""
    def count(v):
        return f"{m + v:.0f}" if m + v < 1e9 else f"{m + v:.1e}"
    return (f"{GROWTH_NODES_DETAIL} at least {count(least)} nodes ({count(wanted)} with the margin) "
            f"so that no segment grows by more than max_growth, more than max_nodes={max_nodes}: "
            f"raise max_nodes")


def predicted_growth(model, seg_arc, Y, p, x, segs, tau_s, g_s, samples=GROWTH_SAMPLES):
    """Growth of segments stopped early: :func:`predicted_log_growth` as ``||Phi||_inf``.

    Returns ``(total (K,), profiles)``; ``total`` is ``inf`` (without a warning) where the
    predicted growth is beyond the floating-point range: the finite log growth is the last
    entry of the segment's profile.
    """
    log_total, profiles = predicted_log_growth(model, seg_arc, Y, p, x, segs, tau_s, g_s, samples)
    with np.errstate(over="ignore"):
        return np.exp(log_total), profiles


def rate_along_lines(model, seg_arc, Y, p, x, segs, samples=GROWTH_SAMPLES):
    """The rate bound ``max(mu(f_y), 0) |h|`` (:func:`log_norm`) at ``samples`` midpoints of the
    straight line between the node states of each segment of ``segs`` (K,): (K, samples), in
    growth of ``log ||Phi||`` per unit of the normalized time; one call of ``model.f_jac``
    (its :class:`~._model.UserFunctionError` propagates)."""
    K, Q = segs.size, samples
    t = (np.arange(Q) + 0.5) / Q
    y0, y1 = Y[:, segs], Y[:, segs + 1]
    h = x[segs + 1] - x[segs]
    xq = (x[segs][:, None] + t * h[:, None]).reshape(-1)
    yq = (y0[:, :, None] + t * (y1 - y0)[:, :, None]).reshape(Y.shape[0], K * Q)
    with np.errstate(all="ignore"):
        _, J, _ = model.f_jac(xq, yq, p, np.repeat(seg_arc[segs], Q))
        return np.maximum(log_norm(J), 0.0).reshape(K, Q) * np.abs(h)[:, None]


def predicted_log_growth(model, seg_arc, Y, p, x, segs, tau_s, g_s, samples=GROWTH_SAMPLES):
    """Log growth of segments stopped early, predicted from the logarithmic norm of ``f_y``.

    ``model``: the wrapped user model (``f_jac``); ``seg_arc`` (m - 1,) the arc of
    each segment.  Segment ``segs[j]`` reached ``||Phi||_inf = g_s[j]`` at its normalized ``tau_s[j]``.
    The rate bound ``mu(f_y)`` (:func:`log_norm`, clipped at 0) is sampled at ``samples``
    midpoints along the straight line between the node states and scaled so that its
    integral up to ``tau_s`` is the observed ``log g_s``: the segment's predicted log growth
    is that integral up to 1.  When the bound sees no growth where there was some, the
    observed rate is extrapolated uniformly.  Everything stays in log space: a growth like
    ``e^5000`` is the finite number 5000.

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
    log_total : (K,) ndarray
        Predicted ``log ||Phi||_inf`` over each whole segment (at least ``log g_s``).
    profiles : dict
        ``{segment: (tau (samples + 1,), cumulative log growth (samples + 1,))}``, the
        predicted growth profile (:meth:`Shooting.split_by_growth` cuts it into equal parts);
        its last entry is the segment's ``log_total``.
    """
    K, Q = segs.size, samples
    if not K:
        return np.zeros(0), {}
    grid = np.linspace(0.0, 1.0, Q + 1)
    log_g = np.log(np.maximum(g_s, 1.0))
    try:
        rate = rate_along_lines(model, seg_arc, Y, p, x, segs, Q)
    except UserFunctionError:
        rate = np.full((K, Q), np.nan)
    with np.errstate(all="ignore"):
        cum = np.concatenate([np.zeros((K, 1)), np.cumsum(rate, axis=1) / Q], axis=1)
        seen = np.array([np.interp(ts, grid, c) for ts, c in zip(tau_s, cum)])
        informative = np.isfinite(cum[:, -1]) & (seen > 0)
        cum = np.where(informative[:, None], cum * (log_g / np.where(informative, seen, 1.0))[:, None],
                       grid * (log_g / np.maximum(tau_s, 1e-12))[:, None])
    log_total = np.maximum(cum[:, -1], log_g)
    cum[:, -1] = log_total
    return log_total, {int(i): (grid, c) for i, c in zip(segs, cum)}


#: the most floats the samples of :func:`rate_profiles` may take (the columns of ``fun`` of a
#: finite-difference ``f_jac`` and the matrices ``f_y``): 32 MB
RATE_SAMPLE_FLOATS = 2 ** 22


def rate_samples(sh):
    """Points per segment for :func:`rate_profiles` of all segments of ``sh`` within
    :data:`RATE_SAMPLE_FLOATS` (at most ``GROWTH_SAMPLES``), or 0 when even 4 do not fit."""
    n = sh.n
    columns = 1 if getattr(sh.model, "fun_jac", None) is not None else 2 * n + 1
    per_point = (sh.m - 1) * (n * columns + n * n)
    q = min(GROWTH_SAMPLES, RATE_SAMPLE_FLOATS // max(per_point, 1))
    return int(q) if q >= 4 else 0


def rate_profiles(sh, Y, p, x, segs, samples=GROWTH_SAMPLES):
    """The growth of the linearized flow that the rate bound predicts along each segment of
    ``segs`` (K,) of ``sh`` at node states ``Y`` (n, m), ``p``, node positions ``x`` (m,): the bound
    of :func:`rate_along_lines` integrated over each segment.

    Returns ``growth`` (K,) (``exp`` of the integral, ``inf`` where it overflows) and ``profiles``
    ``{segment: (tau (samples + 1,), cumulative log growth (samples + 1,))}``, the profiles
    :meth:`Shooting.split_by_growth` cuts into equal parts.
    """
    K, Q = segs.size, samples
    grid = np.linspace(0.0, 1.0, Q + 1)
    rate = rate_along_lines(sh.model, sh.geom.seg_arc, Y, p, x, segs, Q)
    with np.errstate(all="ignore"):
        cum = np.concatenate([np.zeros((K, 1)), np.cumsum(rate, axis=1) / Q], axis=1)
        growth = np.exp(cum[:, -1])
    return growth, {int(i): (grid, c) for i, c in zip(segs, cum)}


def blow_up_cut(sh, z, seg, limit, max_nodes):
    """Cut the segments of the system ``sh`` at unknowns ``z`` whose flow a trial step made run
    away (segment ``seg``) or may: ``(new Shooting, new z, the segments cut)``.

    The rate bound of :func:`rate_profiles`, along the straight lines between the node states of
    ``z``, predicts the growth of each segment's linearization; every segment where it exceeds
    ``limit``, and ``seg`` itself, is cut into pieces of equal predicted growth
    (:meth:`Shooting.split_by_growth`, new node states interpolated linearly: the flow from ``z``
    across such a segment is what ran away).  When the samples of the bound would not fit in
    :data:`RATE_SAMPLE_FLOATS`, or ``fun_jac`` fails on the lines, ``seg`` alone is cut; without
    room for the cuts under ``max_nodes``, ``seg`` alone is halved.
    """
    Y, p = sh.unpack(z)
    x = sh.geom.x(p)
    growth, profiles = np.ones(sh.m - 1), {}
    samples = rate_samples(sh)
    if samples:
        try:
            growth, profiles = rate_profiles(sh, Y, p, x, np.arange(sh.m - 1), samples)
        except UserFunctionError:  # fun_jac failed on the lines: cut the segment that ran away only
            pass
    unknown = np.flatnonzero(np.isnan(growth))  # f_y not finite on the line: no bound there
    growth[unknown] = 1.0
    for i in unknown:
        profiles.pop(int(i), None)
    segs = sorted(set(np.flatnonzero(growth > limit).tolist()) | {int(seg)})
    new, z2 = sh.split_by_growth(z, segs, growth, limit, profiles=profiles, max_nodes=max_nodes)
    if new is None:
        segs = [int(seg)]
        mid = 0.5 * (Y[:, seg] + Y[:, seg + 1])
        new, z2 = sh.insert(z, np.array(segs), np.array([0.5]), mid[None, :])
    return new, z2, segs
