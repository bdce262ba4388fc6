"""The shooting Jacobian assembled from the segments' sensitivities and the boundary derivatives.

Layout (:mod:`._shooting`'s block picture): rows ``i n .. i n + n - 1`` are the continuity
defects of segment ``i`` (``Phi_i`` on the columns of node ``i``, ``-I`` on those of node
``i + 1``, ``G_i`` on the parameter columns), the last ``n + k`` rows the boundary conditions
(``B_a``, ``B_b``, ``B_s`` on the columns of the first, last and switching nodes, ``B_p`` on the
parameters; blocks on a shared column summed).  Sparse (CSC, its structure computed once per
geometry) or dense for small systems; with ``ode_blocks`` only the diagonal blocks of each
``Phi_i`` are stored (:mod:`._blocks`).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import _blocks, _linear

__all__ = ["sparse_pattern", "sparse_jacobian", "dense_jacobian"]


def sparse_pattern(n, k, m, switch_nodes, blocks=None):
    """The CSC structure of the shooting Jacobian of ``m`` nodes, ``n`` states, ``k`` parameters.

    Returns ``(order, slot, nnz, indices, indptr)``: the entries in :func:`sparse_jacobian`'s
    order sorted into (column, row) order (``order``), each entry's slot among the ``nnz``
    distinct positions (duplicates are summed), and the CSC ``indices`` and ``indptr``.
    """
    M = m - 1
    i, a, b = np.meshgrid(np.arange(M), np.arange(n), np.arange(n), indexing="ij")
    if blocks:  # only the diagonal blocks of every Phi_i (the order of sparse_jacobian's Phi[:, mask])
        mask = np.broadcast_to(_blocks.block_mask(n, blocks), i.shape)
        i, a, b = i[mask], a[mask], b[mask]
    r_phi, c_phi = (i * n + a).ravel(), (i * n + b).ravel()
    i2, a2 = np.meshgrid(np.arange(M), np.arange(n), indexing="ij")
    r_id, c_id = (i2 * n + a2).ravel(), ((i2 + 1) * n + a2).ravel()
    i3, a3, q3 = np.meshgrid(np.arange(M), np.arange(n), np.arange(k), indexing="ij")
    r_g, c_g = (i3 * n + a3).ravel(), (n * m + q3).ravel()
    cols = [np.arange(n), n * (m - 1) + np.arange(n)]
    cols += [n * node + np.arange(n) for node in switch_nodes]
    cols.append(n * m + np.arange(k))
    bcols = np.concatenate(cols)
    rb, cb = np.meshgrid(n * M + np.arange(n + k), bcols, indexing="ij")
    rows = np.concatenate([r_phi, r_id, r_g, rb.ravel()])
    cols = np.concatenate([c_phi, c_id, c_g, cb.ravel()])
    N = n * m + k
    key = cols * N + rows  # entry order -> (column, row) order
    order = np.argsort(key, kind="stable")
    uniq, slot = np.unique(key[order], return_inverse=True)
    indptr = np.searchsorted(uniq // N, np.arange(N + 1)).astype(np.int32)
    return order, slot, uniq.size, (uniq % N).astype(np.int32), indptr


def sparse_jacobian(Phi, G, bc_blocks, n, k, m, pattern, blocks=None):
    """The sparse (CSC) shooting Jacobian, (N, N), ``N = n m + k``.

    ``Phi`` (m - 1, n, n), ``G`` (m - 1, n, k); ``bc_blocks`` = ``(dya, dyb, dys, dp)`` with shapes
    (n + k, n), (n + k, n), (n + k, n, n_switch), (n + k, k); ``pattern``: :func:`sparse_pattern`
    of the same geometry (and ``blocks``).
    """
    dya, dyb, dys, dp = bc_blocks
    N = n * m + k
    bc = [dya, dyb] + [dys[:, :, j] for j in range(dys.shape[2])] + [dp]
    phi = Phi[:, _blocks.block_mask(n, blocks)] if blocks else Phi
    data = np.concatenate([phi.ravel(), np.full((m - 1) * n, -1.0), G.ravel(), np.concatenate(bc, axis=1).ravel()])
    order, slot, nnz, indices, indptr = pattern
    vals = np.bincount(slot, weights=data[order], minlength=nnz)
    return sp.csc_matrix((vals, indices, indptr), shape=(N, N))


def dense_jacobian(Phi, G, bc_blocks, n, k, m, switch_nodes):
    """The Jacobian of :func:`sparse_jacobian` as a dense :class:`~._linear.DenseJacobian`: the
    same entries (boundary blocks on a shared column summed, as the sparse assembly does)."""
    dya, dyb, dys, dp = bc_blocks
    M, N = m - 1, n * m + k
    J = np.zeros((N, N))
    i = np.arange(M)
    J[:n * M, :n * M].reshape(M, n, M, n)[i, :, i, :] = Phi  # the diagonal blocks Phi_i
    J.reshape(-1)[n + np.arange(n * M) * (N + 1)] = -1.0  # -I right of them
    J[:n * M, n * m:] = G.reshape(n * M, k)
    B = J[n * M:]
    B[:, :n] += dya
    B[:, n * (m - 1):n * m] += dyb
    for j, node in enumerate(switch_nodes):
        B[:, n * node:n * (node + 1)] += dys[:, :, j]
    B[:, n * m:] += dp
    return J.view(_linear.DenseJacobian)
