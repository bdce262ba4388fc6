"""The dogleg trust-region step, the least-squares globalization of the Newton iteration.

Powell's dogleg on ``|F|^2 / 2`` (Nocedal and Wright, *Numerical Optimization*,
2nd ed., Sec. 4.1) in the scaled unknowns ``u = z w``, ``w = 1 / (1 + |z|)``:
the Newton step when it fits the trust radius, else the point where the path
from the Cauchy point to the Newton step leaves the region.
"""
from __future__ import annotations

import numpy as np

__all__ = ["dogleg_point", "updated_radius"]


def dogleg_point(J, F, dz, w, radius):
    """The dogleg step in the scaled unknowns.

    Parameters
    ----------
    J : (N, N) sparse matrix
        Jacobian of ``F`` with respect to ``z`` (with respect to ``u`` it is ``J diag(1/w)``).
    F : (N,) ndarray
        Residual.
    dz : (N,) ndarray
        Newton step ``-J^{-1} F``.
    w : (N,) ndarray
        Scaling, ``1 / (1 + |z|)``.
    radius : float
        Trust radius in the scaled 2-norm.

    Returns
    -------
    us : (N,) ndarray
        The step in the scaled unknowns (``us / w`` in ``z``).
    full : bool
        True when it is the Newton step.
    """
    un = dz * w
    g = (J.T @ F) / w
    Jg = J @ (g / w)
    if float(np.linalg.norm(un)) <= radius:
        return un, True
    alpha = float(g @ g) / max(float(Jg @ Jg), 1e-300)
    uc = -alpha * g  # the Cauchy point
    nuc = float(np.linalg.norm(uc))
    if nuc >= radius:
        return -radius * g / max(float(np.linalg.norm(g)), 1e-300), False
    d = un - uc
    a, b, c = float(d @ d), 2.0 * float(uc @ d), nuc * nuc - radius * radius
    t = (-b + np.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a) if a > 0 else 0.0
    return uc + t * d, False


def updated_radius(radius, rho, step_norm):
    """The radius after a step of scaled length ``step_norm`` with ratio ``rho`` of actual to
    predicted reduction: a quarter of the step below ``rho = 1/4``, doubled above ``3/4`` when
    the step reached the boundary."""
    if rho < 0.25:
        return 0.25 * min(radius, step_norm)
    if rho > 0.75 and step_norm >= 0.99 * radius:
        return 2.0 * radius
    return radius
