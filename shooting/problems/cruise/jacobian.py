"""The Jacobian of the cruise necessary conditions, assembled from first derivatives.

The right-hand side of :meth:`CruiseOCP.rhs <shooting.problems.cruise.ocp.CruiseOCP.rhs>` is
F(Y) = g(Y, alpha*(Y)) with, at a fixed angle of attack alpha,

    g = [r_f f(x, alpha),  -H~_x(x, lam, alpha),  L~(x, alpha),  M(x)],
    H~ = L~ + r_f lam^T f + nu M.

Its Jacobian follows from the implicit function theorem applied to dH~/dalpha = 0:

    dF/dY = g_Y + g_alpha (dalpha*/dY),   dalpha*/dY = -H~_alphaY / H~_alphaalpha,

zero where alpha* sits on a bound of [ALPHA_MIN_DEG, ALPHA_MAX_DEG] or H~_alphaalpha <= 0.
Every block is a first derivative taken by complex step (exact to rounding), except H~_xx,
the central difference (step eps^(1/3) max(1, |x|)) of the complex-step gradient H~_x, and
the alpha-derivatives of f and L~ (central differences: the model takes no complex alpha).  This
replaces the engine's central difference of the whole right-hand side over its 2 n + 1 columns,
each of which solved alpha* again: one alpha* solve per point instead of 2 n + 1.

:class:`CruiseJacobian` hands it to the engine (``fun_jac`` with ``f_and_jac``): ``f`` is
:meth:`CruiseOCP.rhs` itself, bit for bit, so the residuals of a solve do not change.
"""
from __future__ import annotations

import numpy as np

from ...models.dynamics import ALPHA_MAX_DEG, ALPHA_MIN_DEG, flight_point
from . import kernel as _kernel
from .ocp import CS_STEP, R_REF_M, CruiseOCP, kernel_active

__all__ = ["CruiseJacobian", "rhs_and_jacobian", "FD_STEP"]

#: relative step of the one central difference (H~_xx), as the engine's own
FD_STEP = np.finfo(float).eps ** (1.0 / 3.0)


def _directions(v, h: float = CS_STEP):
    """``v`` (d, m) repeated along a new axis, ``v[j, j] += i h``: shape (d, d, m), complex."""
    d, m = v.shape
    vc = np.broadcast_to(v[:, None, :], (d, d, m)).astype(complex)
    idx = np.arange(d)
    vc[idx, idx, :] += 1j * h
    return vc


def state_gradient(ocp: CruiseOCP, Y, alpha, s, p):
    """H~_x at fixed ``alpha`` (m,) by complex step, as in :meth:`CruiseOCP.rhs`; ``Y`` (n', m), n' >= 2 nx.

    Returns (nx, m).
    """
    nx = ocp.nx
    Yc = np.broadcast_to(Y[:2 * nx, None, :], (2 * nx, nx, Y.shape[1])).astype(complex)
    idx = np.arange(nx)
    Yc[idx, idx, :] += 1j * CS_STEP
    return ocp.hamiltonian(Yc, alpha, s, p).imag / CS_STEP


def state_partials(ocp: CruiseOCP, x, alpha, s):
    """Model terms and their x-derivatives at fixed ``alpha`` (complex step in nx directions).

    Parameters
    ----------
    x : ndarray (nx, m)   scaled states
    alpha, s : ndarray (m,)   angle of attack (deg), throttle

    Returns
    -------
    f : ndarray (nx, m)        scaled rates per metre of range
    fx : ndarray (nx, nx, m)   fx[i, j] = d f_i / d x~_j
    Lx, Mx : ndarray (nx, m)   dL~/dx~, dM/dx~
    """
    xc = _directions(x)
    _, L, f, M = ocp.terms(xc, alpha, s)
    return f.real[:, 0], f.imag / CS_STEP, L.imag / CS_STEP, M.imag / CS_STEP


def alpha_partials(ocp: CruiseOCP, x, alpha, s):
    """d f / dalpha (nx, m) and dL~/dalpha (m,) per degree, at states ``x`` (nx, m).

    Central difference (step eps^(1/3) max(1, |alpha|), both sides in one call): the model's
    angle of attack goes through ``np.deg2rad``, which takes no complex argument.
    """
    alpha = np.asarray(alpha, float)
    d = FD_STEP * np.maximum(1.0, np.abs(alpha))
    ab = np.concatenate([alpha + d, alpha - d])
    dd = ab[:alpha.size] - ab[alpha.size:]
    _, L, f, _ = ocp.terms(np.concatenate([x, x], axis=1), ab, np.concatenate([s, s]))
    m = alpha.size
    return (f[:, :m] - f[:, m:]) / dd, (L[:m] - L[m:]) / dd


def alpha_gradient_x(ocp: CruiseOCP, Y, alpha, s, p):
    """H~_alphax (nx, m): the x-derivative of the analytic dH~/dalpha (complex step)."""
    nx = ocp.nx
    xc = _directions(Y[:nx])
    lam = np.broadcast_to(Y[nx:2 * nx, None, :], xc.shape)
    h, V, g, m = ocp.physical(xc)
    fp = flight_point(h, V, g, m, 0.0, 0.0, ocp.cfg, check=False)
    coef = ocp._alpha_coefficients(fp, lam, p)
    return ocp.dH_dalpha(fp, coef, alpha, s).imag / CS_STEP


def state_hessian(ocp: CruiseOCP, Y, alpha, s, p):
    """H~_xx (nx, nx, m) at fixed ``alpha``: central differences of :func:`state_gradient`
    (all 2 nx perturbed copies of the m points in one call)."""
    nx, m = ocp.nx, Y.shape[1]
    Yx = Y[:2 * nx]
    d = FD_STEP * np.maximum(1.0, np.abs(Yx[:nx]))  # (nx, m)
    Yb = np.empty((2 * nx, 2, nx, m))
    Yb[:] = Yx[:, None, None, :]
    j = np.arange(nx)
    Yb[j, 0, j, :] += d
    Yb[j, 1, j, :] -= d
    dd = Yb[j, 0, j, :] - Yb[j, 1, j, :]  # exactly representable steps, (nx, m)
    rep = lambda v: np.broadcast_to(v, (2, nx, m)).reshape(-1)  # noqa: E731
    G = state_gradient(ocp, Yb.reshape(2 * nx, -1), rep(alpha), rep(s), p).reshape(nx, 2, nx, m)
    return (G[:, 0] - G[:, 1]) / dd[None]


def _alpha_sensitivity_mask(alpha, Haa):
    """Points where alpha* moves with the states: strictly inside the bounds at a strict minimum."""
    return (alpha > ALPHA_MIN_DEG) & (alpha < ALPHA_MAX_DEG) & (Haa > 0) & np.isfinite(Haa)


def rhs_and_jacobian(ocp: CruiseOCP, Y, s, p):
    """dY/dtau (n, m), dfdy (n, n, m), dfdp (n, k, m) at states ``Y`` (n, m) on throttle ``s`` (m,):
    :func:`.kernel.rhs_and_jacobian` when :func:`~.ocp.kernel_active`, else
    :func:`_rhs_and_jacobian_numpy` (see there)."""
    if kernel_active():
        return _kernel.rhs_and_jacobian(ocp, Y, s, p)
    return _rhs_and_jacobian_numpy(ocp, Y, s, p)


def _rhs_and_jacobian_numpy(ocp: CruiseOCP, Y, s, p):
    """dY/dtau and its derivatives at augmented states ``Y`` (n, m) on throttle ``s`` (m,).

    Returns
    -------
    f : ndarray (n, m)         :meth:`CruiseOCP.rhs` (bit for bit)
    dfdy : ndarray (n, n, m)   dfdy[i, j] = dF_i / dY_j
    dfdp : ndarray (n, k, m)   derivatives in ``p`` (zero for the switching points)
    """
    nx, n, k = ocp.nx, ocp.n, ocp.k
    Y = np.asarray(Y, float)
    m = Y.shape[1]
    s = np.broadcast_to(np.asarray(s, float), (m,))
    p = np.asarray(p, float)
    alpha, Haa, _ = ocp._alpha_star_numpy(Y, s, p)
    F = ocp._rhs_numpy(Y, s, p, alpha=alpha)
    rf = ocp.r_f(p)
    x, lam = Y[:nx], Y[nx:2 * nx]
    f0, fx, Lx, Mx = state_partials(ocp, x, alpha, s)
    fa, La = alpha_partials(ocp, x, alpha, s)
    Hxx = state_hessian(ocp, Y, alpha, s, p)
    Hxa = alpha_gradient_x(ocp, Y, alpha, s, p)
    # dalpha*/dx, dalpha*/dlam: (nx, m) each
    live = _alpha_sensitivity_mask(alpha, Haa)
    inv = np.where(live, -1.0 / np.where(live, Haa, 1.0), 0.0)
    a_x, a_l = Hxa * inv, rf * fa * inv
    # g_alpha: the alpha-derivative of every row at fixed states, (n, m)
    ga = np.zeros((n, m))
    ga[:nx], ga[nx:2 * nx], ga[ocp.iJ] = rf * fa, -Hxa, La
    dfdy = np.zeros((n, n, m))
    dfdy[:nx, :nx] = rf * fx
    dfdy[nx:2 * nx, :nx] = -Hxx
    dfdy[nx:2 * nx, nx:2 * nx] = -rf * fx.transpose(1, 0, 2)
    dfdy[ocp.iJ, :nx] = Lx
    dfdy[ocp.iM, :nx] = Mx
    dfdy[:, :nx] += ga[:, None, :] * a_x[None]
    dfdy[:, nx:2 * nx] += ga[:, None, :] * a_l[None]
    dfdp = np.zeros((n, k, m))
    if ocp.i_nu is not None:
        dfdp[nx:2 * nx, ocp.i_nu] = -Mx
    if ocp.i_rf is not None:
        col = np.zeros((n, m))
        col[:nx] = f0
        col[nx:2 * nx] = -np.einsum("kim,km->im", fx, lam)
        a_rf = np.sum(lam * fa, axis=0) * inv
        dfdp[:, ocp.i_rf] = (col + ga * a_rf) * R_REF_M
    return F, dfdy, dfdp


class CruiseJacobian:
    """``fun_jac`` of the engine for ``ocp.fun``: f and its Jacobians from one call
    (:func:`rhs_and_jacobian`, engine layout ``(x, y, p, arc)``)."""

    def __init__(self, ocp: CruiseOCP):
        self.ocp = ocp

    def f_and_jac(self, x, y, p, arc):
        """f (n, m), df_dy (n, n, m), df_dp (n, k, m) at nodes ``x`` (m,) on arcs ``arc`` (m,)."""
        return rhs_and_jacobian(self.ocp, y, self.ocp.arc_throttle(arc), p)

    def __call__(self, x, y, p, arc):
        """(df_dy (n, n, m), df_dp (n, k, m)), scipy's ``fun_jac`` convention."""
        return self.f_and_jac(x, y, p, arc)[1:]

