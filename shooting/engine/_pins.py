"""Boundary conditions on one entry of ``y(a)`` or ``y(b)`` satisfied exactly.

A condition such as ``y_j(a) = 0`` is met by the Newton iteration only to the
rounding of the linear solve (``1e-16``); one scalar Newton step on that row
alone, ``z_j -= g_r / c`` (``c`` its only non-zero derivative), makes an exactly
representable boundary value exact, as a collocation solver that eliminates
such rows does (scipy's ``test_big_problem`` asserts ``y(0) == 0``).
"""
from __future__ import annotations

import numpy as np

from ._model import UserFunctionError

__all__ = ["pinned", "pins_of"]

#: the largest relative step taken: the rows are pinned only at rounding level
PIN_STEP_MAX = 1e-10


def pinned(sh, z):
    """``z`` (N,) with each one-variable boundary row of ``sh.pins`` satisfied exactly.

    Only when the step is at rounding level (``|g_r / c| <= PIN_STEP_MAX (1 + |z_j|)``)
    and ``sh.pin_boundary`` is set (scipy's meaning of ``tol``); otherwise ``z`` itself.
    """
    if not (sh.pin_boundary and sh.pins is not None):
        return z
    rows, cols, coef = sh.pins
    n = sh.n
    Y, p = sh.unpack(z)
    ys = Y[:, sh.geom.switch_nodes] if sh.geom.n_switch else np.zeros((n, 0))
    try:
        with np.errstate(all="ignore"):
            g = np.asarray(sh.bc(Y[:, 0], Y[:, -1], p, ys), float)[rows]
    except UserFunctionError:
        return z
    delta = g / coef
    small = np.isfinite(delta) & (np.abs(delta) <= PIN_STEP_MAX * (1.0 + np.abs(z[cols])))
    if not np.any(small) or not np.any(delta[small]):
        return z
    z = z.copy()
    z[cols[small]] -= delta[small]
    return z


def pins_of(n, m, dya, dyb, dys, dp):
    """The one-variable rows of a boundary Jacobian: ``(rows, columns of z, coefficients)``.

    ``dya``, ``dyb`` (r, n), ``dys`` (r, n, n_switch), ``dp`` (r, k); a row qualifies
    when its only non-zero is in ``dya`` or ``dyb`` (one row per entry of z).
    """
    blocks = np.concatenate([dya, dyb] + [dys[:, :, j] for j in range(dys.shape[2])] + [dp], axis=1)
    nz = blocks != 0
    rows = np.flatnonzero(nz.sum(axis=1) == 1)
    at = np.argmax(nz[rows], axis=1)
    keep = at < 2 * n
    rows, at = rows[keep], at[keep]
    cols = np.where(at < n, at, n * (m - 1) + at - n)
    coef = blocks[rows, at]
    _, first = np.unique(cols, return_index=True)
    return rows[first], cols[first], coef[first]
