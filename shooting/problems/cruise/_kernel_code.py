"""The compiled code of :mod:`shooting.problems.cruise.kernel`: the flight model as scalar
functions of real or complex states, alpha*, the right-hand side and its Jacobian point by point
(numba, cached on disk).  The constants and flags it reads are packed by
:func:`shooting.problems.cruise.kernel.pack` into the vectors indexed by ``C_*`` and ``F_*`` below;
the module docstring of :mod:`~shooting.problems.cruise.kernel` says what is computed and where it
differs from numpy (at rounding level only).
"""
from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.extending import overload

_jit = numba.njit(cache=True, error_model="numpy", nogil=True)

# indices into the constant vector ``c`` (float64) ---------------------------------------------
C_HS, C_VS, C_GS, C_MS, C_JS = 0, 1, 2, 3, 4  # scales: h, V, gamma, mass, cost
C_MASS0, C_R0, C_G0, C_ISP, C_ACONST = 5, 6, 7, 8, 9
C_S, C_AE, C_CD0, C_PW = 10, 11, 12, 13  # wing and engine areas, C_D0, exponent p of Eq. (35)
C_AMIN, C_AMAX, C_CS, C_FD, C_RREF = 14, 15, 16, 17, 18
C_GM, C_RSTAR, C_RAIR, C_GR, C_R0GP, C_CHEB_STEP, C_D2R = 19, 20, 21, 22, 23, 24, 25
N_CONST = 26
# indices into the flag vector ``fl`` (int64) ---------------------------------------------------
F_NX, F_MV, F_ATM, F_LAYER, F_GEOP, F_GCONST, F_ACONST, F_PEXP = 0, 1, 2, 3, 4, 5, 6, 7
N_FLAG = 8
ATM_SMOOTH, ATM_US1976 = 0, 1

#: the Newton step bound of alpha* (deg) and its stopping test, as in CruiseOCP.alpha_star
_STEP_MAX_DEG = 3.0
_STOP_REL = 1e-14
_ALPHA_CS = 1e-20  #: the complex step in alpha of H_a, H_aa (CruiseOCP.alpha_star's ``e``)


# --- elementary functions of a real argument or of a complex step ----------------------------
# Every complex number in this module is a complex step x + i y (y ~ 1e-30 times a derivative in
# the scaled states, 1e-20 in alpha), where f(x + i y) = f(x) + i y f'(x) + O(y^2), the last term
# far below rounding (pow and sqrt need x > 0, which their arguments M, alpha + 5, T_b / T and T
# are).  These functions return that first-order form, what numpy's complex functions give for
# such arguments to rounding, at the cost of the real function (numba's complex pow, arctan and tan
# cost 3-4 times more); a real argument goes to numpy's real function.
def _exp(z):
    return np.exp(z)


def _pow(z, a):
    return z ** a


def _arctan(z):
    return np.arctan(z)


def _tan(z):
    return np.tan(z)


def _cos(z):
    return np.cos(z)


def _sin(z):
    return np.sin(z)


def _sqrt(z):
    return np.sqrt(z)


def _real_exp(z):
    return np.exp(z)


def _real_pow(z, a):
    return z ** a


def _real_arctan(z):
    return np.arctan(z)


def _real_tan(z):
    return np.tan(z)


def _real_cos(z):
    return np.cos(z)


def _real_sin(z):
    return np.sin(z)


def _real_sqrt(z):
    return np.sqrt(z)


def _complex_exp(z):
    e = np.exp(z.real)
    return complex(e, e * z.imag)


def _complex_pow(z, a):
    x = z.real
    r = x ** a
    return complex(r, a * r * (z.imag / x))


def _complex_arctan(z):
    x = z.real
    return complex(np.arctan(x), z.imag / (1.0 + x * x))


def _complex_tan(z):
    t = np.tan(z.real)
    return complex(t, z.imag * (1.0 + t * t))


def _complex_cos(z):
    return complex(np.cos(z.real), -(z.imag * np.sin(z.real)))


def _complex_sin(z):
    return complex(np.sin(z.real), z.imag * np.cos(z.real))


def _complex_sqrt(z):
    r = np.sqrt(z.real)
    return complex(r, 0.5 * z.imag / r)


def _register(stub, real_impl, complex_impl):
    """``stub`` in compiled code: ``complex_impl`` for a complex first argument, else ``real_impl``."""
    if stub is _pow:
        @overload(stub, jit_options=dict(error_model="numpy"))
        def _typed2(z, a):
            return complex_impl if isinstance(z, types.Complex) else real_impl
    else:
        @overload(stub, jit_options=dict(error_model="numpy"))
        def _typed1(z):
            return complex_impl if isinstance(z, types.Complex) else real_impl


for _stub, _r, _c in ((_exp, _real_exp, _complex_exp), (_pow, _real_pow, _complex_pow),
                      (_arctan, _real_arctan, _complex_arctan), (_tan, _real_tan, _complex_tan),
                      (_cos, _real_cos, _complex_cos), (_sin, _real_sin, _complex_sin),
                      (_sqrt, _real_sqrt, _complex_sqrt)):
    _register(_stub, _r, _c)


# --- scalar model (real or complex) ------------------------------------------------------------
@_jit
def _clip(x, lo, hi):
    """``x`` clipped to [lo, hi]; NaN stays NaN (as ``np.clip``)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@_jit
def _at_least_one(x):
    """max(1, x) with NaN propagated (as ``np.maximum``)."""
    if x > 1.0 or x != x:
        return x
    return 1.0


@_jit
def _air(h, c, fl, edges, cheb, layers):
    """Density (kg/m^3) and speed of sound (m/s) at geometric altitude ``h`` (m, real or complex).

    ``edges`` (intervals + 1,) and ``cheb`` (2, intervals, degree + 1): the smooth fit's interval
    edges and the Chebyshev coefficients of T_s and ln p_s; ``layers`` (4, 8): base altitudes,
    lapse rates, base temperatures and base pressures of the 1976 standard.
    """
    if fl[F_GEOP]:
        r0 = c[C_R0GP]
        H = r0 * h / (r0 + h)
    else:
        H = h * 1.0
    if fl[F_ATM] == ATM_SMOOTH:
        step = c[C_CHEB_STEP]
        last = edges.size - 2
        kf = np.floor(H.real / step)
        k = 0
        if kf > 0.0:
            k = last if kf > last else int(kf)
        t = (H - (edges[k] + 0.5 * step)) / (0.5 * step)
        # Clenshaw's recurrence for T_s and ln p_s together
        t2 = 2.0 * t
        b1T = 0.0 * t
        b2T = 0.0 * t
        b1p = 0.0 * t
        b2p = 0.0 * t
        for j in range(cheb.shape[2] - 1, 0, -1):
            b1T, b2T = cheb[0, k, j] + t2 * b1T - b2T, b1T
            b1p, b2p = cheb[1, k, j] + t2 * b1p - b2p, b1p
        T = cheb[0, k, 0] + t * b1T - b2T
        p = _exp(cheb[1, k, 0] + t * b1p - b2p)
    else:
        lay = fl[F_LAYER]
        if lay < 0:
            Hr = H.real
            if Hr != Hr:
                lay = layers.shape[1] - 2
            else:
                cnt = 0
                for j in range(layers.shape[1]):
                    if layers[0, j] <= Hr:
                        cnt += 1
                lay = min(max(cnt - 1, 0), layers.shape[1] - 2)
        Hb, L, Tb, pb = layers[0, lay], layers[1, lay], layers[2, lay], layers[3, lay]
        dH = H - Hb
        T = Tb + L * dH
        if L == 0.0:
            p = pb * _exp(-c[C_GM] * dH / (c[C_RSTAR] * Tb))
        else:
            p = pb * _pow((Tb / T), (c[C_GM] / (c[C_RSTAR] * L)))
    rho = p / (c[C_RAIR] * T)
    if fl[F_ACONST]:
        a = c[C_ACONST] + 0.0 * rho
    else:
        a = _sqrt(c[C_GR] * T)
    return rho, a


@_jit
def _mach_powers(M):
    """The Mach-number factors of Eq. (35): M^1.15, c = M^0.08 / 200 and w = 35 / M^0.6."""
    return _pow(M, 1.15), _pow(M, 0.08) / 200.0, 35.0 / _pow(M, 0.6)


@_jit
def _thrust_from(ap5, M115, cc, w, fl):
    """C_T,max of Eq. (35) at ap5 = alpha + 5 (deg) from the factors of :func:`_mach_powers`:
    15 ap5^0.25 / M^1.15 exp(-c (ap5 - w)^2) (prefactor "exponent"), or 15 ap5 0.25 / ... ("factor")."""
    if fl[F_PEXP]:
        pre = 15.0 * _pow(ap5, 0.25)
    else:
        pre = 15.0 * ap5 * 0.25
    e = ap5 - w
    return pre / M115 * _exp(-cc * (e * e))


@_jit
def _thrust_coefficient(M, alpha, fl):
    """C_T,max(M, alpha), Eq. (35), alpha in degrees (either argument real or complex)."""
    M115, cc, w = _mach_powers(M)
    return _thrust_from(alpha + 5.0, M115, cc, w, fl)


@_jit
def _cl0(M):
    return _arctan(10.0 * (M - 1.0)) / (20.0 * np.pi) - 0.035


@_jit
def _cl_alpha(M):
    return 0.057 * _exp(-0.654 * M) + 0.014


@_jit
def _induced(M):
    return 1.85 * (1.0 - _exp(-0.2356 * M))


@_jit
def _flight(h, V, gam, m, alpha, s, c, fl, edges, cheb, layers):
    """Scaled model terms at one flight point (states real or complex, ``alpha`` (deg) real).

    Returns
    -------
    L~, f_h, f_V, f_gamma, f_m, M
        The scaled cost rate fuel / J_s, the scaled rates dx/dr / D (per metre of range; f_m is
        computed also with constant mass) and the Mach number (Eqs. 24-36, 39).
    """
    rho, a = _air(h, c, fl, edges, cheb, layers)
    return _flight_in_air(rho, a, h, V, gam, m, alpha, s, c, fl)


@_jit
def _flight_in_air(rho, a, h, V, gam, m, alpha, s, c, fl):
    """:func:`_flight` with the density ``rho`` and speed of sound ``a`` at ``h`` given."""
    M, Lf, Df, T = _forces(rho, a, V, alpha, s, c, fl)
    return _rates(h, V, gam, m, M, Lf, Df, T, alpha, c, fl)


@_jit
def _forces(rho, a, V, alpha, s, c, fl):
    """Mach number, lift, drag and thrust (N), Eqs. (28)-(36)."""
    M = V / a
    q = 0.5 * rho * V * V
    CL = _cl0(M) + _cl_alpha(M) * alpha
    CD = c[C_CD0] + _induced(M) * CL * CL
    S = c[C_S]
    Lf = q * CL * S
    Df = q * CD * S
    T = s * q * _thrust_coefficient(M, alpha, fl) * c[C_AE]
    return M, Lf, Df, T


@_jit
def _rates(h, V, gam, m, M, Lf, Df, T, alpha, c, fl):
    """The scaled terms of :func:`_flight` from the forces of :func:`_forces`, Eqs. (24)-(27), (39)."""
    R0 = c[C_R0]
    if fl[F_GCONST]:
        g = c[C_G0] + 0.0 * h
    else:
        r = R0 / (R0 + h)
        g = c[C_G0] * r * r
    al = alpha * c[C_D2R]
    k = 1.0 + h / R0
    cg = _cos(gam)
    dh = _tan(gam) * k
    dV = (T * _cos(al) - Df - m * g * _sin(gam)) / (m * V * cg) * k
    dgam = ((Lf + T * _sin(al) - m * g * cg) / (m * V * V * cg) + 1.0 / (R0 + h)) * k
    dm = -(T * (1.0 + h / R0) / (c[C_G0] * c[C_ISP] * V * _cos(gam)))
    return -dm / c[C_JS], dh / c[C_HS], dV / c[C_VS], dgam / c[C_GS], dm / c[C_MS], M


@_jit
def _coefficients(h, V, gam, m, lam_V, lam_g, lam_m, rf, c, fl):
    """P, Qv, Qg of H~(alpha) (:meth:`CruiseOCP._alpha_coefficients`), states real or complex."""
    k = 1.0 + h / c[C_R0]
    cg = _cos(gam)
    wfuel = 1.0 / c[C_JS]
    if fl[F_MV]:
        wfuel = wfuel - lam_m * rf / c[C_MS]
    P = k / (c[C_G0] * c[C_ISP] * V * cg) * wfuel
    Qv = lam_V * rf * k / (c[C_VS] * m * V * cg)
    Qg = lam_g * rf * k / (c[C_GS] * m * V * V * cg)
    return P, Qv, Qg


@_jit
def _dH_dalpha(M, q, P, Qv, Qg, alpha, s, c, fl):
    """Analytic dH~/dalpha per degree (:meth:`CruiseOCP.dH_dalpha`); any argument complex."""
    D = c[C_D2R]
    S, Ae = c[C_S], c[C_AE]
    M115, cc, w = _mach_powers(M)
    ap5 = alpha + 5.0
    ct = _thrust_from(ap5, M115, cc, w, fl)
    ct1 = ct * (c[C_PW] / ap5 - 2.0 * cc * (ap5 - w))
    cla = _cl_alpha(M)
    CL = _cl0(M) + cla * alpha
    K = _induced(M)
    ca, sa = _cos(alpha * D), _sin(alpha * D)
    T1 = s * q * Ae * ct1
    T0 = s * q * Ae * ct
    return (P * T1 + Qv * (T1 * ca - T0 * sa * D - q * S * 2.0 * K * CL * cla)
            + Qg * (q * S * cla + T1 * sa + T0 * ca * D))


@_jit
def _physical(xs, c, fl):
    """(h, V, gamma, m) in SI from the scaled states ``xs`` (4,) (real or complex)."""
    h = xs[0] * c[C_HS]
    V = xs[1] * c[C_VS]
    g = xs[2] * c[C_GS]
    if fl[F_MV]:
        m = xs[3] * c[C_MS]
    else:
        m = xs[3] * 0.0 + c[C_MASS0]
    return h, V, g, m


@_jit
def _alpha_point(xs, lam, s, rf, a0, have_a0, maxiter, final, c, fl, edges, cheb, layers):
    """alpha* (deg) at one point, real scaled states ``xs`` (4,) and costates ``lam`` (4,).

    Returns (alpha, H_aa, ok); with ``final`` False only alpha (H_aa and ok are NaN and False).
    """
    h, V, gam, m = _physical(xs, c, fl)
    rho, a = _air(h, c, fl, edges, cheb, layers)
    M = V / a
    q = 0.5 * rho * V * V
    P, Qv, Qg = _coefficients(h, V, gam, m, lam[1], lam[2], lam[3], rf, c, fl)
    K = _induced(M)
    c0 = _cl0(M)
    cla = _cl_alpha(M)
    if have_a0:
        al = a0
    else:
        CL = Qg / (2.0 * Qv * K)
        al = (CL - (c0 + cla * 0.0)) / cla
        if not (np.isfinite(al) and Qv < 0.0):
            al = 5.0
    amin, amax = c[C_AMIN], c[C_AMAX]
    al = _clip(al, amin, amax)
    # safeguarded Newton on the real-arithmetic derivatives (CruiseOCP.alpha_newton_derivatives)
    M115, cc, w = _mach_powers(M)
    pw = c[C_PW]
    sqA = s * q * c[C_AE]
    qS = q * c[C_S]
    D = c[C_D2R]
    for _ in range(maxiter):
        u = al + 5.0
        g = pw / u - 2.0 * cc * (u - w)
        T0 = sqA * _thrust_from(u, M115, cc, w, fl)
        T1 = T0 * g
        T2 = T0 * (g * g - pw / (u * u) - 2.0 * cc)
        ca, sa = _cos(al * D), _sin(al * D)
        CL = c0 + cla * al
        Ha = (P * T1 + Qv * (T1 * ca - T0 * sa * D - qS * 2.0 * K * CL * cla)
              + Qg * (qS * cla + T1 * sa + T0 * ca * D))
        Haa = (P * T2 + Qv * (T2 * ca - 2.0 * T1 * sa * D - T0 * ca * D * D - qS * 2.0 * K * cla * cla)
               + Qg * (T2 * sa + 2.0 * T1 * ca * D - T0 * sa * D * D))
        if Haa > 0.0:
            step = -Ha / Haa
        elif Ha > 0.0:
            step = -1.0
        elif Ha < 0.0:
            step = 1.0
        elif Ha == 0.0:
            step = -0.0
        else:
            step = np.nan
        step = _clip(step, -_STEP_MAX_DEG, _STEP_MAX_DEG)
        new = _clip(al + step, amin, amax)
        done = abs(new - al) <= _STOP_REL * (1.0 + abs(al))
        al = new
        if done or not np.isfinite(al):
            break
    if not final:
        return al, np.nan, False
    z = _dH_dalpha(M, q, P, Qv, Qg, complex(al, _ALPHA_CS), s, c, fl)
    Ha = z.real
    Haa = z.imag / _ALPHA_CS
    scale = abs(Qv) * q * c[C_S] * 1e-3 + 1e-300
    ok = (Haa > 0.0) and (abs(Ha) <= 1e-9 * scale)
    return al, Haa, ok


@_jit
def _directions(xs, lam, alpha, s, rf, nu, zs, G, FX, LX, MX, RE, RE0, c, fl, edges, cheb, layers):
    """The model at ``xs + i h e_j`` for every state direction j < nx (complex step, h = CS_STEP).

    Fills G (nx,) = H~_x, FX (4, nx) = df~/dx~ (per metre), LX, MX (nx,) = dL~/dx~, dM/dx~, and
    RE (6,) / RE0 (6,) = the real parts (L~, f_h, f_V, f_gamma, f_m, M) of the last / first
    direction.  ``zs`` (4,) complex scratch.
    """
    nx = fl[F_NX]
    hcs = c[C_CS]
    for j in range(nx):
        for r in range(4):
            zs[r] = complex(xs[r], 0.0)
        zs[j] = complex(xs[j], hcs)
        h, V, g, m = _physical(zs, c, fl)
        # what does not depend on the perturbed state is the same complex number with a zero
        # imaginary part in every later direction: the air from direction 1 on (h real), the forces
        # from direction 2 on (h and V real)
        if j <= 1:
            rho, a = _air(h, c, fl, edges, cheb, layers)
        if j <= 2:
            M, Lf, Df, T = _forces(rho, a, V, alpha, s, c, fl)
        L, f0, f1, f2, f3, M = _rates(h, V, g, m, M, Lf, Df, T, alpha, c, fl)
        if nx == 4:
            lf = lam[0] * f0 + lam[1] * f1 + lam[2] * f2 + lam[3] * f3
        else:
            lf = lam[0] * f0 + lam[1] * f1 + lam[2] * f2
        H = L + rf * lf + nu * M
        G[j] = H.imag / hcs
        FX[0, j] = f0.imag / hcs
        FX[1, j] = f1.imag / hcs
        FX[2, j] = f2.imag / hcs
        FX[3, j] = f3.imag / hcs
        LX[j] = L.imag / hcs
        MX[j] = M.imag / hcs
        if j == 0:
            RE0[0], RE0[1], RE0[2], RE0[3], RE0[4], RE0[5] = L.real, f0.real, f1.real, f2.real, f3.real, M.real
        if j == nx - 1:
            RE[0], RE[1], RE[2], RE[3], RE[4], RE[5] = L.real, f0.real, f1.real, f2.real, f3.real, M.real


@_jit
def _load(Y, i, nx, xs, lam):
    """Scaled states and costates of point ``i`` into ``xs`` (4,), ``lam`` (4,) (zero-padded)."""
    for r in range(4):
        xs[r] = 0.0
        lam[r] = 0.0
    for r in range(nx):
        xs[r] = Y[r, i]
        lam[r] = Y[nx + r, i]


@_jit
def _alpha_kernel(Y, s, alpha0, have_a0, rf, maxiter, c, fl, edges, cheb, layers):
    """alpha* (m,), H_aa (m,), ok (m,) at states ``Y`` (>= 2 nx, m), throttle ``s`` (m,)."""
    nx = fl[F_NX]
    m = Y.shape[1]
    al = np.empty(m)
    Haa = np.empty(m)
    ok = np.empty(m, dtype=np.bool_)
    xs = np.zeros(4)
    lam = np.zeros(4)
    for i in range(m):
        _load(Y, i, nx, xs, lam)
        al[i], Haa[i], ok[i] = _alpha_point(xs, lam, s[i], rf, alpha0[i], have_a0, maxiter, True,
                                            c, fl, edges, cheb, layers)
    return al, Haa, ok


@_jit
def _rhs_kernel(Y, s, alpha, have_alpha, rf, nu, c, fl, edges, cheb, layers):
    """dY/dtau (n, m) at states ``Y`` (>= 2 nx, m), throttle ``s`` (m,), alpha (m,) if given."""
    nx = fl[F_NX]
    n = 2 * nx + 2
    m = Y.shape[1]
    out = np.empty((n, m))
    xs, lam = np.zeros(4), np.zeros(4)
    zs = np.zeros(4, dtype=np.complex128)
    G, LX, MX, RE, RE0 = np.empty(4), np.empty(4), np.empty(4), np.empty(6), np.empty(6)
    FX = np.empty((4, 4))
    for i in range(m):
        _load(Y, i, nx, xs, lam)
        if have_alpha:
            a = alpha[i]
        else:
            a = _alpha_point(xs, lam, s[i], rf, 0.0, False, 40, False, c, fl, edges, cheb, layers)[0]
        _directions(xs, lam, a, s[i], rf, nu, zs, G, FX, LX, MX, RE, RE0, c, fl, edges, cheb, layers)
        for r in range(nx):
            out[r, i] = rf * RE[1 + r]
            out[nx + r, i] = -G[r]
        out[2 * nx, i] = RE[0]
        out[2 * nx + 1, i] = RE[5]
    return out


@_jit
def _jacobian_kernel(Y, s, rf, nu, i_nu, i_rf, k, c, fl, edges, cheb, layers):
    """F (n, m), dF/dY (n, n, m), dF/dp (n, k, m): :func:`.jacobian.rhs_and_jacobian` per point."""
    nx = fl[F_NX]
    n = 2 * nx + 2
    iJ, iM = 2 * nx, 2 * nx + 1
    m = Y.shape[1]
    F = np.empty((n, m))
    J = np.zeros((n, n, m))
    Jp = np.zeros((n, k, m))
    xs, lam, xp = np.zeros(4), np.zeros(4), np.zeros(4)
    zs = np.zeros(4, dtype=np.complex128)
    G, LX, MX, RE, RE0 = np.empty(4), np.empty(4), np.empty(4), np.empty(6), np.empty(6)
    Gp, Gm, FXs, SX, SRE = np.empty(4), np.empty(4), np.empty((4, 4)), np.empty(4), np.empty(6)
    FX = np.empty((4, 4))
    fa, Hxa, ga = np.zeros(4), np.zeros(4), np.zeros(n)
    Hxx = np.empty((4, 4))
    hcs, fd = c[C_CS], c[C_FD]
    amin, amax = c[C_AMIN], c[C_AMAX]
    for i in range(m):
        si = s[i]
        _load(Y, i, nx, xs, lam)
        a, Haa, _ = _alpha_point(xs, lam, si, rf, 0.0, False, 40, True, c, fl, edges, cheb, layers)
        # the right-hand side and the first derivatives in the states (complex steps)
        _directions(xs, lam, a, si, rf, nu, zs, G, FX, LX, MX, RE, RE0, c, fl, edges, cheb, layers)
        for r in range(nx):
            F[r, i] = rf * RE[1 + r]
            F[nx + r, i] = -G[r]
        F[iJ, i] = RE[0]
        F[iM, i] = RE[5]
        # derivatives in alpha at fixed states: central difference
        d = fd * _at_least_one(abs(a))
        ap, am = a + d, a - d
        dd = ap - am
        h, V, g, mm = _physical(xs, c, fl)
        Lp, p0, p1, p2, p3, _ = _flight(h, V, g, mm, ap, si, c, fl, edges, cheb, layers)
        Lm, m0, m1, m2, m3, _ = _flight(h, V, g, mm, am, si, c, fl, edges, cheb, layers)
        fa[0], fa[1], fa[2], fa[3] = (p0 - m0) / dd, (p1 - m1) / dd, (p2 - m2) / dd, (p3 - m3) / dd
        La = (Lp - Lm) / dd
        # H~_xx: central differences of the complex-step gradient
        for j in range(nx):
            dj = fd * _at_least_one(abs(xs[j]))
            for r in range(4):
                xp[r] = xs[r]
            xp[j] = xs[j] + dj
            _directions(xp, lam, a, si, rf, nu, zs, Gp, FXs, SX, SX, SRE, SRE, c, fl, edges, cheb, layers)
            hi = xp[j]
            xp[j] = xs[j] - dj
            _directions(xp, lam, a, si, rf, nu, zs, Gm, FXs, SX, SX, SRE, SRE, c, fl, edges, cheb, layers)
            ddj = hi - xp[j]
            for r in range(nx):
                Hxx[r, j] = (Gp[r] - Gm[r]) / ddj
        # H~_alphax: complex step of the analytic dH~/dalpha
        for j in range(nx):
            for r in range(4):
                zs[r] = complex(xs[r], 0.0)
            zs[j] = complex(xs[j], hcs)
            hc, Vc, gc, mc = _physical(zs, c, fl)
            rho, ac = _air(hc, c, fl, edges, cheb, layers)
            Mc = Vc / ac
            qc = 0.5 * rho * Vc * Vc
            P, Qv, Qg = _coefficients(hc, Vc, gc, mc, lam[1], lam[2], lam[3], rf, c, fl)
            Hxa[j] = _dH_dalpha(Mc, qc, P, Qv, Qg, a, si, c, fl).imag / hcs
        # dalpha*/dY where alpha* moves with the states
        live = (a > amin) and (a < amax) and (Haa > 0.0) and np.isfinite(Haa)
        inv = -1.0 / Haa if live else 0.0
        for r in range(nx):
            ga[r] = rf * fa[r]
            ga[nx + r] = -Hxa[r]
        ga[iJ] = La
        ga[iM] = 0.0
        for r in range(nx):
            for q in range(nx):
                J[r, q, i] = rf * FX[r, q]
                J[nx + r, q, i] = -Hxx[r, q]
                J[nx + r, nx + q, i] = -rf * FX[q, r]
            J[iJ, r, i] = LX[r]
            J[iM, r, i] = MX[r]
        for r in range(n):
            for q in range(nx):
                J[r, q, i] += ga[r] * (Hxa[q] * inv)
                J[r, nx + q, i] += ga[r] * (rf * fa[q] * inv)
        if i_nu >= 0:
            for r in range(nx):
                Jp[nx + r, i_nu, i] = -MX[r]
        if i_rf >= 0:
            a_rf = 0.0
            for r in range(nx):
                a_rf += lam[r] * fa[r]
            a_rf = a_rf * inv
            for r in range(n):
                if r < nx:
                    col = RE0[1 + r]
                elif r < 2 * nx:
                    col = 0.0
                    for q in range(nx):
                        col += FX[q, r - nx] * lam[q]
                    col = -col
                else:
                    col = 0.0
                Jp[r, i_rf, i] = (col + ga[r] * a_rf) * c[C_RREF]
    return F, J, Jp
