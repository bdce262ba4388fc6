"""Globalized Newton iteration for the shooting system.

Damped Newton with the natural monotonicity test of Deuflhard (*Newton Methods
for Nonlinear Problems*, Springer 2004, Sec. 3.3 and 7.1): a trial
``z + lam dz`` is accepted when the simplified correction
``dz_bar = -J(z)^{-1} F(z + lam dz)`` satisfies ``|dz_bar| <= (1 - lam/4) |dz|``
(or the residual itself decreases by that factor); otherwise ``lam`` is
reduced by Deuflhard's prediction ``lam^2 |dz| / (2 |dz_bar - (1 - lam) dz|)``.
Near the solution (full step accepted with contraction ``theta < theta_reuse``)
the Jacobian is kept and the next iterate costs one state-only integration
(simplified Newton).  When damping fails: Levenberg-Marquardt steps on
``|F|^2`` (the least-squares fallback), then node insertion in the segments
with the largest defects.  Segments whose transition matrix grows beyond
``max_growth`` are split as well.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

__all__ = ["NewtonOptions", "newton", "Outcome", "failure_status", "is_converged", "LinearSolver"]


@dataclass
class NewtonOptions:
    tol: float = 1e-8
    bc_tol: float = 1e-8
    max_iter: int = 50
    max_nodes: int = 1000
    max_growth: float = 1e4
    refine: bool = True
    lam_min: float = 1e-4
    theta_reuse: float = 0.1
    xtol: float = 1e-12
    residual_growth: float = 2.0
    lam_switch: float = 0.05
    max_refinements: int = 12
    steps_per_segment: float | None = 1.0
    placement_rtol: float = 1e-6
    placement_safety: float = 0.5


@dataclass
class Outcome:
    status: int
    detail: str
    z: np.ndarray
    ev: object
    sh: object
    niter: int


class LinearSolver:
    """Sparse LU (SuperLU) of the shooting Jacobian with a 1-norm condition estimate.

    Singular matrices get minimum-norm least-squares solutions (LSQR) instead.
    A matrix counts as singular when ``rcond < rcond_min``; the solver passes
    ``10 rtol``: a Jacobian from an integration accurate to ``rtol`` cannot
    tell a smaller reciprocal condition number from zero.
    """

    def __init__(self, J, rcond_min=1e-14):
        self.J = J if sp.isspmatrix_csc(J) else sp.csc_matrix(J)
        self.singular = False
        self.rcond = 0.0
        try:
            self.lu = spl.splu(self.J)
        except RuntimeError:  # "Factor is exactly singular"
            self.lu, self.singular = None, True
            return
        with np.errstate(all="ignore"):
            inv_norm = self._inverse_norm_estimate()
        anorm = float(np.abs(self.J).sum(axis=0).max())
        if np.isfinite(inv_norm) and inv_norm > 0 and anorm > 0:
            self.rcond = 1.0 / (anorm * inv_norm)
        self.singular = not (self.rcond > rcond_min)

    def _inverse_norm_estimate(self, iterations=4):
        """Hager's estimate of ``||J^{-1}||_1`` (Higham, *Accuracy and Stability*, Alg. 15.1)."""
        N = self.J.shape[0]
        v = np.full(N, 1.0 / N)
        est = 0.0
        for _ in range(iterations):
            y = self.lu.solve(v)
            est_new = float(np.abs(y).sum())
            if not np.isfinite(est_new):
                return np.inf
            zeta = np.where(y >= 0, 1.0, -1.0)
            zz = self.lu.solve(zeta, trans="T")
            j = int(np.argmax(np.abs(zz)))
            if est_new <= est or abs(zz[j]) <= zz @ v:
                return max(est, est_new)
            est = est_new
            v = np.zeros(N)
            v[j] = 1.0
        return est

    def solve(self, rhs):
        if self.singular:
            return spl.lsqr(self.J, rhs, atol=1e-15, btol=1e-15, iter_lim=10 * self.J.shape[0])[0]
        return self.lu.solve(rhs)


def is_converged(sh, ev, tol, bc_tol):
    """Scaled continuity defects ``|c_i| / (1 + |y_{i+1}|) <= tol`` and ``|g| <= bc_tol``.

    The Newton iteration requires in addition a scaled Newton correction below ``tol``.
    """
    if not ev.ok:
        return False
    Y, _ = sh.unpack(ev.z)
    scaled = np.abs(ev.cont) / (1.0 + np.abs(Y[:, 1:].T))
    c = scaled.max() if scaled.size else 0.0
    b = np.abs(ev.bcres).max() if ev.bcres.size else 0.0
    return c <= tol and b <= bc_tol


def failure_status(ev):
    """Status code and detail for a failed evaluation."""
    seg = "" if ev.failed_segment is None else f"segment {ev.failed_segment}"
    if ev.failure == "exception":
        return 6, str(ev.exception)
    if ev.failure == "nonfinite":
        return 5, seg or "boundary conditions or Jacobian"
    kind = {"underflow": "step size underflow", "max_steps": "too many steps"}[ev.failure]
    return 4, f"{kind} in {seg}" if seg else kind


def _wnorm(v, w):
    return float(np.sqrt(np.mean((v * w) ** 2))) if v.size else 0.0


def newton(sh, z0, opts: NewtonOptions, evaluate, limiter=None, log=None):
    """Solve ``F(z) = 0`` for the shooting system ``sh`` from ``z0``.

    Parameters
    ----------
    sh : Shooting
    z0 : ndarray
    opts : NewtonOptions
    evaluate : callable
        ``evaluate(sh, z, jac) -> Evaluation`` (records telemetry).
    limiter : callable, optional
        ``limiter(sh, z, dz, lam) -> lam``, keeps iterates admissible
        (switching points ordered).
    log : callable, optional
        ``log(level, text)``.

    Returns
    -------
    Outcome
    """
    return _Newton(sh, opts, evaluate, limiter, log).run(z0)


class _Newton:
    """State of one globalized Newton solve (see the module docstring)."""

    def __init__(self, sh, opts, evaluate, limiter, log):
        self.sh, self.opts, self._evaluate = sh, opts, evaluate
        self.limiter = limiter or (lambda sh_, z_, dz_, lam_: lam_)
        self.log = log or (lambda level, text: None)
        self.refinements = 0
        self.niter = 0
        self.max_placed = opts.max_nodes
        self.place = bool(opts.refine and opts.steps_per_segment)  # node placement for speed
        self.placed = False  # the placement added nodes to the user's
        self.initial = None  # (Shooting, z) of the user's nodes and guess

    # -- helpers -------------------------------------------------------------
    def evaluate(self, z, jac, trial=False):
        """Evaluate; trial evaluations may not take many more steps than the last good one."""
        sh = self.sh
        sh.step_cap = self.step_cap if trial else None
        ev = self._evaluate(sh, z, jac)
        sh.step_cap = None
        if ev.ok and ev.n_steps is not None and ev.n_steps.size:
            self.step_cap = max(64, 8 * int(ev.n_steps.max()))
        return ev

    def out(self, status, detail, z, ev):
        return Outcome(status, detail, z, ev, self.sh, self.niter)

    def fail(self, ev, z, prefix=""):
        st, det = failure_status(ev)
        return self.out(st, prefix + det, z, ev)

    def split(self, z, segs, why):
        self.log("info", f"{why}: splitting {len(segs)} segment(s), {self.sh.m} -> {self.sh.m + len(segs)} nodes")
        self.sh, z = self.sh.split(z, segs)
        self.refinements += 1
        return z

    def can_split(self, count):
        return (self.opts.refine and self.refinements < self.opts.max_refinements
                and self.sh.m + count <= self.opts.max_nodes)

    # -- phases --------------------------------------------------------------
    def start(self, z):
        """Node placement, then an integrable, well-conditioned initial evaluation with J."""
        opts = self.opts
        self.step_cap = None
        if self.initial is None:
            self.initial = (self.sh, z)
        if self.place:
            sh = self.sh
            rl = max(sh.rtol, opts.placement_rtol)
            probe = sh.loosened(rl, sh.atol * rl / sh.rtol)
            probe.warm = np.ones(sh.m - 1)
            ev = self._evaluate(probe, z, False)
            if ev.ok:
                placed = probe.place_nodes(ev, opts.steps_per_segment, opts.placement_safety,
                                           rtol_target=sh.rtol)
                if placed is not None and placed[0].m <= opts.max_nodes:
                    placed[0].rtol, placed[0].atol = sh.rtol, sh.atol
                    self.log("info", f"node placement: {sh.m} -> {placed[0].m} nodes")
                    self.sh, z = placed
                    self.placed = True
        self.max_placed = min(opts.max_nodes, 4 * self.sh.m)
        ev = self._evaluate(self.sh, z, True)
        if ev.ok and self.place:
            m = self.sh.m
            z = self.stragglers(z, ev)  # a segment the placement made too long
            if self.sh.m != m:
                ev = self._evaluate(self.sh, z, True)
        while True:
            if not ev.ok:
                if ev.failure == "exception" or ev.failed_segment is None or not self.can_split(1):
                    return z, self.fail(ev, z, "at the initial guess: ")
                segs = [ev.failed_segment]
                why = "initial guess not integrable"
            else:
                segs = _long_segments(ev, opts)
                if not segs or not self.can_split(len(segs)):
                    return z, ev
                why = "ill-conditioned segments"
            z = self.split(z, segs, why)
            ev = self._evaluate(self.sh, z, True)

    def stragglers(self, z, ev):
        """Split segments that need more integrator steps than the others (lockstep balance)."""
        opts = self.opts
        if not (self.place and ev.ok):
            return z
        out = self.sh.split_at_steps(ev, opts.steps_per_segment)
        if out is None or out[0].m > self.max_placed:
            return z
        self.log("info", f"splitting segments at integrator steps: {self.sh.m} -> {out[0].m} nodes")
        self.sh, z = out
        return z

    def run(self, z):
        opts = self.opts
        z, ev = self.start(z)
        if isinstance(ev, Outcome):
            return ev
        lin = None
        fresh = False
        lam_next = 1.0
        last_theta = None  # contraction of the last accepted full step
        radius = None  # trust radius (scaled norm) once damping has failed
        while True:
            if ev.J is not None:
                segs = _long_segments(ev, opts)
                if segs and self.can_split(len(segs)):
                    z = self.split(z, segs, "ill-conditioned segments")
                    ev = self.evaluate(z, True)
                    if not ev.ok:
                        return self.fail(ev, z)
                    continue
                lin = LinearSolver(ev.J, max(1e-14, 10.0 * self.sh.rtol))
                fresh = True
            w = 1.0 / (1.0 + np.abs(z))
            dz = -lin.solve(ev.F)
            if not np.all(np.isfinite(dz)):
                return self.out(2, "non-finite Newton step", z, ev)
            # converged: small defects and a small (simplified) Newton correction, i.e. the
            # estimated error of z, scaled by 1 + |z|, below tol
            if is_converged(self.sh, ev, opts.tol, opts.bc_tol) and \
                    (lin.singular or np.max(np.abs(dz) * w) <= opts.tol):
                return self.out(0, "", z, ev)
            if self.niter >= opts.max_iter:
                return self.out(1, f"{self.niter} iterations", z, ev)
            self.niter += 1
            ndz = _wnorm(dz, w)
            nF = float(np.linalg.norm(ev.F))
            if fresh and not lin.singular and np.max(np.abs(dz) * w) <= opts.xtol:
                evt = self.evaluate(z + dz, False, trial=True)  # negligible correction: take it, stop
                if evt.ok:
                    return self.out(0, "", z + dz, evt)
            if radius is not None and fresh:
                # -- trust-region (dogleg) mode: the least-squares globalization --------------
                zt, evt, radius, full = self.dogleg(z, ev, dz, w, radius)
                if evt is None:
                    if radius < 1e-6 * np.sqrt(z.size):
                        res = self.stalled(z, ev, lin, nF)
                        if isinstance(res, Outcome):
                            return res
                        z, ev = res
                        radius, lam_next = None, 1.0
                    continue
                z, ev = zt, evt
                if full:
                    radius = None  # the Newton step fits: back to damped Newton
                    lam_next = 1.0
                ev = self.evaluate(z, True)
                if not ev.ok:
                    return self.fail(ev, z)
                continue
            lam = self.limiter(self.sh, z, dz, lam_next if fresh else 1.0)
            # when the last full step contracted slowly, the next Jacobian will be needed:
            # integrate the sensitivities along with the full-step trial (optimistic)
            optimistic = fresh and lam == 1.0 and last_theta is not None and last_theta >= opts.theta_reuse
            accepted, theta = False, 1.0
            while lam >= opts.lam_min:
                zt = z + lam * dz
                evt = self.evaluate(zt, optimistic, trial=True)
                optimistic = False
                if not evt.ok:
                    lam *= 0.25
                    continue
                dzb = -lin.solve(evt.F)
                # the trial point meets the convergence test itself (defects and its simplified
                # correction below tol): stop, even if it does not contract, which happens when
                # the residual is at the integrator's noise floor
                wt = 1.0 / (1.0 + np.abs(zt))
                if is_converged(self.sh, evt, opts.tol, opts.bc_tol) and not lin.singular and \
                        np.max(np.abs(dzb) * wt) <= opts.tol:
                    return self.out(0, "", zt, evt)
                theta = _wnorm(dzb, w) / ndz if ndz > 0 else 0.0
                nFt = float(np.linalg.norm(evt.F))
                # natural monotonicity (guarded against an exploding residual), or a residual
                # decrease (guarded against a wild simplified correction)
                if (theta <= 1.0 - lam / 4.0 and nFt <= opts.residual_growth * nF) or \
                        (nFt <= (1.0 - lam / 4.0) * nF and theta <= opts.residual_growth):
                    accepted = True
                    break
                if not fresh:
                    break
                pred = lam * lam * ndz / (2.0 * max(_wnorm(dzb - (1.0 - lam) * dz, w), 1e-300))
                lam = max(0.1 * lam, min(0.5 * lam, pred))
                if lam < opts.lam_switch:
                    break
            self.log("debug", f"iteration {self.niter}: lam {lam:.3g}, theta {theta:.3g}, |F| {nF:.3e}, "
                     f"{'accepted' if accepted else 'rejected'}{'' if fresh else ' (simplified)'}")
            if accepted:
                z, ev = zt, evt
                last_theta = theta if lam == 1.0 else None
                if ev.J is not None:
                    lam_next = 1.0
                    continue
                if lam == 1.0 and theta < opts.theta_reuse and not lin.singular:
                    fresh = False  # keep the Jacobian: simplified Newton step next
                    continue
                lam_next = min(1.0, 4.0 * lam)
                if lam == 1.0 and theta < 0.5:
                    z = self.stragglers(z, ev)
                ev = self.evaluate(z, True)
                if not ev.ok:
                    return self.fail(ev, z)
                continue
            if not fresh:
                self.niter -= 1  # the stale Jacobian failed: refresh it and redo this iteration
                ev = self.evaluate(z, True)
                if not ev.ok:
                    return self.fail(ev, z)
                continue
            if self.placed:
                # damping failed on the nodes placed for speed: restart from the guess on the
                # user's nodes, whose longer segments let the flow itself carry the iterate
                # (nonlinear elimination of the placed nodes; see docs/engine.md, Globalization)
                res = self.coarse_restart()
                if isinstance(res, Outcome):
                    return res
                z, ev = res
                lin, fresh, lam_next, last_theta = None, False, 1.0, None
                continue
            # damping failed with a fresh Jacobian: switch to the trust-region mode
            self.log("info", f"iteration {self.niter}: damped Newton failed, trust-region steps")
            radius = max(opts.lam_switch * ndz, 1e-3) * np.sqrt(z.size)

    def coarse_restart(self):
        """Back to the user's nodes and guess without placement for speed (-> (z, ev) or Outcome)."""
        sh0, z0 = self.initial
        self.log("info", f"iteration {self.niter}: damped Newton failed on {self.sh.m} placed nodes, "
                 f"restarting from the guess on the {sh0.m} given nodes")
        self.sh, self.place, self.placed = sh0, False, False
        sh0.warm = None
        z, ev = self.start(z0)
        return ev if isinstance(ev, Outcome) else (z, ev)

    def dogleg(self, z, ev, dz, w, radius):
        """One dogleg trust-region trial on ``|F|^2/2`` in the scaled variables ``z w``.

        Returns (z, ev or None, new radius, full) with ``full`` True when the Newton step was taken.
        """
        J, F = ev.J, ev.F  # J w.r.t. the scaled variables u = z w is J diag(1/w)
        un = dz * w
        g = (J.T @ F) / w
        Jg = J @ (g / w)
        nun = float(np.linalg.norm(un))
        full = nun <= radius
        if full:
            us = un
        else:
            alpha = float(g @ g) / max(float(Jg @ Jg), 1e-300)
            uc = -alpha * g
            nuc = float(np.linalg.norm(uc))
            if nuc >= radius:
                us = -radius * g / max(float(np.linalg.norm(g)), 1e-300)
            else:
                d = un - uc
                a, b, c = float(d @ d), 2.0 * float(uc @ d), nuc * nuc - radius * radius
                t = (-b + np.sqrt(max(b * b - 4 * a * c, 0.0))) / (2 * a) if a > 0 else 0.0
                us = uc + t * d
        step = us / w
        lam = self.limiter(self.sh, z, step, 1.0)
        step = lam * step
        us = step * w
        nus = float(np.linalg.norm(us))
        pred = float(F @ F) - float(np.sum((F + J @ step) ** 2))
        evt = self.evaluate(z + step, False, trial=True)
        if not evt.ok or pred <= 0:
            return z, None, 0.25 * min(radius, nus), False
        actual = float(F @ F) - float(evt.F @ evt.F)
        rho = actual / pred
        self.log("debug", f"iteration {self.niter}: trust radius {radius:.3g}, rho {rho:.3g}, "
                 f"|F| {np.sqrt(F @ F):.3e} -> {np.sqrt(evt.F @ evt.F):.3e}")
        if rho < 0.25:
            radius = 0.25 * min(radius, nus)
        elif rho > 0.75 and nus >= 0.99 * radius:
            radius = 2.0 * radius
        if rho <= 1e-4:
            return z, None, radius, False
        return z + step, evt, radius, full and lam == 1.0 and rho > 0.5

    def stalled(self, z, ev, lin, nF):
        """Trust region collapsed: insert nodes where the defects are (-> (z, ev)), or an Outcome."""
        if lin.singular:
            return self.out(2, f"reciprocal condition number {lin.rcond:.1e}", z, ev)
        segs = _worst_segments(self.sh, ev)
        if not self.can_split(len(segs)):
            if self.sh.m + len(segs) > self.opts.max_nodes:
                return self.out(7, f"{self.sh.m} nodes, {len(segs)} more needed, "
                                f"max_nodes={self.opts.max_nodes}", z, ev)
            return self.out(3, f"residual norm {nF:.3e} after {self.niter} iterations", z, ev)
        z = self.split(z, segs, "no progress")
        ev = self.evaluate(z, True)
        if not ev.ok:
            return self.fail(ev, z)
        return z, ev


def _long_segments(ev, opts):
    """Segments whose transition matrix norm exceeds ``max_growth``."""
    if ev.growth is None:
        return []
    return [int(i) for i in np.flatnonzero(ev.growth > opts.max_growth)]


def _worst_segments(sh, ev):
    """Segments with a defect of at least a quarter of the largest one."""
    Y, _ = sh.unpack(ev.z)
    d = (np.abs(ev.cont) / (1.0 + np.abs(Y[:, 1:].T))).max(axis=1)
    if d.size == 0:
        return []
    return [int(i) for i in np.flatnonzero(d >= 0.25 * d.max())]
