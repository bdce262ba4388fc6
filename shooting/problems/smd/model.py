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

The optimization, its repair of published sets and the well-posedness of the variants:
:mod:`.optimization`.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ...errors import InputError, check_range

__all__ = [
    "SMDParams", "VARIANTS", "FREE_NAMES", "TWO_PI", "check_zeta", "damping_coefficients", "propagate",
    "trajectory", "cost", "energy_ratio", "evaluate", "defects", "variant_defect", "check_variant",
    "constraint_values", "arcs",
]

TWO_PI = 2.0 * np.pi
VARIANTS = ("x_periodic", "state_periodic", "energy_ratio")
FREE_NAMES = ("x0", "tau_on", "tau_off")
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


def arcs(x0, v0, F, tau_on, tau_off, a, k):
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
    return arcs(*np.broadcast_arrays(*map(np.asarray, (x0, v0, F, tau_on, tau_off))), a, k)[2]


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
    (x1, v1), _, _ = arcs(x0, v0, F, tau_on, tau_off, a, k)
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
    (x1, v1), (x2, v2), _ = arcs(p.x0, p.v0, p.F, p.tau_on, p.tau_off, a, k)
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


def constraint_values(variant, x0, v0, xf, vf):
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
    check_variant(variant)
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


def check_variant(variant):
    """InputError unless ``variant`` is one of :data:`VARIANTS`."""
    if variant not in VARIANTS:
        raise InputError("variant", f"unknown variant {variant!r}", ", ".join(VARIANTS))
