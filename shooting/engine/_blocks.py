"""Decoupled subsystems: the variational equations and the shooting Jacobian block by block.

An ODE of ``n = nb b`` states that is ``nb`` independent subsystems of ``b`` consecutive
states each (``solve_bvp(..., ode_blocks=b)``: ``df_i/dy_j = 0`` unless states ``i`` and ``j``
lie in the same block, e.g. the stacked arcs of a multi-phase problem, every arc a copy of
the state on a common normalized grid) has a block-diagonal transition matrix on every
segment.  Then

* the variational equations carry ``nb`` blocks ``Phi_q`` (b, b) instead of ``Phi`` (n, n):
  ``dPhi_q/dx = (f_y)_qq Phi_q``, ``n b`` entries instead of ``n^2``, and the product costs
  ``n b^2`` instead of ``n^3`` per stage; the parameter sensitivities ``G`` (n, k) keep their
  shape (``dG/dx = blockdiag(f_y) G + f_p``);
* finite differences need ``2 b`` perturbed copies instead of ``2 n``: copy ``j`` moves
  state ``j`` of every block at once (the grouping of Curtis, Powell and Reid, *J. Inst. Maths
  Applics* 13, 1974), since no block sees another's perturbation;
* the sparse shooting Jacobian stores only the diagonal blocks of each ``Phi_i``.

Layout of a segment's augmented state in block form (what :func:`from_standard` builds and
:func:`expanded` turns into the standard one): the state (n), the blocks ``Phi_q`` (nb, b, b)
row-major, then ``G`` (n, k) row-major.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["check_blocks", "block_mask", "from_standard", "expanded", "diagonal_blocks", "growth_measure",
           "off_block_size", "variational_rhs"]


def check_blocks(ode_blocks, n):
    """``ode_blocks`` checked against the state dimension ``n``: an int dividing ``n``, or None.

    ``ode_blocks == n`` (one block) is the ordinary dense case and returns None.
    """
    if ode_blocks is None:
        return None
    try:
        b = int(ode_blocks)
    except (TypeError, ValueError):
        raise InputError("ode_blocks", f"{ode_blocks!r} is not an integer",
                         f"a divisor of n = {n} (the size of each independent subsystem)") from None
    if b != ode_blocks or b < 1 or n % b:
        raise InputError("ode_blocks", f"{ode_blocks!r} does not divide the {n} states into equal blocks",
                         f"a divisor of n = {n} (the size of each independent subsystem)")
    return None if b == n else b


def block_mask(n, b):
    """(n, n) bool: True on the diagonal blocks of size ``b``."""
    q = np.arange(n) // b
    return q[:, None] == q[None, :]


def from_standard(Z0, n, k, b):
    """The block form (M, n + n b + n k) of augmented states in the standard layout
    ``Z0`` (M, n + n (n + k)) (state, then ``[Phi | G]`` (n, n + k) row-major) whose
    ``Phi`` is block diagonal (the entries outside the blocks are dropped)."""
    M = Z0.shape[0]
    S0 = Z0[:, n:].reshape(M, n, n + k)
    Z = np.empty((M, n + n * b + n * k))
    Z[:, :n] = Z0[:, :n]
    Z[:, n:n + n * b].reshape(M, n // b, b, b)[...] = diagonal_blocks(S0[:, :, :n], b)
    Z[:, n + n * b:].reshape(M, n, k)[...] = S0[:, :, n:]
    return Z


def diagonal_blocks(J, b):
    """The diagonal blocks of ``J`` (M, n, n) as a view (M, nb, b, b), writable when ``J`` is
    (block ``q`` starts at ``J[:, q b, q b]``: the stride of ``q`` is that of one row and one
    column together)."""
    M, n = J.shape[0], J.shape[1]
    s0, s1, s2 = J.strides
    return np.lib.stride_tricks.as_strided(J, shape=(M, n // b, b, b), strides=(s0, b * (s1 + s2), s1, s2),
                                           writeable=J.flags.writeable)


def expanded(Z, n, k, b):
    """The standard layout (M, n + n (n + k)) of block-form states ``Z`` (M, n + n b + n k)."""
    M = Z.shape[0]
    nb = n // b
    out = np.zeros((M, n + n * (n + k)))
    out[:, :n] = Z[:, :n]
    S = out[:, n:].reshape(M, n, n + k)
    diagonal_blocks(S[:, :, :n], b)[...] = Z[:, n:n + n * b].reshape(M, nb, b, b)
    S[:, :, n:] = Z[:, n + n * b:].reshape(M, n, k)
    return out


def growth_measure(Z, n, b):
    """``||Phi||_inf`` of block-form states ``Z`` (M, ...): the largest absolute row sum, (M,)."""
    M = Z.shape[0]
    blocks = Z[:, n:n + n * b].reshape(M, n, b)  # row a of block a // b: its b entries
    return np.abs(blocks).sum(axis=2).max(axis=1)


def off_block_size(J, b):
    """Largest ``|J|`` outside the diagonal blocks of ``J`` (M, n, n), 0.0 when empty."""
    n = J.shape[1]
    off = J[:, ~block_mask(n, b)]
    return float(np.max(np.abs(off))) if off.size else 0.0


def variational_rhs(model, sub, p, n, k, b):
    """``rhs(tau, Z, idx)`` of the lockstep integrator for block-form states ``Z`` (len(idx),
    n + n b + n k): ``dPhi_q = (f_y)_qq Phi_q`` for the ``n // b`` diagonal blocks,
    ``dG = blockdiag(f_y) G + f_p``, all in the normalized time of each segment.

    ``model``: the wrapped user model (``f_jac`` in engine layout); ``sub(idx) -> (a, h, h[:, None],
    arc)`` of the segments ``idx`` (start, length, arc); ``p`` (k,).
    """
    nb, nbb = n // b, n * b

    def rhs(tau, Z, idx):
        ai, hi, hci, arci = sub(idx)
        Mi = idx.size
        f, J, Jp = model.f_jac(ai + tau * hi, Z[:, :n].T, p, arci)
        Jb = np.ascontiguousarray(diagonal_blocks(J, b))  # (Mi, nb, b, b)
        out = np.empty_like(Z)
        np.multiply(f.T, hci, out=out[:, :n])
        dPhi = Jb @ Z[:, n:n + nbb].reshape(Mi, nb, b, b)
        np.multiply(dPhi.reshape(Mi, nbb), hci, out=out[:, n:n + nbb])
        if k:
            dG = (Jb @ Z[:, n + nbb:].reshape(Mi, nb, b, k)).reshape(Mi, n, k) + Jp
            np.multiply(dG.reshape(Mi, n * k), hci, out=out[:, n + nbb:])
        return out
    return rhs
