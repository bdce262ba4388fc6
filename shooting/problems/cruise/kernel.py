"""A compiled (numba) kernel of the cruise necessary conditions: alpha*, the right-hand side and
its Jacobian as scalar loops over the points.

The numpy implementation of :class:`~.ocp.CruiseOCP` spends most of a call in numpy's per-call
overhead (hundreds of small array operations on arrays of a few dozen points), not in arithmetic.
This module evaluates the same formulas, in the same steps, point by point in compiled code:

* :func:`alpha_star`: the closed-form engine-off start (or ``alpha0``), the safeguarded Newton
  iterations on the real-arithmetic derivatives (each point iterates until its own step passes
  the stopping test), then H_a and H_aa by the complex step of dH~/dalpha and the same ``ok`` test
  (:meth:`CruiseOCP.alpha_star <shooting.problems.cruise.ocp.CruiseOCP.alpha_star>`);
* :func:`rhs`: [r_f f~, -H~_x by complex step at fixed alpha, L~, M], the rates taken from the
  real part of the complex-step evaluation (:meth:`CruiseOCP.rhs`, ``SHARED_TERMS``);
* :func:`rhs_and_jacobian`: every block of
  :func:`shooting.problems.cruise.jacobian.rhs_and_jacobian` (complex steps in the states, the
  central difference in alpha, H~_xx as central differences of the complex-step gradient, H~_alphax
  by complex step of dH~/dalpha, the live mask, the r_f and nu columns).

The flight model is written once as scalar functions of either real or complex states (numba
compiles one specialization per argument type): :func:`_air` (the smooth fit's Chebyshev series
with its interval clip and Clenshaw recurrence, or the 1976 layer formulas, the layer chosen from
the real part of H or fixed, continued beyond its bounds), :func:`_flight` (Eqs. 24-36: the scaled
cost rate, the scaled state rates and the Mach number), :func:`_coefficients` and
:func:`_dH_dalpha` (the alpha-dependent part of H~).  Every option of
:class:`~shooting.models.config.ModelConfig` that enters these is packed once per problem into a
constant vector and an integer flag vector (:func:`pack`).

Where the kernel's arithmetic differs from numpy's, it differs at rounding level only (the tests
hold F to 1e-13 of each row's scale, the Jacobian to 1e-8 of each column's, alpha* to 1e-12):

* each point stops its alpha* iterations at its own stopping test (numpy iterates every point
  until all have passed it);
* the elementary functions of a complex step x + i y are evaluated in their first-order form
  f(x) + i y f'(x) (below), the O(y^2) left out being far below rounding at y ~ 1e-30;
* in the complex-step directions of the states, what does not depend on the perturbed state (the
  air in the directions after the altitude's, the forces after the speed's) is evaluated once, as
  the real number numpy's complex arithmetic carries with a zero imaginary part.

A complex division by an exact zero (a state with V = 0, say) raises in compiled code; those calls
go to the numpy implementation, which answers with inf / NaN as before.

:data:`ENABLED` switches :class:`CruiseOCP` and :mod:`~.jacobian` to this kernel (True) or to their
numpy implementations (False: the former numbers, bit for bit); so do the former ways
``ocp.ALPHA_NEWTON = "complex"`` and ``ocp.SHARED_TERMS = False``, which only numpy has
(:func:`~.ocp.kernel_active`).  :func:`warm_up` compiles, or loads from numba's on-disk cache,
every signature the solves use (one per kernel: the entry points normalize their arguments).
"""
from __future__ import annotations

import time

import numpy as np

from ._kernel_code import (C_HS, C_VS, C_GS, C_MS, C_JS, C_MASS0, C_R0, C_G0, C_ISP, C_ACONST, C_S, C_AE,
                           C_CD0, C_PW, C_AMIN, C_AMAX, C_CS, C_FD, C_RREF, C_GM, C_RSTAR, C_RAIR, C_GR,
                           C_R0GP, C_CHEB_STEP, C_D2R, N_CONST, F_NX, F_MV, F_ATM, F_LAYER, F_GEOP, F_GCONST,
                           F_ACONST, F_PEXP, N_FLAG, ATM_SMOOTH, ATM_US1976, _alpha_kernel, _rhs_kernel,
                           _jacobian_kernel)

__all__ = ["ENABLED", "alpha_star", "rhs", "rhs_and_jacobian", "pack", "warm_up"]

#: evaluate alpha*, the right-hand side and its Jacobian here (True) or with numpy (False)
ENABLED = True


# --- packing and the Python entry points -------------------------------------------------------
_TABLES = {}
_PACKS = {}
_MAX_PACKS = 256


def _smooth_tables():
    """(edges (intervals + 1,), cheb (2, intervals, degree + 1)): the smooth fit's series of T_s and
    ln p_s (:func:`shooting.models.smooth_atmosphere._chebyshev_tables` at its ``WIDTH_M``)."""
    if "smooth" not in _TABLES:
        from ...models import smooth_atmosphere as sm
        edges, C = sm._chebyshev_tables(sm.WIDTH_M)
        _TABLES["smooth"] = (np.ascontiguousarray(edges, float), np.ascontiguousarray(C[[0, 2]], float))
    return _TABLES["smooth"]


def _layer_table():
    """(4, 8): base altitudes (geopotential m), lapse rates (K/m, the last padded with 0), base
    temperatures (K) and base pressures (Pa) of the 1976 standard."""
    if "us1976" not in _TABLES:
        from ...models import atmosphere as atm
        t = np.zeros((4, atm.H_BASE_GP_M.size))
        t[0], t[2], t[3] = atm.H_BASE_GP_M, atm.T_BASE_K, atm.P_BASE_PA
        t[1, :atm.LAPSE_K_M.size] = atm.LAPSE_K_M
        _TABLES["us1976"] = t
    return _TABLES["us1976"]


def _build(ocp):
    from ...models import atmosphere as atm
    from ...models import smooth_atmosphere as sm
    from . import ocp as ocp_module
    from .jacobian import FD_STEP

    cfg, sc, veh = ocp.cfg, ocp.scales, ocp.cfg.vehicle
    c = np.zeros(N_CONST)
    c[[C_HS, C_VS, C_GS, C_MS, C_JS]] = sc.h_m, sc.V_m_s, sc.gamma_rad, sc.mass_kg, sc.J_kg_m
    c[[C_MASS0, C_R0, C_G0, C_ISP, C_ACONST]] = ocp.mass0_kg, cfg.R0_m, cfg.g0_m_s2, cfg.isp_s, cfg.a_const_m_s
    c[[C_S, C_AE, C_CD0]] = veh.wing_area_m2, veh.engine_area_m2, veh.cd0
    c[C_PW] = 0.25 if cfg.thrust_prefactor == "exponent" else 1.0
    c[[C_AMIN, C_AMAX]] = ocp_module.ALPHA_MIN_DEG, ocp_module.ALPHA_MAX_DEG
    c[[C_CS, C_FD, C_RREF]] = ocp_module.CS_STEP, FD_STEP, ocp_module.R_REF_M
    c[C_GM] = atm.G0 * atm.M_AIR
    c[[C_RSTAR, C_RAIR, C_GR, C_R0GP]] = atm.R_STAR, atm.R_AIR, atm.GAMMA_AIR * atm.R_AIR, atm.R0_GEOPOTENTIAL
    c[C_CHEB_STEP] = sm._CHEB_STEP_M
    c[C_D2R] = np.pi / 180.0
    fl = np.zeros(N_FLAG, dtype=np.int64)
    fl[F_NX] = ocp.nx
    fl[F_MV] = int(bool(ocp.mass_varying))
    fl[F_ATM] = ATM_SMOOTH if cfg.atmosphere == "smooth" else ATM_US1976
    fl[F_LAYER] = -1 if cfg.us1976_layer is None else int(cfg.us1976_layer)
    fl[F_GEOP] = int(bool(cfg.geopotential))
    fl[F_GCONST] = int(cfg.gravity == "constant")
    fl[F_ACONST] = int(cfg.speed_of_sound == "constant")
    fl[F_PEXP] = int(cfg.thrust_prefactor == "exponent")
    if cfg.atmosphere == "smooth":
        edges, cheb = _smooth_tables()
    else:  # not read: the same argument types, no table built
        edges, cheb = np.zeros(2), np.zeros((2, 1, 1))
    return c, fl, edges, cheb, _layer_table()


def pack(ocp):
    """Constants, flags and tables of ``ocp`` for the kernels, built once per problem.

    Returns
    -------
    c : ndarray (26,)       scales, model constants, step sizes (``C_*`` indices)
    fl : ndarray (8,) int   nx, mass varying, atmosphere, layer (-1: by altitude), geopotential,
                            constant gravity, constant speed of sound, exponent prefactor
    edges, cheb : ndarray   the smooth fit's interval edges and (2, intervals, 15) series
    layers : ndarray (4, 8) the 1976 standard's layer table
    """
    try:
        got = _PACKS.get(ocp)
    except TypeError:  # an unhashable field (e.g. a throttle list): no cache
        return _build(ocp)
    if got is None:
        if len(_PACKS) >= _MAX_PACKS:
            _PACKS.clear()
        got = _PACKS[ocp] = _build(ocp)
    return got


def _points(Y, s):
    """``Y`` as a writable C-contiguous float (rows, m) array and ``s`` as a float (m,) array."""
    Y = np.asarray(Y, dtype=float)
    if not (Y.flags.c_contiguous and Y.flags.writeable):
        Y = np.array(Y, dtype=float, order="C")
    s = np.array(np.broadcast_to(np.asarray(s, dtype=float), Y.shape[1:]), dtype=float)
    return Y, s


def _rf_nu(ocp, p):
    rf = float(ocp.r_f(p))
    nu = 0.0 if ocp.i_nu is None else float(p[ocp.i_nu])
    return rf, nu


def alpha_star(ocp, Y, s, p, alpha0=None, maxiter: int = 40):
    """:meth:`CruiseOCP.alpha_star` in the kernel: (alpha_deg, H_aa, ok), each of ``Y.shape[1:]``.

    ``Y`` (n', ...) with n' >= 2 nx; ``s`` and ``alpha0`` broadcast to ``Y.shape[1:]``.
    """
    Y = np.asarray(Y, dtype=float)
    shape = Y.shape[1:]
    Y2, s2 = _points(Y.reshape(Y.shape[0], -1), np.broadcast_to(np.asarray(s, float), shape).reshape(-1))
    p = np.asarray(p, dtype=float)
    rf, _ = _rf_nu(ocp, p)
    if alpha0 is None:
        a0, have = s2, False
    else:
        a0, have = np.array(np.broadcast_to(np.asarray(alpha0, float), shape).reshape(-1), dtype=float), True
    try:
        al, Haa, ok = _alpha_kernel(Y2, s2, a0, have, rf, int(maxiter), *pack(ocp))
    except ZeroDivisionError:  # a complex division by an exact zero: numpy gives inf / nan
        return ocp._alpha_star_numpy(Y, s, p, alpha0=alpha0, maxiter=maxiter)
    return al.reshape(shape), Haa.reshape(shape), ok.reshape(shape)


def rhs(ocp, Y, s, p, alpha=None):
    """:meth:`CruiseOCP.rhs` in the kernel: dY/dtau (n, m) at states ``Y`` (n', m), n' >= 2 nx."""
    Y2, s2 = _points(Y, s)
    p = np.asarray(p, dtype=float)
    rf, nu = _rf_nu(ocp, p)
    if alpha is None:
        a, have = s2, False
    else:
        a, have = np.array(np.broadcast_to(np.asarray(alpha, float), s2.shape), dtype=float), True
    try:
        return _rhs_kernel(Y2, s2, a, have, rf, nu, *pack(ocp))
    except ZeroDivisionError:
        return ocp._rhs_numpy(Y, s, p, alpha=alpha)


def rhs_and_jacobian(ocp, Y, s, p):
    """:func:`.jacobian.rhs_and_jacobian` in the kernel: F (n, m), dfdy (n, n, m), dfdp (n, k, m)."""
    Y2, s2 = _points(Y, s)
    p = np.asarray(p, dtype=float)
    rf, nu = _rf_nu(ocp, p)
    i_nu = -1 if ocp.i_nu is None else int(ocp.i_nu)
    i_rf = -1 if ocp.i_rf is None else int(ocp.i_rf)
    try:
        return _jacobian_kernel(Y2, s2, rf, nu, i_nu, i_rf, int(ocp.k), *pack(ocp))
    except ZeroDivisionError:
        from .jacobian import _rhs_and_jacobian_numpy
        return _rhs_and_jacobian_numpy(ocp, Y, s, p)


def warm_up() -> dict:
    """Compile (or load from numba's on-disk cache) every kernel signature the solves use.

    Tiny inputs, each atmosphere and mass layout, with and without a given alpha.  Returns the
    seconds taken per kernel (a first call in a fresh process: the compile or the cache load).
    """
    from ...models.config import DEFAULT
    from .ocp import CruiseOCP

    y3 = np.array([[4.0], [4.7], [0.1], [-0.1], [-4.5], [-0.25], [0.0], [0.0]])
    y4 = np.array([[4.0], [4.7], [0.1], [8.99], [-0.1], [-4.5], [-0.28], [0.18], [0.0], [0.0]])
    times = {}
    for atm in ("smooth", "us1976"):
        for mv, y in ((False, y3), (True, y4)):
            o = CruiseOCP(cfg=DEFAULT.replace(atmosphere=atm), mass_varying=mv, mean_mach=15.0,
                          free_range=mv, throttle=(1.0, 0.0))
            p = np.array([0.5, 0.27, 1.17][:o.k])
            for name, call in (("alpha_star", lambda: alpha_star(o, y, [1.0], p)),
                               ("alpha_star alpha0", lambda: alpha_star(o, y, [1.0], p, alpha0=[3.0])),
                               ("rhs", lambda: rhs(o, y, [1.0], p)),
                               ("rhs alpha", lambda: rhs(o, y, [1.0], p, alpha=[3.0])),
                               ("rhs_and_jacobian", lambda: rhs_and_jacobian(o, y, [1.0], p))):
                t0 = time.perf_counter()
                call()
                times[name] = times.get(name, 0.0) + time.perf_counter() - t0
    return times
