"""Spring-mass-damper analogy of damped periodic cruise (paper, Eqs. 1–22, Table 2).

Model
-----
Eq. (2), ``ẍ + 2ζω_n ẋ + ω_n² x = F/m``, in the nondimensional variables of
Eqs. (17)–(19) (``τ = ω_d t``, ``x_nd = x ω_d²/g``, ``F_nd = F/(m g)``) reads

    x'' + 2 a x' + (1 + a²) x = F_nd(τ),      a = ζ ω_n/ω_d = ζ/√(1−ζ²),

since ``ω_n/ω_d = 1/√(1−ζ²)`` (Eq. 8), so that ``(ω_n/ω_d)² = 1 + a²``; primes
are d/dτ and ``v = x' = ẋ ω_d/g``.  In τ the damped frequency is exactly 1 and
the damped period exactly 2π.  The force is bang-on-bang-off: ``F_nd`` on
``[τ_on, τ_off]``, 0 elsewhere.  The ODE is linear with a piecewise-constant
input, so it is integrated **exactly** (closed form on each arc); only the cost
integral needs quadrature (composite Gauss–Legendre on the on-arc, where the
integrand is analytic).

Cost, Eq. (16): ``J = (1/2π) ∫₀^{2π} F_nd/(v + 2) dτ``.  Because ``|v| ≪ 2`` in
Table 2, ``J ≈ F_nd·Δτ/(4π)`` (the impulse over 4π) to a few tenths of a percent.

Energy ratio, Eq. (11) in nondimensional form::

    K.E./P.E. = m ẋ²/(k x²) = ẋ²/(ω_n² x²) = (ω_d/ω_n)² v²/x² = (1 − ζ²) v²/x².

Variants
--------
``"x_periodic"``
    The paper's column ``x(0) = x(2π)``, read literally: one equality
    ``x(2π) = x(0)``; ``ẋ(0) = 0`` as listed in Table 2; ``ẋ(2π)`` free.
    Evidence for this reading: the published set closes x to 5e-3 relative at
    ζ = 0.10 (and exactly at ζ ≈ 0.0995), whereas ``ẋ(2π) ≈ −1.2e-4`` (3 % of the
    velocity amplitude) for every ζ in [0.05, 0.15]; no ζ closes both.
``"state_periodic"``
    Both ``x(2π) = x(0)`` and ``ẋ(2π) = ẋ(0)`` (offered for comparison).
``"energy_ratio"``
    The paper's column ``x(0) ≠ x(2π)``: Eq. (22), K.E./P.E.(0) = K.E./P.E.(2π).
    It is imposed in the signed form ``v(2π)·x(0) − v(0)·x(2π) = 0`` (equal
    ``v/x``), the branch of Eq. (22) that contains the free motion; it implies
    Eq. (22) and, unlike the squared form, has a nonzero gradient.  The
    reported defect is the Eq. (22) difference itself.

Well-posedness (what the paper does not say)
--------------------------------------------
* The unforced motion satisfies Eq. (22) exactly: over one damped period the
  free flow maps ``(x, v) → e^{−2πa}(x, v)`` (Eq. 14).  So the minimum of the
  ``"energy_ratio"`` problem is **zero** (no force); the published point is not
  an optimum of its stated problem, and our optimizer says so.  (The same
  degeneracy as the vehicle's P5 zero-fuel glide.)
* In ``"x_periodic"`` the required impulse, and so J, scales with the
  amplitude x0: with x0 free, J → 0 as x0 → its lower bound.  The amplitude is
  the "energy level" and is held fixed by default (at the start value, the
  paper's x0); ``free=("x0", "tau_on", "tau_off")`` frees it within
  ``x0_bounds`` and the result reports the active bound.
* Eqs. (13)–(14) as printed are not the derivative of Eq. (6): the ζ term of
  the velocity has the wrong sign and the P.E. uses sin where Eq. (6) has cos.
  The property they illustrate (equal ratio at 0 and 2π for the free motion)
  holds either way; the tests use the correct expression.
* ``F_nd`` is held fixed (6.626e-3 in Table 2): to first order J depends on
  ``F_nd`` and Δτ only through the impulse ``F_nd·Δτ``, so freeing it has no
  interior optimum (it runs to the impulsive limit).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.optimize import OptimizeResult, brentq, lsq_linear, minimize

from logging_tools import as_sink

from ..errors import InputError, check_range

__all__ = [
    "SMDParams", "VARIANTS", "FREE_NAMES", "damping_coefficients", "propagate",
    "trajectory", "cost", "energy_ratio", "evaluate", "defects", "optimize",
    "repair", "fit_zeta", "SMDResult",
]

TWO_PI = 2.0 * np.pi
VARIANTS = ("x_periodic", "state_periodic", "energy_ratio")
FREE_NAMES = ("x0", "tau_on", "tau_off")
#: Default envelope of the amplitude when it is free (nondimensional).
X0_BOUNDS = (1e-4, 1e-2)
#: Composite Gauss–Legendre rule for the on-arc cost integral.
_GL_PANELS, _GL_NODES = 8, 12
_GL_XI, _GL_W = np.polynomial.legendre.leggauss(_GL_NODES)


@dataclass(frozen=True)
class SMDParams:
    """One bang-on-bang-off parameter set (all nondimensional, Eqs. 17–19).

    Attributes
    ----------
    x0, v0 : float
        Initial displacement ``x_nd(0)`` and velocity ``x_nd'(0)``.
    F : float
        Force level ``F_nd`` on ``[tau_on, tau_off]``.
    tau_on, tau_off : float
        Switching times in rad, ``0 <= tau_on <= tau_off <= 2π``.
    """

    x0: float
    v0: float = 0.0
    F: float = 6.626e-3
    tau_on: float = 0.0
    tau_off: float = 0.0

    def __post_init__(self):
        for name in ("x0", "v0", "F", "tau_on", "tau_off"):
            check_range(name, getattr(self, name))
        check_range("tau_on", self.tau_on, 0.0, TWO_PI, unit="rad")
        check_range("tau_off", self.tau_off, self.tau_on, TWO_PI, unit="rad")

    def as_dict(self) -> dict:
        return {k: float(v) for k, v in asdict(self).items()}


def check_zeta(zeta: float) -> float:
    """Validate the damping ratio (underdamped, Eq. 5–8): ``0 <= ζ < 1``."""
    check_range("zeta", zeta, 0.0, 1.0, hi_open=True)
    return float(zeta)


def damping_coefficients(zeta: float) -> tuple[float, float]:
    """Return ``(a, k)`` of the nondimensional ODE ``x'' + 2a x' + k x = F``.

    ``a = ζ/√(1−ζ²)`` (= ζ ω_n/ω_d) and ``k = 1 + a² = (ω_n/ω_d)²``.
    """
    zeta = check_zeta(zeta)
    a = zeta / np.sqrt(1.0 - zeta * zeta)
    return a, 1.0 + a * a


def _flow(x, v, F, s, a, k):
    """Exact flow of ``x'' + 2a x' + k x = F`` (F constant) over a time ``s``.

    All arguments broadcast; returns ``(x(s), v(s))``.  With ``y = x − F/k``:
    ``y(s) = e^{−as}[y cos s + (v + a y) sin s]``,
    ``v(s) = e^{−as}[v cos s − (a v + k y) sin s]`` (damped frequency 1).
    """
    y = x - F / k
    e, c, sn = np.exp(-a * s), np.cos(s), np.sin(s)
    return F / k + e * (y * c + (v + a * y) * sn), e * (v * c - (a * v + k * y) * sn)


def _arcs(x0, v0, F, tau_on, tau_off, a, k):
    """States at τ_on, τ_off and 2π, exactly (arrays broadcast)."""
    x1, v1 = _flow(x0, v0, 0.0, tau_on, a, k)
    x2, v2 = _flow(x1, v1, F, tau_off - tau_on, a, k)
    x3, v3 = _flow(x2, v2, 0.0, TWO_PI - tau_off, a, k)
    return (x1, v1), (x2, v2), (x3, v3)


def propagate(x0, v0, F, tau_on, tau_off, zeta):
    """State at τ = 2π for one or a batch of parameter sets (exact).

    Parameters
    ----------
    x0, v0, F, tau_on, tau_off : float or array_like, broadcastable, shape (...)
    zeta : float

    Returns
    -------
    x_f, v_f : ndarray, shape (...)
    """
    a, k = damping_coefficients(zeta)
    return _arcs(*np.broadcast_arrays(*map(np.asarray, (x0, v0, F, tau_on, tau_off))), a, k)[2]


def _on_arc_nodes(tau_on, tau_off):
    """Composite Gauss–Legendre nodes (offsets from τ_on) and weights, shape (..., N)."""
    h = (np.asarray(tau_off) - np.asarray(tau_on))[..., None, None] / _GL_PANELS
    shape = (*h.shape[:-2], _GL_PANELS * _GL_NODES)
    s = h * (np.arange(_GL_PANELS)[:, None] + 0.5 * (_GL_XI + 1.0))
    w = 0.5 * h * np.broadcast_to(_GL_W, (_GL_PANELS, _GL_NODES))
    return s.reshape(shape), w.reshape(shape)


def cost(x0, v0, F, tau_on, tau_off, zeta):
    """Cost of Eq. (16), ``J = (1/2π) ∫ F/(v + 2) dτ``, for one or a batch of sets.

    Returns ``inf`` where ``v + 2 <= 0`` on the on-arc (the integrand's pole).

    Returns
    -------
    J : ndarray, shape (...) of the broadcast inputs
    """
    a, k = damping_coefficients(zeta)
    x0, v0, F, tau_on, tau_off = np.broadcast_arrays(*map(np.asarray, (x0, v0, F, tau_on, tau_off)))
    (x1, v1), _, _ = _arcs(x0, v0, F, tau_on, tau_off, a, k)
    s, w = _on_arc_nodes(tau_on, tau_off)
    _, v = _flow(x1[..., None], v1[..., None], F[..., None], s, a, k)
    den = v + 2.0
    J = np.sum(w * F[..., None] / den, axis=-1) / TWO_PI
    return np.where(np.all(den > 0, axis=-1), J, np.inf)


def energy_ratio(x, v, zeta):
    """K.E./P.E. of Eq. (11) in nondimensional variables: ``(1 − ζ²) v²/x²``."""
    zeta = check_zeta(zeta)
    with np.errstate(divide="ignore", invalid="ignore"):
        return (1.0 - zeta * zeta) * np.asarray(v) ** 2 / np.asarray(x) ** 2


def trajectory(p: SMDParams, zeta: float, n: int = 400) -> dict:
    """Dense trajectory on [0, 2π], the grid split exactly at τ_on and τ_off.

    Returns
    -------
    dict with ``tau`` (K,), ``x`` (K,), ``v`` (K,), ``F`` (K,) and
    ``viscous`` (K,), the damper force on the mass, ``−2a·v`` (= −cẋ/(mg)).
    At the switching times two samples share τ (before and after), so F is a
    clean step.
    """
    a, k = damping_coefficients(zeta)
    (x1, v1), (x2, v2), _ = _arcs(p.x0, p.v0, p.F, p.tau_on, p.tau_off, a, k)
    pieces = []
    for t0, t1, xs, vs, F in ((0.0, p.tau_on, p.x0, p.v0, 0.0),
                              (p.tau_on, p.tau_off, x1, v1, p.F),
                              (p.tau_off, TWO_PI, x2, v2, 0.0)):
        m = max(2, int(np.ceil(n * (t1 - t0) / TWO_PI)) + 1)
        s = np.linspace(0.0, t1 - t0, m)
        x, v = _flow(xs, vs, F, s, a, k)
        pieces.append((t0 + s, x, v, np.full(m, F)))
    tau, x, v, F = (np.concatenate(c) for c in zip(*pieces))
    return {"tau": tau, "x": x, "v": v, "F": F, "viscous": -2.0 * a * v}


def defects(p: SMDParams, zeta: float) -> dict:
    """Boundary-condition defects of one set (nondimensional, absolute).

    ``x_defect = x(2π) − x(0)``, ``v_defect = ẋ(2π) − ẋ(0)``,
    ``energy_ratio_defect = K.E./P.E.(2π) − K.E./P.E.(0)`` (Eq. 22) and
    ``signed_ratio_defect = ẋ(2π)x(0) − ẋ(0)x(2π)`` (the form we constrain).
    """
    xf, vf = propagate(p.x0, p.v0, p.F, p.tau_on, p.tau_off, zeta)
    er0, erf = energy_ratio(p.x0, p.v0, zeta), energy_ratio(xf, vf, zeta)
    return {
        "x_f": float(xf), "v_f": float(vf),
        "x_defect": float(xf - p.x0), "v_defect": float(vf - p.v0),
        "energy_ratio_0": float(er0), "energy_ratio_f": float(erf),
        "energy_ratio_defect": float(erf - er0),
        "signed_ratio_defect": float(vf * p.x0 - p.v0 * xf),
    }


def _constraint_values(variant, x0, v0, xf, vf):
    """Equality residuals of a variant (before scaling), stacked on axis 0."""
    if variant == "x_periodic":
        return np.stack([xf - x0])
    if variant == "state_periodic":
        return np.stack([xf - x0, vf - v0])
    return np.stack([vf * x0 - v0 * xf])


def variant_defect(variant: str, d: dict) -> float:
    """The one number that says how far a set is from satisfying ``variant``.

    ``|x(2π) − x(0)|`` for ``x_periodic``, the max of |x| and |ẋ| defects for
    ``state_periodic``, and ``|K.E./P.E.(2π) − K.E./P.E.(0)|`` (Eq. 22) for
    ``energy_ratio``.
    """
    _check_variant(variant)
    if variant == "x_periodic":
        return abs(d["x_defect"])
    if variant == "state_periodic":
        return max(abs(d["x_defect"]), abs(d["v_defect"]))
    return abs(d["energy_ratio_defect"])


def evaluate(p: SMDParams, zeta: float, variant: str | None = None) -> dict:
    """Cost, impulse approximation and defects of one set.

    Returns
    -------
    dict: ``params``, ``zeta``, ``cost`` (Eq. 16), ``impulse`` (F·Δτ),
    ``cost_impulse_approx`` (F·Δτ/4π), the entries of :func:`defects` and,
    with ``variant``, ``defect`` (:func:`variant_defect`).
    """
    J = float(cost(p.x0, p.v0, p.F, p.tau_on, p.tau_off, zeta))
    imp = p.F * (p.tau_off - p.tau_on)
    out = {"params": p.as_dict(), "zeta": float(zeta), "cost": J, "impulse": imp,
           "cost_impulse_approx": imp / (2.0 * TWO_PI), **defects(p, zeta)}
    if variant is not None:
        out["defect"] = variant_defect(variant, out)
    return out


def _check_variant(variant):
    if variant not in VARIANTS:
        raise InputError("variant", f"unknown variant {variant!r}", ", ".join(VARIANTS))


class SMDResult(OptimizeResult):
    """Result of :func:`optimize` (an :class:`scipy.optimize.OptimizeResult`).

    Attributes
    ----------
    params : SMDParams
        The final parameter set.
    cost : float
        J of Eq. (16) at ``params``.
    defect : float
        :func:`variant_defect` at ``params``.
    defects : dict
        :func:`defects` at ``params``.
    success : bool
        SLSQP converged *and* ``defect <= ctol``.
    status : int
        SLSQP exit mode (0 converged, 9 iteration limit, ...), or 10 when
        SLSQP reported success but the constraint defect exceeds ``ctol``.
    message : str
    nit, nfev : int
    kkt_residual : float
        ∞-norm of the Lagrangian gradient over the free variables off their
        bounds, in scaled units (J/(F/4π) ≈ Δτ in rad; x0/x0_start).
    active_bounds : list of str
        E.g. ``["x0 at lower bound 0.0001", "tau_off - tau_on >= 0 (no force)"]``.
    notes : list of str
        Plain-language remarks (degenerate optimum, bound-limited result).
    x : ndarray, shape (len(free),)
        The free variables at the solution, in the order of ``free``.
    free : tuple of str
    variant : str
    zeta : float
    """


_MESSAGES = {
    0: "converged: KKT conditions met to ftol and constraints satisfied",
    1: "function evaluation failed (NaN/inf): the start is outside the model's range; "
       "check x0 (|v| must stay below 2 on the on-arc)",
    2: "more equality constraints than free variables: free more of x0, tau_on, tau_off",
    3: "LSQ subproblem iteration limit: the problem is badly scaled or nearly infeasible at this zeta",
    4: "inequality constraints incompatible: try a start closer to feasibility (see repair())",
    5: "singular matrix E in the LSQ subproblem: the constraint is degenerate here; try another start",
    6: "singular matrix C in the LSQ subproblem: the constraint may be infeasible with F fixed at this "
       "zeta (heavy damping: one pulse cannot restore x(0)); lower zeta or raise F",
    7: "rank-deficient equality constraints: the constraint is degenerate here; try another start",
    8: "positive directional derivative in line search: try a feasible start (repair()) or a larger ftol",
    9: "iteration limit reached: raise maxiter",
    10: "SLSQP stopped, but the constraint defect exceeds ctol: start from repair() or tighten ftol",
}


def _make_problem(variant, start, zeta, free, x0_bounds):
    """Scaled objective/constraint functions over the free variables."""
    a, k = damping_coefficients(zeta)
    base = np.array([start.x0, start.tau_on, start.tau_off])
    idx = [FREE_NAMES.index(n) for n in free]
    xs = abs(start.x0)                      # amplitude scale
    scale = np.array([xs, 1.0, 1.0])[idx]
    jscale = start.F / (2.0 * TWO_PI)       # J/jscale ≈ Δτ in rad

    def full(z):
        """Unscaled (x0, tau_on, tau_off) for z of shape (nfree, ...)."""
        z = np.asarray(z, float)
        u = np.broadcast_to(base.reshape(3, *([1] * (z.ndim - 1))), (3, *z.shape[1:])).copy()
        u[idx] = z * scale.reshape(-1, *([1] * (z.ndim - 1)))
        return u

    def fun(z):
        x0, ton, toff = full(z)
        return cost(x0, start.v0, start.F, ton, toff, zeta) / jscale

    def eq(z):
        x0, ton, toff = full(z)
        _, _, (xf, vf) = _arcs(x0, start.v0, start.F, ton, toff, a, k)
        c = _constraint_values(variant, x0, start.v0, xf, vf)
        return c / (xs * xs if variant == "energy_ratio" else xs)

    bounds_full = [tuple(b / xs for b in x0_bounds), (0.0, TWO_PI), (0.0, TWO_PI)]
    bounds = [bounds_full[i] for i in idx]
    return full, fun, eq, bounds, base[idx] / scale


def _central_jac(f, h=1e-6):
    """Central-difference Jacobian, all 2n columns in one batched call of ``f``.

    ``f`` maps z of shape (n,) to () or (m,), and z of shape (n, B) to (B,) or (m, B).
    """
    def jac(z):
        z = np.asarray(z, float)
        n = z.size
        steps = h * np.maximum(1.0, np.abs(z))
        F = np.asarray(f(np.concatenate([z[:, None] + np.diag(steps), z[:, None] - np.diag(steps)], axis=1)))
        return (F[..., :n] - F[..., n:]) / (2.0 * steps)
    return jac


def optimize(variant: str, start: SMDParams, zeta: float = 0.10, *,
             free=("tau_on", "tau_off"), x0_bounds=X0_BOUNDS, ftol: float = 1e-14,
             ctol: float = 1e-10, maxiter: int = 200, sinks=None) -> SMDResult:
    """Minimize J (Eq. 16) over the free design variables with SLSQP.

    Parameters
    ----------
    variant : {"x_periodic", "state_periodic", "energy_ratio"}
        Which equality constraint(s) (module docstring).
    start : SMDParams
        Start point; its ``v0`` and ``F`` (and any non-free variable) are held.
    zeta : float
        Damping ratio, ``0 <= ζ < 1`` (default 0.10, MODEL.md).
    free : sequence of str
        Subset of ``("x0", "tau_on", "tau_off")``.  Default: x0 held (the
        amplitude sets the energy level; freeing it drives J to 0 with x0).
    x0_bounds : (float, float)
        Envelope of x0 when free.
    ftol, maxiter : SLSQP options.
    ctol : float
        Largest accepted :func:`variant_defect` for ``success``.
    sinks : None, sink or list of sinks
        Telemetry (``logging_tools``): ``start``, one ``iterate`` per SLSQP
        iteration (``objective`` = J, ``constraint_violation``), ``finish``.

    Returns
    -------
    SMDResult
        Never raises for a failed solve; see ``status``/``message``.
    """
    _check_variant(variant)
    zeta = check_zeta(zeta)
    free = tuple(free)
    for n in free:
        if n not in FREE_NAMES:
            raise InputError("free", f"unknown design variable {n!r}", ", ".join(FREE_NAMES))
    if not free:
        raise InputError("free", "no design variable is free", ", ".join(FREE_NAMES))
    lo, hi = x0_bounds
    check_range("x0_bounds", np.array([lo, hi]), 0.0, None, lo_open=True)
    if not lo < hi:
        raise InputError("x0_bounds", f"lower bound {lo:g} is not below upper bound {hi:g}", "0 < lo < hi")
    sink = as_sink(sinks)
    full, fun, eq, bounds, z0 = _make_problem(variant, start, zeta, free, x0_bounds)
    z0 = np.clip(z0, [b[0] for b in bounds], [b[1] for b in bounds])
    cons = [{"type": "eq", "fun": eq, "jac": _central_jac(eq)}]
    if "tau_on" in free or "tau_off" in free:   # tau_off - tau_on >= 0
        def ineq(z):
            _, ton, toff = full(z)
            return np.stack([toff - ton])
        cons.append({"type": "ineq", "fun": ineq, "jac": _central_jac(ineq)})

    t0 = time.perf_counter()
    sink.start({
        "solver": "smd.optimize",
        "problem": {"name": f"smd.{variant}", "variant": variant, "zeta": zeta,
                    "free": list(free), "F": start.F, "v0": start.v0,
                    "start": start.as_dict()},
        "options": {"method": "SLSQP", "ftol": ftol, "ctol": ctol, "maxiter": maxiter,
                    "x0_bounds": [float(lo), float(hi)]},
        "model": None, "state_names": ["x_nd", "v_nd"], "x_name": "tau_rad",
    })
    it = [0]

    def callback(zk):
        zk = np.asarray(getattr(zk, "x", zk))
        viol = float(np.max(np.abs(eq(zk))))
        J = float(fun(zk)) * start.F / (2.0 * TWO_PI)
        sink.iterate({"iteration": it[0], "residual_norm": J, "objective": J,
                      "constraint_violation": viol, "residual_norms": {"constraint": viol},
                      "step_norm": None, "wall_time_s": time.perf_counter() - t0,
                      "p": full(zk).astype(float)})
        it[0] += 1

    status, message, res = 1, _MESSAGES[1], None
    try:
        if not np.isfinite(fun(z0)):
            raise ValueError("the cost at the start is not finite")
        with np.errstate(all="ignore"):
            res = minimize(fun, z0, jac=_central_jac(fun), method="SLSQP", bounds=bounds,
                           constraints=cons, callback=callback,
                           options={"ftol": ftol, "maxiter": maxiter})
        status = int(res.status)
        message = _MESSAGES.get(status, str(res.message))
        z = res.x
    except (ValueError, FloatingPointError) as exc:   # e.g. nonfinite objective at the start
        message = f"{_MESSAGES[1]} ({exc})"
        z = z0
    x0, ton, toff = (float(v) for v in full(z))
    toff = max(toff, ton)
    p = replace(start, x0=x0, tau_on=ton, tau_off=min(toff, TWO_PI))
    ev = evaluate(p, zeta, variant)
    if status == 0 and not ev["defect"] <= ctol:
        status, message = 10, _MESSAGES[10]
    active, notes = _active_and_notes(variant, p, free, x0_bounds, ev)
    kkt = _kkt_residual(fun, cons, bounds, np.asarray(z, float)) if res is not None else np.nan
    result = SMDResult(
        params=p, cost=ev["cost"], defect=ev["defect"], defects={k: ev[k] for k in defects(p, zeta)},
        success=status == 0, status=status, message=message,
        kkt_residual=kkt, nit=int(getattr(res, "nit", 0) or 0), nfev=int(getattr(res, "nfev", 0) or 0),
        active_bounds=active, notes=notes, free=free, variant=variant, zeta=zeta,
        x=np.array([getattr(p, n) for n in free]))
    tr = trajectory(p, zeta)
    sink.finish({"status": status, "success": result.success, "message": message,
                 "niter": result.nit, "objective": ev["cost"], "constraint_violation": ev["defect"],
                 "p": np.array([p.x0, p.tau_on, p.tau_off]),
                 "trajectory": {"x": tr["tau"], "y": np.vstack([tr["x"], tr["v"]])},
                 "wall_time_s": time.perf_counter() - t0})
    return result


def _kkt_residual(fun, cons, bounds, z):
    """∞-norm of ∇J − Aᵀλ over the free variables not on a bound (scaled units).

    λ is fitted by least squares (equality multipliers free, multipliers of
    active inequalities ≥ 0), so the residual does not depend on how SLSQP
    split them where constraint gradients are parallel (e.g. a zero-width pulse).
    The objective is scaled so that J/scale ≈ Δτ in rad, x0 by its start value.
    """
    rows, lo_l = [], []
    for c in cons:
        A = np.atleast_2d(c["jac"](z))
        if c["type"] == "ineq":
            A = A[np.atleast_1d(c["fun"](z)) <= 1e-10]
        rows.append(A)
        lo_l += [-np.inf if c["type"] == "eq" else 0.0] * A.shape[0]
    A = np.vstack(rows)
    lo, hi = np.array(bounds).T
    free = ~((z <= lo + 1e-9 * np.maximum(1, abs(lo))) | (z >= hi - 1e-9 * np.maximum(1, abs(hi))))
    g = np.asarray(_central_jac(fun)(z))[free]
    if not free.any():
        return 0.0
    At = A.T[free]
    lam = lsq_linear(At, g, bounds=(lo_l, np.inf)).x if A.shape[0] else np.zeros(0)
    return float(np.max(np.abs(g - At @ lam)))


def _active_and_notes(variant, p, free, x0_bounds, ev):
    """Active bounds and plain-language notes on an optimum."""
    active, notes = [], []
    tol = 1e-9
    if "x0" in free:
        if p.x0 <= x0_bounds[0] * (1 + 1e-6):
            active.append(f"x0 at lower bound {x0_bounds[0]:g}")
            notes.append("x0 sits on its lower bound: the required impulse, and so J, scales with the "
                         "amplitude; hold x0 fixed (the energy level) for a meaningful optimum")
        elif p.x0 >= x0_bounds[1] * (1 - 1e-6):
            active.append(f"x0 at upper bound {x0_bounds[1]:g}")
    if p.tau_off - p.tau_on <= tol:
        active.append("tau_off - tau_on >= 0 (no force)")
        if variant == "energy_ratio" and abs(ev["energy_ratio_defect"]) <= 1e-10:
            notes.append("degenerate optimum: the unforced motion satisfies Eq. 22 exactly (free decay "
                         "over one damped period scales (x, x') by exp(-2*pi*zeta/sqrt(1-zeta^2)), "
                         "Eq. 14), so the minimum cost is zero; the paper's point is not an optimum "
                         "of its stated problem")
    if p.tau_on <= tol:
        active.append("tau_on at lower bound 0")
    if p.tau_off >= TWO_PI - tol:
        active.append("tau_off at upper bound 2*pi")
    return active, notes


def _roots_near(f, s_lo, s_hi, s_ref, n=241):
    """Root of scalar ``f`` in [s_lo, s_hi] nearest to ``s_ref`` (None if no sign change)."""
    s = np.linspace(s_lo, s_hi, n)
    fs = np.array([f(si) for si in s])
    brackets = [(s[i], s[i + 1]) for i in range(n - 1) if np.sign(fs[i]) != np.sign(fs[i + 1])]
    if not brackets:
        return None
    roots = [brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
             for lo, hi in brackets]
    return min(roots, key=lambda r: abs(r - s_ref))


def repair(variant: str, p: SMDParams, zeta: float = 0.10) -> dict:
    """Smallest one-parameter change of a published set that satisfies ``variant``.

    ``x_periodic``: ``tau_off`` is adjusted (pulse width, i.e. impulse), x0 and
    ``tau_on`` held.  ``energy_ratio``: the pulse is shifted in τ with its width
    held (the root of the signed Eq. 22 residual nearest to the published
    timing).  ``state_periodic`` has two conditions and is not repaired by one
    parameter; use :func:`optimize`.

    Returns
    -------
    dict: ``ok`` (bool), ``params`` (SMDParams or None), ``changed`` (str) and
    ``message``.
    """
    _check_variant(variant)
    zeta = check_zeta(zeta)
    a, k = damping_coefficients(zeta)
    if variant == "x_periodic":
        def f(toff):
            (_, _, (xf, _)) = _arcs(p.x0, p.v0, p.F, p.tau_on, toff, a, k)
            return float(xf - p.x0)
        r = _roots_near(f, p.tau_on, TWO_PI, p.tau_off)
        changed, make = "tau_off", (lambda r: replace(p, tau_off=r))
    elif variant == "energy_ratio":
        w = p.tau_off - p.tau_on

        def f(ton):
            (_, _, (xf, vf)) = _arcs(p.x0, p.v0, p.F, ton, ton + w, a, k)
            return float((vf * p.x0 - p.v0 * xf) / p.x0)
        r = _roots_near(f, 0.0, TWO_PI - w, p.tau_on)
        changed, make = "tau_on and tau_off (shifted, width held)", (lambda r: replace(p, tau_on=r, tau_off=r + w))
    else:
        return {"ok": False, "params": None, "changed": "",
                "message": "state_periodic needs two parameters: use optimize()"}
    if r is None:
        return {"ok": False, "params": None, "changed": changed,
                "message": f"no {changed} in range satisfies {variant} with the other parameters held"}
    return {"ok": True, "params": make(r), "changed": changed, "message": "repaired"}


def fit_zeta(p: SMDParams, lo: float = 0.01, hi: float = 0.5) -> float | None:
    """ζ at which the set closes ``x(2π) = x(0)`` exactly (None if not in [lo, hi])."""
    def f(z):
        return float(propagate(p.x0, p.v0, p.F, p.tau_on, p.tau_off, z)[0] - p.x0)
    return _roots_near(f, lo, hi, 0.1, n=50)
