"""Deuflhard's damped Newton arithmetic: scaled norms, the natural monotonicity test, the damping prediction.

P. Deuflhard, *Newton Methods for Nonlinear Problems* (Springer, 2004), Sec. 3.3 (the
natural monotonicity test and the damping strategy of NLEQ-RES/ERR) and Sec. 2.1 (the local
convergence region ``h_0 = 2 theta < 1`` of the ordinary Newton iteration).  Used by
:mod:`._newton`; pure functions of scalars and vectors.
"""
from __future__ import annotations

import numpy as np

__all__ = ["THETA_LOCAL", "_wnorm", "_scaled", "_monotone", "_damping_prediction"]

#: a full Newton step whose contraction ``theta`` is at most this is accepted whatever the residual
#: does: Deuflhard's local convergence region of the ordinary Newton iteration (``h_0 = 2 theta < 1``),
#: where a residual that grows only reflects an ill-conditioned Jacobian
THETA_LOCAL = 0.5


def _wnorm(v, w):
    """Root-mean-square norm of ``v * w`` (the scaled norm of the monotonicity test)."""
    return float(np.sqrt(np.mean((v * w) ** 2))) if v.size else 0.0


def _scaled(dz, w):
    """The scaled correction ``max |dz| w`` (``w = 1 / (1 + |z|)``) of the convergence tests; 0 if empty."""
    return float(np.max(np.abs(dz) * w)) if dz.size else 0.0


def _monotone(theta, lam, nFt, nF, growth):
    """Deuflhard's natural monotonicity test ``theta <= 1 - lam/4`` (guarded against an
    exploding residual ``|F_t| > growth |F|``, except for a full step with ``theta <= THETA_LOCAL``),
    or the residual decrease ``|F_t| <= (1 - lam/4) |F|`` (guarded against a wild simplified
    correction ``theta > growth``)."""
    tame = nFt <= growth * nF or (lam == 1.0 and theta <= THETA_LOCAL)
    return (theta <= 1.0 - lam / 4.0 and tame) or \
        (nFt <= (1.0 - lam / 4.0) * nF and theta <= growth)


def _damping_prediction(lam, ndz, dzb, dz, w):
    """The next damping factor: Deuflhard's ``lam^2 |dz| / (2 |dz_bar - (1 - lam) dz|)``,
    kept within ``[lam / 10, lam / 2]``."""
    pred = lam * lam * ndz / (2.0 * max(_wnorm(dzb - (1.0 - lam) * dz, w), 1e-300))
    return max(0.1 * lam, min(0.5 * lam, pred))
