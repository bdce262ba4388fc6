"""Fixed-point (Picard) sweeps over a whole batch, and the discrete solution they give.

Both discretizations (:mod:`.chebyshev`, :mod:`.rk4`) write the integration of the two
states as a fixed point y = step(y) over the whole range and sweep it until it reproduces
itself; members of a batch are frozen individually when converged, so a batch gives exactly
the numbers of one-by-one evaluation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rhs import Nodes

__all__ = ["Solution", "sweeps"]


@dataclass
class Solution:
    """A discrete solution of a batch of B trajectories (node arrays (B, ...)).

    Attributes
    ----------
    nd : Nodes
        The profile at the nodes.
    u, fuel, alpha : ndarray
        Speed state (m/s, or Mach with the printed Mach equation), fuel burned (kg) and
        angle of attack (deg) at the nodes.
    converged, bad, no_trim : ndarray of bool, (B,)
        Sweeps converged; speed not positive or non-finite; an angle of attack out of range.
    sweeps : ndarray of int, (B,)
    weights : ndarray
        Quadrature weights of the nodes (m), for range-means.
    n_points : int
        Integration nodes (or steps) per trajectory.
    """

    nd: Nodes
    u: np.ndarray
    fuel: np.ndarray
    alpha: np.ndarray
    converged: np.ndarray
    bad: np.ndarray
    no_trim: np.ndarray
    sweeps: np.ndarray
    weights: np.ndarray
    n_points: int


def _max_abs(x):
    """Largest |x| of each member (axis 0), (B,)."""
    return np.max(np.abs(x).reshape(x.shape[0], -1), axis=1)


def sweeps(step, y, alpha, max_sweeps, tol, scale):
    """Fixed-point sweeps y <- step(y); members (axis 0) frozen when their update < tol.

    ``step(y, alpha, idx) -> (y_new, alpha_new, bad, no_trim)``; ``y`` is a tuple of arrays
    (B, ...); ``bad`` (speed not positive) stops a member, ``no_trim`` (an angle of attack
    outside its range, clipped) is only recorded: intermediate sweeps may need lift the
    converged trajectory does not.  ``scale`` gives one scale per array of ``y`` for the
    relative update.

    Returns
    -------
    y, alpha, converged (B,), bad (B,), no_trim of the last sweep (B,), sweeps (B,)
    """
    B = y[0].shape[0]
    active = np.ones(B, bool)
    conv = np.zeros(B, bool)
    bad_all = np.zeros(B, bool)
    no_trim = np.zeros(B, bool)
    nsw = np.zeros(B, int)
    for _ in range(max_sweeps):
        idx = np.flatnonzero(active)
        y_new, al_new, bad, nt = step(tuple(v[idx] for v in y), alpha[idx], idx)
        no_trim[idx] = nt
        upd = np.zeros(idx.size)
        for v_old, v_new, sc in zip(y, y_new, scale):
            upd = np.maximum(upd, _max_abs(v_new - v_old[idx]) / sc)
        bad = bad | ~np.isfinite(upd)
        for v, vn in zip(y, y_new):
            v[idx] = vn
        alpha[idx] = al_new
        nsw[idx] += 1
        done = (upd <= tol) | bad
        conv[idx[done & ~bad]] = True
        bad_all[idx[bad]] = True
        active[idx[done]] = False
        if not active.any():
            break
    return y, alpha, conv, bad_all, no_trim, nsw
