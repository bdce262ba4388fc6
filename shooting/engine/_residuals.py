"""The relative residual of the dense solution, scipy's ``rms_residuals``.

For the dense output ``sol`` of a solve, ``r(x) = (sol(x, 1) - f(x, sol(x))) /
(1 + |f(x, sol(x))|)`` (component-wise) is the defect of the interpolant: the
amount by which it fails to satisfy the differential equation.  On each
interval ``[x_i, x_{i+1}]`` of the final nodes its root-mean-square value,
normalized by the interval length, is approximated by the 5-point Lobatto rule
(the defect vanishes at the nodes, so only the three interior points count)::

    rms_i = sqrt(0.5 * (32/45 |r(mid)|^2 + 49/90 (|r(x_1)|^2 + |r(x_2)|^2)))

with ``x_{1,2} = mid -+ 0.5 h_i sqrt(3/7)`` and ``|r|^2`` summed over the
components, the definition of :func:`scipy.integrate.solve_bvp`.
"""
from __future__ import annotations

import numpy as np

__all__ = ["lobatto_points", "rms_residuals", "LOBATTO_OFFSET"]

#: interior Lobatto points of the 5-point rule, as offsets from the middle in units of h / 2
LOBATTO_OFFSET = np.sqrt(3.0 / 7.0)
_W_MID, _W_SIDE = 32.0 / 45.0, 49.0 / 90.0


def lobatto_points(x):
    """The three interior Lobatto points of every interval of the nodes ``x`` (m,).

    Returns
    -------
    xq : (3 (m - 1),) ndarray
        ``[x_1 of all intervals, mid of all, x_2 of all]``.
    seg : (3 (m - 1),) int ndarray
        The interval of each point.
    """
    h = np.diff(x)
    mid = x[:-1] + 0.5 * h
    d = 0.5 * h * LOBATTO_OFFSET
    seg = np.arange(h.size)
    return np.concatenate([mid - d, mid, mid + d]), np.tile(seg, 3)


def rms_residuals(sol, rhs, x):
    """RMS of the relative residual of ``sol`` on each interval of ``x``, (m - 1,).

    Parameters
    ----------
    sol : callable
        ``sol(xq, nu) -> (n, len(xq))`` for ``nu`` = 0, 1 (real or complex).
    rhs : callable
        ``rhs(xq, yq, seg) -> (n, len(xq))``: the right-hand side at the points
        ``xq`` (q,) with states ``yq`` (n, q); ``seg`` (q,) their intervals.
    x : (m,) ndarray
        The nodes.
    """
    xq, seg = lobatto_points(x)
    both = getattr(sol, "value_and_derivative", None)  # one search of the steps for both
    yq, dyq = both(xq) if both is not None else (sol(xq, 0), None)
    with np.errstate(all="ignore"):
        f = rhs(xq, yq, seg)
        r = ((sol(xq, 1) if dyq is None else dyq) - f) / (1.0 + np.abs(f))
    r2 = np.sum(np.real(r * np.conj(r)), axis=0).reshape(3, -1)
    return np.sqrt(0.5 * (_W_MID * r2[1] + _W_SIDE * (r2[0] + r2[2])))
