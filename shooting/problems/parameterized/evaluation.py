"""Trajectory evaluation along a prescribed altitude profile (parameterizations P1-P5).

Given a parameter set (h_a, h_b, h_c, r_f, M0, r_u, r_d, eta) (:mod:`.params`), the
altitude h(r) and its derivatives are known in closed form
(:mod:`shooting.problems.profiles`), so the angle of attack follows from the inverse
dynamics and the speed V (and the mass m, Eq. 27) are the only states (:mod:`.rhs`), with
V(0) = M0 a(h(0)), m(0) = m0.  For the constant-mass cases (P1, P2) the fuel is integrated
as a quadrature but m = m0 in the dynamics.  With ``mach_equation="printed"`` the state is
M and dM/dr = (dV/dr)/a (Eq. 25 as printed); by default (``"consistent"``) M = V/a(h)
exactly.  J is Eq. (39), fuel / r_f.

Two discretizations, both vectorized over a batch of parameter sets:

``"rk4"`` (the reference; the paper's)
    Classical RK4 at a fixed step (150 m by default), solved by sweeps (:mod:`.rk4`).
``"chebyshev"`` (fast, default)
    Picard iteration on Chebyshev-Gauss-Lobatto collocation (:mod:`.chebyshev`).

Members of a batch are frozen individually when converged, so a batch gives exactly the
numbers of one-by-one evaluation.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError, check_range
from ...models.config import ModelConfig
from ...models.dynamics import ALPHA_MAX_DEG, ALPHA_MIN_DEG
from ...models.energy import ke_pe_ratio, specific_energy_J_kg
from ...models.vehicle import heating_rate_W_cm2, load_factor
from ..cases import case_spec
from .chebyshev import FAST_OPTIONS, solve_fast
from .params import INDEX, params_dict, prepare
from .rhs import UNPOWERED_ALPHA_MIN_DEG, forces
from .rk4 import DEFAULT_STEP_M, RK4_OPTIONS, solve_rk4
from .sweeps import Solution

__all__ = ["EvalStatus", "MESSAGES", "evaluate_batch", "BatchEvaluation", "trajectory", "Trajectory"]


class EvalStatus(enum.IntEnum):
    """Status of one evaluated trajectory (:attr:`BatchEvaluation.status`); :data:`MESSAGES`."""

    OK = 0
    NO_TRIM = 1
    NOT_CONVERGED = 2
    NONFINITE = 3
    LOW_MACH = 4

    @property
    def message(self) -> str:
        return MESSAGES[self]


#: EvalStatus -> what happened and what to try.
MESSAGES = {
    EvalStatus.OK: "ok",
    EvalStatus.NO_TRIM: "the profile needs more lift than any angle of attack in [-4.9, 40] deg gives "
                        "(or less than the lowest): the vehicle cannot fly it",
    EvalStatus.NOT_CONVERGED: "the fixed-point sweeps did not converge (raise max_sweeps, or the "
                              "trajectory is near a failure)",
    EvalStatus.NONFINITE: "the speed became zero, negative or non-finite along the profile",
    EvalStatus.LOW_MACH: "Mach number below the minimum (6) somewhere along the path",
}


@dataclass
class BatchEvaluation:
    """Evaluation of B parameter sets (all arrays (B,) unless noted).

    Attributes
    ----------
    params : ndarray (B, 8)
        In the order of :data:`.params.NAMES`.
    case, method : str
    J_kg_m : ndarray
        Eq. (39): fuel burned / r_f.  NaN where ``status`` is neither OK nor LOW_MACH.
    fuel_kg, mass_final_kg : ndarray
    mach0, mach_f, V0_m_s, V_f_m_s, h0_m, h_f_m : ndarray
    mach_defect : ndarray
        M(r_f) - M(0) (signed).
    energy_ratio_defect : ndarray
        [K.E./P.E.](r_f) / [K.E./P.E.](0) - 1 (signed).
    periodicity_defect : ndarray
        |mach_defect| for P1-P4, |energy_ratio_defect| for P5 (the case's constraint).
    constraint : ndarray
        The signed equality-constraint value (mach_defect, or energy_ratio_defect for P5).
    delta_e_J_kg : ndarray
        Specific mechanical energy e(0) - e(r_f) (J/kg, > 0: energy lost over the period;
        :func:`shooting.models.energy.specific_energy_J_kg`).
    fuel_equivalent_kg : ndarray
        m(r_f) delta_e / (g0 I_sp V_mean): fuel that would restore the lost energy.
    energy_corrected_J_kg_m : ndarray
        (fuel + fuel_equivalent) / r_f; equals J for an exactly periodic trajectory.
    mach_min, mach_mean, V_mean_m_s : ndarray
        Path minimum (at the nodes) and range-means.
    alpha_min_deg, alpha_max_deg, load_factor_max, heating_max_W_cm2 : ndarray
    alpha_margin_deg : ndarray
        Smallest distance of alpha to its range along the path: [-4.9, 40] deg powered,
        [UNPOWERED_ALPHA_MIN_DEG, 40] unpowered (> 0 inside; the optimizer keeps it >= 0).
    status : ndarray of int
        :class:`EvalStatus`: 0 ok, 1 no trim, 2 not converged, 3 non-finite, 4 Mach below 6
        (numbers still given).
    message : list of str
    sweeps : ndarray of int
    n_points : int
        Integration nodes (or steps) per trajectory.
    """

    params: np.ndarray
    case: str
    method: str
    J_kg_m: np.ndarray
    fuel_kg: np.ndarray
    mass_final_kg: np.ndarray
    mach0: np.ndarray
    mach_f: np.ndarray
    V0_m_s: np.ndarray
    V_f_m_s: np.ndarray
    h0_m: np.ndarray
    h_f_m: np.ndarray
    mach_defect: np.ndarray
    energy_ratio_defect: np.ndarray
    periodicity_defect: np.ndarray
    constraint: np.ndarray
    delta_e_J_kg: np.ndarray
    fuel_equivalent_kg: np.ndarray
    energy_corrected_J_kg_m: np.ndarray
    mach_min: np.ndarray
    mach_mean: np.ndarray
    V_mean_m_s: np.ndarray
    alpha_min_deg: np.ndarray
    alpha_margin_deg: np.ndarray
    alpha_max_deg: np.ndarray
    load_factor_max: np.ndarray
    heating_max_W_cm2: np.ndarray
    status: np.ndarray
    message: list
    sweeps: np.ndarray
    n_points: int
    model: dict = field(repr=False, default_factory=dict)
    _sol: object = field(repr=False, default=None)

    def row(self, b: int = 0) -> dict:
        """Member ``b`` as a JSON-able dict of scalars (params by name)."""
        out = {"params": params_dict(self.params[b])}
        for k, v in self.__dict__.items():
            if k in ("params", "model", "_sol", "case", "method", "n_points"):
                continue
            out[k] = v[b] if isinstance(v, list) else (v[b].item() if np.ndim(v) else v)
        out.update(case=self.case, method=self.method, n_points=self.n_points)
        return out


def _path(sol: Solution, cfg, m0, mass_varying):
    """Flight quantities at every node, arrays (B, K) (flattened pieces)."""
    B = sol.u.shape[0]
    flat = lambda x: np.asarray(x).reshape(B, -1)  # noqa: E731
    nd = sol.nd.map(flat)
    u, fuel, al = flat(sol.u), flat(sol.fuel), flat(sol.alpha)
    V, m, M, q, alpha, ok, L, D, T = forces(nd, u, fuel, al, m0, mass_varying, cfg)
    return nd, V, m, M, alpha, L, D, T, fuel


def _status(sol: Solution, V, M, cfg) -> np.ndarray:
    """:class:`EvalStatus` of every member (B,) as ints."""
    status = np.where(sol.no_trim, EvalStatus.NO_TRIM, np.where(~sol.converged, EvalStatus.NOT_CONVERGED,
                                                                EvalStatus.OK))
    finite = np.all(np.isfinite(V), axis=1) & np.all(V > 0, axis=1)
    status = np.where(~finite | sol.bad, EvalStatus.NONFINITE, status)
    low = (status == EvalStatus.OK) & (np.min(M, axis=1) < cfg.vehicle.mach_min)
    return np.where(low, EvalStatus.LOW_MACH, status)


def _summarize(P, case, method, sol: Solution, cfg, m0, mass_varying) -> BatchEvaluation:
    """The :class:`BatchEvaluation` of a discrete solution (energy accounting, path extremes)."""
    spec = case_spec(case)
    nd, V, m, M, alpha, L, D, T, fuel = _path(sol, cfg, m0, mass_varying)
    B = P.shape[0]
    w = sol.weights.reshape(B, -1)
    rf = P[:, INDEX["r_f_m"]]
    Vm = np.sum(w * V, axis=1) / rf
    ends_h, ends_V = nd.h[:, [0, -1]], V[:, [0, -1]]
    ratio = ke_pe_ratio(ends_h, ends_V, cfg)
    er_def = ratio[:, 1] / ratio[:, 0] - 1.0
    e = specific_energy_J_kg(ends_h, ends_V, cfg)
    de = e[:, 0] - e[:, 1]
    fuel_f = fuel[:, -1]
    mf = m0 - fuel_f
    feq = mf * de / (cfg.g0_m_s2 * cfg.isp_s * Vm)
    mdef = M[:, -1] - M[:, 0]
    cons = er_def if spec.damped else mdef
    status = _status(sol, V, M, cfg)
    nan = np.where((status == EvalStatus.OK) | (status == EvalStatus.LOW_MACH), 1.0, np.nan)
    n_load = load_factor(T, D, L, alpha, m, cfg)
    heat = heating_rate_W_cm2(nd.rho, V)
    lo = np.where(nd.s > 0, ALPHA_MIN_DEG, UNPOWERED_ALPHA_MIN_DEG)
    margin = np.min(np.minimum(alpha - lo, ALPHA_MAX_DEG - alpha), axis=1)
    J = fuel_f / rf * nan
    return BatchEvaluation(
        params=P, case=spec.name, method=method, J_kg_m=J, fuel_kg=fuel_f * nan,
        mass_final_kg=mf * nan, mach0=M[:, 0], mach_f=M[:, -1] * nan, V0_m_s=V[:, 0],
        V_f_m_s=V[:, -1] * nan, h0_m=nd.h[:, 0], h_f_m=nd.h[:, -1], mach_defect=mdef * nan,
        energy_ratio_defect=er_def * nan, periodicity_defect=np.abs(cons) * nan, constraint=cons * nan,
        delta_e_J_kg=de * nan, fuel_equivalent_kg=feq * nan,
        energy_corrected_J_kg_m=(fuel_f + feq) / rf * nan, mach_min=np.min(M, axis=1) * nan,
        mach_mean=np.sum(w * M, axis=1) / rf * nan, V_mean_m_s=Vm * nan,
        alpha_min_deg=np.min(alpha, axis=1) * nan, alpha_margin_deg=margin * nan,
        alpha_max_deg=np.max(alpha, axis=1) * nan,
        load_factor_max=np.max(n_load, axis=1) * nan, heating_max_W_cm2=np.max(heat, axis=1) * nan,
        status=status, message=[MESSAGES[EvalStatus(int(c))] for c in status], sweeps=sol.sweeps,
        n_points=sol.n_points, model=cfg.as_dict(), _sol=sol)


def evaluate_batch(params, case: str, cfg: ModelConfig | None = None, method: str = "chebyshev",
                   step_m: float = DEFAULT_STEP_M, **options) -> BatchEvaluation:
    """Evaluate a batch of parameter sets of ``case`` along their profiles, all at once.

    Parameters
    ----------
    params : dict, list of dicts or array (B, 8)
        Parameter sets (:data:`.params.NAMES`, SI).  For P1-P4 ``eta`` is used as given (0
        in the paper); r_f is whatever the set says.
    case : {"P1", ..., "P5"}
        Selects the speed-of-sound option (constant for P1), constant or varying mass, and
        the constraint (periodic Mach, or the energy ratio for P5).
    cfg : ModelConfig, optional
        Base model (default :data:`shooting.models.config.DEFAULT`); the case's speed-of-
        sound option is applied on top.
    method : {"chebyshev", "rk4"}
        Fast spectral Picard (default) or the reference RK4 at ``step_m``.
    step_m : float
        RK4 step (m), 150 by default.
    **options
        Fast method: ``n_nodes``, ``n_uniform``, ``max_sweeps``, ``tol``
        (:data:`.chebyshev.FAST_OPTIONS`); RK4: ``max_sweeps``, ``tol``.

    Returns
    -------
    BatchEvaluation
    """
    P, cfg, m0, mv = prepare(params, case, cfg)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # failures get a status
        return _summarize(P, case, method, _solve(P, cfg, m0, mv, method, step_m, options), cfg, m0, mv)


def _solve(P, cfg, m0, mv, method, step_m, options) -> Solution:
    """The discrete solution of ``method`` ("chebyshev" or "rk4")."""
    if method == "chebyshev":
        return solve_fast(P, cfg, m0, mv, **{**FAST_OPTIONS, **options})
    if method == "rk4":
        check_range("step_m", step_m, 1.0, 1e5, "m")
        return solve_rk4(P, cfg, m0, mv, step_m, **{**RK4_OPTIONS, **options})
    raise InputError("method", f"unknown method {method!r}", "chebyshev | rk4")


# --------------------------------------------------------------------------- dense trajectories

@dataclass
class Trajectory:
    """One evaluated trajectory with dense arrays against range (all (K,), SI, alpha in deg).

    ``summary`` is :meth:`BatchEvaluation.row` of the same evaluation.
    """

    r_m: np.ndarray
    h_m: np.ndarray
    V_m_s: np.ndarray
    mach: np.ndarray
    gamma_rad: np.ndarray
    mass_kg: np.ndarray
    alpha_deg: np.ndarray
    throttle: np.ndarray
    lift_to_drag: np.ndarray
    load_factor: np.ndarray
    heating_W_cm2: np.ndarray
    drag_N: np.ndarray
    fuel_kg: np.ndarray
    summary: dict

    def as_telemetry(self) -> dict:
        """``{"x": r (K,), "y": (6, K)}`` with rows :data:`.params.STATE_NAMES`."""
        return {"x": self.r_m, "y": np.vstack([self.h_m, self.mach, self.gamma_rad, self.mass_kg,
                                               self.alpha_deg, self.throttle])}

    def arrays(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}


def trajectory(params, case: str, cfg: ModelConfig | None = None, method: str = "chebyshev",
               step_m: float = DEFAULT_STEP_M, **options) -> Trajectory:
    """Evaluate one parameter set and return the dense trajectory at the integration nodes.

    The nodes are sorted by range; a piece boundary appears twice (at r_u and r_d with the
    throttle before and after the switch), so the arrays show the bang-bang throttle exactly.
    """
    ev = evaluate_batch(params, case, cfg, method, step_m, **options)
    if ev.params.shape[0] != 1:
        raise InputError("params", f"{ev.params.shape[0]} sets given", "exactly one parameter set")
    P, cfg, m0, mv = prepare(params, case, cfg)
    nd, V, m, M, alpha, L, D, T, fuel = _path(ev._sol, cfg, m0, mv)
    r = nd.r[0]
    keep = np.ones(r.size, bool)
    if method == "chebyshev":  # drop repeated nodes at joins with equal throttle (and empty pieces)
        dup = np.diff(r) == 0
        same = np.diff(nd.s[0]) == 0
        keep[1:] = ~(dup & same)
    cut = lambda x: np.asarray(x)[0][keep]  # noqa: E731
    n_load = load_factor(T, D, L, alpha, m, cfg)
    return Trajectory(cut(nd.r), cut(nd.h), cut(V), cut(M), cut(nd.gamma), cut(m), cut(alpha), cut(nd.s),
                      cut(L / D), cut(n_load), cut(heating_rate_W_cm2(nd.rho, V)), cut(D), cut(fuel),
                      ev.row(0))
