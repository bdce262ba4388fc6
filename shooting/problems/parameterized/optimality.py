"""First-order optimality of a parameter set: the KKT residual and the one-sided kink test.

The KKT residual fits the objective's gradient with the gradients of the active constraints
and bound normals (least-squares multipliers); on a layer boundary of the atmosphere, where
M0 = V0 / a(h(0)) has a kink, the conditions are those of the plane h(0) = const and the
kink itself is tested from both sides.
"""
from __future__ import annotations

import numpy as np

from ...models.config import ModelConfig
from ..cases import case_spec
from .envelope import envelope_for
from .params import FREE, as_params
from .problem import Problem, null_space

__all__ = ["active_bounds", "kkt", "kink_test", "check_optimum"]


def active_bounds(x, tol):
    """(index, upper) of the scaled variables within ``tol`` of a bound of [0, 1]."""
    return [(i, x[i] >= 1 - tol) for i in range(x.size) if x[i] <= tol or x[i] >= 1 - tol]


def kkt(pb: Problem, x, active_tol=1e-7, kink=False):
    """KKT residual at x (scaled variables, objective in g/m = 1e3 kg/m).

    The gradient of J is fitted by least squares with the gradients of the equality
    constraint, of the active path constraints (Mach >= 6, alpha range) and the normals of
    the active bounds.  With ``kink=True`` (h(0) on a layer boundary of the atmosphere,
    where M0 = V0 / a(h(0)) is not differentiable) everything is taken in the tangent space
    of the plane h(0) = const, where J and the constraint are smooth; the boundary is then
    one more active constraint, tested by :func:`kink_test`.

    Returns
    -------
    dict with ``residual`` (inf-norm of the Lagrangian gradient), ``grad_norm``,
    ``multipliers`` (name -> value; >= 0 expected for inequalities and bounds),
    ``sign_ok`` and ``active`` (names).
    """
    T = null_space(pb.h0_normal()[None], x.size) if kink else np.eye(x.size)
    G = pb.gradients(x, T if kink else None)
    ev = pb.values(x)
    rows, names, ineq = [G[1]], ["periodicity" if not pb.damped else "energy ratio"], [False]
    if ev.mach_min[0] - pb.mach_min <= 1e-6:
        rows.append(G[2]), names.append("mach >= 6"), ineq.append(True)
    if ev.alpha_margin_deg[0] <= 1e-6:
        rows.append(G[3]), names.append("alpha within its range"), ineq.append(True)
    for i, upper in active_bounds(x, active_tol):
        e = np.zeros(x.size)
        e[i] = -1.0 if upper else 1.0
        rows.append(T.T @ e), names.append(pb.bound_name(i, upper)), ineq.append(True)
    A = np.array(rows)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(G[0]))):  # e.g. a point outside the model
        return dict(residual=float("inf"), grad_norm=float("inf"), multipliers={n: float("nan") for n in names},
                    sign_ok=False, active=names[1:] + (["h(0) on an atmosphere layer boundary"] if kink else []))
    lam, *_ = np.linalg.lstsq(A.T, G[0], rcond=None)
    res = G[0] - A.T @ lam
    scale = max(1.0, float(np.max(np.abs(G[0]))))
    sign_ok = bool(np.all(lam[np.array(ineq)] >= -1e-6 * scale)) if any(ineq) else True
    active = names[1:] + (["h(0) on an atmosphere layer boundary"] if kink else [])
    return dict(residual=float(np.max(np.abs(res))), grad_norm=float(np.max(np.abs(G[0]))),
                multipliers={n: float(v) for n, v in zip(names, lam)}, sign_ok=sign_ok, active=active)


def kink_test(pb: Problem, x, dh: float = 2.0):
    """One-sided test of a minimum on the kink h(0) = layer boundary.

    Moves h(0) by +-dh metres (along the normal of the plane, within the bounds) and
    restores the equality constraint by one Newton step along the constraint gradient in the
    plane; a minimum on the kink has J larger on both sides.

    Returns
    -------
    dict with ``dJ_kg_m`` (increase of J below and above) and ``ok``.
    """
    w = pb.h0_normal()
    for i, _ in active_bounds(x, 1e-9):  # move only the variables off their bounds
        w[i] = 0.0
    if not np.any(w):
        return dict(dJ_kg_m=[float("nan")] * 2, ok=False)
    T = null_space(np.vstack([w] + [np.eye(x.size)[i] for i, _ in active_bounds(x, 1e-9)]), x.size)
    out = []
    for sgn in (-1.0, 1.0):
        xs = x + sgn * dh * w / (w @ w)
        for _ in range(3):  # Newton on c = 0 along the constraint gradient within the plane
            c = float(pb.values(xs).constraint[0])
            if not np.isfinite(c) or abs(c) < 1e-12:
                break
            g = T @ pb.gradients(xs, T)[1]
            xs = xs - c * g / (g @ g)
        ev = pb.values(xs)
        out.append(float(ev.J_kg_m[0] - pb.values(x).J_kg_m[0]) if abs(ev.constraint[0]) < 1e-9 else float("nan"))
    return dict(dJ_kg_m=out, ok=bool(all(np.isfinite(out)) and min(out) > 0))


def check_optimum(case: str, params: dict, cfg: ModelConfig | None = None, *, fixed=(),
                  envelope: dict | None = None, fd_step: float = 1e-5, kink_tol_m: float = 1e-3) -> dict:
    """Constraints and KKT conditions of a claimed optimum (e.g. a cached seed).

    Returns
    -------
    dict with ``constraint`` (signed), ``mach_min``, ``alpha_margin_deg``, ``inside_envelope``,
    ``kink`` (h(0) on a layer boundary), ``kink_test`` (or None) and the :func:`kkt` entries.
    """
    spec = case_spec(case)
    free = tuple(n for n in FREE[spec.name] if n not in fixed)
    env = envelope_for(spec.name, params, envelope)
    pb = Problem(spec.name, params, free, env, cfg, {}, fd_step)
    x = pb.x_of(as_params(params)[0])
    inside = bool(np.all((x >= -1e-12) & (x <= 1 + 1e-12)))
    x = np.clip(x, 0.0, 1.0)
    _, dist = pb.nearest_kink(x)
    kink = bool(abs(dist) <= kink_tol_m and np.any(pb.h0_normal()))
    K = kkt(pb, x, kink=kink)
    ev = pb.values(x)
    return dict(constraint=float(ev.constraint[0]), mach_min=float(ev.mach_min[0]),
                alpha_margin_deg=float(ev.alpha_margin_deg[0]), J_kg_m=float(ev.J_kg_m[0]),
                inside_envelope=inside, kink=kink, kink_test=kink_test(pb, x) if kink else None, **K)
