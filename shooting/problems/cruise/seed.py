"""Seeds of the exact TPBVP: a parameterized trajectory and its least-squares costates.

The trajectory is a parameterized profile flown through the inverse dynamics
(:mod:`.seed_flight`: :func:`fly_profile`, :func:`repair_periodic`, :class:`SeedTrajectory`,
re-exported here).  The costate estimate solves the adjoint equations, which are linear in
(lam~, nu), along that trajectory, and fits lam~(0) and nu by weighted least squares to
dH~/dalpha = 0 along the track (weight 1/H_aa: misfit in degrees of alpha), to the costate
boundary conditions and to the switching conditions.  :func:`prepare_seed` is the seed of a case.
"""
from __future__ import annotations

import copy
from collections import OrderedDict

import numpy as np
from scipy.integrate import cumulative_trapezoid

from ...models.config import ModelConfig
from ..paper import TABLE5
from . import seed_flight as _flight
from .cases import SEED_KEYS, CruiseCase
from .ocp import CS_STEP, R_REF_M, CruiseOCP
from .seed_flight import SeedRepairError, SeedTrajectory, fly_profile, repair_periodic, rotate_to_burn

__all__ = ["SeedTrajectory", "SeedRepairError", "rotate_to_burn", "fly_profile", "costate_seed",
           "augmented_seed_states", "seed_params", "repair_periodic", "prepare_seed", "ocp_for", "initial_p",
           "guess_from_seed", "clear_seed_memo"]

#: :func:`prepare_seed` results kept in this process (0: no memo, the default: a seed now costs
#: ~0.1 s, and a memo would hide it from side-by-side timings that build one seed twice).
SEED_MEMO_SIZE = 0


def _adjoint_affine(ocp: CruiseOCP, Y, alpha, s, p):
    """Adjoint right-hand side -dH~/dx~ as an affine map of theta = (lam~, nu).

    Returns A (m, nx, nx + 2): column j < nx is the map of unit lam~_j, column nx the
    constant term, column nx + 1 the nu term.  Exact (complex step; H~ is affine in theta).
    """
    nx = ocp.nx
    m_ = Y.shape[1]
    cols = []
    basis = [np.eye(nx)[j] for j in range(nx)] + [np.zeros(nx), np.zeros(nx)]
    for j, lam in enumerate(basis):
        pj = np.array(p, float)
        if ocp.i_nu is not None:
            pj[ocp.i_nu] = 1.0 if j == nx + 1 else 0.0
        Yj = np.array(Y[:2 * nx], float)
        Yj[nx:] = lam[:, None]
        Yc = np.broadcast_to(Yj[:, None, :], (2 * nx, nx, m_)).astype(complex)
        Yc[np.arange(nx), np.arange(nx), :] += 1j * CS_STEP
        cols.append(-ocp.hamiltonian(Yc, alpha, s, pj).imag / CS_STEP)  # (nx, m)
    A = np.stack(cols, axis=-1)  # (nx, m, nx+2)
    A[..., :nx] -= A[..., nx:nx + 1]  # remove the constant from the unit columns
    if ocp.i_nu is not None:
        A[..., nx + 1] -= A[..., nx]
    return np.moveaxis(A, 1, 0)


def _alpha_affine(ocp: CruiseOCP, Y, alpha, s, p):
    """dH~/dalpha and H~(1) - H~(0) at fixed alpha as affine maps of theta (rows (m, nx+2))."""
    nx = ocp.nx
    m_ = Y.shape[1]
    rows_a, rows_b = [], []
    for j in range(nx + 2):
        lam = np.zeros((nx, m_))
        if j < nx:
            lam[j] = 1.0
        Yj = np.concatenate([Y[:nx], lam])
        pj = np.array(p, float)
        if ocp.i_nu is not None:
            pj[ocp.i_nu] = 0.0
        Ha = ocp.alpha_derivatives(Yj, alpha, s, pj)[0]
        dH = ocp.hamiltonian(Yj, alpha, 1.0, pj) - ocp.hamiltonian(Yj, alpha, 0.0, pj)
        rows_a.append(Ha)
        rows_b.append(dH)
    a, b = np.stack(rows_a, -1), np.stack(rows_b, -1)
    a[:, :nx] -= a[:, nx:nx + 1]
    b[:, :nx] -= b[:, nx:nx + 1]
    a[:, nx + 1] = 0.0  # M does not depend on alpha or s
    b[:, nx + 1] = 0.0
    return a, b


def costate_seed(ocp: CruiseOCP, seed: SeedTrajectory, p, terminal: str = "periodic",
                 w_bc: float = 1e3, iterations: int = 3):
    """Least-squares lam~(0) and nu along a seed trajectory.

    The adjoint ODE lam~' = A(tau) theta (affine in theta = (lam~, nu)) is integrated by RK4 on
    the seed grid (midpoints by linear interpolation of the coefficients), giving
    lam~(tau) = Phi(tau) lam~(0) + psi(tau) + nu chi(tau).  Fitted equations, weighted:
    dH~/dalpha / H_aa = 0 at every sample (degrees of alpha), the costate boundary conditions
    (``terminal="periodic"``: lam~(1) = lam~(0) for h, V, gamma and lam_m(1) = 0; ``"free_mass"``:
    only lam_m(1) = 0) and the switching conditions at r_u, r_d (weight ``w_bc``).

    Returns
    -------
    lam0 : ndarray (nx,)
    nu : float
    lam : ndarray (nx, K)   costates along the seed grid
    info : dict   residual norms
    """
    nx = ocp.nx
    Y = np.zeros((ocp.n, seed.r.size))
    Y[:nx] = ocp.scale_state(seed.h, seed.V, seed.gamma, seed.m)
    tau = seed.r / seed.r_f
    A = _adjoint_affine(ocp, Y, seed.alpha_deg, seed.s, p)  # (K, nx, nx+2)
    # propagate the affine fundamental matrix G (nx, nx+2): lam = G @ [lam0; 1; nu]
    K = tau.size
    G = np.zeros((K, nx, nx + 2))
    G[0, :, :nx] = np.eye(nx)
    ext = lambda Gk: np.concatenate([Gk, np.eye(nx + 2)[nx:]], axis=0)  # (nx+2, nx+2)
    for i in range(K - 1):
        dt = tau[i + 1] - tau[i]
        if dt <= 0:
            G[i + 1] = G[i]
            continue
        A0, A1 = A[i], A[i + 1]
        Am = 0.5 * (A0 + A1)
        k1 = A0 @ ext(G[i])
        k2 = Am @ ext(G[i] + 0.5 * dt * k1)
        k3 = Am @ ext(G[i] + 0.5 * dt * k2)
        k4 = A1 @ ext(G[i] + dt * k3)
        G[i + 1] = G[i] + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    a, b = _alpha_affine(ocp, Y, seed.alpha_deg, seed.s, p)  # (K, nx+2)
    ra = np.einsum("kj,kjl->kl", a[:, :nx], G)
    rb = np.einsum("kj,kjl->kl", b[:, :nx], G)
    ra[:, nx:] += a[:, nx:]
    rb[:, nx:] += b[:, nx:]
    # boundary rows of the costates: rows (nx+2) affine in [lam0; 1; nu]
    E0 = np.concatenate([np.eye(nx), np.zeros((nx, 2))], axis=1)
    bc_rows = []
    n_per = 3
    if terminal == "periodic":
        bc_rows += [G[-1][j] - E0[j] for j in range(n_per)]
    if ocp.mass_varying:
        bc_rows.append(G[-1][3])
    sw = [np.flatnonzero((seed.arc == j))[-1] for j in range(ocp.n_switch)]
    sw_rows = [rb[i] for i in sw]
    w = np.ones(K)
    theta = None
    for _ in range(iterations):
        rows = np.concatenate([ra * w[:, None], w_bc * np.array(bc_rows + sw_rows)], axis=0)
        mask = np.ones(nx + 2, bool)
        mask[nx] = False
        if ocp.i_nu is None:
            mask[nx + 1] = False
        Amat, rhs = rows[:, mask], -rows[:, nx]
        sol, *_ = np.linalg.lstsq(Amat, rhs, rcond=None)
        theta = np.zeros(nx + 2)
        theta[mask] = sol
        theta[nx] = 1.0
        lam = np.einsum("kjl,l->jk", G, theta)
        # reweight by 1/H_aa at the current costates (misfit in degrees of alpha)
        Yl = Y.copy()
        Yl[nx:2 * nx] = lam
        pp = np.array(p, float)
        if ocp.i_nu is not None:
            pp[ocp.i_nu] = theta[nx + 1]
        Haa = ocp.alpha_derivatives(Yl, seed.alpha_deg, seed.s, pp)[1]
        w = 1.0 / np.maximum(np.abs(Haa), 1e-12 * np.max(np.abs(Haa)))
    misfit_deg = (ra @ theta) * w
    info = dict(alpha_misfit_rms_deg=float(np.sqrt(np.mean(misfit_deg ** 2))),
                alpha_misfit_max_deg=float(np.max(np.abs(misfit_deg))),
                bc_residual=float(np.linalg.norm(np.array(bc_rows + sw_rows) @ theta)))
    return theta[:nx], (theta[nx + 1] if ocp.i_nu is not None else 0.0), lam, info


def augmented_seed_states(ocp, seed: SeedTrajectory, lam):
    """Augmented states Y (n, K) along a seed: scaled x~, the costates ``lam`` (nx, K) and the
    accumulated cost z_J and Mach number z_M (trapezoidal)."""
    nx = ocp.nx
    tau = seed.r / seed.r_f
    Y = np.zeros((ocp.n, tau.size))
    Y[:nx] = ocp.scale_state(seed.h, seed.V, seed.gamma, seed.m)
    Y[nx:2 * nx] = lam
    Y[ocp.iJ] = cumulative_trapezoid(seed.fuel_kg_m / ocp.scales.J_kg_m, tau, initial=0.0)
    Y[ocp.iM] = cumulative_trapezoid(seed.mach, tau, initial=0.0)
    return Y


# ------------------------------------------------------------------------------------------
# the seed of a case
# ------------------------------------------------------------------------------------------
def seed_params(case: CruiseCase) -> dict:
    """The published Table 5 set of the case's parameterization (only the profile keys)."""
    ref = TABLE5[case.seed_case]
    return {k: ref[k] for k in SEED_KEYS if k in ref}


def prepare_seed(case: CruiseCase, cfg: ModelConfig, params: dict | None = None, mass0_kg: float | None = None,
                 repair: bool = True):
    """Seed trajectory of a case in the TPBVP's model ``cfg``.

    Returns ``(params, seed, defect_before)``; periodic cases are repaired to exact periodicity
    (r_d adjusted) unless ``repair=False``.  The last :data:`SEED_MEMO_SIZE` results of this
    process are kept (keyed by the case's kind and mass flag, ``cfg``, the set, m0, ``repair``
    and the flight method); each call returns its own copy.
    """
    params = dict(seed_params(case) if params is None else params)
    m0 = cfg.vehicle.mass0_kg if mass0_kg is None else mass0_kg
    key = _memo_key(case, cfg, params, m0, repair)
    if key is not None and key in _SEED_MEMO:
        _SEED_MEMO.move_to_end(key)
        return copy.deepcopy(_SEED_MEMO[key])
    if case.kind == "periodic" and repair:
        out = repair_periodic(params, cfg, case.mass_varying, m0)
    else:
        seed = fly_profile(params, cfg, case.mass_varying, m0)
        out = params, seed, abs(seed.mach[-1] - seed.mach[0])
    if key is not None and SEED_MEMO_SIZE > 0:
        _SEED_MEMO[key] = copy.deepcopy(out)
        while len(_SEED_MEMO) > SEED_MEMO_SIZE:
            _SEED_MEMO.popitem(last=False)
    return out


_SEED_MEMO: OrderedDict = OrderedDict()


def clear_seed_memo() -> None:
    """Forget the :func:`prepare_seed` results kept in this process."""
    _SEED_MEMO.clear()


def _memo_key(case: CruiseCase, cfg: ModelConfig, params: dict, mass0_kg: float, repair: bool):
    """The memo key of a :func:`prepare_seed` call (None if ``params`` holds unhashable values)."""
    f = _flight
    method = (f.FLY_METHOD,) if f.FLY_METHOD == "ivp" else (f.FLY_METHOD, f.FLY_NODES, f.FLY_PIECES, f.FLY_TOL,
                                                          f.REPAIR_SCAN)
    key = (method, case.kind, case.mass_varying, cfg, tuple(sorted(params.items())), float(mass0_kg), bool(repair))
    try:
        hash(key)
    except TypeError:
        return None
    return key


def ocp_for(case: CruiseCase, cfg: ModelConfig, seed: SeedTrajectory, mass0_kg: float,
            throttle=(0.0, 1.0, 0.0)) -> CruiseOCP:
    """The bang-bang problem of ``case`` at the seed's r_f (and, periodic, its mean Mach number)."""
    return CruiseOCP(cfg=cfg, mass_varying=case.mass_varying, mass0_kg=mass0_kg, r_f_m=seed.r_f,
                     free_range=case.free_range, throttle=tuple(throttle),
                     mean_mach=seed.mean_mach if case.kind == "periodic" else None)


def initial_p(ocp: CruiseOCP, seed: SeedTrajectory) -> np.ndarray:
    """Parameters (k,) of ``ocp`` from a seed: its switching points / r_f, nu = 0, r_f / R_REF_M."""
    p = list(seed.switches / seed.r_f)
    if ocp.i_nu is not None:
        p.append(0.0)
    if ocp.free_range:
        p.append(seed.r_f / R_REF_M)
    return np.array(p)


def guess_from_seed(ocp: CruiseOCP, seed: SeedTrajectory, p, nodes_per_arc: int = 10,
                    terminal: str = "periodic"):
    """Nodes tau (m,), node states (n, m), parameters (k,) and the costate-fit report of a seed
    (``nodes_per_arc`` samples of each arc, the arc ends shared)."""
    lam0, nu, lam, info = costate_seed(ocp, seed, p, terminal=terminal)
    p = np.array(p, float)
    if ocp.i_nu is not None:
        p[ocp.i_nu] = nu
    tau = seed.r / seed.r_f
    Y = augmented_seed_states(ocp, seed, lam)
    picks = []
    for j in range(ocp.n_switch + 1):
        idx = np.flatnonzero(seed.arc == j)
        picks.append(idx[np.unique(np.linspace(0, idx.size - 1, nodes_per_arc + 1).round().astype(int))])
    picks = np.concatenate(picks)
    _, first = np.unique(tau[picks], return_index=True)  # arc ends coincide with the next arc's start
    cols = picks[first]
    return tau[cols], Y[:, cols], p, info
