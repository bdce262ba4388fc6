"""The optimal-control problem of minimum-fuel cruise and its necessary conditions (exact TPBVP).

The optimal control problem (derivation with the paper's equation numbers in
``docs/cruise_tpbvp.md``): state x = (h, V, gamma[, m]) with the range r as the independent
variable, Eqs. (24), (25) times a, (26), (27) (:func:`shooting.models.dynamics.eom_range_V`);
controls alpha (degrees in the fits) and throttle s in [0, 1]; cost the range-averaged fuel
per range, Eq. (39).  Everything is written in scaled form on tau = r / r_f in [0, 1]:

    x~ = x / D,  dx~/dtau = f~ = r_f f(x, alpha, s) / D,
    J / J_s = int_0^1 L~ dtau,  L~ = fuel(x, alpha, s) / J_s      (Eq. 39),
    H~ = L~ + lam~^T f~ + nu M(x),

with D = diag(h_s, V_s, gamma_s, m_s) (:class:`Scales`).  ``nu`` is the constant multiplier
of the energy-level constraint int_0^1 M dtau = M_bar (the range-mean Mach number held
fixed; docs/cruise_tpbvp.md, "Energy level").  Necessary conditions:

* costates  lam~' = -dH~/dx~, by complex step through the complex-safe model (exact);
* alpha*(x, lam, s) from dH~/dalpha = 0 (analytic dH/dalpha, its alpha-derivative by
  complex step; vectorized safeguarded Newton);
* bang-bang throttle from the switching function
  Delta = min_alpha H~(alpha, s=1) - min_alpha H~(alpha, s=0)  (H~ is affine in s, but
  alpha* depends on s): s = 1 where Delta < 0; switching points are unknowns with Delta = 0.

Augmented state Y = [x~ (nx), lam~ (nx), z_J, z_M] with z_J' = L~ (the cost) and
z_M' = M (the mean-Mach accumulator).  Unknown parameters p = [tau_1 .. tau_{A-1}
(switching points / r_f), nu (if the energy level is constrained), r_f / R_REF (if free)].
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import InputError
from ...models.config import DEFAULT, ModelConfig
from ...models.dynamics import ALPHA_MAX_DEG, ALPHA_MIN_DEG, rates_V, flight_point
from ...models.vehicle import cl0, cl_alpha_per_deg, induced_drag_factor, lift_coefficient
from ...models.vehicle import thrust_coefficient_max, thrust_coefficient_max_dalpha
from . import kernel as _kernel

__all__ = ["Scales", "CruiseOCP", "R_REF_M", "CS_STEP", "arc_nodes"]

R_REF_M = 1.0e6  #: scale of a free final range in ``p``
CS_STEP = 1e-30  #: complex-step size (scaled variables are O(1))
_D2R = np.pi / 180.0
#: the derivatives of the alpha* iterations: "real" (:meth:`CruiseOCP.alpha_newton_derivatives`)
#: or "complex" (complex step of :meth:`CruiseOCP.dH_dalpha`, the former way; benchmarks)
ALPHA_NEWTON = "real"
#: :meth:`CruiseOCP.rhs` takes the rates from the real part of its complex-step evaluation (True)
#: or from a second, real evaluation of the model (False, the former way; benchmarks)
SHARED_TERMS = True


def kernel_active() -> bool:
    """alpha*, the right-hand side and its Jacobian are evaluated by the compiled kernel
    (:data:`shooting.problems.cruise.kernel.ENABLED`, with the default :data:`ALPHA_NEWTON` and
    :data:`SHARED_TERMS`, the ways the kernel computes them)."""
    return _kernel.ENABLED and ALPHA_NEWTON == "real" and SHARED_TERMS


def arc_nodes(switches, per_arc: int) -> np.ndarray:
    """Nodes in tau: ``per_arc`` evenly spaced in each arc between the switching points
    ``switches`` (increasing, in (0, 1)), the switching points themselves excluded (the engine
    places them from ``p``), 0 and 1 included."""
    edges = np.concatenate([[0.0], np.asarray(switches, float), [1.0]])
    parts = [np.linspace(a, b, per_arc + 1)[:-1] for a, b in zip(edges[:-1], edges[1:])]
    return np.concatenate([parts[0]] + [q[1:] for q in parts[1:]] + [[1.0]])


@dataclass(frozen=True)
class Scales:
    """Scales of the states and of the cost (SI units)."""

    h_m: float = 1.0e4
    V_m_s: float = 1.0e3
    gamma_rad: float = 0.05
    mass_kg: float = 1.0e4
    J_kg_m: float = 1.0e-3

    def vector(self, nx: int) -> np.ndarray:
        return np.array([self.h_m, self.V_m_s, self.gamma_rad, self.mass_kg][:nx])


@dataclass(frozen=True)
class CruiseOCP:
    """Necessary conditions of one cruise problem (periodic or damped).

    Parameters
    ----------
    cfg : ModelConfig
        Flight model; the exact TPBVP uses ``atmosphere="smooth"`` (docs/model.md, "Atmosphere").
    mass_varying : bool
        m is a state (Eq. 27, P3-P5) or the constant ``mass0_kg`` (P1-P2).
    mass0_kg : float
        Initial (or constant) mass.
    r_f_m : float
        Final range; with ``free_range`` the reference value and ``p`` holds r_f / R_REF_M.
    free_range : bool
        r_f is an unknown (transversality condition H~ = J~ + nu M_bar).
    mean_mach : float or None
        Range-mean Mach number held fixed (periodic problems); ``None``: no energy-level
        constraint (damped problem, whose energy is set by its end conditions).
    throttle : tuple of float
        Throttle of each arc in order, e.g. ``(0, 1, 0)`` (coast, burn, coast).
    scales : Scales
    """

    cfg: ModelConfig = DEFAULT
    mass_varying: bool = False
    mass0_kg: float = DEFAULT.vehicle.mass0_kg
    r_f_m: float = 1_194_041.0
    free_range: bool = False
    mean_mach: float | None = None
    throttle: tuple = (0.0, 1.0, 0.0)
    scales: Scales = field(default_factory=Scales)

    def __post_init__(self):
        if len(self.throttle) < 1 or any(s not in (0.0, 1.0) for s in self.throttle):
            raise InputError("throttle", f"arcs {self.throttle!r}", "a tuple of 0.0 / 1.0 per arc")
        if self.free_range and self.mean_mach is None:
            raise InputError("free_range", "needs the energy level fixed", "mean_mach given")

    # -- layout ------------------------------------------------------------------------------
    @property
    def nx(self) -> int:
        """Number of physical states (3 with constant mass, 4 with varying mass)."""
        return 4 if self.mass_varying else 3

    @property
    def n(self) -> int:
        """Augmented state dimension 2 nx + 2."""
        return 2 * self.nx + 2

    @property
    def n_switch(self) -> int:
        return len(self.throttle) - 1

    @property
    def k(self) -> int:
        """Number of unknown parameters."""
        return self.n_switch + (self.mean_mach is not None) + bool(self.free_range)

    @property
    def i_nu(self):
        return self.n_switch if self.mean_mach is not None else None

    @property
    def i_rf(self):
        return self.k - 1 if self.free_range else None

    @property
    def iJ(self) -> int:
        return 2 * self.nx

    @property
    def iM(self) -> int:
        return 2 * self.nx + 1

    @property
    def state_names(self) -> list:
        x = ["h", "V", "gamma", "m"][: self.nx]
        return [f"{v}~" for v in x] + [f"lam_{v}" for v in x] + ["z_J", "z_M"]

    def nu(self, p):
        return 0.0 if self.i_nu is None else p[self.i_nu]

    def r_f(self, p):
        """Final range (m)."""
        return self.r_f_m if self.i_rf is None else p[self.i_rf] * R_REF_M

    def switches(self, p):
        return np.asarray(p[: self.n_switch], float)

    def arc_throttle(self, arc):
        """Throttle for an array of arc labels."""
        return np.asarray(self.throttle, float)[np.asarray(arc)]

    # -- scaling -----------------------------------------------------------------------------
    def physical(self, xt):
        """(h, V, gamma, m) in SI from scaled states ``xt`` (nx, ...)."""
        sc = self.scales
        h, V, g = xt[0] * sc.h_m, xt[1] * sc.V_m_s, xt[2] * sc.gamma_rad
        m = xt[3] * sc.mass_kg if self.mass_varying else self.mass0_kg + 0.0 * np.real(h)
        return h, V, g, m

    def scale_state(self, h, V, gamma, m=None):
        """Scaled x~ (nx, ...) from SI states."""
        sc = self.scales
        rows = [np.asarray(h) / sc.h_m, np.asarray(V) / sc.V_m_s, np.asarray(gamma) / sc.gamma_rad]
        if self.mass_varying:
            rows.append(np.asarray(m) / sc.mass_kg)
        return np.array(rows)

    # -- the Hamiltonian ---------------------------------------------------------------------
    def terms(self, xt, alpha_deg, s):
        """Model terms at scaled states (complex-safe).

        Returns
        -------
        fp : FlightPoint
        L : ndarray (...)
            Scaled running cost fuel / J_s (Eq. 39 integrand).
        f : ndarray (nx, ...)
            Scaled physical rates dx/dr / D (per metre of range; times r_f gives f~).
        mach : ndarray (...)
        """
        h, V, g, m = self.physical(xt)
        fp = flight_point(h, V, g, m, alpha_deg, s, self.cfg, check=False)
        dh, dV, dg, dm = rates_V(fp, self.cfg)
        D = self.scales
        rows = [dh / D.h_m, dV / D.V_m_s, dg / D.gamma_rad]
        if self.mass_varying:
            rows.append(dm / D.mass_kg)
        return fp, -dm / D.J_kg_m, np.stack(rows), fp.mach

    def hamiltonian(self, Y, alpha_deg, s, p):
        """H~ = L~ + lam~^T f~ + nu M at augmented states ``Y`` (n, ...); complex-safe."""
        nx = self.nx
        _, L, f, M = self.terms(Y[:nx], alpha_deg, s)
        return L + self.r_f(p) * np.sum(Y[nx:2 * nx] * f, axis=0) + self.nu(p) * M

    # -- alpha* -------------------------------------------------------------------------------
    def _alpha_coefficients(self, fp, lam, p):
        """P, Qv, Qg with H~(alpha) = const + P s T_max/(qAe)... (see dH_dalpha)."""
        cfg, sc, rf = self.cfg, self.scales, self.r_f(p)
        k = 1.0 + fp.h_m / cfg.R0_m
        cg = np.cos(fp.gamma_rad)
        m, V = fp.mass_kg, fp.V_m_s
        wfuel = 1.0 / sc.J_kg_m
        if self.mass_varying:
            wfuel = wfuel - lam[3] * rf / sc.mass_kg
        P = k / (cfg.g0_m_s2 * cfg.isp_s * V * cg) * wfuel
        Qv = lam[1] * rf * k / (sc.V_m_s * m * V * cg)
        Qg = lam[2] * rf * k / (sc.gamma_rad * m * V * V * cg)
        return P, Qv, Qg

    def dH_dalpha(self, fp, coef, alpha_deg, s):
        """Analytic dH~/dalpha (per degree) from the alpha-dependent part of H~.

        H~ = const + P T + Qv (T cos a - D) + Qg (L + T sin a), T = s q A_e C_T(M, a),
        L = q S C_L, D = q S C_D (Eqs. 28-36).  Complex-safe in ``alpha_deg``.
        """
        P, Qv, Qg = coef
        M, q = fp.mach, fp.q_Pa
        S, Ae = self.cfg.vehicle.wing_area_m2, self.cfg.vehicle.engine_area_m2
        ct = thrust_coefficient_max(M, alpha_deg, self.cfg)
        ct1 = thrust_coefficient_max_dalpha(M, alpha_deg, self.cfg)
        cla = cl_alpha_per_deg(M)
        CL = lift_coefficient(M, alpha_deg)
        K = induced_drag_factor(M)
        ca, sa = np.cos(alpha_deg * _D2R), np.sin(alpha_deg * _D2R)
        T1 = s * q * Ae * ct1
        T0 = s * q * Ae * ct
        return (P * T1 + Qv * (T1 * ca - T0 * sa * _D2R - q * S * 2.0 * K * CL * cla)
                + Qg * (q * S * cla + T1 * sa + T0 * ca * _D2R))

    def alpha_newton_derivatives(self, fp, coef, s):
        """dH~/dalpha and d2H~/dalpha2 (per degree) as a function of alpha, in real arithmetic.

        The alpha-independent factors of :meth:`dH_dalpha` (q, the Mach-number fits, the
        exponent of Eq. (35)) are evaluated once; C_T' = C_T g and C_T'' = C_T (g^2 + g') with
        g = d ln C_T / dalpha = p/(alpha+5) - 2 c (alpha + 5 - w), c = M^0.08/200, w = 35/M^0.6,
        p = 1/4 (prefactor "exponent") or 1 ("factor").  Used for the iterations of
        :meth:`alpha_star` (the same values as the complex step of :meth:`dH_dalpha`, to rounding).

        Returns
        -------
        callable
            ``alpha_deg (m,) -> (H_a, H_aa)``, each (m,).
        """
        P, Qv, Qg = coef
        M, q = fp.mach, fp.q_Pa
        S, Ae = self.cfg.vehicle.wing_area_m2, self.cfg.vehicle.engine_area_m2
        cla, K, c0 = cl_alpha_per_deg(M), induced_drag_factor(M), cl0(M)
        c, w = M ** 0.08 / 200.0, 35.0 / M ** 0.6
        pw = 0.25 if self.cfg.thrust_prefactor == "exponent" else 1.0
        sqA = s * q * Ae
        qS = q * S
        D = _D2R

        def derivatives(alpha_deg):
            u = alpha_deg + 5.0
            g = pw / u - 2.0 * c * (u - w)
            T0 = sqA * thrust_coefficient_max(M, alpha_deg, self.cfg)
            T1 = T0 * g
            T2 = T0 * (g * g - pw / (u * u) - 2.0 * c)
            ca, sa = np.cos(alpha_deg * D), np.sin(alpha_deg * D)
            CL = c0 + cla * alpha_deg
            Ha = (P * T1 + Qv * (T1 * ca - T0 * sa * D - qS * 2.0 * K * CL * cla)
                  + Qg * (qS * cla + T1 * sa + T0 * ca * D))
            Haa = (P * T2 + Qv * (T2 * ca - 2.0 * T1 * sa * D - T0 * ca * D * D - qS * 2.0 * K * cla * cla)
                   + Qg * (T2 * sa + 2.0 * T1 * ca * D - T0 * sa * D * D))
            return Ha, Haa

        return derivatives

    def alpha_derivatives(self, Y, alpha_deg, s, p):
        """dH~/dalpha and d2H~/dalpha2 (per degree) at states ``Y`` (n, m), ``alpha_deg`` (m,).

        Analytic first derivative (:meth:`dH_dalpha`), its alpha-derivative by complex step.
        """
        nx = self.nx
        Y = np.asarray(Y, float)
        h, V, g, m = self.physical(Y[:nx])
        fp = flight_point(h, V, g, m, 0.0, 0.0, self.cfg, check=False)
        coef = self._alpha_coefficients(fp, Y[nx:2 * nx], p)
        e = 1e-20
        z = self.dH_dalpha(fp, coef, np.asarray(alpha_deg, float) + 1j * e, s)
        return z.real, z.imag / e

    def alpha_star(self, Y, s, p, alpha0=None, maxiter: int = 40):
        """Minimizer alpha* (deg) of H~ over alpha at states ``Y`` (n, m) and throttle ``s``:
        :func:`.kernel.alpha_star` when :func:`kernel_active`, else :meth:`_alpha_star_numpy`
        (see there)."""
        if kernel_active():
            return _kernel.alpha_star(self, Y, s, p, alpha0=alpha0, maxiter=maxiter)
        return self._alpha_star_numpy(Y, s, p, alpha0=alpha0, maxiter=maxiter)

    def _alpha_star_numpy(self, Y, s, p, alpha0=None, maxiter: int = 40):
        """Minimizer alpha* (deg) of H~ over alpha at states ``Y`` (n, m) and throttle ``s``.

        Started from the closed-form minimizer of the engine-off Hamiltonian (quadratic in
        C_L: C_L* = Qg / (2 Qv K)) unless ``alpha0`` is given; safeguarded Newton steps (at
        most 3 deg, gradient steps where H_aa <= 0), clipped to [ALPHA_MIN_DEG, ALPHA_MAX_DEG],
        on the real-arithmetic derivatives of :meth:`alpha_newton_derivatives`; the returned H_aa
        and the convergence test from the complex step of :meth:`dH_dalpha`.

        Returns
        -------
        alpha_deg : ndarray (m,)
        H_aa : ndarray (m,)
            d2H~/dalpha2 at alpha* (> 0 at a strict minimum).
        ok : ndarray of bool (m,)
            Converged to a stationary point with H_aa > 0.
        """
        nx = self.nx
        Y = np.asarray(Y, float)
        s = np.broadcast_to(np.asarray(s, float), Y.shape[1:])
        h, V, g, m = self.physical(Y[:nx])
        fp = flight_point(h, V, g, m, 0.0, 0.0, self.cfg, check=False)
        coef = self._alpha_coefficients(fp, Y[nx:2 * nx], p)
        if alpha0 is None:
            K = induced_drag_factor(fp.mach)
            Qv, Qg = coef[1], coef[2]
            with np.errstate(divide="ignore", invalid="ignore"):
                CL = Qg / (2.0 * Qv * K)
                al = (CL - lift_coefficient(fp.mach, 0.0)) / cl_alpha_per_deg(fp.mach)
            al = np.where(np.isfinite(al) & (Qv < 0), al, 5.0)
        else:
            al = np.broadcast_to(np.asarray(alpha0, float), Y.shape[1:]).copy()
        al = np.clip(al, ALPHA_MIN_DEG, ALPHA_MAX_DEG)
        e = 1e-20
        if ALPHA_NEWTON == "real":
            derivatives = self.alpha_newton_derivatives(fp, coef, s)
        else:
            def derivatives(a):
                z = self.dH_dalpha(fp, coef, a + 1j * e, s)
                return z.real, z.imag / e
        for _ in range(maxiter):
            Ha, Haa = derivatives(al)
            step = np.where(Haa > 0, -Ha / np.where(Haa > 0, Haa, 1.0), -np.sign(Ha))
            step = np.clip(step, -3.0, 3.0)
            new = np.clip(al + step, ALPHA_MIN_DEG, ALPHA_MAX_DEG)
            done = np.abs(new - al) <= 1e-14 * (1.0 + np.abs(al))
            al = new
            if np.all(done | ~np.isfinite(al)):
                break
        z = self.dH_dalpha(fp, coef, al + 1j * e, s)
        Ha, Haa = z.real, z.imag / e
        scale = np.abs(coef[1]) * fp.q_Pa * self.cfg.vehicle.wing_area_m2 * 1e-3 + 1e-300
        ok = (Haa > 0) & (np.abs(Ha) <= 1e-9 * scale)
        return al, Haa, ok

    # -- right-hand side ---------------------------------------------------------------------
    def rhs(self, Y, s, p, alpha=None):
        """dY/dtau (n, m) at augmented states ``Y`` (n, m) on arcs of throttle ``s`` (m,):
        :func:`.kernel.rhs` when :func:`kernel_active`, else :meth:`_rhs_numpy` (see there)."""
        if kernel_active():
            return _kernel.rhs(self, Y, s, p, alpha=alpha)
        return self._rhs_numpy(Y, s, p, alpha=alpha)

    def _rhs_numpy(self, Y, s, p, alpha=None):
        """dY/dtau at augmented states ``Y`` (n, m) on arcs of throttle ``s`` (m,).

        [f~, -dH~/dx~ (complex step, alpha fixed at alpha*: envelope theorem), L~, M]; with
        :data:`SHARED_TERMS` f~, L~ and M are the real parts of the complex-step evaluation (of
        the direction of the last state, whose altitude is real), one model evaluation in all.
        """
        nx, n = self.nx, self.n
        Y = np.asarray(Y, float)
        m_ = Y.shape[1]
        if alpha is None:
            alpha = self._alpha_star_numpy(Y, s, p)[0]
        Yc = np.broadcast_to(Y[:2 * nx, None, :], (2 * nx, nx, m_)).astype(complex)
        idx = np.arange(nx)
        Yc[idx, idx, :] += 1j * CS_STEP
        out = np.empty((n, m_))
        if SHARED_TERMS:
            _, Lc, fc, Mc = self.terms(Yc[:nx], alpha, s)  # (nx, nx, m), (nx, m), (nx, m)
            Hc = Lc + self.r_f(p) * np.sum(Yc[nx:2 * nx] * fc, axis=0) + self.nu(p) * Mc
            f, L, M = fc.real[:, -1], Lc.real[-1], Mc.real[-1]
        else:
            Hc = self.hamiltonian(Yc, alpha, s, p)  # (nx, m)
            _, L, f, M = self.terms(Y[:nx], alpha, s)
        out[:nx] = self.r_f(p) * f
        out[nx:2 * nx] = -Hc.imag / CS_STEP
        out[self.iJ] = L
        out[self.iM] = M
        return out

    def fun(self, x, Y, p, arc):
        """Engine/scipy multi-arc right-hand side ``fun(x, y, p, arc)``."""
        return self.rhs(Y, self.arc_throttle(arc), p)

    def switching_function(self, Y, p):
        """Delta = min_a H~(a, 1) - min_a H~(a, 0) at states ``Y`` (n, m).

        Returns
        -------
        Delta : ndarray (m,)   (burn where Delta < 0)
        alpha_off, alpha_on : ndarray (m,)
        """
        Y = np.asarray(Y, float)
        a0 = self.alpha_star(Y, 0.0, p)[0]
        a1 = self.alpha_star(Y, 1.0, p, alpha0=a0)[0]
        H0 = self.hamiltonian(Y[: self.iJ], a0, 0.0, p)
        H1 = self.hamiltonian(Y[: self.iJ], a1, 1.0, p)
        return H1 - H0, a0, a1

    def hamiltonian_value(self, Y, s, p):
        """H~ at alpha* (the conserved quantity on autonomous arcs)."""
        a = self.alpha_star(Y, s, p)[0]
        return self.hamiltonian(np.asarray(Y, float)[: self.iJ], a, s, p)
