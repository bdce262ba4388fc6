"""Parameter optimization of the profiles P1-P5 (SLSQP over an explicit flight envelope).

The paper minimizes J (Eq. 39) over (h_a, h_b, h_c, M0, r_u, r_d) [+ r_f for P4, + r_f and
eta for P5] subject to periodicity M(r_f) = M0 (P1-P4) or the energy ratio
K.E./P.E.(r_f) = K.E./P.E.(0) (P5), with Mach >= 6 along the path.  In this model the
problem has no interior optimum (MODEL.md item 2: J falls with the energy level, so an
unbounded search runs to h_c ~ 100 km, M0 ~ 30); the optimization therefore runs inside an
explicit envelope of bounds on the design variables (:data:`DEFAULT_ENVELOPE`, printed
by every command that uses it), or with M0 held at the paper's value (``fixed=("M0",)``).

Gradients are central finite differences computed in one batched evaluation
(:func:`.param_eval.evaluate_batch`, all columns at once), in variables scaled to [0, 1]
over the envelope.  The result reports iterations, constraint violation, the KKT residual
(least-squares multipliers of the active constraints and bounds) and the active bounds.
"""
from __future__ import annotations

import copy
import time
import numpy as np
from scipy.optimize import OptimizeResult, brentq, minimize

import logging_tools

from ..errors import InputError
from ..models.config import DEFAULT, ModelConfig
from .cases import case_config, case_spec
from .param_eval import FREE, NAMES, STATE_NAMES, as_params, evaluate_batch, params_dict
from .param_eval import _kink_levels, published_params, trajectory

__all__ = ["DEFAULT_ENVELOPE", "ENVELOPE_LIMITS", "REPAIR_VARIABLE", "envelope_for", "format_envelope", "repair",
           "optimize", "ParamOptResult", "kkt", "kink_test", "check_optimum"]

_I = {n: i for i, n in enumerate(NAMES)}

#: Default flight envelope (bounds of the design variables, SI).  It contains every
#: published Table 5 set; its upper M0 and h_c bounds are where the runaway of MODEL.md
#: item 2 stops.  The throttle switches are not bounded separately: the optimizer works
#: with the fractions f_u = r_u / r_f and f_b = (r_d - r_u) / (r_f - r_u) in [0, 1], so
#: that 0 <= r_u <= r_d <= r_f always holds.
DEFAULT_ENVELOPE = {
    "h_a_m": (0.0, 15_000.0),
    "h_b_m": (-5_000.0, 5_000.0),
    "h_c_m": (35_000.0, 50_000.0),
    "r_f_m": (800_000.0, 1_600_000.0),
    "M0": (6.0, 16.0),
    "eta": (0.0, 5.0),
}
_THROTTLE = ("r_u_m", "r_d_m")

#: The variable a published set is repaired with (1-D root of the constraint): the end of
#: the burn for the periodic cases; M0 for P5, whose constraint concerns the initial state
#: (the burn moves the energy ratio only ~0.1 over its whole length).
REPAIR_VARIABLE = {"P1": "r_d_m", "P2": "r_d_m", "P3": "r_d_m", "P4": "r_d_m", "P5": "M0"}

# SLSQP exit modes (scipy.optimize._slsqp_py) -> short meaning
_SLSQP = {0: "optimization terminated successfully", 1: "function evaluation required",
          2: "more equality constraints than independent variables",
          3: "more than 3*n iterations in the LSQ subproblem", 4: "inequality constraints incompatible",
          5: "singular matrix E in LSQ subproblem", 6: "singular matrix C in LSQ subproblem",
          7: "rank-deficient equality constraint subproblem HFTI",
          8: "positive directional derivative for linesearch", 9: "iteration limit reached"}


#: Where an envelope bound may lie at all: the model's validity (altitudes inside the
#: 0-86 km of the 1976 atmosphere, Mach >= 6 of the fits, a positive period).  A bound
#: outside these limits is an input error, not a failed optimization.
ENVELOPE_LIMITS = {
    "h_a_m": (-86_000.0, 86_000.0),
    "h_b_m": (-86_000.0, 86_000.0),
    "h_c_m": (0.0, 86_000.0),
    "r_f_m": (1_000.0, 20_000_000.0),
    "M0": (6.0, 40.0),
    "eta": (-50.0, 50.0),
}


def envelope_for(case: str, params: dict, envelope: dict | None = None) -> dict:
    """The envelope of ``case``: :data:`DEFAULT_ENVELOPE` overridden by ``envelope``.

    Raises :class:`~shooting.errors.InputError` for an unknown variable, bounds that are not
    finite with lo < hi, or bounds outside :data:`ENVELOPE_LIMITS`.
    """
    env = {**DEFAULT_ENVELOPE, **(envelope or {})}
    for k, (lo, hi) in env.items():
        if k not in DEFAULT_ENVELOPE:
            raise InputError("envelope", f"unknown variable {k!r}", ", ".join(DEFAULT_ENVELOPE))
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise InputError(f"envelope {k}", f"bounds ({lo:g}, {hi:g})", "finite lo < hi")
        a, b = ENVELOPE_LIMITS[k]
        if lo < a or hi > b:
            raise InputError(f"envelope {k}", f"bounds ({lo:g}, {hi:g}) outside the model's range",
                             f"{a:g} <= lo < hi <= {b:g}")
    return env


def format_envelope(env: dict) -> str:
    """One line per variable: ``name  [lo, hi]``, and the throttle ordering."""
    lines = [f"  {k:<6} [{lo:g}, {hi:g}]" for k, (lo, hi) in env.items()]
    return "\n".join(lines + ["  r_u_m, r_d_m: 0 <= r_u <= r_d <= r_f"])


# --------------------------------------------------------------------------- the problem

class _Problem:
    """Scaled variables x in [0, 1]^n <-> parameter rows; cached batched evaluations.

    x holds, in the order of ``names``, the free envelope variables scaled to their bounds
    and the throttle fractions: ``f_u`` = r_u / r_d_or_r_f and ``f_b`` = (r_d - r_u) /
    (r_f - r_u) (whichever of r_u, r_d is free).
    """

    def __init__(self, case, base_params, free, env, cfg, eval_options, fd_step):
        self.case, self.free, self.env, self.cfg = case, tuple(free), env, cfg
        self.base = as_params(base_params)[0]
        self.box = [n for n in self.free if n not in _THROTTLE]
        self.thr = [n for n in _THROTTLE if n in self.free]
        self.names = self.box + [{"r_u_m": "f_u", "r_d_m": "f_b"}[n] for n in self.thr]
        self.idx = np.array([_I[n] for n in self.box], int)
        self.lo = np.array([env[n][0] for n in self.box])
        self.hi = np.array([env[n][1] for n in self.box])
        self.eval_options = eval_options
        self.fd_step = fd_step
        self.damped = case_spec(case).damped
        self._cache = {}
        self._grad_cache = {}
        self.nfev = 0
        self.mach_min = (DEFAULT if cfg is None else cfg).vehicle.mach_min

    def params(self, X):
        X = np.atleast_2d(X)
        nb = len(self.box)
        P = np.repeat(self.base[None], X.shape[0], axis=0)
        P[:, self.idx] = self.lo + X[:, :nb] * (self.hi - self.lo)
        rf = P[:, _I["r_f_m"]]
        f = dict(zip(self.thr, X[:, nb:].T))
        if "r_u_m" in f:
            top = rf if "r_d_m" in f else P[:, _I["r_d_m"]]
            P[:, _I["r_u_m"]] = f["r_u_m"] * top
        if "r_d_m" in f:
            ru = P[:, _I["r_u_m"]]
            P[:, _I["r_d_m"]] = ru + f["r_d_m"] * (rf - ru)
        return P

    def x_of(self, row):
        row = np.asarray(row, float)
        x = list((row[self.idx] - self.lo) / (self.hi - self.lo))
        ru, rd, rf = row[_I["r_u_m"]], row[_I["r_d_m"]], row[_I["r_f_m"]]
        if "r_u_m" in self.thr:
            top = rf if "r_d_m" in self.thr else rd
            x.append(ru / top if top > 0 else 0.0)
        if "r_d_m" in self.thr:
            x.append((rd - ru) / (rf - ru) if rf > ru else 0.0)
        return np.array(x)

    def bound_name(self, i, upper):
        """The envelope bound of variable i in words."""
        n = self.names[i]
        if n == "f_u":
            return ("r_u_m = r_f_m" if "r_d_m" in self.thr else "r_u_m = r_d_m") if upper else "r_u_m >= 0"
        if n == "f_b":
            return "r_d_m <= r_f_m" if upper else "r_d_m = r_u_m (no burn)"
        return f"{n} <= {self.hi[i]:g}" if upper else f"{n} >= {self.lo[i]:g}"

    def _valid(self, X):
        return np.all((X >= 0.0) | (np.arange(X.shape[1]) < len(self.box)), axis=1) & \
            np.all((X <= 1.0) | (np.arange(X.shape[1]) < len(self.box)), axis=1) & \
            (self.params(X)[:, _I["M0"]] >= self.mach_min) & (self.params(X)[:, _I["r_f_m"]] >= 1e3)

    def _eval(self, P):
        self.nfev += P.shape[0]
        return evaluate_batch(P, self.case, self.cfg, **self.eval_options)

    def values(self, x):
        """The evaluation at x (cached)."""
        key = x.tobytes()
        if key not in self._cache:
            self._cache[key] = self._eval(self.params(x))
        return self._cache[key]

    def gradients(self, x, D=None):
        """Derivatives of (J in g/m, constraint, mach_min, alpha_margin_deg) along the columns of
        D (default: the coordinate directions), (4, k).

        Central differences with step ``fd_step``, one-sided where a central step would leave
        the domain (a throttle fraction outside [0, 1], M0 < 6); all columns in one batch.
        """
        key = x.tobytes() + (b"" if D is None else np.asarray(D).tobytes())
        if key in self._grad_cache:
            return self._grad_cache[key]
        D = np.eye(x.size) if D is None else np.asarray(D)
        k = D.shape[1]
        d = self.fd_step
        Xp, Xm = x + d * D.T, x - d * D.T
        vp, vm = self._valid(Xp), self._valid(Xm)
        X = np.vstack([x[None], Xp[vp], Xm[vm]])
        ev = self._eval(self.params(X))
        self._cache.setdefault(x.tobytes(), _take(ev, 0))
        f = np.stack([ev.J_kg_m * 1e3, ev.constraint, ev.mach_min, ev.alpha_margin_deg])  # (4, rows)
        f0 = f[:, :1]
        fp = np.full((4, k), np.nan)
        fm = np.full((4, k), np.nan)
        fp[:, vp] = f[:, 1:1 + vp.sum()]
        fm[:, vm] = f[:, 1 + vp.sum():]
        G = np.where(vp & vm, (fp - fm) / (2 * d), np.where(vp, (fp - f0) / d, (f0 - fm) / d))
        self._grad_cache[key] = G
        return G

    def h0_normal(self):
        """d h(0) / dx (h(0) = h_a + h_b + h_c for Eqs. 41-42), in scaled variables (n,)."""
        w = np.zeros(len(self.names))
        for i, n in enumerate(self.box):
            if n in ("h_a_m", "h_b_m", "h_c_m"):
                w[i] = self.hi[i] - self.lo[i]
        return w

    def h0(self, x):
        p = self.params(x)[0]
        return p[_I["h_a_m"]] + p[_I["h_b_m"]] + p[_I["h_c_m"]]

    def nearest_kink(self, x):
        """(altitude, distance) of the atmosphere layer boundary nearest to h(0)."""
        cfg = case_config(self.case, DEFAULT if self.cfg is None else self.cfg)
        lev = _kink_levels(cfg)
        h0 = self.h0(x)
        j = int(np.argmin(np.abs(lev - h0)))
        return float(lev[j]), float(h0 - lev[j])


def _take(ev, b):
    """A one-member copy of a BatchEvaluation (arrays sliced to b:b+1)."""
    out = copy.copy(ev)
    for k, v in ev.__dict__.items():
        if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == ev.params.shape[0]:
            setattr(out, k, v[b:b + 1])
        elif isinstance(v, list):
            setattr(out, k, v[b:b + 1])
    out._sol = None
    return out


def _null(A, n):
    """Orthonormal basis (n, n - rank) of the null space of the rows of A (m, n)."""
    if A.size == 0:
        return np.eye(n)
    _, sv, Vt = np.linalg.svd(A)
    rank = int(np.sum(sv > 1e-12 * max(1.0, sv[0])))
    return Vt[rank:].T


# --------------------------------------------------------------------------- KKT

def _active_bounds(x, tol):
    return [(i, x[i] >= 1 - tol) for i in range(x.size) if x[i] <= tol or x[i] >= 1 - tol]


def kkt(pb: _Problem, x, active_tol=1e-7, kink=False):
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
    T = _null(pb.h0_normal()[None], x.size) if kink else np.eye(x.size)
    G = pb.gradients(x, T if kink else None)
    ev = pb.values(x)
    rows, names, ineq = [G[1]], ["periodicity" if not pb.damped else "energy ratio"], [False]
    if ev.mach_min[0] - pb.mach_min <= 1e-6:
        rows.append(G[2]), names.append("mach >= 6"), ineq.append(True)
    if ev.alpha_margin_deg[0] <= 1e-6:
        rows.append(G[3]), names.append("alpha within its range"), ineq.append(True)
    for i, upper in _active_bounds(x, active_tol):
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


def kink_test(pb: _Problem, x, dh: float = 2.0):
    """One-sided test of a minimum on the kink h(0) = layer boundary.

    Moves h(0) by +-dh metres (along the normal of the plane, within the bounds) and
    restores the equality constraint by one Newton step along the constraint gradient in the
    plane; a minimum on the kink has J larger on both sides.

    Returns
    -------
    dict with ``dJ_kg_m`` (increase of J below and above) and ``ok``.
    """
    w = pb.h0_normal()
    for i, _ in _active_bounds(x, 1e-9):  # move only the variables off their bounds
        w[i] = 0.0
    if not np.any(w):
        return dict(dJ_kg_m=[float("nan")] * 2, ok=False)
    T = _null(np.vstack([w] + [np.eye(x.size)[i] for i, _ in _active_bounds(x, 1e-9)]), x.size)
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


# --------------------------------------------------------------------------- polish

def _second_differences(pb: _Problem, x, D, h):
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
    if not np.all(pb._valid(X)):
        return None
    ev = pb._eval(pb.params(X))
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


def _polish(pb: _Problem, x, kink: bool = False, maxiter: int = 10, h: float = 1e-3,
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
        D = _null(np.array(rows).reshape(len(rows), x.size), x.size)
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
            wrong = [i for i, upper in _active_bounds(x, 0.0)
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


def _polish_candidates(pb: _Problem, starts, kink_band_m):
    """Polish from each start in turn (plain, then with h(0) on a nearby layer boundary);
    the first that converges wins.  Returns (polish result, kink flag)."""
    msgs = []
    for x in starts:
        pol = _polish(pb, x)
        if pol["ok"]:
            return pol, False
        msgs.append(pol["message"])
        hk, dist = pb.nearest_kink(x)
        if abs(dist) < kink_band_m:
            pol = _polish(pb, x, kink=True)
            if pol["ok"]:
                return pol, True
            msgs.append(f"with h(0) held on the {hk:.0f} m layer boundary: {pol['message']}")
    return dict(ok=False, x=starts[-1], message="; ".join(msgs)), False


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
    pb = _Problem(spec.name, params, free, env, cfg, {}, fd_step)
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


# --------------------------------------------------------------------------- repair

def repair(case: str, params: dict, cfg: ModelConfig | None = None, variable: str | None = None,
           bracket=None, xtol: float = 1e-9, **eval_options) -> dict:
    """Close the case's constraint exactly by changing one variable (1-D root, Brent).

    Parameters
    ----------
    case : {"P1", ..., "P5"}
    params : dict
        The set to repair (e.g. :func:`.param_eval.published_params`).
    variable : str, optional
        Default :data:`REPAIR_VARIABLE` of the case.
    bracket : (lo, hi), optional
        Search interval; default r_d in [r_u, r_f], M0 in [0.85, 1.15] x its value,
        otherwise +-20 % of the value.

    Returns
    -------
    dict with ``ok``, ``params`` (repaired), ``variable``, ``change`` (new - old),
    ``constraint`` (the remaining constraint value), ``message``.
    """
    spec = case_spec(case)
    var = variable or REPAIR_VARIABLE[spec.name]
    if var not in NAMES:
        raise InputError("variable", f"unknown variable {var!r}", ", ".join(NAMES))
    p0 = dict(params)
    if bracket is None:
        if var == "r_d_m":
            bracket = (p0["r_u_m"], p0["r_f_m"])
        elif var == "M0":
            bracket = (0.85 * p0["M0"], 1.15 * p0["M0"])
        else:
            v = p0[var]
            bracket = (v - 0.2 * abs(v) - 1e-3, v + 0.2 * abs(v) + 1e-3)

    def c_of(vals):
        P = np.repeat(as_params(p0), len(vals), axis=0)
        P[:, _I[var]] = vals
        return evaluate_batch(P, spec.name, cfg, **eval_options).constraint

    # bracket on a vectorized scan, then Brent on the sign change next to the old value
    grid = np.linspace(bracket[0], bracket[1], 33)
    c = c_of(grid)
    ok = np.isfinite(c)
    sc = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(c[:-1]) != np.sign(c[1:])))
    if sc.size == 0:
        return dict(ok=False, params=p0, variable=var, change=0.0, constraint=float("nan"),
                    message=f"no sign change of the constraint for {var} in [{bracket[0]:g}, {bracket[1]:g}]: "
                            "try another variable or a wider bracket")
    j = sc[np.argmin(np.abs(0.5 * (grid[sc] + grid[sc + 1]) - p0[var]))]
    root = brentq(lambda v: float(c_of([v])[0]), grid[j], grid[j + 1], xtol=xtol, rtol=1e-15)
    out = dict(p0, **{var: float(root)})
    cval = float(c_of([root])[0])
    return dict(ok=True, params=out, variable=var, change=float(root - p0[var]), constraint=cval,
                message=f"{var} changed by {root - p0[var]:+.6g} to close the constraint")


# --------------------------------------------------------------------------- optimize

class ParamOptResult(OptimizeResult):
    """Result of :func:`optimize` (an ``OptimizeResult``; attribute access).

    Attributes
    ----------
    params : dict
        The optimum, all :data:`NAMES`.
    J_kg_m, constraint : float
        Objective and signed equality-constraint value at the optimum.
    success : bool
        SLSQP converged, the constraints hold (|c| <= ``ctol``, Mach >= 6) and the KKT
        residual is below ``kkt_tol``.
    status : int
        SLSQP's exit mode (0 = converged); 10 if SLSQP stopped at a point worse than the
        start (the start is returned).
    message : str
    nit, nfev : int
        SLSQP iterations; trajectory evaluations (every batch member counts).
    constraint_violation : float
        max(|c|, Mach deficit, throttle-order deficit).
    kkt_residual : float
        inf-norm of the Lagrangian gradient (scaled variables, J in g/m).
    multipliers : dict
    active_bounds : list of str
        Envelope bounds and inequality constraints active at the optimum, in words.
    free, fixed : tuple of str
    envelope : dict
    notes : list of str
        Plain-language remarks (envelope bound active, zero-fuel glide, ...).
    evaluation : dict
        :meth:`.param_eval.BatchEvaluation.row` at the optimum.
    wall_time_s : float
    """


def _record(pb, x, it, t0):
    ev = pb.values(x)
    J = float(ev.J_kg_m[0])
    c = float(ev.constraint[0])
    return dict(iteration=it, residual_norm=J, objective=J, constraint_violation=abs(c),
                residual_norms={"objective_J_kg_m": J, "constraint": abs(c)}, step_norm=None,
                wall_time_s=time.perf_counter() - t0, p=pb.params(x)[0].copy())


def optimize(case: str, start: dict | None = None, cfg: ModelConfig | None = None, *,
             fixed=(), envelope: dict | None = None, maxiter: int = 100, ftol: float = 1e-12,
             fd_step: float = 1e-5, ctol: float = 1e-10, kkt_tol: float = 1e-6, polish: bool = True,
             kink_band_m: float = 300.0, chunk_iter: int = 20, sinks=None,
             **eval_options) -> ParamOptResult:
    """Minimize J of ``case`` with SLSQP over the envelope, from ``start``.

    Parameters
    ----------
    case : {"P1", ..., "P5"}
    start : dict, optional
        Starting set (default the published set); variables not free in the case are held
        at its values (r_f for P1-P3, eta for P1-P4).
    fixed : sequence of str
        Further variables held at their start values, e.g. ``("M0",)`` (fixed-M0 mode).
    envelope : dict, optional
        Overrides of :data:`DEFAULT_ENVELOPE`.
    maxiter, ftol : SLSQP options (ftol on J in g/m).
    fd_step : float
        Finite-difference step in the scaled variables (1e-5 of the envelope width).
    ctol, kkt_tol : float
        Acceptance: |constraint| and KKT residual (inf-norm, scaled variables, J in g/m).
    polish : bool
        After SLSQP, Newton steps on the KKT conditions of the active set with a
        finite-difference Hessian (:func:`_polish`).  SLSQP's quasi-Newton model converges
        slowly here (the reduced Hessian is ill-conditioned); the polish makes the optimum
        exact to the evaluation's precision.
    chunk_iter : int
        SLSQP runs in chunks of this many iterations (restarted from where it stopped) with a
        polish attempt after each, until one converges or ``maxiter`` iterations are spent.
    kink_band_m : float
        If the plain polish fails and h(0) is within this distance of a layer boundary of
        the atmosphere, polish again with h(0) held on the boundary (an optimum on the kink
        of a(h); the result says so and tests both sides, :func:`kink_test`).
    sinks : telemetry sink(s) (``logging_tools``); events ``start``, ``iterate`` (one per
        SLSQP iteration; ``residual_norm`` is the objective J in kg/m, ``constraint_violation``
        the |constraint|), ``finish`` (with the optimum's trajectory).
    **eval_options
        Passed to :func:`.param_eval.evaluate_batch`.

    Returns
    -------
    ParamOptResult
    """
    spec = case_spec(case)
    t0 = time.perf_counter()
    start = dict(published_params(spec.name) if start is None else start)
    for f in fixed:
        if f not in NAMES:
            raise InputError("fixed", f"unknown variable {f!r}", ", ".join(NAMES))
    free = tuple(n for n in FREE[spec.name] if n not in fixed)
    env = envelope_for(spec.name, start, envelope)
    mcfg = case_config(spec.name, DEFAULT if cfg is None else cfg)
    pb = _Problem(spec.name, start, free, env, cfg, eval_options, fd_step)
    sink = logging_tools.as_sink(sinks)
    held = tuple(n for n in NAMES if n not in free)
    x0 = pb.x_of(as_params(start)[0])
    outside = [n for n, v in zip(free, x0) if v < -1e-12 or v > 1 + 1e-12]
    sink.start(dict(solver=f"parameterized.{spec.name}", problem=dict(
        case=spec.name, description=spec.description, free=list(free), fixed=list(held),
        envelope={k: list(v) for k, v in env.items()}),
        options=dict(method="SLSQP", maxiter=maxiter, ftol=ftol, fd_step=fd_step, ctol=ctol,
                     residual_norm="objective J_kg_m", **eval_options),
        model=mcfg.as_dict(), state_names=list(STATE_NAMES), x_name="range_m"))
    x0 = np.clip(x0, 0.0, 1.0)
    if outside:
        sink.log("warning", f"start outside the envelope in {outside}: clipped")

    def fun(x):
        return float(np.nan_to_num(pb.values(x).J_kg_m[0] * 1e3, nan=1e3))

    def jac(x):
        return np.nan_to_num(pb.gradients(x)[0])

    def ceq(x):
        return np.array([np.nan_to_num(pb.values(x).constraint[0], nan=1.0)])

    def ceq_jac(x):
        return np.nan_to_num(pb.gradients(x)[1:2])

    def cmach(x):
        return np.array([np.nan_to_num(pb.values(x).mach_min[0] - pb.mach_min, nan=-1.0)])

    def cmach_jac(x):
        return np.nan_to_num(pb.gradients(x)[2:3])

    def calpha(x):
        return np.array([np.nan_to_num(pb.values(x).alpha_margin_deg[0], nan=-1.0)])

    def calpha_jac(x):
        return np.nan_to_num(pb.gradients(x)[3:4])

    cons = [dict(type="eq", fun=ceq, jac=ceq_jac), dict(type="ineq", fun=cmach, jac=cmach_jac),
            dict(type="ineq", fun=calpha, jac=calpha_jac)]
    it = [0]
    best = [None, (np.inf, np.inf)]  # best feasible iterate (SLSQP may wander off at the end)

    def feasible(ev, tol):
        return (abs(ev.constraint[0]) <= tol and ev.mach_min[0] >= pb.mach_min
                and ev.alpha_margin_deg[0] >= 0.0)

    def track(x):  # lowest J among the points feasible to 1e-6; ties go to the smaller |c|
        ev = pb.values(x)
        key = (float(ev.J_kg_m[0]), abs(float(ev.constraint[0])))
        if feasible(ev, 1e-6) and key < best[1]:
            best[0], best[1] = x.copy(), key

    track(x0)
    sink.iterate(_record(pb, x0, 0, t0))

    def callback(xk):
        it[0] += 1
        track(xk)
        sink.iterate(_record(pb, xk, it[0], t0))

    try:
        # SLSQP in chunks (each restart resets its quasi-Newton model); after each chunk try
        # the KKT polish, which converges fast once SLSQP is near the optimum
        xs, nit, pol, kink = x0, 0, None, False
        while True:
            chunk = min(chunk_iter, maxiter - nit) if polish else maxiter
            res = minimize(fun, xs, jac=jac, method="SLSQP", bounds=[(0.0, 1.0)] * x0.size,
                           constraints=cons, callback=callback, options=dict(maxiter=chunk, ftol=ftol))
            mode, smsg = int(res.status), str(res.message)
            nit += int(res.nit)
            xs = np.clip(res.x, 0.0, 1.0)
            track(xs)
            if polish:
                pol, kink = _polish_candidates(pb, [xs] + ([best[0]] if best[0] is not None else []),
                                               kink_band_m)
                if pol["ok"]:
                    break
            if not polish or nit >= maxiter or mode not in (0, 9) or res.nit == 0:
                break
        x = best[0] if best[0] is not None else xs
        if pol is not None and pol["ok"]:
            x = pol["x"]
            it[0] += 1
            sink.iterate(_record(pb, x, it[0], t0))
    except KeyboardInterrupt:
        sink.finish(dict(status=-1, success=False, message="interrupted", niter=it[0]))
        raise
    notes = []
    if pol is not None:
        notes.append(pol["message"])
    # never worse than a feasible start
    e0, e1 = pb.values(x0), pb.values(x)
    if feasible(e0, ctol) and not (e1.J_kg_m[0] <= e0.J_kg_m[0] and feasible(e1, ctol)):
        notes.insert(0, "the optimizer found no feasible point better than the (feasible) start; "
                        "the start is returned")
        x, mode = x0, 10
        e1 = e0
    K = kkt(pb, x, kink=kink)
    if kink:
        kt = kink_test(pb, x)
        hk, _ = pb.nearest_kink(x)
        notes.append(f"h(0) = {hk:.1f} m sits on a layer boundary of the 1976 atmosphere, where a(h) and "
                     f"so V0 = M0 a(h(0)) have a kink (MODEL.md item 6); the KKT conditions are those of the "
                     f"plane h(0) = {hk:.1f} m, and moving h(0) by -2/+2 m raises J by "
                     f"{kt['dJ_kg_m'][0]:.2e}/{kt['dJ_kg_m'][1]:.2e} kg/m "
                     + ("(a minimum on the kink)" if kt["ok"] else "(NOT a minimum on the kink)"))
        K["sign_ok"] = K["sign_ok"] and kt["ok"]
    viol = max(abs(e1.constraint[0]), max(0.0, pb.mach_min - e1.mach_min[0]),
               max(0.0, -e1.alpha_margin_deg[0]))
    p_opt = params_dict(pb.params(x)[0])
    active = K["active"]
    for a in active:
        if a.startswith(tuple(DEFAULT_ENVELOPE)):
            notes.append(f"the optimum sits on the envelope bound {a} (no interior optimum there: "
                         "MODEL.md item 2, J falls with the energy level)")
    if "r_u_m >= 0" in active:
        notes.append("the burn starts at r = 0 (r_u = 0 is a bound of the parameterization: the burn "
                     "cannot wrap around the start of the period); with M(0) = M0 the start is then "
                     "the slowest point of the period")
    if p_opt["r_d_m"] - p_opt["r_u_m"] <= 1e-6 * p_opt["r_f_m"]:
        notes.append("zero-fuel glide: the engine is never on (r_u = r_d) and the constraint is met "
                     "by the unpowered trajectory alone; 'minimum fuel' is then zero and only the "
                     "energy-corrected fuel per range is meaningful (MODEL.md item 3)")
    success = bool(mode != 10 and viol <= ctol and K["residual"] <= kkt_tol and K["sign_ok"])
    if success:
        msg = "converged: constraints and KKT conditions hold within the envelope"
        mode = 0
    elif mode == 10:
        msg = notes[0]
    else:
        why = []
        if mode != 0:
            why.append(f"SLSQP: {_SLSQP.get(mode, smsg)}")
        if viol > ctol:
            why.append(f"constraint violation {viol:.2e} > {ctol:g}")
        if K["residual"] > kkt_tol:
            why.append(f"KKT residual {K['residual']:.2e} > {kkt_tol:g} (raise maxiter, or the "
                       "FD gradient is too noisy: adjust fd_step)")
        if not K["sign_ok"]:
            why.append("a multiplier of an active inequality has the wrong sign")
        msg = "not converged: " + "; ".join(why)
    tr = None
    try:
        tr = trajectory(p_opt, spec.name, cfg, **eval_options)
    except InputError:
        pass
    ev_row = pb.values(x).row(0)
    out = ParamOptResult(
        params=p_opt, x=x, J_kg_m=float(e1.J_kg_m[0]), constraint=float(e1.constraint[0]),
        success=success, status=mode, message=msg, nit=nit, nfev=pb.nfev,
        constraint_violation=float(viol), kkt_residual=K["residual"], kkt_grad_norm=K["grad_norm"],
        multipliers=K["multipliers"], kkt_sign_ok=K["sign_ok"], active_bounds=active,
        free=free, fixed=held, envelope=env, notes=notes, evaluation=ev_row,
        start=dict(start), slsqp_message=smsg, wall_time_s=time.perf_counter() - t0, trajectory=tr)
    final = dict(status=mode, success=success, message=msg, niter=nit, p=pb.params(x)[0].copy(),
                 objective=out.J_kg_m, constraint_violation=out.constraint_violation,
                 kkt_residual=out.kkt_residual)
    if tr is not None:
        final["trajectory"] = tr.as_telemetry()
    sink.finish(final)
    return out
