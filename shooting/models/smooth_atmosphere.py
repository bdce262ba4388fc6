"""A C-infinity smooth fit of the U.S. Standard Atmosphere 1976 for the exact TPBVP.

The 1976 standard is piecewise linear in temperature against geopotential altitude H, so
dT/dH, d(rho)/dh and d(a)/dh jump at the layer boundaries (docs/model.md, "The standard
atmosphere has kinks"; 47 and 51 km geopotential lie inside the cruise band).  The costate
equations of the exact TPBVP contain these derivatives, so they need an atmosphere that is
at least C^2.

The fit keeps the physics of the standard and only rounds its corners:

* the lapse rate is smoothed by logistic steps of width ``w`` at each boundary H_i,
  so that the temperature is the piecewise-linear profile with each kink replaced by a
  softplus blend,

      T_s(H) = T_0 + L_0 H + sum_i (L_i - L_{i-1}) w softplus((H - H_i) / w);

* the pressure follows from hydrostatic equilibrium with T_s (the same equation the
  standard integrates layer by layer),

      ln p_s(H) = ln p_0 - (g_0 M_0 / R*) int_0^H dH' / T_s(H'),

  the integral tabulated at 1 km knots and completed between knots by a 10-point
  Gauss-Legendre rule on [H_k, H] (analytic in H, hence complex-step safe; continuous at the
  knots to rounding);
* rho = p / (R T), a = sqrt(1.4 R T) as in the standard;
* for speed, T_s, dT_s/dH and ln p_s are evaluated from degree-14 Chebyshev series on 500 m
  intervals, built once from the definition above (agreement ~1e-14 relative; analytic in H).

With the default ``w = 500 m`` the fit is within 0.4 % of the standard in T, p, rho and a over
the cruise band (:data:`CRUISE_BAND_M`; the test suite checks 0.5 %), and it is C-infinity.
Away from the boundaries it equals the standard to rounding.  Every function is vectorized
and complex-safe (complex altitude for complex-step derivatives).
"""
from __future__ import annotations

import numpy as np

from .atmosphere import (G0, GAMMA_AIR, H_BASE_GP_M, H_MAX_M, LAPSE_K_M, M_AIR, P0_PA, R0_GEOPOTENTIAL,
                         R_AIR, R_STAR, T0_K, T_BASE_K, _check_altitude, geopotential_altitude)

__all__ = ["WIDTH_M", "CRUISE_BAND_M", "temperature_gp", "atmosphere"]

WIDTH_M = 500.0  #: blend width w of each layer-boundary corner (geopotential metres)
CRUISE_BAND_M = (20_000.0, 80_000.0)  #: geometric band over which the 0.5 % accuracy is checked
_KNOT_M = 1000.0  #: spacing of the tabulated hydrostatic integral
_C_HYD = G0 * M_AIR / R_STAR  # K/m
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)
_DL = np.diff(LAPSE_K_M)  # lapse-rate changes at the interior boundaries
_HB = H_BASE_GP_M[1:-1]  # interior boundaries (11, 20, 32, 47, 51, 71 km)


def _softplus(u):
    """log(1 + exp(u)), overflow-free and analytic (branch chosen by the real part)."""
    pos = np.real(u) > 0
    up = np.where(pos, u, 0.0 * u)
    un = np.where(pos, 0.0 * u, u)
    return np.where(pos, up + np.log1p(np.exp(-up)), np.log1p(np.exp(un)))


def temperature_gp(H, width_m: float = WIDTH_M):
    """Smoothed temperature T_s (K) and dT_s/dH (K/m) at geopotential altitude H (m).

    Parameters
    ----------
    H : array_like, shape (...)
        Geopotential altitude (may be complex).

    Returns
    -------
    T_K, dT_dH_K_m : ndarray, shape (...)
    """
    H = np.asarray(H)
    u = (H[..., None] - _HB) / width_m
    T = T0_K + LAPSE_K_M[0] * H + (_DL * width_m * _softplus(u)).sum(-1)
    sig = 0.5 * (1.0 + np.tanh(0.5 * u))  # logistic, analytic
    dT = LAPSE_K_M[0] + (_DL * sig).sum(-1)
    return T, dT


def _inv_T_integral_fine(a, b, width_m):
    """int_a^b dH / T_s(H) by the 10-point Gauss-Legendre rule (a, b arrays, b may be complex)."""
    half = 0.5 * (b - a)
    nodes = a[..., None] + half[..., None] * (1.0 + _GL_X)
    return half * (_GL_W / temperature_gp(nodes, width_m)[0]).sum(-1)


def _fine_cumulative(edges, inv_T):
    """Cumulative int 1/T over ``edges`` (8 sub-intervals of the 10-point rule per interval)."""
    sub = np.linspace(edges[:-1], edges[1:], 9, axis=1)
    a, b = sub[:, :-1], sub[:, 1:]
    half = 0.5 * (b - a)
    nodes = a[..., None] + half[..., None] * (1.0 + _GL_X)
    parts = (half * (_GL_W / inv_T(nodes)).sum(-1)).sum(-1)
    return np.concatenate([[0.0], np.cumsum(parts)])


def _standard_T(H):
    idx = np.clip(np.searchsorted(H_BASE_GP_M, H, side="right") - 1, 0, len(LAPSE_K_M) - 1)
    return T_BASE_K[idx] + LAPSE_K_M[idx] * (H - H_BASE_GP_M[idx])


def _knot_table(width_m):
    """Knots, int_0^H_k dH/T_s at the knots, and the corner biases B_i.

    B_i = int (1/T_s - 1/T_1976) dH across corner i: the softplus blend shifts the
    hydrostatic integral by this constant above each corner; :func:`atmosphere` removes it
    with a logistic step, so that the fit's pressure equals the standard's away from corners.
    """
    knots = np.arange(0.0, H_MAX_M + 2 * _KNOT_M, _KNOT_M)
    G = _fine_cumulative(knots, lambda x: temperature_gp(x, width_m)[0])
    # the difference integrand has kinks only at the boundaries: integrate between them
    edges = np.unique(np.concatenate([H_BASE_GP_M, 0.5 * (_HB[1:] + _HB[:-1]), [0.5 * (0 + _HB[0])]]))
    edges = np.unique(np.concatenate([np.linspace(e0, e1, 41)
                                      for e0, e1 in zip(edges[:-1], edges[1:])]))
    D = (_fine_cumulative(edges, lambda x: temperature_gp(x, width_m)[0])
         - _fine_cumulative(edges, _standard_T))
    mids = np.concatenate([[0.0], 0.5 * (_HB[1:] + _HB[:-1]), [H_BASE_GP_M[-1]]])
    Dm = np.interp(mids, edges, D)
    return knots, G, np.diff(Dm)


_TABLES = {}


def _table(width_m):
    if width_m not in _TABLES:
        _TABLES[width_m] = _knot_table(width_m)
    return _TABLES[width_m]


def _reference_gp(H, width_m):
    """T_s, dT_s/dH and ln p_s at geopotential H by the quadrature (slow; builds the tables)."""
    knots, G, bias = _table(width_m)
    k = np.clip(np.floor(np.real(H) / _KNOT_M).astype(int), 0, len(knots) - 2)
    step = 0.5 * (1.0 + np.tanh(0.5 * (H[..., None] - _HB) / width_m))
    integral = G[k] + _inv_T_integral_fine(knots[k], H, width_m) - (bias * step).sum(-1)
    T, dT = temperature_gp(H, width_m)
    return T, dT, np.log(P0_PA) - _C_HYD * integral


_CHEB_DEG = 14  #: degree of the per-interval Chebyshev series
_CHEB_STEP_M = 500.0  #: interval length of the series (geopotential m)
_CHEB = {}


def _chebyshev_tables(width_m):
    """Chebyshev coefficients of T_s, dT_s/dH (its derivative series) and ln p_s on every 500 m
    interval, 0-87 km.

    Interpolation at the Chebyshev points of each interval; the series agree with the
    quadrature to ~1e-14 relative and with each other at the interval ends to rounding.
    """
    if width_m not in _CHEB:
        edges = np.arange(0.0, H_MAX_M + 2 * _CHEB_STEP_M, _CHEB_STEP_M)
        n = _CHEB_DEG + 1
        t = np.cos(np.pi * (np.arange(n) + 0.5) / n)  # Chebyshev points of the first kind
        mid = 0.5 * (edges[:-1] + edges[1:])
        H = mid[:, None] + 0.5 * _CHEB_STEP_M * t
        V = np.polynomial.chebyshev.chebvander(t, _CHEB_DEG)  # (n, n)
        Vinv = np.linalg.inv(V)
        T, _, lnp = _reference_gp(H, width_m)
        cT, cp = T @ Vinv.T, lnp @ Vinv.T  # (intervals, n)
        # dT/dH as the exact derivative of the T series (consistent with complex steps of T)
        cdT = np.polynomial.chebyshev.chebder(cT.T, scl=2.0 / _CHEB_STEP_M).T
        cdT = np.concatenate([cdT, np.zeros((cdT.shape[0], 1))], axis=1)
        _CHEB[width_m] = (edges, np.stack([cT, cdT, cp]))  # (3, intervals, n)
    return _CHEB[width_m]


def _clenshaw(c, t):
    """sum_k c[..., k] T_k(t) for coefficient rows ``c`` (..., n) and points ``t`` (...)."""
    b1 = np.zeros_like(t)
    b2 = np.zeros_like(t)
    t2 = 2.0 * t
    for k in range(c.shape[-1] - 1, 0, -1):
        b1, b2 = c[..., k] + t2 * b1 - b2, b1
    return c[..., 0] + t * b1 - b2


def atmosphere(h_m, geopotential: bool = True, check: bool = True, width_m: float = WIDTH_M):
    """Smooth-fit temperature, pressure, density, speed of sound and dT/dh at geometric h.

    Same signature and returns as :func:`shooting.models.atmosphere.atmosphere`.  Evaluated
    from per-500-m Chebyshev series of T_s, dT_s/dH and ln p_s (degree 14, built once from the
    quadrature definition in the module docstring; analytic in H, hence complex-step safe).

    Parameters
    ----------
    h_m : float or array_like, shape (...)
        Geometric altitude (m), 0-86 km, may be complex.
    geopotential : bool
        Convert geometric to geopotential altitude (default True).
    check : bool
        Raise :class:`shooting.errors.InputError` outside 0-86 km.
    width_m : float
        Corner blend width w (geopotential m).

    Returns
    -------
    T_K, p_Pa, rho_kg_m3, a_m_s, dT_dh_K_m : ndarray, shape (...)
        ``dT_dh_K_m`` is with respect to the geometric altitude; all are C-infinity in h.
    """
    h = np.asarray(h_m)
    if check:
        _check_altitude(h)
    H = geopotential_altitude(h, geopotential)
    edges, C = _chebyshev_tables(width_m)
    k = np.clip(np.floor(np.real(H) / _CHEB_STEP_M).astype(int), 0, edges.size - 2)
    t = (H - (edges[k] + 0.5 * _CHEB_STEP_M)) / (0.5 * _CHEB_STEP_M)
    T, dT_dH, lnp = _clenshaw(C[:, k], t)  # the three series in one pass
    p = np.exp(lnp)
    rho = p / (R_AIR * T)
    a = np.sqrt(GAMMA_AIR * R_AIR * T)
    dH_dh = (R0_GEOPOTENTIAL / (R0_GEOPOTENTIAL + h)) ** 2 if geopotential else 1.0 + 0.0 * h
    return T, p, rho, a, dT_dH * dH_dh
