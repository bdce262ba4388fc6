"""LU of the shooting Jacobian with a condition estimate, least squares when singular.

Systems of at most :data:`DENSE_MAX` unknowns are factored dense (LAPACK
``getrf``, ``gecon``): for the small problems of scipy's interface the sparse
machinery (CSC conversion, SuperLU, Hager's estimate with its eight triangular
solves) costs several times the arithmetic.  Larger systems, the cruise
problems among them, use the sparse LU (SuperLU) unchanged.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from scipy.linalg import lapack

__all__ = ["LinearSolver", "DenseLU", "DenseJacobian", "factored", "singular_below", "DENSE_MAX"]

#: largest system (unknowns) factored dense; above it the sparse LU is faster (and dense
#: LU time grows as N^3: 120 unknowns ~0.7 ms dense against ~3 ms sparse, 300 about even)
#: (the shooting Jacobian of such a system is assembled dense too, :class:`DenseJacobian`)
DENSE_MAX = 150


class DenseJacobian(np.ndarray):
    """A shooting Jacobian of at most :data:`DENSE_MAX` unknowns, assembled dense.

    A plain ``(N, N)`` float array that also answers the one method of the sparse
    matrices its callers use, ``toarray()``; the results of arithmetic on it are
    plain arrays (so the type does not spread into steps and iterates).
    """

    def toarray(self):
        return np.asarray(self)

    def __array_wrap__(self, arr, context=None, return_scalar=False):
        arr = np.asarray(arr)
        return arr[()] if return_scalar else arr


def jacobian_values(J):
    """The stored values of a shooting Jacobian (sparse: its ``data``; dense: the array)."""
    return J.data if sp.issparse(J) else np.asarray(J)


class DenseLU:
    """Dense LU (LAPACK ``getrf``) of a small shooting Jacobian with LAPACK's 1-norm ``rcond``.

    Same interface as :class:`LinearSolver` (``singular``, ``rcond``, ``solve``).

    Parameters
    ----------
    J : (N, N) sparse matrix or ndarray
    rcond_min : float
        Reciprocal condition number below which ``J`` counts as singular.
    """

    def __init__(self, J, rcond_min=1e-14):
        self.J = J
        self.A = J.toarray() if sp.issparse(J) else np.asarray(J, dtype=float)  # getrf copies
        self.singular, self.rcond = True, 0.0
        lu, piv, info = lapack.dgetrf(self.A)
        self.lu = (lu, piv)
        if info != 0:  # exactly singular (info > 0) or a bad argument
            return
        anorm = float(np.abs(self.A).sum(axis=0).max())
        if anorm > 0 and np.all(np.isfinite(lu)):
            rc, info = lapack.dgecon(lu, anorm, norm="1")
            self.rcond = float(rc) if info == 0 else 0.0
        self.singular = not (self.rcond > rcond_min)

    def solve(self, rhs):
        """``J^{-1} rhs`` for ``rhs`` (N,) (the minimum-norm least-squares solution when singular)."""
        if self.singular:  # as the sparse solver: LSQR, whose iteration limit regularizes
            return _lsqr(self.A, rhs)
        x, _info = lapack.dgetrs(self.lu[0], self.lu[1], rhs)
        return x


def _lsqr(A, rhs):
    """The minimum-norm least-squares solution of ``A x = rhs`` by LSQR (at most ``10 N``
    iterations, whose limit regularizes); its floating-point warnings on a badly scaled singular
    system stay inside the engine (the iteration judges the step it gets)."""
    with np.errstate(all="ignore"):
        return spl.lsqr(A, rhs, atol=1e-15, btol=1e-15, iter_lim=10 * A.shape[0])[0]


def factored(J, rcond_min=1e-14):
    """The factorization of the shooting Jacobian ``J``: :class:`DenseLU` for at most
    :data:`DENSE_MAX` unknowns, else the sparse :class:`LinearSolver`."""
    if J.shape[0] <= DENSE_MAX:
        return DenseLU(J, rcond_min)
    return LinearSolver(J, rcond_min)


class LinearSolver:
    """Sparse LU (SuperLU) of the shooting Jacobian with a 1-norm condition estimate.

    Singular matrices get minimum-norm least-squares solutions (LSQR) instead.
    A matrix counts as singular when ``rcond < rcond_min``; the solver passes
    ``10 rtol``: a Jacobian from an integration accurate to ``rtol`` cannot
    tell a smaller reciprocal condition number from zero.

    Parameters
    ----------
    J : (N, N) sparse matrix or ndarray
        The shooting Jacobian.
    rcond_min : float
        Reciprocal 1-norm condition number below which ``J`` counts as singular.
    """

    def __init__(self, J, rcond_min=1e-14):
        self.J = J if sp.isspmatrix_csc(J) else sp.csc_matrix(J)
        self.singular = False
        self.rcond = 0.0
        try:
            self.lu = spl.splu(self.J)
        except RuntimeError:  # "Factor is exactly singular"
            self.lu, self.singular = None, True
            return
        with np.errstate(all="ignore"):
            inv_norm = self._inverse_norm_estimate()
        anorm = float(np.abs(self.J).sum(axis=0).max())
        if np.isfinite(inv_norm) and inv_norm > 0 and anorm > 0:
            self.rcond = 1.0 / (anorm * inv_norm)
        self.singular = not (self.rcond > rcond_min)

    def _inverse_norm_estimate(self, iterations=4):
        """Hager's estimate of ``||J^{-1}||_1`` (Higham, *Accuracy and Stability*, Alg. 15.1)."""
        N = self.J.shape[0]
        v = np.full(N, 1.0 / N)
        est = 0.0
        for _ in range(iterations):
            y = self.lu.solve(v)
            est_new = float(np.abs(y).sum())
            if not np.isfinite(est_new):
                return np.inf
            zeta = np.where(y >= 0, 1.0, -1.0)
            zz = self.lu.solve(zeta, trans="T")
            j = int(np.argmax(np.abs(zz)))
            if est_new <= est or abs(zz[j]) <= zz @ v:
                return max(est, est_new)
            est = est_new
            v = np.zeros(N)
            v[j] = 1.0
        return est

    def solve(self, rhs):
        """``J^{-1} rhs`` for ``rhs`` (N,) (the minimum-norm least-squares solution when singular)."""
        if self.singular:
            return _lsqr(self.J, rhs)
        return self.lu.solve(rhs)


def singular_below(rtol):
    """The reciprocal condition number below which a Jacobian from an integration at ``rtol``
    counts as singular: ``10 min(rtol, 1e-10)`` (at least 1e-14).

    A looser integration does not make a well-posed but ill-conditioned shooting
    matrix (a boundary layer cut into many growing segments) singular: its
    Newton step is still a contraction, which the monotonicity test checks.
    """
    return max(1e-14, 10.0 * min(rtol, 1e-10))
