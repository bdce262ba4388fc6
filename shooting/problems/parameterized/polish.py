"""The KKT polish: Newton iterations on the KKT system of the active set.

SLSQP's quasi-Newton model converges slowly on the parameter optimizations (the reduced
Hessian is ill-conditioned); Newton steps with a finite-difference Hessian of the
Lagrangian make the optimum exact to the evaluation's precision.
"""
from __future__ import annotations

import numpy as np

from .optimality import active_bounds, kkt
from .problem import Problem, null_space

__all__ = ["polish", "polish_candidates"]


def _second_differences(pb: Problem, x, D, h):
    """Hessians of J (g/m) and of the constraint along the columns of D (n, k) by central
    second differences of values (one batched evaluation), each (k, k); None if a point
    leaves the domain."""
    k = D.shape[1]
    E = D.T * h
    pts = [x]
    for i in range(k):
        pts += [x + E[i], x - E[i]]
    pairs = [(i, j) for i in range(k) for j in range(i + 1, k)]
    for i, j in pairs:
        pts += [x + E[i] + E[j], x + E[i] - E[j], x - E[i] + E[j], x - E[i] - E[j]]
    X = np.array(pts)
    if not np.all(pb.valid(X)):
        return None
    ev = pb.evaluate(pb.params(X))
    out = []
    for f in (ev.J_kg_m * 1e3, ev.constraint):
        H = np.empty((k, k))
        for i in range(k):
            H[i, i] = (f[1 + 2 * i] - 2 * f[0] + f[2 + 2 * i]) / h ** 2
        for n, (i, j) in enumerate(pairs):
            q = f[1 + 2 * k + 4 * n: 5 + 2 * k + 4 * n]
            H[i, j] = H[j, i] = (q[0] - q[1] - q[2] + q[3]) / (4 * h * h)
        out.append(H)
    return out


def polish(pb: Problem, x, kink: bool = False, maxiter: int = 10, h: float = 1e-3,
            tol: float = 1e-10, bound_tol: float = 1e-6):
    """Newton iterations on the KKT system of the active set at x.

    Variables within ``bound_tol`` of a bound are held there (and, with ``kink``, h(0) is
    held on its layer boundary); in the remaining subspace (basis D) the step solves
    [H_L, -a; a^T, 0] [dz; dlam] = -[g - lam a; c] with H_L = H_J - lam H_c by second
    differences (:func:`_second_differences`).  A step that crosses a bound is cut there and
    the variable is held; at a KKT point a held variable whose bound multiplier has the
    wrong sign is released once.  Path constraints must be inactive.

    Returns
    -------
    dict with ``ok``, ``x``, ``message``.
    """
    x = np.clip(np.asarray(x, float).copy(), 0.0, 1.0)
    ev = pb.values(x)
    if not np.isfinite(ev.J_kg_m[0]) or ev.mach_min[0] - pb.mach_min < 1e-3 or ev.alpha_margin_deg[0] < 1e-3:
        return dict(ok=False, x=x, message="polish skipped: a path constraint is active or the point is infeasible")
    if kink:  # put h(0) exactly on the boundary
        w = pb.h0_normal()
        x = x - pb.nearest_kink(x)[1] * w / (w @ w)
    x[x < bound_tol] = 0.0
    x[x > 1 - bound_tol] = 1.0
    held = (x == 0.0) | (x == 1.0)
    J0 = float(pb.values(x).J_kg_m[0])
    released = set()
    r_prev, grew = np.inf, 0
    for k in range(maxiter):
        rows = [np.eye(x.size)[i] for i in np.flatnonzero(held)] + ([pb.h0_normal()] if kink else [])
        D = null_space(np.array(rows).reshape(len(rows), x.size), x.size)
        if D.shape[1] == 0:
            return dict(ok=False, x=x, message="polish stopped: no free direction")
        G = pb.gradients(x, D)
        if not np.all(np.isfinite(G[:2])):
            return dict(ok=False, x=x, message="polish stopped: non-finite gradient")
        g, a, c = G[0], G[1], float(pb.values(x).constraint[0])
        lam = float(a @ g / (a @ a))
        r_now = max(np.max(np.abs(g - lam * a)), abs(c))
        grew = grew + 1 if r_now > r_prev else 0
        if grew >= 2:
            return dict(ok=False, x=x, message="polish stopped: the KKT residual grows (not near a KKT point yet)")
        r_prev = r_now
        if np.max(np.abs(g)) <= tol and abs(c) > tol:  # J flat here (a glide): restore c only
            x = np.clip(x - c * (D @ a) / (a @ a), 0.0, 1.0)
            continue
        if max(np.max(np.abs(g - lam * a)), abs(c)) <= tol:
            K = kkt(pb, x, kink=kink)
            wrong = [i for i, upper in active_bounds(x, 0.0)
                     if K["multipliers"].get(pb.bound_name(i, upper), 0.0) < -1e-6 and i not in released]
            if not wrong:
                break
            held[wrong[0]] = False
            released.add(wrong[0])
            continue
        H = None
        for hh in (h, h / 10, h / 100):  # smaller steps next to a bound
            H = _second_differences(pb, x, D, hh)
            if H is not None:
                break
        if H is None:
            return dict(ok=False, x=x, message="polish stopped: second differences leave the domain")
        n = D.shape[1]
        K = np.zeros((n + 1, n + 1))
        K[:n, :n], K[:n, n], K[n, :n] = H[0] - lam * H[1], -a, a
        try:
            step = np.linalg.solve(K, -np.concatenate([g - lam * a, [c]]))
        except np.linalg.LinAlgError:
            return dict(ok=False, x=x, message="polish stopped: singular KKT matrix")
        xn = x + D @ step[:n]
        hit = (xn <= 0.0) | (xn >= 1.0)
        xn = np.clip(xn, 0.0, 1.0)
        if not np.isfinite(pb.values(xn).J_kg_m[0]):
            return dict(ok=False, x=x, message="polish stopped: Newton step left the feasible region")
        x = xn
        held |= hit
    else:
        return dict(ok=False, x=x, message=f"polish: no convergence in {maxiter} Newton steps")
    J1 = float(pb.values(x).J_kg_m[0])
    where = " with h(0) on the atmosphere layer boundary" if kink else ""
    return dict(ok=True, x=x, message=f"KKT polish{where}: {k} Newton steps, J changed by {J1 - J0:+.3e} kg/m")


def polish_candidates(pb: Problem, starts, kink_band_m):
    """Polish from each start in turn (plain, then with h(0) on a nearby layer boundary);
    the first that converges wins.  Returns (polish result, kink flag)."""
    msgs = []
    for x in starts:
        pol = polish(pb, x)
        if pol["ok"]:
            return pol, False
        msgs.append(pol["message"])
        hk, dist = pb.nearest_kink(x)
        if abs(dist) < kink_band_m:
            pol = polish(pb, x, kink=True)
            if pol["ok"]:
                return pol, True
            msgs.append(f"with h(0) held on the {hk:.0f} m layer boundary: {pol['message']}")
    return dict(ok=False, x=starts[-1], message="; ".join(msgs)), False
