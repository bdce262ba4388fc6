"""The user's right-hand side and boundary conditions behind one internal interface.

The engine calls, with ``x`` of shape (M,), ``y`` of shape (n, M), ``p`` of
shape (k,) and ``arc`` an int array of shape (M,) (all zeros for single-arc
problems):

* ``model.f(x, y, p, arc) -> (n, M)``
* ``model.f_jac(x, y, p, arc) -> f (n, M), df_dy (M, n, n), df_dp (M, n, k)``

Without a user ``fun_jac`` the Jacobian is a central difference, vectorized
over the columns: one call of ``fun`` on ``(1 + 2 n) M`` columns gives ``f``
and ``df_dy`` (step ``eps**(1/3) max(1, |y|)``, error O(1e-10) relative); each
unknown parameter that ``fun`` depends on costs two further calls.
:class:`FlowDifferences` differences the segment flows instead (``integrator="auto"``
without ``fun_jac``: no ``df_dy`` at the stages, no variational equations).
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from ._blocks import diagonal_blocks

__all__ = ["UserModel", "BoundaryConditions", "FD_STEP", "FlowDifferences", "UserFunctionError", "fd_jacobian",
           "speculation_pays"]

FD_STEP = np.finfo(float).eps ** (1.0 / 3.0)
#: speculative sensitivities (``Shooting.speculative``) for at most this many states and no
#: free parameter (a state-only stage then stays one call of ``fun``, on ``1 + 2 n`` columns)
SPECULATIVE_MAX_N = 8


class UserFunctionError(Exception):
    """An exception raised inside the user's fun, fun_jac, bc or bc_jac (``.original``)."""

    def __init__(self, name, original):
        super().__init__(f"{name}: {type(original).__name__}: {original}")
        self.name, self.original = name, original


def _user_call(name, fn, *args):
    """Call a user function; its exceptions become :class:`UserFunctionError`."""
    try:
        return fn(*args)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as exc:  # noqa: BLE001 - reported as a solver outcome
        raise UserFunctionError(name, exc) from exc


def _args(multiarc, k, a, b, p, extra):
    """Positional arguments in scipy's convention: (a, b), (a, b, p) or (a, b, p, extra)."""
    if multiarc:
        return (a, b, p, extra)
    return (a, b, p) if k else (a, b)


class UserModel:
    """Adapter for ``fun`` / ``fun_jac`` with scipy's calling conventions.

    Parameters
    ----------
    fun, fun_jac : callable
        ``fun(x, y)``, ``fun(x, y, p)`` or, for multi-arc problems, ``fun(x, y, p, arc)``.
        ``fun_jac`` has the same arguments and returns ``df_dy`` (n, n, M), and
        with parameters ``(df_dy, df_dp)`` with ``df_dp`` (n, k, M).
    n, k : int
        State and parameter dimensions.
    multiarc : bool
        Pass the arc labels as the fourth argument.
    p_free : sequence of int, optional
        The parameters ``fun`` depends on (default all); the others have zero
        ``df_dp`` (switching points of multi-arc problems).
    blocks : int, optional
        ``ode_blocks``: ``fun`` is ``n // blocks`` independent subsystems; its
        differences perturb one state of every block at once (:func:`fd_jacobian`).
    """

    def __init__(self, fun, fun_jac, n, k, multiarc=False, p_free=None, blocks=None):
        self.fun, self.fun_jac = fun, fun_jac
        self.n, self.k, self.multiarc = n, k, multiarc
        self.p_free = list(range(k)) if p_free is None else list(p_free)
        self.blocks = blocks  # ode_blocks (:mod:`._blocks`): grouped differences
        self.ncalls = 0  # calls of fun
        self.ncols = 0  # columns evaluated by fun
        self.njac = 0  # calls of fun_jac

    def _call(self, x, y, p, arc):
        self.ncalls += 1
        self.ncols += x.shape[0]
        try:  # _user_call and _args inlined: this is the innermost call of every stage
            if self.multiarc:
                out = self.fun(x, y, p, arc)
            elif self.k:
                out = self.fun(x, y, p)
            else:
                out = self.fun(x, y)
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:  # noqa: BLE001 - reported as a solver outcome
            raise UserFunctionError("fun", exc) from exc
        return np.asarray(out, dtype=float)

    def f(self, x, y, p, arc):
        """Right-hand side, (n, M)."""
        return self._call(x, y, p, arc)

    def f_jac(self, x, y, p, arc):
        """Right-hand side and its Jacobians in engine layout (M first)."""
        combined = getattr(self.fun_jac, "f_and_jac", None)
        if combined is not None:  # f and its Jacobian from one call (e.g. time_scaled)
            self.ncalls += 1
            self.ncols += x.shape[0]
            self.njac += 1
            f, dfdy, dfdp = _user_call("fun_jac", combined, *_args(self.multiarc, self.k, x, y, p, arc))
            return (np.asarray(f, float), np.asarray(dfdy, float).transpose(2, 0, 1),
                    np.asarray(dfdp, float).reshape(self.n, self.k, -1).transpose(2, 0, 1))
        if self.fun_jac is not None:
            f = self._call(x, y, p, arc)
            self.njac += 1
            out = _user_call("fun_jac", self.fun_jac, *_args(self.multiarc, self.k, x, y, p, arc))
            if self.k:
                dfdy, dfdp = out
                dfdp = np.moveaxis(np.asarray(dfdp, float), 2, 0)
            else:
                dfdy = out
                dfdp = np.zeros((x.shape[0], self.n, 0))
            return f, np.moveaxis(np.asarray(dfdy, float), 2, 0), dfdp
        return self.f_jac_fd(x, y, p, arc)

    def f_jac_fd(self, x, y, p, arc):
        """Central-difference ``f``, ``df_dy``, ``df_dp`` (one call for f and df_dy)."""
        f, dfdy, dfdp = fd_jacobian(self._call, x, y, p, arc, self.p_free, blocks=self.blocks)
        return f, dfdy.transpose(2, 0, 1), dfdp.transpose(2, 0, 1)


def fd_jacobian(call, x, y, p, arc, p_free, blocks=None):
    """``f`` (n, M), ``df_dy`` (n, n, M), ``df_dp`` (n, k, M) by central differences.

    ``call(x, y, p, arc) -> (n, cols)``.  ``f`` and ``df_dy`` come from one call on
    ``(1 + 2 n) M`` columns (step ``eps^(1/3) max(1, |y|)``); each parameter in
    ``p_free`` costs two calls on ``M`` columns (the others get zero columns).
    ``blocks`` (``ode_blocks``): ``n // blocks`` independent subsystems; the call is on
    ``(1 + 2 blocks) M`` columns, copy ``j`` moving state ``j`` of every block, and ``df_dy``
    is zero outside the diagonal blocks.
    """
    n, M = y.shape
    d = FD_STEP * np.maximum(1.0, np.abs(y))  # (n, M)
    if blocks:
        return _grouped_fd_jacobian(call, x, y, p, arc, p_free, blocks, d)
    c = 2 * n + 1
    # the columns (n, c, M) live at the start of one buffer with room for two strided views:
    # yb[i, 1 + i, :] (the "+" columns) and yb[i, 1 + n + i, :] (the "-" columns) are rows of
    # stride (c + 1) M, so the steps are added by plain slicing instead of fancy indexing
    buf = np.empty((n + 1) * M + n * (c + 1) * M)
    yb = buf[:n * c * M].reshape(n, c, M)
    yb[:] = y[:, None, :]
    plus = buf[M:M + n * (c + 1) * M].reshape(n, (c + 1) * M)[:, :M]
    minus = buf[(n + 1) * M:].reshape(n, (c + 1) * M)[:, :M]
    plus += d
    minus -= d
    dd = plus - minus  # exactly representable steps, (n, M)
    xb = np.empty((c, M))
    xb[:] = x
    xb = xb.reshape(-1)
    ab = None
    if arc is not None:
        ab = np.empty((c, M), dtype=np.asarray(arc).dtype)
        ab[:] = arc
        ab = ab.reshape(-1)
    fb = np.asarray(call(xb, yb.reshape(n, -1), p, ab), float).reshape(n, c, M)
    f = fb[:, 0, :]
    dfdy = (fb[:, 1:n + 1, :] - fb[:, n + 1:, :]) / dd[None, :, :]
    return f, dfdy, _fd_parameters(call, x, y, p, arc, p_free)


def _grouped_fd_jacobian(call, x, y, p, arc, p_free, b, d):
    """:func:`fd_jacobian` of ``n // b`` independent subsystems of ``b`` states (steps ``d`` (n, M))."""
    n, M = y.shape
    c = 2 * b + 1
    i = np.arange(n)
    j = i % b  # the copy that moves state i
    yb = np.repeat(y[:, None, :], c, axis=1)  # (n, c, M)
    yb[i, 1 + j] += d
    yb[i, 1 + b + j] -= d
    dd = yb[i, 1 + j] - yb[i, 1 + b + j]  # exactly representable steps, (n, M)
    xb = np.repeat(np.asarray(x, float)[None, :], c, axis=0).reshape(-1)
    ab = None if arc is None else np.repeat(np.asarray(arc)[None, :], c, axis=0).reshape(-1)
    fb = np.asarray(call(xb, yb.reshape(n, -1), p, ab), float).reshape(n, c, M)
    f = fb[:, 0, :]
    D = fb[:, 1:b + 1] - fb[:, b + 1:]  # (n, b, M): row a, copy j
    cols = (i // b)[:, None] * b + np.arange(b)[None, :]  # (n, b): the columns of row a's block
    dfdy = np.zeros((n, n, M))
    dfdy[i[:, None], cols] = D / dd[cols]
    return f, dfdy, _fd_parameters(call, x, y, p, arc, p_free)


def _fd_parameters(call, x, y, p, arc, p_free):
    """Central-difference ``df_dp`` (n, k, M): two calls per parameter in ``p_free``."""
    n, M = y.shape
    dfdp = np.zeros((n, np.size(p), M))
    for q in p_free:
        dq = FD_STEP * max(1.0, abs(p[q]))
        pp = np.array(p, float)
        pp[q] += dq
        pm = np.array(p, float)
        pm[q] -= dq
        dfdp[:, q, :] = (np.asarray(call(x, y, pp, arc), float) - np.asarray(call(x, y, pm, arc), float)) \
            / (pp[q] - pm[q])
    return dfdp


class FlowDifferences:
    """The sensitivities of the segment flows by central differences of the flow itself.

    In place of the variational equations (``Phi' = f_y Phi`` with a finite-difference
    ``f_y`` at every stage and the product ``f_y Phi``), each segment integrates, besides
    its state, perturbed copies of it: started from ``y_0 +- d_j s_j`` (``s_j`` the
    ``j``-th column of the initial sensitivities, ``e_j``, or ``B e_j`` under a singular
    term) and, for each parameter ``fun`` depends on, integrated with ``p +- d_q e_q``
    (``d = FD_STEP max(1, |.|)``).  Every copy takes the steps of the state (whose error
    alone is controlled), so the differences are those of the discrete flow map (internal
    numerical differentiation): ``Phi s_j = (phi(y_0 + d_j s_j) - phi(y_0 - d_j s_j)) /
    (2 d_j)``, error ``O(d^2)`` ~ 1e-11 relative, as the central ``f_y`` of the variational
    equations (forward differences, ~1e-8, would hide a singular shooting matrix:
    ``_linear.singular_below`` is 1e-9).  One call of ``fun`` per stage evaluates the state
    and its ``2 n`` state copies together (``(1 + 2 n) M`` columns), two more per free
    parameter (``M`` columns each).

    Parameters
    ----------
    model : UserModel
    p : (k,) ndarray
        The parameters of the integration.
    p_free : sequence of int
        The parameters ``fun`` depends on (the others get zero sensitivities).
    blocks : int, optional
        ``ode_blocks``: ``n // blocks`` independent subsystems.  Copy ``j`` (of ``2 blocks``)
        then moves state ``j`` of every block at once, and block ``q`` of its difference is
        column ``j`` of ``Phi_q`` (the initial sensitivities must be block diagonal).

    Attributes
    ----------
    g : int
        Copies per segment, the state first: ``1 + 2 (n + len(p_free))`` (``1 + 2 (blocks +
        len(p_free))`` with ``blocks``).
    """

    def __init__(self, model, p, p_free, blocks=None):
        self.model, self.n, self.k = model, model.n, model.k
        self.p = np.asarray(p, float)
        self.p_free = list(p_free)
        self.b = blocks or self.n  # states moved per group of copies (n: one state per copy)
        self.ny = 1 + 2 * self.b  # the copies evaluated by the first call of a stage
        self.g = self.ny + 2 * len(self.p_free)
        self.dp = np.array([FD_STEP * max(1.0, abs(self.p[q])) for q in self.p_free])
        self.pp = []  # the parameters of the parameter copies, in layout order (+, - per parameter)
        for j, q in enumerate(self.p_free):
            for sign in (1.0, -1.0):
                shifted = self.p.copy()
                shifted[q] += sign * self.dp[j]
                self.pp.append(shifted)
        self.dy = None

    def start(self, Z0):
        """The copies' initial states from the standard layout: (M, n + n (n + k)) -> (M, g n).

        ``Z0``: the state, then the initial sensitivities ``S0`` (n, n + k) row-major (the
        layout :meth:`sensitivities` returns).  Layout of a segment's copies: the state, the
        ``n`` copies ``+ d_j s_j``, the ``n`` copies ``- d_j s_j``, then ``+``, ``-`` per parameter.
        """
        n, k, b = self.n, self.k, self.b
        M = Z0.shape[0]
        y0 = Z0[:, :n]
        S0 = Z0[:, n:].reshape(M, n, n + k)
        self.dy = FD_STEP * np.maximum(1.0, np.abs(y0))  # (M, n): one step per state entry
        out = np.empty((M, self.g, n))
        out[:, 0] = y0
        shift = self.dy[:, :, None] * S0[:, :, :n].transpose(0, 2, 1)  # (M, j, n): d_j s_j
        if b < n:  # copy j: the sum of d_j s_j over the blocks' state j
            shift = shift.reshape(M, n // b, b, n).sum(axis=1)
        out[:, 1:b + 1] = y0[:, None, :] + shift
        out[:, b + 1:2 * b + 1] = y0[:, None, :] - shift
        for j, q in enumerate(self.p_free):
            out[:, self.ny + 2 * j] = y0 + self.dp[j] * S0[:, :, n + q]
            out[:, self.ny + 2 * j + 1] = y0 - self.dp[j] * S0[:, :, n + q]
        return out.reshape(M, self.g * n)

    def sensitivities(self, z):
        """The standard layout of the integrated copies ``z`` (M, g n): the state, then
        ``[Phi | G]`` (n, n + k) row-major, ``S[:, a, j] = d y_a / d z_j``; (M, n + n (n + k))."""
        n, k = self.n, self.k
        M = z.shape[0]
        zr = z.reshape(M, self.g, n)
        out = np.zeros((M, n + n * (n + k)))
        out[:, :n] = zr[:, 0]
        S = out[:, n:].reshape(M, n, n + k)
        if self.b < n:
            diagonal_blocks(S[:, :, :n], self.b)[...] = self._phi_blocks(zr, self.dy)
        else:
            S[:, :, :n] = ((zr[:, 1:n + 1] - zr[:, n + 1:2 * n + 1]) / (2.0 * self.dy[:, :, None])).transpose(0, 2, 1)
        for j, q in enumerate(self.p_free):
            c = self.ny + 2 * j
            S[:, :, n + q] = (zr[:, c] - zr[:, c + 1]) / (2.0 * self.dp[j])
        return out

    def _phi_blocks(self, zr, dy):
        """The blocks ``Phi_q`` (M, nb, b, b) of grouped copies ``zr`` (M, g, n) with steps ``dy`` (M, n)."""
        n, b = self.n, self.b
        M = zr.shape[0]
        D = (zr[:, 1:b + 1] - zr[:, b + 1:2 * b + 1]).reshape(M, b, n // b, b)  # (M, copy j, block q, row)
        return D.transpose(0, 2, 3, 1) / (2.0 * dy.reshape(M, n // b, 1, b))

    def growth(self, Z, idx):
        """``||Phi||_inf`` (len(idx),) of the copies ``Z`` (len(idx), g n) of segments ``idx``."""
        n, b = self.n, self.b
        zr = Z.reshape(idx.size, -1, n)
        if b < n:
            return np.abs(self._phi_blocks(zr, self.dy[idx])).sum(axis=3).max(axis=(1, 2))
        Phi_t = (zr[:, 1:n + 1] - zr[:, n + 1:2 * n + 1]) / (2.0 * self.dy[idx][:, :, None])
        return np.abs(Phi_t).sum(axis=1).max(axis=1)  # (Phi_t[:, j, a] = Phi[a, j])

    def rhs(self, a, h, arc):
        """``rhs(tau, Z, idx)`` of :func:`~._rk.integrate_lockstep` for all copies, in normalized time.

        ``a``, ``h``, ``arc`` (M,): start, length and arc of every segment.
        """
        n, g, ny, model, p, pp = self.n, self.g, self.ny, self.model, self.p, self.pp
        M = a.size
        full = (arc, h[:, None], np.repeat(arc, ny), np.repeat(h, ny)[:, None])

        def rhs(tau, Z, idx):
            if idx.size == M:
                ai, hi, (arci, hc, arcr, hr) = a, h, full
            else:
                ai, hi, arci = a[idx], h[idx], arc[idx]
                hc, arcr, hr = hi[:, None], np.repeat(arci, ny), np.repeat(hi, ny)[:, None]
            Mi = idx.size
            x = ai + tau * hi
            Zr = Z.reshape(Mi, g, n)
            f = model.f(np.repeat(x, ny), Zr[:, :ny].reshape(Mi * ny, n).T, p, arcr)  # (n, Mi ny)
            fy = np.multiply(f.T, hr, order="C")  # (Mi ny, n), in normalized time
            if not pp:
                return fy.reshape(Mi, g * n)
            out = np.empty((Mi, g, n))
            out[:, :ny] = fy.reshape(Mi, ny, n)
            for c, pc in enumerate(pp, start=ny):
                np.multiply(model.f(x, Zr[:, c].T, pc, arci).T, hc, out=out[:, c])
            return out.reshape(Mi, g * n)
        return rhs


def speculation_pays(n, k_free):
    """Whether state-only evaluations should integrate :class:`FlowDifferences` copies too:
    at most ``SPECULATIVE_MAX_N`` states and no free parameter (each would add two calls of
    ``fun`` per stage)."""
    return n <= SPECULATIVE_MAX_N and k_free == 0


class BoundaryConditions:
    """Adapter for ``bc`` / ``bc_jac``.

    ``bc(ya, yb)``, ``bc(ya, yb, p)`` or, multi-arc, ``bc(ya, yb, p, ys)`` with
    ``ys`` (n, n_switch) the states at the switching points.  ``jac`` returns
    the derivatives with respect to ``ya``, ``yb``, ``ys`` and ``p`` as arrays
    of shape (r, n), (r, n), (r, n, n_switch), (r, k); analytic when
    ``bc_jac`` is given (``dbc_dya, dbc_dyb[, dbc_dp[, dbc_dys]]``), else
    central differences.
    """

    def __init__(self, bc, bc_jac, n, k, n_switch=None):
        self.bc, self.bc_jac = bc, bc_jac
        self.n, self.k = n, k
        self.multiarc = n_switch is not None
        self.ns = n_switch or 0
        self.ncalls = 0

    def __call__(self, ya, yb, p, ys):
        self.ncalls += 1
        try:  # _user_call and _args inlined: 2 (2 n + k) calls per finite-difference Jacobian
            if self.multiarc:
                out = self.bc(ya, yb, p, ys)
            elif self.k:
                out = self.bc(ya, yb, p)
            else:
                out = self.bc(ya, yb)
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:  # noqa: BLE001 - reported as a solver outcome
            raise UserFunctionError("bc", exc) from exc
        return np.asarray(out, dtype=float).reshape(-1)

    def jac(self, ya, yb, p, ys, r0=None):
        """Derivatives (dya, dyb, dys, dp) of the residual vector."""
        n, k, ns = self.n, self.k, self.ns
        if self.bc_jac is not None:
            out = _user_call("bc_jac", self.bc_jac, *_args(self.multiarc, k, ya, yb, p, ys))
            out = [np.asarray(o, dtype=float) for o in out]
            r = out[0].shape[0]
            dya, dyb = out[0], out[1]
            dp = out[2] if k else np.zeros((r, 0))
            dys = out[3] if self.multiarc else np.zeros((r, n, 0))
            return dya, dyb, dys.reshape(r, n, ns), dp.reshape(r, k)
        w0 = np.concatenate([ya, yb, ys.T.reshape(-1), p])

        def split(w):
            return w[:n], w[n:2 * n], w[2 * n + n * ns:], w[2 * n:2 * n + n * ns].reshape(ns, n).T

        cols = []
        for j in range(w0.size):
            dj = FD_STEP * max(1.0, abs(w0[j]))
            wp = w0.copy()
            wp[j] += dj
            wm = w0.copy()
            wm[j] -= dj
            cols.append((self(*split(wp)) - self(*split(wm))) / (wp[j] - wm[j]))
        D = np.array(cols).T
        r = D.shape[0]
        return (D[:, :n], D[:, n:2 * n], D[:, 2 * n:2 * n + n * ns].reshape(r, ns, n).transpose(0, 2, 1),
                D[:, 2 * n + n * ns:])


def check_fun_output(f, n, M, name="fun"):
    """Raise InputError unless ``f`` has shape (n, M)."""
    if f.shape != (n, M):
        raise InputError(name, f"returned shape {f.shape}", f"(n, m) = ({n}, {M})")
