"""Lockstep Radau IIA (order 5) integration of many segments at once, in normalized time.

The stiff counterpart of :mod:`._rk`: the same layout (every segment mapped to
``tau`` in [0, 1], all segments advanced together, each with its own step, accepted
or rejected on its own, finished segments leaving the vectorized calls) and the same
result (:class:`~._rk.LockstepResult`, the state and the sensitivity columns in one
array ``(M, n + n c)``), so that :class:`~._shooting.Shooting` can use either.

Why Radau IIA 5 (Hairer and Wanner, *Solving Ordinary Differential Equations II*,
2nd ed., Sec. IV.8, code RADAU5; scipy's ``Radau``):

* it is L-stable and stiffly accurate (``y_{n+1}`` is the last stage), so the
  decaying modes of a boundary layer are damped at any step;
* the sensitivities are *exact derivatives of the discrete map*: differentiating
  the collocation equations ``W = dt (A x I) F(y_n + W)`` gives one linear system
  ``(I - dt (A x I) blockdiag(J_1, J_2, J_3)) dW = dt (A x I)(J_j S_n + [0 | F_p,j])``
  per segment, of size ``3n`` with ``c = n + k`` right-hand sides (batched
  ``numpy.linalg.solve`` on (M, 3n, 3n) stacks), with the Jacobians at the
  converged stages.  Newton on the shooting system then sees the Jacobian of the
  residual it actually evaluates (internal numerical differentiation, as for DOP853).
  A Rosenbrock method would need the derivative of ``df/dy`` for the same property;
* the stage Jacobians at the converged stages include the one at ``y_{n+1}``
  (``c_3 = 1``), which the next step's simplified Newton iteration needs.

Per step and segment: the Jacobian ``J`` at ``(tau_n, y_n)``; the inverses of the
real ``(mu / dt) I - J`` and complex ``(mu_c / dt) I - J`` matrices (the eigen
decomposition of ``A^{-1}``, batched ``numpy.linalg.inv``); the simplified Newton
iteration of the collocation system (one vectorized call of ``fun`` for the three
stages of all running segments per iteration, at most ``NEWTON_MAXITER``, stopped
by the predicted contraction); Hairer's error estimate (filtered by
``((mu / dt) I - J)^{-1}``, embedded order 3, step factor ``err^(-1/4)``); on
acceptance one call of ``fun_jac`` at the three stages (with sensitivities) or at
``y_{n+1}`` (without).  Dense output: a polynomial through the stages and its
derivative (a quartic: the three stages and the slope at the start).  The coefficients are those of Hairer and Wanner (also scipy's table).
"""
from __future__ import annotations

import numpy as np

from ._rk import MAX_STEPS, NONFINITE, OK, UNDERFLOW, LockstepResult, initial_steps

__all__ = ["integrate_radau", "RadauDense", "MixedDense", "radau_dense_from_kept", "ORDER_EXP", "A"]

_S6 = 6.0 ** 0.5
C = np.array([(4 - _S6) / 10, (4 + _S6) / 10, 1.0])
#: the Butcher matrix of Radau IIA 5 (used by the sensitivity system)
A = np.array([[(88 - 7 * _S6) / 360, (296 - 169 * _S6) / 1800, (-2 + 3 * _S6) / 225],
              [(296 + 169 * _S6) / 1800, (88 + 7 * _S6) / 360, (-2 - 3 * _S6) / 225],
              [(16 - _S6) / 36, (16 + _S6) / 36, 1.0 / 9.0]])
E = np.array([-13 - 7 * _S6, -13 + 7 * _S6, -1.0]) / 3
MU_REAL = 3 + 3 ** (2 / 3) - 3 ** (1 / 3)
MU_COMPLEX = 3 + 0.5 * (3 ** (1 / 3) - 3 ** (2 / 3)) - 0.5j * (3 ** (5 / 6) + 3 ** (7 / 6))
T = np.array([[0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
              [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
              [1.0, 1.0, 0.0]])
TI = np.array([[4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
               [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
               [0.50287263494578682, -2.57192694985560522, 0.59603920482822492]])
TI_REAL = TI[0]
TI_COMPLEX = TI[1] + 1j * TI[2]
#: dense output: ``y(s) = y_n + q_1 s + q_2 s^2 + q_3 s^3 + q_4 s^4`` with ``q_1 = dt f(y_n)``
#: and ``(q_2, q_3, q_4) = V^{-1} (Z - C q_1)`` through the three stages (``V_ij = c_i^(j+2)``):
#: the collocation values plus the slope at the start, so ``sol(x_i, 1) = f(x_i, y_i)`` at nodes
V_INV = np.linalg.inv(C[:, None] ** np.arange(2, 5)[None, :])
NEWTON_MAXITER = 6
ORDER_EXP = -0.25  # step-size exponent of the embedded order-3 estimate
_MIN_FACTOR, _MAX_FACTOR = 0.2, 10.0


class RadauDense:
    """Cubic collocation polynomials of all accepted Radau steps of all segments.

    Same interface as :class:`~._rk.DenseSegments` (``seg``, ``tau0``, ``dtau``,
    ``y0``, :meth:`evaluate`, :meth:`derivative`), so :class:`~._result.DenseSolution`
    takes either.

    Parameters
    ----------
    seg : (K,) int ndarray
        Segment of each step.
    tau0, dtau : (K,) ndarray
        Normalized start and length of each step.
    y0 : (K, n) ndarray
        State at the start of each step.
    Q : (K, n, 4) ndarray
        Coefficients of ``s, ..., s^4`` (``s`` in [0, 1] the local coordinate).
    """

    def __init__(self, seg, tau0, dtau, y0, Q):
        self.seg, self.tau0, self.dtau, self.y0, self.Q = seg, tau0, dtau, y0, Q

    def evaluate(self, k, s):
        """State at local coordinate ``s`` (len(k),) of steps ``k``; returns (len(k), n)."""
        s = s[:, None]
        Q = self.Q[k]
        return self.y0[k] + s * (Q[:, :, 0] + s * (Q[:, :, 1] + s * (Q[:, :, 2] + s * Q[:, :, 3])))

    def derivative(self, k, s):
        """``dy/ds`` at local coordinate ``s`` of steps ``k``; returns (len(k), n)."""
        s = s[:, None]
        Q = self.Q[k]
        return Q[:, :, 0] + s * (2.0 * Q[:, :, 1] + s * (3.0 * Q[:, :, 2] + 4.0 * s * Q[:, :, 3]))


class MixedDense:
    """Dense output of segments integrated by both methods (``integrator="auto"``).

    ``explicit`` (:class:`~._rk.DenseSegments` or None) holds steps ``0 .. K1-1``,
    ``implicit`` (:class:`RadauDense`) the following ones; same interface.
    """

    def __init__(self, explicit, implicit):
        parts = [d for d in (explicit, implicit) if d is not None]
        self.parts = parts
        self.first = np.cumsum([0] + [d.seg.size for d in parts])
        for name in ("seg", "tau0", "dtau", "y0"):
            setattr(self, name, np.concatenate([getattr(d, name) for d in parts]))

    def _each(self, what, k, s):
        k = np.asarray(k)
        out = np.empty((k.size, self.y0.shape[1]))
        for d, lo, hi in zip(self.parts, self.first[:-1], self.first[1:]):
            sel = (k >= lo) & (k < hi)
            if np.any(sel):
                out[sel] = getattr(d, what)(k[sel] - lo, s[sel])
        return out

    def evaluate(self, k, s):
        """State at local coordinate ``s`` of steps ``k``; returns (len(k), n)."""
        return self._each("evaluate", k, s)

    def derivative(self, k, s):
        """``dy/ds`` at local coordinate ``s`` of steps ``k``; returns (len(k), n)."""
        return self._each("derivative", k, s)


def radau_dense_from_kept(kept):
    """:class:`RadauDense` of ``LockstepResult.kept`` of :func:`integrate_radau` (no calls of fun)."""
    return RadauDense(np.concatenate([k[0] for k in kept]), np.concatenate([k[1] for k in kept]),
                      np.concatenate([k[2] for k in kept]), np.concatenate([k[3] for k in kept]),
                      np.concatenate([k[5] for k in kept]))


def _dense_coefficients(Z, q1):
    """``Q`` (na, n, 4) of :class:`RadauDense` from the stage increments ``Z`` (3, na, n) and the
    start slope ``q1 = dt f(y_n)`` (na, n)."""
    rest = np.einsum("ji,imn->mnj", V_INV, Z - C[:, None, None] * q1[None])
    return np.concatenate([q1[:, :, None], rest], axis=2)


def _rms(v):
    """Root-mean-square over the last axis, (M,)."""
    return np.sqrt(np.mean(v * v, axis=-1))


def _inverses(J, h):
    """Inverses of ``(mu / h) I - J`` (real, (M, n, n)) and ``(mu_c / h) I - J`` (complex)."""
    n = J.shape[1]
    eye = np.eye(n)
    real = np.linalg.inv(MU_REAL / h[:, None, None] * eye - J)
    cplx = np.linalg.inv(MU_COMPLEX / h[:, None, None] * eye - J)
    return real, cplx


def _stage_call(fun, tau, h, y, Z, idx):
    """``fun`` at the three stages of the segments ``idx`` in one call; returns (3, len(idx), n)."""
    na, n = y.shape
    t = np.concatenate([tau + c * h for c in C])
    Y = (y[None] + Z).reshape(3 * na, n)
    return fun(t, Y, np.tile(idx, 3)).reshape(3, na, n)


def _collocation(fun, tau, h, y, Z0, scale, inv_r, inv_c, idx, tol):
    """Simplified Newton iteration of the collocation system of all segments together.

    Parameters
    ----------
    fun : callable
        ``fun(tau, Y, idx) -> (len(idx), n)``.
    tau, h : (na,) ndarray
        Start and length of each step.
    y : (na, n) ndarray
        States at the start.
    Z0 : (3, na, n) ndarray
        Initial guess of the stage increments.
    scale : (na, n) ndarray
        ``atol + rtol |y|``.
    inv_r, inv_c : (na, n, n) ndarray
        From :func:`_inverses`.
    idx : (na,) int ndarray
        Segment numbers (passed to ``fun``).
    tol : float
        Newton tolerance (scaled norm).

    Returns
    -------
    converged : (na,) bool
    Z : (3, na, n) ndarray
    n_iter : (na,) int
    calls : int
        Vectorized calls of ``fun``.
    """
    na = y.shape[0]
    W = np.einsum("ij,jmn->imn", TI, Z0)
    Z = Z0.copy()
    run = np.ones(na, bool)
    converged = np.zeros(na, bool)
    n_iter = np.zeros(na, int)
    old = np.full(na, np.nan)
    mr = MU_REAL / h
    mc = MU_COMPLEX / h
    calls = 0
    for k in range(NEWTON_MAXITER):
        sel = np.flatnonzero(run)
        if not sel.size:
            break
        F = _stage_call(fun, tau[sel], h[sel], y[sel], Z[:, sel], idx[sel])
        calls += 1
        n_iter[sel] += 1
        finite = np.all(np.isfinite(F), axis=(0, 2))
        F = np.where(finite[None, :, None], F, 0.0)
        Ws = W[:, sel]
        f_real = np.einsum("i,imn->mn", TI_REAL, F) - mr[sel, None] * Ws[0]
        f_cplx = np.einsum("i,imn->mn", TI_COMPLEX, F) - mc[sel, None] * (Ws[1] + 1j * Ws[2])
        d_real = np.einsum("mij,mj->mi", inv_r[sel], f_real)
        d_cplx = np.einsum("mij,mj->mi", inv_c[sel], f_cplx)
        dW = np.stack([d_real, d_cplx.real, d_cplx.imag])
        norm = _rms(np.moveaxis(dW / scale[sel][None], 0, 1).reshape(sel.size, -1))
        with np.errstate(divide="ignore", invalid="ignore"):
            rate = norm / old[sel]
            has_rate = np.isfinite(rate)
            bad = ~finite | ~np.isfinite(norm) | (has_rate & ((rate >= 1) | (
                rate ** (NEWTON_MAXITER - k) / (1 - rate) * norm > tol)))
            good = ~bad
            done = good & ((norm == 0) | (has_rate & (rate / (1 - rate) * norm < tol)))
        upd = sel[good]
        W[:, upd] += dW[:, good]
        Z[:, upd] = np.einsum("ij,jmn->imn", T, W[:, upd])
        converged[sel[done]] = True
        run[sel[bad | done]] = False
        old[sel] = norm
    return converged, Z, n_iter, calls


def _error(fun, tau, y, y_new, f0, Z, h, inv_r, idx, rtol, atol, retry):
    """Hairer's error estimate per segment, (na,); ``retry``: segments whose last step was
    rejected get the second, better filtered estimate (one more call of ``fun``)."""
    ZE = np.einsum("i,imn->mn", E, Z) / h[:, None]
    err = np.einsum("mij,mj->mi", inv_r, f0 + ZE)
    scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
    norm = _rms(err / scale)
    calls = 0
    again = np.flatnonzero(retry & (norm > 1))
    if again.size:
        f1 = fun(tau[again], y[again] + err[again], idx[again])
        calls = 1
        err2 = np.einsum("mij,mj->mi", inv_r[again], f1 + ZE[again])
        norm[again] = _rms(err2 / scale[again])
    return np.where(np.isfinite(norm), norm, np.inf), calls


def _sensitivity_step(S, Js, Jps, h):
    """Sensitivities after one step: the derivative of the discrete Radau map.

    Parameters
    ----------
    S : (na, n, c) ndarray
        ``[Phi | G]`` at the start of the step (``c = n + k``).
    Js : (3, na, n, n) ndarray
        ``df/dy`` (normalized time) at the converged stages.
    Jps : (3, na, n, k) ndarray
        ``df/dp`` there.
    h : (na,) ndarray

    Returns
    -------
    S_new : (na, n, c) ndarray
        ``S + dW_3`` with ``dW`` solving the differentiated collocation equations.
    dW : (na, 3, n, c) ndarray
        The stage increments of the sensitivities.
    """
    na, n, c = S.shape
    k = c - n
    hA = h[:, None, None] * A[None]  # (na, 3, 3)
    Mat = -np.einsum("mij,jmab->miajb", hA, Js)  # (na, 3, n, 3, n)
    Mat[:, np.arange(3), :, np.arange(3), :] += np.eye(n)
    G = np.einsum("jmab,mbc->jmac", Js, S)  # (3, na, n, c)
    if k:
        G[..., n:] += Jps
    rhs = np.einsum("mij,jmac->miac", hA, G)  # (na, 3, n, c)
    dW = np.linalg.solve(Mat.reshape(na, 3 * n, 3 * n), rhs.reshape(na, 3 * n, c)).reshape(na, 3, n, c)
    return S + dW[:, 2], dW


def _sensitivity_error(S, S_new, dW, J0, inv_r, h, n, rtol, atol):
    """Hairer's error estimate applied to the transition matrix ``Phi`` (the first n columns), (na,).

    The variational equation ``Phi' = J Phi`` has the slope ``J(y_n) Phi_n`` at the start and
    the stage increments ``dW``; controlling its error keeps the discrete map a faithful flow
    where the state alone would allow long steps (an unstable mode that the state does not
    excite is still resolved in ``Phi``, so growing segments are seen and cut).
    """
    Phi, dP = S[:, :, :n], dW[..., :n]
    ZE = np.einsum("i,minc->mnc", E, dP) / h[:, None, None]
    err = inv_r @ (J0 @ Phi + ZE)
    scale = atol + np.maximum(np.abs(Phi), np.abs(S_new[:, :, :n])) * rtol
    norm = np.sqrt(np.mean((err / scale).reshape(S.shape[0], -1) ** 2, axis=1))
    return np.where(np.isfinite(norm), norm, np.inf)


def _newton_tol(rtol):
    """scipy's Radau Newton tolerance."""
    return max(10 * np.finfo(float).eps / rtol, min(0.03, rtol ** 0.5))


def integrate_radau(fun, fun_jac, z0, n, *, rtol, atol, sens=False, first_step=None, max_steps=10000,
                    keep=True):
    """Integrate all segments from ``tau = 0`` to 1 together by Radau IIA 5.

    Parameters
    ----------
    fun : callable
        ``fun(tau, Y, idx) -> (len(idx), n)``: the state right-hand side (normalized
        time) of the segments ``idx`` (int array; repeated entries allowed) at
        ``tau`` (len(idx),), ``Y`` (len(idx), n).
    fun_jac : callable
        ``fun_jac(tau, Y, idx) -> (f (len, n), df_dy (len, n, n), df_dp (len, n, k))``.
    z0 : (M, n) or (M, n + n c) ndarray
        Initial states, with the sensitivity columns ``S`` (n, c) flattened after
        them when ``sens``.
    n : int
        State dimension (the components under error control).
    rtol, atol : float
        Local error tolerances.
    sens : bool
        Propagate the sensitivity columns (the derivative of the discrete map).
    first_step : (M,) ndarray, optional
        Starting normalized steps (warm start).
    max_steps : int
        Maximum number of lockstep steps (accepted or rejected).
    keep : bool
        Keep the accepted steps ``(idx, tau0, dtau, y0, y1, Q, factor)`` with the
        dense-output coefficients ``Q`` (len(idx), n, 4).

    Returns
    -------
    LockstepResult
        ``n_stages`` counts the vectorized calls of ``fun`` and ``fun_jac``.
    """
    z = np.array(z0, dtype=float)
    M = z.shape[0]
    c = (z.shape[1] - n) // n if sens else 0
    every = np.arange(M)
    y = z[:, :n]
    f0, J, _ = fun_jac(np.zeros(M), y, every)
    calls = 1
    res = LockstepResult(z, n_stages=calls)
    if not (np.all(np.isfinite(f0)) and np.all(np.isfinite(J))):
        res.failure = NONFINITE
        res.failed_segment = int(np.flatnonzero(~np.all(np.isfinite(f0), axis=1) |
                                                ~np.all(np.isfinite(J), axis=(1, 2)))[0])
        return res
    if first_step is None:
        dtau = initial_steps(lambda t, yy: fun(t, yy, every), y, f0, n, rtol, atol, exponent=0.25)
        calls += 1
    else:
        dtau = np.minimum(np.asarray(first_step, float).copy(), 1.0)
    tol = _newton_tol(rtol)
    tau = np.zeros(M)
    done = np.zeros(M, bool)
    rejected = np.zeros(M, bool)
    first = np.full(M, np.nan)
    n_acc = np.zeros(M, int)
    kept = []
    for _ in range(max_steps):
        act = np.flatnonzero(~done)
        ta, ya, da = tau[act], y[act], dtau[act]
        last = da >= 1.0 - ta
        h = np.where(last, 1.0 - ta, da)
        inv_r, inv_c = _inverses(J[act], h)
        scale = atol + np.abs(ya) * rtol
        Z0 = np.zeros((3, act.size, n))
        conv, Z, n_iter, nc = _collocation(fun, ta, h, ya, Z0, scale, inv_r, inv_c, act, tol)
        calls += nc
        y_new = ya + Z[2]
        err, nc = _error(fun, ta, ya, y_new, f0[act], Z, h, inv_r, act, rtol, atol, rejected[act])
        calls += nc
        err = np.where(conv, err, np.inf)
        sel = np.flatnonzero(err <= 1.0)  # candidates: the state's error is within tolerance
        if sel.size:
            idx = act[sel]
            if sens:
                tq = np.concatenate([ta[sel] + cc * h[sel] for cc in C])
                Yq = (ya[sel][None] + Z[:, sel]).reshape(3 * sel.size, n)
                fq, Jq, Jpq = fun_jac(tq, Yq, np.tile(idx, 3))
                fq, Jq = fq.reshape(3, sel.size, n), Jq.reshape(3, sel.size, n, n)
                Jpq = Jpq.reshape(3, sel.size, n, c - n)
                S = z[idx, n:].reshape(sel.size, n, c)
                S_new, dW = _sensitivity_step(S, Jq, Jpq, h[sel])
                with np.errstate(all="ignore"):
                    err_s = _sensitivity_error(S, S_new, dW, J[idx], inv_r[sel], h[sel], n, rtol, atol)
                err[sel] = np.maximum(err[sel], err_s)
                S_new = S_new.reshape(sel.size, n * c)
                f_new, J_new = fq[2], Jq[2]
            else:
                f_new, J_new, _ = fun_jac(ta[sel] + h[sel], y_new[sel], idx)
            calls += 1
            ok = np.all(np.isfinite(f_new), axis=1) & np.all(np.isfinite(J_new), axis=(1, 2))
            if sens:
                ok &= np.all(np.isfinite(S_new), axis=1)
            err[sel[~ok]] = np.inf
        accept = err <= 1.0
        safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
        with np.errstate(divide="ignore"):
            factor = np.where(err == 0, _MAX_FACTOR,
                              np.clip(safety * err ** ORDER_EXP, _MIN_FACTOR, _MAX_FACTOR))
        factor = np.where(conv, np.where(accept, factor, np.minimum(factor, 1.0)), 0.5)
        if sel.size:
            good = accept[sel]
            factor[sel[~ok]] = 0.25
            sel, f_new, J_new = sel[good], f_new[good], J_new[good]
            idx = act[sel]
            if sens:
                z[idx, n:] = S_new[good]
            if keep and sel.size:
                Q = _dense_coefficients(Z[:, sel], h[sel, None] * f0[idx])
                kept.append((idx, ta[sel], h[sel], ya[sel], y_new[sel], Q, factor[sel]))
            y[idx] = y_new[sel]
            f0[idx], J[idx] = f_new, J_new
        fa = first[act]
        first[act] = np.where(accept & np.isnan(fa), np.maximum(h, np.minimum(h * factor, 1.0)), fa)
        n_acc[act] += accept
        tau[act] = np.where(accept, np.where(last, 1.0, ta + h), ta)
        rejected[act] = ~accept
        fin = accept & last
        done[act] = fin
        if np.all(done):
            break
        dtau[act] = np.where(fin, da, h * factor)
        small = ~fin & (h * factor < 1e-13)
        if np.any(small):
            i = int(np.flatnonzero(small)[0])
            finite = np.all(np.isfinite(y_new[i])) and conv[i]
            res.failure, res.failed_segment = (UNDERFLOW if finite else NONFINITE), int(act[i])
            break
    else:
        res.failure, res.failed_segment = MAX_STEPS, int(np.flatnonzero(~done)[0])
    z[:, :n] = y
    res.z = z
    res.first_step = np.where(np.isnan(first), dtau, first)
    res.n_steps = n_acc
    res.n_stages = calls
    res.kept = kept
    res.method = "radau"
    return res
