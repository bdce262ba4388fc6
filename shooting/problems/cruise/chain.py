"""K consecutive damped periods as one multiple-shooting problem: every arc its own copy of the states.

The damped problem with interior-point conditions (docs/damped.md, "Method").  A chain of K
periods, each a sequence of bang-bang arcs (default coast, burn, coast), from the P5 initial
state: at every cycle boundary r_k the K.E./P.E. ratio equals its value at the start of the
period, which (the initial state being fixed) is K.E./P.E.(0) at every boundary,

    psi_k(x(r_k)) = ke_pe(h, V)(r_k) / ke_pe(0) - 1 = 0,                 (interior points)
    lam~(r_k+) = lam~(r_k-) + mu_k d psi_k / d x~                         (costate jumps)

with the multipliers mu_k unknown.  At the end of the chain the specific energy is prescribed
(e(r_end) = e_f) together with the last period's ratio condition, gamma(r_end) is free
(lam_gamma = 0) or prescribed, m(r_end) free (lam_m = 0).  One period (K = 1) is the
energy-drawdown family of :mod:`.damped`.

**Why stacked arcs.**  The engine's ``switches=`` keeps every state continuous across a
switching point, but the costates jump at a cycle boundary; and the switching points of
different periods move independently.  So each of the A = K a arcs is mapped onto sigma in
[0, 1] with its own length L_j as an unknown parameter, and the A copies of the augmented state
[x~, lam~, z_J, z_M] (10 each) are stacked into one state vector of 10 A components on the
common sigma grid:

    dY_j/dsigma = (L_j / r_ref) F(Y_j, s_j),

F the right-hand side of :class:`~.ocp.CruiseOCP` with r_f = r_ref (so lam~ keeps its meaning
and scaling, and z_J(1) of arc j is its fuel / (J_s r_ref)).  Continuity (states; costates
except for the jumps), Delta = 0 at the switches inside a period, psi_k = 0 at the cycle
boundaries, and the arc lengths are boundary conditions.  The engine sees one single-arc
problem; its Jacobian is block diagonal (:meth:`ChainProblem.f_and_jac` gives it per block).

Count: unknowns 10 A (states at sigma = 0) + A (lengths) + K - 1 (mu); conditions x(0) (4),
state and costate continuity / jumps 8 (A - 1), z_J(0) = z_M(0) = 0 (2 A), one switching or
interior-point condition per junction (A - 1), K length conditions (fixed: each period's
length; free: H~ continuous at each cycle boundary and the total range), 4 terminal: equal.

**Relaxation to the unconstrained problem** (``relax`` t in [0, 1], :mod:`.baselines`): the
interior conditions become (1 - t) psi_k + t mu_k = 0, the terminal ratio condition
(1 - t) psi_end + t T = 0 with T the transversality condition of a free split of e_f into
K.E. and P.E. (lam~_(h,V) parallel to grad e), a prescribed gamma likewise with lam_gamma.
At t = 1 only e(r_end) = e_f remains: the minimum-fuel transfer over the same range.

**Coupling homotopy** (``couple`` u in [0, 1], a seed for K > 1): at every cycle boundary the
next period starts from (1 - u) x0 + u x(r_k-), and the four costate rows become
u (chain row) + (1 - u) (own row), the own rows being this period's end conditions of a single
period, e(r_k-) = e_f, -lam_gamma(r_k-) = 0, -lam_m(r_k-) = 0, and -mu_k dpsi_k/dV~ = 0 (signs
and factor chosen so that no unknown's coefficient passes through zero on the way: mu_k's
in the lam_V row stays -dpsi_k/dV~, lam_gamma(r_k-)'s and lam_m(r_k-)'s stay -1).  At u = 0 the chain
is K independent copies of one period from x0 to e_f (so K copies of the one-period solution
solve it exactly); at u = 1 it is the chain.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import InputError
from ...models.energy import ke_pe_ratio, specific_energy_J_kg
from .ocp import CS_STEP, CruiseOCP

__all__ = ["ChainProblem", "NY", "R_REF_DAMPED_M"]

#: augmented states per arc copy: x~ (4), lam~ (4), z_J, z_M
NY = 10
#: the range scale of the damped problems: the P5 period (Table 5), m
R_REF_DAMPED_M = 1_263_807.0
_FD = np.finfo(float).eps ** (1.0 / 3.0)
#: how the arcs' 10 x 10 Jacobian blocks are formed: "assembled" (:mod:`.jacobian`) or "fd"
#: (central differences, the former way; side-by-side benchmarks)
CHAIN_JACOBIAN = "assembled"


@dataclass(frozen=True)
class ChainProblem:
    """The stacked-arc problem of K damped periods (or its relaxation toward the unconstrained one).

    Parameters
    ----------
    ocp : CruiseOCP
        Varying mass, no energy-level constraint, ``r_f_m = r_ref`` (the range scale).
    throttles : tuple of float
        Throttle of every arc, in order (length A).
    period_of_arc : tuple of int
        Period index of every arc (nondecreasing, 0 .. K - 1).
    x0 : tuple
        Initial (h m, V m/s, gamma rad, m kg).
    e_final_J_kg : float
        Specific energy prescribed at the end of the chain.
    gamma_final_rad : float or None
        gamma at the end of the chain (None: free, lam_gamma = 0).
    period_lengths_m : tuple of float or None
        Fixed length of each period (K,); None: free lengths with total ``total_range_m``.
    total_range_m : float
    relax : float
        0: the chain; 1: the unconstrained problem (only e_f prescribed).
    couple : float
        1: the chain; 0: K independent periods, each from ``x0`` to the end conditions of one
        period (module docstring, "Coupling homotopy"); in between, the blend.
    """

    ocp: CruiseOCP
    throttles: tuple
    period_of_arc: tuple
    x0: tuple
    e_final_J_kg: float
    gamma_final_rad: float | None
    period_lengths_m: tuple | None
    total_range_m: float
    relax: float = 0.0
    couple: float = 1.0

    def __post_init__(self):
        if len(self.throttles) != len(self.period_of_arc) or not self.throttles:
            raise InputError("throttles", "one period index per arc", "equal lengths, at least one arc")
        if self.period_lengths_m is not None and len(self.period_lengths_m) != self.K:
            raise InputError("period_lengths_m", f"{len(self.period_lengths_m)} lengths", f"{self.K} (one per period)")

    # -- layout ------------------------------------------------------------------------------
    @property
    def A(self) -> int:
        """Number of arcs."""
        return len(self.throttles)

    @property
    def K(self) -> int:
        """Number of periods."""
        return int(self.period_of_arc[-1]) + 1

    @property
    def n(self) -> int:
        return NY * self.A

    @property
    def k(self) -> int:
        return self.A + self.K - 1

    @property
    def r_ref(self) -> float:
        return self.ocp.r_f_m

    @property
    def junctions(self) -> list:
        """For every junction j (after arc j): the cycle-boundary index k (1 ..) or None (a switch)."""
        return [self.period_of_arc[j + 1] if self.period_of_arc[j + 1] != self.period_of_arc[j] else None
                for j in range(self.A - 1)]

    def lengths_m(self, p) -> np.ndarray:
        """Arc lengths (A,) in metres."""
        return np.asarray(p[: self.A], float) * self.r_ref

    def mu(self, p) -> np.ndarray:
        return np.asarray(p[self.A:], float)

    def arcs(self, Y):
        """(A, NY, ...) view of stacked states (n, ...)."""
        return np.asarray(Y).reshape((self.A, NY) + np.shape(Y)[1:])

    # -- right-hand side and its block-diagonal Jacobian ----------------------------------------
    def _columns(self, Y):
        """Stacked (n, m) -> per-arc columns (NY, A m) and the throttle of each column."""
        m = Y.shape[1]
        cols = self.arcs(Y).transpose(1, 0, 2).reshape(NY, self.A * m)
        s = np.repeat(np.asarray(self.throttles, float), m)
        return cols, s

    def _stack(self, F, m):
        return F.reshape(NY, self.A, m).transpose(1, 0, 2).reshape(self.n, m)

    def fun(self, x, Y, p):
        """dY/dsigma (n, m) at stacked states ``Y`` (n, m)."""
        cols, s = self._columns(np.asarray(Y, float))
        F = self.ocp.rhs(cols, s, np.zeros(0))
        scale = np.repeat(np.asarray(p[: self.A], float), Y.shape[1])
        return self._stack(F * scale, Y.shape[1])

    def block_jacobian(self, cols, s):
        """F (NY, c) and dF/dY (NY, NY, c) of the arcs' right-hand side at columns ``cols``
        (NY, c) of throttles ``s`` (c,): assembled from first derivatives
        (:func:`~.jacobian.rhs_and_jacobian`, one alpha* solve per column) when
        :data:`CHAIN_JACOBIAN` is "assembled", else central differences over 2 NY + 1 columns."""
        if CHAIN_JACOBIAN == "assembled":
            from .jacobian import rhs_and_jacobian

            F, J, _ = rhs_and_jacobian(self.ocp, cols, s, np.zeros(0))
            return F, J
        c = cols.shape[1]
        d = _FD * np.maximum(1.0, np.abs(cols))
        yb = np.repeat(cols[:, None, :], 2 * NY + 1, axis=1)
        i = np.arange(NY)
        yb[i, 1 + i, :] += d
        yb[i, 1 + NY + i, :] -= d
        dd = yb[i, 1 + i, :] - yb[i, 1 + NY + i, :]
        Fb = self.ocp.rhs(yb.reshape(NY, -1), np.tile(s, 2 * NY + 1), np.zeros(0)).reshape(NY, 2 * NY + 1, c)
        return Fb[:, 0, :], (Fb[:, 1:NY + 1, :] - Fb[:, NY + 1:, :]) / dd[None, :, :]

    def f_and_jac(self, x, Y, p):
        """``(f (n, m), df_dy (n, n, m), df_dp (n, k, m))``; df_dy block diagonal, one 10 x 10
        block per arc (:meth:`block_jacobian`)."""
        Y = np.asarray(Y, float)
        m = Y.shape[1]
        cols, s = self._columns(Y)
        F, Jc = self.block_jacobian(cols, s)  # (NY, A m), (NY, NY, A m)
        L = np.asarray(p[: self.A], float)
        Jc = Jc.reshape(NY, NY, self.A, m) * L[None, None, :, None]
        Fa = F.reshape(NY, self.A, m)
        dfdy = np.zeros((self.n, self.n, m))
        dfdp = np.zeros((self.n, self.k, m))
        for j in range(self.A):
            sl = slice(NY * j, NY * (j + 1))
            dfdy[sl, sl, :] = Jc[:, :, j, :]
            dfdp[sl, j, :] = Fa[:, j, :]
        f = self._stack(F * np.repeat(L, m), m)
        return f, dfdy, dfdp

    def fun_jac(self):
        """The engine's ``fun_jac`` (with the combined ``f_and_jac``)."""
        def jac(x, Y, p):
            _, J, Jp = self.f_and_jac(x, Y, p)
            return J, Jp

        jac.f_and_jac = self.f_and_jac
        return jac

    # -- boundary conditions -------------------------------------------------------------------
    def _ratio0(self):
        return float(ke_pe_ratio(self.x0[0], self.x0[1], self.ocp.cfg))

    def psi(self, Yend):
        """Ratio condition ke_pe / ke_pe(0) - 1 at arc states (NY, c); complex-safe."""
        sc = self.ocp.scales
        return ke_pe_ratio(Yend[0] * sc.h_m, Yend[1] * sc.V_m_s, self.ocp.cfg) / self._ratio0() - 1.0

    def grad_psi(self, Yend):
        """d psi / d(h~, V~) (2, c) by complex step."""
        out = []
        for i in (0, 1):
            Yc = np.array(Yend[:2], complex)
            Yc[i] += 1j * CS_STEP
            out.append(self.psi(Yc).imag / CS_STEP)
        return np.array(out)

    def energy_residual(self, Yend):
        sc = self.ocp.scales
        return specific_energy_J_kg(Yend[0] * sc.h_m, Yend[1] * sc.V_m_s, self.ocp.cfg) / self.e_final_J_kg - 1.0

    def transversality(self, Yend):
        """lam~_h de/dV~ - lam~_V de/dh~, normalized by |grad e| (zero when lam~ is parallel to grad e)."""
        sc = self.ocp.scales
        g = []
        for i in (0, 1):
            Yc = np.array(Yend[:2], complex)
            Yc[i] += 1j * CS_STEP
            g.append(specific_energy_J_kg(Yc[0] * sc.h_m, Yc[1] * sc.V_m_s, self.ocp.cfg).imag / CS_STEP)
        g = np.array(g)
        return (Yend[4] * g[1] - Yend[5] * g[0]) / np.hypot(g[0], g[1])

    def bc_batch(self, ya, yb, p):
        """Residuals (n + k, c) at ``c`` columns of (ya (n, c), yb (n, c), p (k, c))."""
        A, t, o = self.A, self.relax, self.ocp
        Ya, Yb = self.arcs(ya), self.arcs(yb)  # (A, NY, c)
        x0s = o.scale_state(*self.x0)
        rows = [Ya[0, i] - x0s[i] for i in range(4)]
        junc = self.junctions
        sw = [j for j in range(A - 1) if junc[j] is None]
        cb = [j for j in range(A - 1) if junc[j] is not None]
        mu = p[A:]
        u = self.couple
        jump_dir = self.grad_psi
        for j in range(A - 1):
            jump = np.zeros((4,) + ya.shape[1:])
            if junc[j] is not None:
                jump[:2] = mu[junc[j] - 1] * jump_dir(Yb[j])
            chain = [Ya[j + 1, 4 + i] - Yb[j, 4 + i] - jump[i] for i in range(4)]
            if junc[j] is None or u == 1.0:
                rows += [Ya[j + 1, i] - Yb[j, i] for i in range(4)] + chain
                continue
            # coupling homotopy: the next period starts from a blend of x0 and this period's end;
            # the costate rows blend into this period's own end conditions (energy, lam_gamma,
            # lam_m) and mu = 0
            rows += [Ya[j + 1, i] - ((1.0 - u) * x0s[i] + u * Yb[j, i]) for i in range(4)]
            m_k = mu[junc[j] - 1]
            own = [self.energy_residual(Yb[j]), -m_k * jump_dir(Yb[j])[1], -Yb[j, 6], -Yb[j, 7]]
            rows += [u * c + (1.0 - u) * d for c, d in zip(chain, own)]
        for j in range(A):
            rows += [Ya[j, 8], Ya[j, 9]]
        c = ya.shape[1]
        junction_rows = np.zeros((A - 1, c))
        if sw:
            ys = Yb[sw].transpose(1, 0, 2).reshape(NY, -1)
            junction_rows[sw] = o.switching_function(ys, np.zeros(0))[0].reshape(len(sw), c)
        for j in cb:
            junction_rows[j] = (1.0 - t) * self.psi(Yb[j]) + t * mu[junc[j] - 1]
        rows += list(junction_rows)
        L = p[:A]
        per = np.asarray(self.period_of_arc)
        if self.period_lengths_m is not None:
            for kk in range(self.K):
                rows.append(np.sum(L[per == kk], axis=0) - self.period_lengths_m[kk] / self.r_ref)
        else:
            for j in cb:
                Ha = o.hamiltonian_value(Ya[j + 1], self.throttles[j + 1], np.zeros(0))
                Hb = o.hamiltonian_value(Yb[j], self.throttles[j], np.zeros(0))
                rows.append(Ha - Hb)
            rows.append(np.sum(L, axis=0) - self.total_range_m / self.r_ref)
        end = Yb[-1]
        rows.append(self.energy_residual(end))
        rows.append((1.0 - t) * self.psi(end) + t * self.transversality(end))
        if self.gamma_final_rad is None:
            rows.append(end[6])
        else:
            rows.append((1.0 - t) * (end[2] - self.gamma_final_rad / o.scales.gamma_rad) + t * end[6])
        rows.append(end[7])
        return np.array([np.broadcast_to(r, (c,)) for r in rows], float)

    def bc(self, ya, yb, p):
        return self.bc_batch(np.asarray(ya, float)[:, None], np.asarray(yb, float)[:, None],
                             np.asarray(p, float)[:, None])[:, 0]

    def bc_jac(self, ya, yb, p):
        """Central differences of :meth:`bc_batch` in one batched call: (dbc_dya, dbc_dyb, dbc_dp)."""
        z = np.concatenate([ya, yb, p]).astype(float)
        N = z.size
        d = _FD * np.maximum(1.0, np.abs(z))
        Z = np.repeat(z[:, None], 2 * N, axis=1)
        i = np.arange(N)
        Z[i, i] += d
        Z[i, N + i] -= d
        dd = Z[i, i] - Z[i, N + i]
        n = self.n
        R = self.bc_batch(Z[:n], Z[n:2 * n], Z[2 * n:])
        J = (R[:, :N] - R[:, N:]) / dd[None, :]
        return J[:, :n], J[:, n:2 * n], J[:, 2 * n:]
