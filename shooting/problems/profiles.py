"""Altitude profiles h(r) of the parameterizations (Eqs. 23, 41, 42) and the throttle law.

Every profile gives h, dh/dr and d^2h/dr^2 exactly (closed form), vectorized: parameters
are arrays of shape (B,) (a batch of parameter sets, or scalars) and the range ``r`` has
shape (B, ...) or anything broadcasting against ``param[:, None, ...]`` after
:func:`_col`.  All lengths in metres.

* Eq. (23), the general Fourier form,
  h = h0 + sum_n a_n cos(n w r) + b_n sin(n w r),  w = 2 pi / r_f.
* Eq. (41), P1-P4: h = h_a cos(w r) + h_b cos(2 w r) + h_c.
* Eq. (42), P5:    h = exp(-eta r / r_f) [h_a cos(w r) + h_b cos(2 w r)] + h_c.
  With eta = 0 it is Eq. (41).

The throttle is bang-on-bang-off: s = 1 on [r_u, r_d], 0 elsewhere.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["fourier_profile", "harmonic_profile", "throttle", "layer_crossings"]


def fourier_profile(r, h0, a, b, r_f):
    """The Fourier altitude profile of Eq. (23) and its first two range derivatives.

    Parameters
    ----------
    r : array_like, shape (...)
        Range (m).
    h0 : float
        Mean altitude (m).
    a, b : array_like, shape (N,)
        Cosine and sine amplitudes a_n, b_n (m), n = 1 ... N.
    r_f : float
        Period (final range, m), w = 2 pi / r_f.

    Returns
    -------
    h, dh_dr, d2h_dr2 : ndarray, shape (...)
    """
    a = np.atleast_1d(np.asarray(a, float))
    b = np.atleast_1d(np.asarray(b, float))
    if a.shape != b.shape or a.ndim != 1:
        raise InputError("a, b", f"shapes {a.shape} and {b.shape} differ", "two 1-d arrays of equal length")
    r = np.asarray(r, float)
    n = np.arange(1, a.size + 1)
    w = 2.0 * np.pi / r_f * n
    ph = r[..., None] * w
    c, s = np.cos(ph), np.sin(ph)
    h = h0 + c @ a + s @ b
    dh = s @ (-a * w) + c @ (b * w)
    d2h = c @ (-a * w * w) + s @ (-b * w * w)
    return h, dh, d2h


def harmonic_profile(r, h_a, h_b, h_c, r_f, eta=0.0):
    """Eq. (41) (eta = 0) or the exponentially damped Eq. (42), with derivatives.

    With E = exp(-k r), k = eta / r_f and C = h_a cos(w r) + h_b cos(2 w r):
    h = E C + h_c,  h' = E (C' - k C),  h'' = E (C'' - 2 k C' + k^2 C).

    Parameters
    ----------
    r : array_like
        Range (m); broadcasts against the parameters.
    h_a, h_b, h_c, r_f, eta : float or array_like
        Profile parameters (m, except eta, dimensionless), broadcasting against ``r``.

    Returns
    -------
    h, dh_dr, d2h_dr2 : ndarray
    """
    w = 2.0 * np.pi / r_f
    k = eta / r_f
    c1, s1 = np.cos(w * r), np.sin(w * r)
    c2, s2 = np.cos(2 * w * r), np.sin(2 * w * r)
    C = h_a * c1 + h_b * c2
    C1 = -w * (h_a * s1 + 2.0 * h_b * s2)
    C2 = -w * w * (h_a * c1 + 4.0 * h_b * c2)
    E = np.exp(-k * r)
    return E * C + h_c, E * (C1 - k * C), E * (C2 - 2.0 * k * C1 + k * k * C)


def throttle(r, r_u, r_d):
    """Bang-on-bang-off throttle: 1.0 for r_u <= r <= r_d, else 0.0 (broadcasting)."""
    r = np.asarray(r, float)
    return ((r >= r_u) & (r <= r_d)).astype(float)


def layer_crossings(profile, r_f, levels_m, n_scan: int = 2048, max_crossings: int = 16):
    """Ranges where a batch of profiles crosses given altitudes (the atmosphere's kinks).

    The 1976 standard atmosphere's temperature has kinks at its layer boundaries, so the
    flight dynamics along a profile are only piecewise smooth; splitting the integration
    grid at the crossings keeps a high-order method at its order.  Roots are bracketed on a
    scan of ``n_scan`` points, started by linear interpolation and polished by six Newton
    steps (the bracket is r_f / n_scan wide, so Newton converges at once).

    Parameters
    ----------
    profile : callable
        ``profile(r) -> (h, dh, d2h)`` for ``r`` of shape (B, K).
    r_f : ndarray, shape (B,)
        Final ranges.
    levels_m : sequence of float
        Altitudes (geometric, m) of the kinks.
    max_crossings : int
        Width of the returned array.

    Returns
    -------
    roots : ndarray, shape (B, max_crossings)
        Crossing ranges in (0, r_f), sorted, padded with ``r_f``.
    overflow : ndarray of bool, shape (B,)
        True where more than ``max_crossings`` crossings were found (the extra ones dropped).
    """
    r_f = np.asarray(r_f, float)
    B = r_f.shape[0]
    r = r_f[:, None] * np.linspace(0.0, 1.0, n_scan)
    h = profile(r)[0]
    rows, starts, levs = [], [], []
    for lev in levels_m:
        d = h - lev
        b, k = np.nonzero((d[:, :-1] < 0) != (d[:, 1:] < 0))
        t = d[b, k] / (d[b, k] - d[b, k + 1])
        rows.append(b)
        starts.append(r[b, k] + t * (r[b, k + 1] - r[b, k]))
        levs.append(np.full(b.size, float(lev)))
    b, x0, lev = (np.concatenate(v) for v in (rows, starts, levs))
    out = np.tile(r_f[:, None], (1, max_crossings))
    if b.size == 0:
        return out, np.zeros(B, bool)
    order = np.lexsort((x0, b))
    b, x0, lev = b[order], x0[order], lev[order]
    count = np.bincount(b, minlength=B)
    col = np.arange(b.size) - np.repeat(np.cumsum(count) - count, count)
    kmax = int(count.max())
    x = np.tile(r_f[:, None], (1, kmax))
    target = np.tile(profile(r_f[:, None])[0], (1, kmax))
    x[b, col], target[b, col] = x0, lev
    for _ in range(6):  # a fixed count: every root's result is independent of the batch
        hh, dh, _ = profile(x)
        x = x - (hh - target) / np.where(dh == 0.0, 1.0, dh)
    n = min(kmax, max_crossings)
    out[:, :n] = np.sort(x, axis=1)[:, :n]
    return np.clip(out, 0.0, r_f[:, None]), count > max_crossings
