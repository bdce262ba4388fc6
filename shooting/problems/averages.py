"""Range-means of quantities sampled along a trajectory: the one definition every result uses.

A "mean" in a result (Mach number, altitude, speed, mass) is the integral over range divided
by the range,

    f_bar = (1 / (r_end - r_start)) int_{r_start}^{r_end} f(r) dr,

never the mean of the samples: a trajectory is sampled per arc (a fixed number of samples on
each arc, whatever its length), so the sample mean weights a short arc as much as a long one.

The samples may repeat a point where one arc ends and the next starts (a switching point): the
integral is taken piece by piece between such breaks (or by the ``pieces`` labels), with
Simpson's rule on each piece (exact for cubics; trapezoid on a piece of two samples).
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import simpson

__all__ = ["range_integral", "range_mean"]


def _pieces(r, pieces):
    """Index arrays of the smooth pieces of the grid ``r`` (K,)."""
    if pieces is not None:
        labels = np.asarray(pieces)
        change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    else:
        change = np.flatnonzero(np.diff(r) == 0.0) + 1
    return np.split(np.arange(r.size), change)


def range_integral(r, f, pieces=None) -> float:
    """int f dr over the samples ``f`` (K,) at the nondecreasing ranges ``r`` (K,) (units of f times m).

    Parameters
    ----------
    r : array_like, shape (K,)
        Range (or any independent variable) of the samples, nondecreasing; a repeated value
        marks a break between pieces (a switching point).
    f : array_like, shape (K,)
        The sampled quantity.
    pieces : array_like, shape (K,), optional
        A piece label per sample (e.g. the arc index); pieces are integrated separately.
    """
    r = np.asarray(r, float)
    f = np.asarray(f, float)
    if r.shape != f.shape or r.ndim != 1:
        raise ValueError(f"r and f must be 1-D of the same length, got {r.shape} and {f.shape}")
    parts = _pieces(r, pieces)
    total = 0.0
    for idx in parts:
        if idx.size >= 3:
            total += float(simpson(f[idx], x=r[idx]))
        elif idx.size == 2:
            total += _trapezoid(f, r, idx[0], idx[1])
    for a, b in zip(parts[:-1], parts[1:]):  # a gap between pieces (no repeated point): trapezoid
        total += _trapezoid(f, r, a[-1], b[0])
    return total


def _trapezoid(f, r, i, j) -> float:
    """Trapezoid from sample ``i`` to sample ``j`` (zero where ``r[i] == r[j]``)."""
    return float(0.5 * (f[i] + f[j]) * (r[j] - r[i]))


def range_mean(r, f, pieces=None) -> float:
    """Range-mean ``(1/(r[-1] - r[0])) int f dr`` of the samples ``f`` (K,) at ranges ``r`` (K,).

    See :func:`range_integral` for ``pieces``.  Raises ``ValueError`` on a zero-length range.
    """
    r = np.asarray(r, float)
    span = float(r[-1] - r[0])
    if span <= 0.0:
        raise ValueError("range_mean needs r[-1] > r[0]")
    return range_integral(r, f, pieces) / span
