"""The optimization problem in scaled variables: parameter rows <-> x in [0, 1]^n, cached
batched evaluations and their finite-difference derivatives.

Gradients are central finite differences computed in one batched evaluation
(:func:`.evaluation.evaluate_batch`, all columns at once), in variables scaled to [0, 1]
over the envelope (:mod:`.envelope`).
"""
from __future__ import annotations

import copy

import numpy as np

from ...models.config import DEFAULT
from ..cases import case_config, case_spec
from .chebyshev import kink_levels
from .envelope import THROTTLE
from .evaluation import evaluate_batch
from .params import INDEX, as_params

__all__ = ["Problem", "take", "null_space"]


class Problem:
    """Scaled variables x in [0, 1]^n <-> parameter rows; cached batched evaluations.

    x holds, in the order of ``names``, the free envelope variables scaled to their bounds
    and the throttle fractions: ``f_u`` = r_u / r_d_or_r_f and ``f_b`` = (r_d - r_u) /
    (r_f - r_u) (whichever of r_u, r_d is free).
    """

    def __init__(self, case, base_params, free, env, cfg, eval_options, fd_step):
        self.case, self.free, self.env, self.cfg = case, tuple(free), env, cfg
        self.base = as_params(base_params)[0]
        self.box = [n for n in self.free if n not in THROTTLE]
        self.thr = [n for n in THROTTLE if n in self.free]
        self.names = self.box + [{"r_u_m": "f_u", "r_d_m": "f_b"}[n] for n in self.thr]
        self.idx = np.array([INDEX[n] for n in self.box], int)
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
        """Parameter rows (N, 8) of scaled points X (N, n) or (n,)."""
        X = np.atleast_2d(X)
        nb = len(self.box)
        P = np.repeat(self.base[None], X.shape[0], axis=0)
        P[:, self.idx] = self.lo + X[:, :nb] * (self.hi - self.lo)
        rf = P[:, INDEX["r_f_m"]]
        f = dict(zip(self.thr, X[:, nb:].T))
        if "r_u_m" in f:
            top = rf if "r_d_m" in f else P[:, INDEX["r_d_m"]]
            P[:, INDEX["r_u_m"]] = f["r_u_m"] * top
        if "r_d_m" in f:
            ru = P[:, INDEX["r_u_m"]]
            P[:, INDEX["r_d_m"]] = ru + f["r_d_m"] * (rf - ru)
        return P

    def x_of(self, row):
        """The scaled point (n,) of a parameter row (8,) (inverse of :meth:`params`)."""
        row = np.asarray(row, float)
        x = list((row[self.idx] - self.lo) / (self.hi - self.lo))
        ru, rd, rf = row[INDEX["r_u_m"]], row[INDEX["r_d_m"]], row[INDEX["r_f_m"]]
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

    def valid(self, X):
        """Which rows of X (N, n) lie in the domain: fractions in [0, 1], M0 >= the minimum, r_f >= 1 km."""
        return np.all((X >= 0.0) | (np.arange(X.shape[1]) < len(self.box)), axis=1) & \
            np.all((X <= 1.0) | (np.arange(X.shape[1]) < len(self.box)), axis=1) & \
            (self.params(X)[:, INDEX["M0"]] >= self.mach_min) & (self.params(X)[:, INDEX["r_f_m"]] >= 1e3)

    def evaluate(self, P):
        """Evaluate parameter rows P (N, 8) (counted in ``nfev``)."""
        self.nfev += P.shape[0]
        return evaluate_batch(P, self.case, self.cfg, **self.eval_options)

    def values(self, x):
        """The evaluation at x (cached)."""
        key = x.tobytes()
        if key not in self._cache:
            self._cache[key] = self.evaluate(self.params(x))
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
        vp, vm = self.valid(Xp), self.valid(Xm)
        X = np.vstack([x[None], Xp[vp], Xm[vm]])
        ev = self.evaluate(self.params(X))
        self._cache.setdefault(x.tobytes(), take(ev, 0))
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
        """Initial altitude h(0) = h_a + h_b + h_c (m) at the scaled point x."""
        p = self.params(x)[0]
        return p[INDEX["h_a_m"]] + p[INDEX["h_b_m"]] + p[INDEX["h_c_m"]]

    def nearest_kink(self, x):
        """(altitude, distance) of the atmosphere layer boundary nearest to h(0)."""
        cfg = case_config(self.case, DEFAULT if self.cfg is None else self.cfg)
        lev = kink_levels(cfg)
        h0 = self.h0(x)
        j = int(np.argmin(np.abs(lev - h0)))
        return float(lev[j]), float(h0 - lev[j])


def take(ev, b):
    """A one-member copy of a BatchEvaluation (arrays sliced to b:b+1)."""
    out = copy.copy(ev)
    for k, v in ev.__dict__.items():
        if isinstance(v, np.ndarray) and v.ndim >= 1 and v.shape[0] == ev.params.shape[0]:
            setattr(out, k, v[b:b + 1])
        elif isinstance(v, list):
            setattr(out, k, v[b:b + 1])
    out._sol = None
    return out


def null_space(A, n):
    """Orthonormal basis (n, n - rank) of the null space of the rows of A (m, n)."""
    if A.size == 0:
        return np.eye(n)
    _, sv, Vt = np.linalg.svd(A)
    rank = int(np.sum(sv > 1e-12 * max(1.0, sv[0])))
    return Vt[rank:].T
