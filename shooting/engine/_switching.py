"""Interior switching points of multi-arc problems: the initial geometry and admissible steps.

The switching points ``s_j = p[switches[j]]`` become nodes (docs/engine.md,
"Multi-arc problems"); Newton and dogleg steps are shortened so that every arc
keeps at least a tenth of its length, and the fallback refuses iterates whose
switching points are out of order.
"""
from __future__ import annotations

import numpy as np

from ._shooting import Geometry

__all__ = ["initial_geometry", "merge_switch_nodes", "switch_limiter", "arcs_ordered"]


def merge_switch_nodes(x, y, s):
    """Nodes containing the switching points ``s`` (snapped or inserted, y interpolated).

    Parameters
    ----------
    x : (m,) ndarray
        Nodes.
    y : (n, m) ndarray
        States at the nodes.
    s : (n_switch,) ndarray
        Switching points inside ``(x[0], x[-1])``.

    Returns
    -------
    x : (m',) ndarray
        A node within ``1e-9 (x[-1] - x[0])`` of a switching point is moved onto
        it, else the point is inserted.
    y : (n, m') ndarray
        States there (linear interpolation at inserted nodes).
    """
    x, y = x.copy(), y.copy()
    span = x[-1] - x[0]
    for sj in s:
        i = int(np.argmin(np.abs(x - sj)))
        if abs(x[i] - sj) <= 1e-9 * span and 0 < i < x.size - 1:
            x[i] = sj
            continue
        j = int(np.searchsorted(x, sj))
        yj = np.array([np.interp(sj, x, row) for row in y])
        x = np.insert(x, j, sj)
        y = np.insert(y, j, yj, axis=1)
    return x, y


def initial_geometry(x, y, p, switches):
    """The geometry of the given nodes, switching points made nodes.

    ``switches``: the checked indices into ``p`` (None for a single arc).
    Returns ``(geom, y, p_free, n_switch)``: the :class:`Geometry`, the guess on
    its nodes (n, m'), the indices of ``p`` that ``fun`` may depend on (None: all)
    and the number of switching points.
    """
    if switches is None:
        return Geometry.single(x), y, None, 0
    sw = switches
    xs, ys = merge_switch_nodes(x, y, p[sw])
    order = np.argsort(p[sw])
    geom = Geometry.multiarc(xs, p[sw][order], [sw[i] for i in order])
    return geom, ys, [q for q in range(p.size) if q not in sw], len(sw)


def switch_limiter(sh, z, dz, lam):
    """Largest ``lam' <= lam`` keeping every arc at least 10 % of its length."""
    _, p = sh.unpack(z)
    _, dp = sh.unpack(dz)
    s, ds = sh.geom.s(p), np.concatenate([[0.0], dp[sh.geom.switches], [0.0]])
    L, dL = np.diff(s), np.diff(ds)
    shrink = dL < 0
    if np.any(shrink):
        lam = min(lam, float(np.min(0.9 * L[shrink] / -dL[shrink])))
    return lam


def arcs_ordered(sh, z):
    """Whether the switching points of ``z`` on ``sh`` are strictly increasing."""
    return bool(np.all(np.diff(sh.geom.s(sh.unpack(z)[1])) > 0))
