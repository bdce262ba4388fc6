"""Steady-state (level, constant-speed) cruise: trim, optimal altitude, envelope optimum,
and the mass-varying steady cruise over a range (the J_ss of P3-P5).

Level flight at altitude h and Mach M means gamma = 0 and dgamma/dr = 0 in Eq. (26) and
dV/dr = 0 in Eq. (25):

    T cos(alpha) = D,        L + T sin(alpha) = m (g - V^2 / (R0 + h)),

so that L(alpha) + D(alpha) tan(alpha) = m (g - V^2/(R0+h)) fixes alpha and then
s = D / (q C_T,max A_e cos alpha).  The fuel per range is Eq. (40).  A trim with s > 1
(or no solution) is infeasible and reported as such, never as a number.

docs/model.md, "No interior steady optimum in Mach": with constant I_sp the steady fuel per
range falls monotonically with Mach (centrifugal relief), so there is no interior optimum in
Mach: optimizations over Mach take an explicit envelope and report the active bound.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from ..errors import check_range
from .config import DEFAULT, ModelConfig
from .dynamics import air, eom_range_V
from .vehicle import (aero_forces, cl_alpha_per_deg, dynamic_pressure, fuel_flow_per_range, gravity,
                      heating_rate_W_cm2, induced_drag_factor, lift_coefficient, load_factor, thrust,
                      thrust_coefficient_max)

__all__ = ["TrimResult", "trim", "level_flight_residuals", "fuel_per_range_steady", "optimal_altitude", "optimize_envelope",
           "SteadyCruise", "steady_cruise_mass_varying", "DEFAULT_H_BOUNDS_M", "DEFAULT_MACH_BOUNDS"]

DEFAULT_H_BOUNDS_M = (20_000.0, 80_000.0)  #: altitude search band of the steady optimizations
DEFAULT_MACH_BOUNDS = (6.0, 15.0)  #: explicit Mach envelope of the (h, M) optimization


@dataclass
class TrimResult:
    """Level-flight trim at (h, M).  Arrays broadcast over the inputs.

    ``feasible`` is False where no alpha solves the lift equation or the throttle is outside
    [0, 1]; ``message`` says which.  The numbers of an infeasible point are NaN.
    """

    h_m: np.ndarray
    mach: np.ndarray
    mass_kg: np.ndarray
    V_m_s: np.ndarray
    alpha_deg: np.ndarray
    throttle: np.ndarray
    lift_to_drag: np.ndarray
    heating_W_cm2: np.ndarray
    load_factor: np.ndarray
    fuel_per_range_kg_m: np.ndarray
    feasible: np.ndarray
    message: object
    residual: np.ndarray = field(repr=False)  #: max |force residual| / (m g0) of the two equations

    def as_dict(self) -> dict:
        d = asdict(self)
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}


def _validate(h_m, mach, cfg):
    check_range("h_m", h_m, 0.0, 86_000.0, "m")
    check_range("mach", mach, cfg.vehicle.mach_min, 40.0)


def trim(h_m, mach, cfg: ModelConfig = DEFAULT, mass_kg=None, maxiter: int = 60) -> TrimResult:
    """Trim level flight at altitude ``h_m`` and Mach ``mach`` (vectorized Newton in alpha).

    Parameters
    ----------
    h_m, mach : float or array_like
        Geometric altitude (0-86 km) and Mach number (>= 6).
    cfg : ModelConfig
    mass_kg : float or array_like, optional
        Vehicle mass; default ``cfg.vehicle.mass0_kg``.

    Returns
    -------
    TrimResult
    """
    _validate(h_m, mach, cfg)
    m = cfg.vehicle.mass0_kg if mass_kg is None else mass_kg
    check_range("mass_kg", m, 0.0, None, "kg", lo_open=True)
    h, M, m = np.broadcast_arrays(*(np.asarray(v, float) for v in (h_m, mach, m)))
    rho, a, _ = air(h, cfg)
    V = M * a
    q = dynamic_pressure(rho, V)
    g = gravity(h, cfg)
    W = m * (g - V * V / (cfg.R0_m + h))
    S = cfg.vehicle.wing_area_m2
    d2r = np.pi / 180.0
    K = induced_drag_factor(M)
    cla = cl_alpha_per_deg(M)
    al = (W / (q * S) - lift_coefficient(M, 0.0)) / cla
    for _ in range(maxiter):
        CL = lift_coefficient(M, al)
        CD = cfg.vehicle.cd0 + K * CL * CL
        ta = np.tan(al * d2r)
        f = q * S * (CL + CD * ta) - W
        df = q * S * (cla + 2 * K * CL * cla * ta + CD * (1 + ta * ta) * d2r)
        step = f / df
        al = np.clip(al - step, -4.9, 40.0)
        if np.all(np.abs(step) < 1e-13 * (1 + np.abs(al))):
            break
    L, D = aero_forces(q, M, al, cfg)
    ct = thrust_coefficient_max(M, al, cfg)
    s = D / (q * ct * cfg.vehicle.engine_area_m2 * np.cos(al * d2r))
    T = thrust(q, M, al, s, cfg)
    res = np.maximum(np.abs(T * np.cos(al * d2r) - D), np.abs(L + T * np.sin(al * d2r) - W))
    res = res / (m * cfg.g0_m_s2)
    solved = res < 1e-9
    feasible = solved & (s >= 0.0) & (s <= 1.0)
    msg = np.where(~solved, "no trim: lift equation has no solution for -4.9 < alpha < 40 deg",
                   np.where(s > 1.0, "infeasible: throttle s > 1 needed", "ok"))
    nan = np.where(feasible, 1.0, np.nan)
    J = fuel_flow_per_range(T, V, 0.0, h, cfg)
    n = load_factor(T, D, L, al, m, cfg)
    out = TrimResult(h, M, m, V, al * nan, s * np.where(solved, 1.0, np.nan), L / D * nan,
                     heating_rate_W_cm2(rho, V) * nan, n * nan, J * nan, feasible,
                     msg.item() if msg.ndim == 0 else msg, res)
    if np.ndim(out.h_m) == 0:
        for k in ("h_m", "mach", "mass_kg", "V_m_s", "alpha_deg", "throttle", "lift_to_drag",
                  "heating_W_cm2", "load_factor", "fuel_per_range_kg_m", "residual"):
            setattr(out, k, float(getattr(out, k)))
        out.feasible = bool(out.feasible)
    return out


def level_flight_residuals(tr: TrimResult, cfg: ModelConfig = DEFAULT):
    """dV/dr and dgamma/dr of Eqs. (25)-(26) at a trim point (both ~0 for a true trim)."""
    _, dV, dg, _ = eom_range_V(tr.h_m, tr.V_m_s, 0.0, tr.mass_kg, tr.alpha_deg, tr.throttle, cfg)
    return dV, dg


def fuel_per_range_steady(h_m, mach, cfg: ModelConfig = DEFAULT, mass_kg=None):
    """Steady fuel per range J_ss (kg/m), Eq. (40); +inf where the trim is infeasible."""
    tr = trim(h_m, mach, cfg, mass_kg)
    return np.where(tr.feasible, tr.fuel_per_range_kg_m, np.inf)


@dataclass
class SteadyOptimum:
    """Result of a steady-cruise optimization."""

    h_m: float
    mach: float
    fuel_per_range_kg_m: float
    trim: TrimResult
    active_bounds: list
    h_bounds_m: tuple
    mach_bounds: tuple | None
    message: str


def _active(value, bounds, name, tol):
    out = []
    if abs(value - bounds[0]) <= tol:
        out.append(f"{name} at lower bound {bounds[0]:g}")
    if abs(value - bounds[1]) <= tol:
        out.append(f"{name} at upper bound {bounds[1]:g}")
    return out


def optimal_altitude(mach, cfg: ModelConfig = DEFAULT, mass_kg=None,
                     h_bounds_m=DEFAULT_H_BOUNDS_M) -> SteadyOptimum:
    """Altitude minimizing the steady fuel per range at a given Mach (bounded Brent, 0.01 m)."""
    check_range("mach", mach, cfg.vehicle.mach_min, 40.0)
    check_range("h_bounds_m", np.array(h_bounds_m), 0.0, 86_000.0, "m")
    lo, hi = h_bounds_m
    # coarse vectorized scan to find the feasible band and bracket the minimum, then Brent
    grid = np.linspace(lo, hi, 241)
    J = fuel_per_range_steady(grid, mach, cfg, mass_kg)
    if not np.any(np.isfinite(J)):
        tr = trim(grid[0], mach, cfg, mass_kg)
        return SteadyOptimum(np.nan, float(mach), np.nan, tr, [], tuple(h_bounds_m), None,
                             f"no feasible trim for {lo:g} <= h <= {hi:g} m at M = {mach:g}")
    i = int(np.argmin(J))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = minimize_scalar(lambda h: float(fuel_per_range_steady(h, mach, cfg, mass_kg)),
                          bounds=(a, b), method="bounded", options={"xatol": 1e-2})
    if not res.fun <= J[i]:
        res.x = grid[i]
    tr = trim(res.x, mach, cfg, mass_kg)
    act = _active(res.x, h_bounds_m, "h_m", 1.0)
    msg = "interior optimum in altitude" if not act else "; ".join(act)
    return SteadyOptimum(float(res.x), float(mach), float(tr.fuel_per_range_kg_m), tr, act,
                         tuple(h_bounds_m), None, msg)


def optimize_envelope(cfg: ModelConfig = DEFAULT, mass_kg=None, mach_bounds=DEFAULT_MACH_BOUNDS,
                      h_bounds_m=DEFAULT_H_BOUNDS_M) -> SteadyOptimum:
    """(h, M) steady-cruise optimum over an explicit envelope, reporting active bounds.

    docs/model.md, "No interior steady optimum in Mach": this model has no interior optimum in
    Mach, so expect the upper Mach bound to be active; the message says so.
    """
    check_range("mach_bounds", np.array(mach_bounds), cfg.vehicle.mach_min, 40.0)
    res = minimize_scalar(lambda M: optimal_altitude(M, cfg, mass_kg, h_bounds_m).fuel_per_range_kg_m,
                          bounds=mach_bounds, method="bounded", options={"xatol": 1e-6})
    best = optimal_altitude(res.x, cfg, mass_kg, h_bounds_m)
    # the bounded method never evaluates the bounds exactly: compare with them
    for M in mach_bounds:
        cand = optimal_altitude(M, cfg, mass_kg, h_bounds_m)
        if cand.fuel_per_range_kg_m <= best.fuel_per_range_kg_m:
            best = cand
    act = _active(best.mach, mach_bounds, "mach", 1e-4) + best.active_bounds
    msg = ("; ".join(act) + " (no interior optimum in Mach: J_ss falls with Mach; docs/model.md, "
                            "\"No interior steady optimum in Mach\")"
           if any(a.startswith("mach") for a in act) else "interior optimum")
    return SteadyOptimum(best.h_m, best.mach, best.fuel_per_range_kg_m, best.trim, act,
                         tuple(h_bounds_m), tuple(mach_bounds), msg)


@dataclass
class SteadyCruise:
    """Mass-varying steady cruise at fixed (h, M) over a range r_f (the J_ss of P3-P5)."""

    h_m: float
    mach: float
    range_m: float
    mass0_kg: float
    mass_final_kg: float
    fuel_per_range_kg_m: float  #: J_ss = (m0 - m_f) / r_f
    start: TrimResult
    end: TrimResult
    feasible: bool
    message: str


def steady_cruise_mass_varying(h_m, mach, range_m, cfg: ModelConfig = DEFAULT,
                               mass0_kg=None) -> SteadyCruise:
    """Integrate dm/dr = -J_ss(h, M, m) (Eq. 27 at trim) over ``range_m`` at fixed (h, M).

    The vehicle re-trims continuously as it gets lighter; J_ss is the range-average fuel per
    range, (m0 - m(r_f)) / r_f.  Integrated with DOP853, rtol 1e-12.
    """
    check_range("range_m", range_m, 0.0, 1e8, "m", lo_open=True)
    m0 = cfg.vehicle.mass0_kg if mass0_kg is None else float(mass0_kg)
    start = trim(h_m, mach, cfg, m0)
    if not start.feasible:
        return SteadyCruise(float(h_m), float(mach), float(range_m), m0, np.nan, np.nan, start, start,
                            False, str(start.message))

    def rhs(r, y):
        return [-float(fuel_per_range_steady(h_m, mach, cfg, y[0]))]

    sol = solve_ivp(rhs, (0.0, range_m), [m0], method="DOP853", rtol=1e-12, atol=1e-9)
    mf = float(sol.y[0, -1])
    end = trim(h_m, mach, cfg, mf)
    ok = bool(sol.success and end.feasible)
    return SteadyCruise(float(h_m), float(mach), float(range_m), m0, mf, (m0 - mf) / range_m, start, end,
                        ok, "ok" if ok else (sol.message if not sol.success else str(end.message)))
