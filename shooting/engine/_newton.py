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
import scipy.linalg as sla
from scipy.linalg import lapack

__all__ = ["NewtonOptions", "newton", "Outcome", "failure_status", "is_converged", "LinearSolver"]


@dataclass
class NewtonOptions:
    tol: float = 1e-8
    bc_tol: float = 1e-8
    max_iter: int = 50
    max_nodes: int = 1000
    max_growth: float = 1e6
    refine: bool = True
    lam_min: float = 1e-4
    theta_reuse: float = 0.25
    lm_tries: int = 6
    max_refinements: int = 12


@dataclass
class Outcome:
    status: int
    detail: str
    z: np.ndarray
    ev: object
    sh: object
    niter: int


class LinearSolver:
    """LU of the dense shooting Jacobian with a condition estimate; lstsq when singular."""

    RCOND_MIN = 1e-14

    def __init__(self, J):
        self.J = J
        self.singular = False
        try:
            self.lu = sla.lu_factor(J, check_finite=False)
            anorm = np.abs(J).sum(axis=0).max()
            rcond, _ = lapack.dgecon(self.lu[0], anorm, norm="1")
            self.rcond = float(rcond)
            self.singular = not (self.rcond > self.RCOND_MIN)
        except (ValueError, np.linalg.LinAlgError):
            self.lu, self.rcond, self.singular = None, 0.0, True

    def solve(self, rhs):
        if self.singular:
            return np.linalg.lstsq(self.J, rhs, rcond=None)[0]
        return sla.lu_solve(self.lu, rhs, check_finite=False)


def is_converged(sh, ev, tol, bc_tol):
    """Scaled continuity defects ``|c_i| / (1 + |y_{i+1}|) <= tol`` and ``|g| <= bc_tol``."""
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
        return 6, f"{type(ev.exception).__name__}: {ev.exception}"
    if ev.failure == "nonfinite":
        return 5, seg or "boundary conditions or Jacobian"
    kind = {"underflow": "step size underflow", "max_steps": "too many steps"}[ev.failure]
    return 4, f"{kind} in {seg}" if seg else kind


def _wnorm(v, w):
    return float(np.sqrt(np.mean((v * w) ** 2))) if v.size else 0.0


def _lm_step(J, F, mu):
    """Levenberg-Marquardt step ``-(J^T J + mu D)^{-1} J^T F`` with ``D = diag(J^T J)`` (+ floor)."""
    JTJ = J.T @ J
    d = np.diag(JTJ).copy()
    d = np.maximum(d, 1e-12 * max(d.max(), 1.0))
    A = JTJ + mu * np.diag(d)
    try:
        return -sla.solve(A, J.T @ F, assume_a="pos", check_finite=False)
    except (ValueError, np.linalg.LinAlgError):
        return -np.linalg.lstsq(A, J.T @ F, rcond=None)[0]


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
    log = log or (lambda level, text: None)
    limiter = limiter or (lambda sh_, z_, dz_, lam_: lam_)
    refinements = 0
    z = z0
    ev = evaluate(sh, z, True)
    # -- make the initial guess integrable and well conditioned --------------
    while True:
        if not ev.ok:
            if ev.failure == "exception" or not opts.refine or ev.failed_segment is None \
                    or refinements >= opts.max_refinements:
                st, det = failure_status(ev)
                return Outcome(st, "at the initial guess: " + det, z, ev, sh, 0)
            segs = [ev.failed_segment]
        else:
            segs = _long_segments(ev, opts)
            if not segs:
                break
        if sh.m + len(segs) > opts.max_nodes or refinements >= opts.max_refinements:
            if ev.ok:
                break
            st, det = failure_status(ev)
            return Outcome(st, "at the initial guess: " + det, z, ev, sh, 0)
        log("info", f"initial guess: splitting {len(segs)} segment(s)")
        sh, z = sh.split(z, segs)
        refinements += 1
        ev = evaluate(sh, z, True)

    niter = 0
    lin = None
    fresh = False
    lam_next = 1.0
    theta = 1.0
    while True:
        if is_converged(sh, ev, opts.tol, opts.bc_tol):
            return Outcome(0, "", z, ev, sh, niter)
        if niter >= opts.max_iter:
            return Outcome(1, f"{niter} iterations", z, ev, sh, niter)
        if ev.J is not None:
            if opts.refine and refinements < opts.max_refinements:
                segs = _long_segments(ev, opts)
                if segs and sh.m + len(segs) <= opts.max_nodes:
                    log("info", f"splitting {len(segs)} ill-conditioned segment(s)")
                    sh, z = sh.split(z, segs)
                    refinements += 1
                    ev = evaluate(sh, z, True)
                    continue
            lin = LinearSolver(ev.J)
            fresh = True
        niter += 1
        w = 1.0 / (1.0 + np.abs(z))
        dz = -lin.solve(ev.F)
        ndz = _wnorm(dz, w)
        nF = float(np.linalg.norm(ev.F))
        if not np.all(np.isfinite(dz)):
            return Outcome(2, "non-finite Newton step", z, ev, sh, niter)
        lam = lam_next if fresh else 1.0
        lam = limiter(sh, z, dz, lam)
        accepted = False
        while lam >= opts.lam_min:
            zt = z + lam * dz
            evt = evaluate(sh, zt, False)
            if not evt.ok:
                lam *= 0.25
                continue
            dzb = -lin.solve(evt.F)
            theta = _wnorm(dzb, w) / ndz if ndz > 0 else 0.0
            nFt = float(np.linalg.norm(evt.F))
            if theta <= 1.0 - lam / 4.0 or nFt <= (1.0 - lam / 4.0) * nF:
                accepted = True
                break
            if not fresh:
                break
            pred = lam * lam * ndz / (2.0 * max(_wnorm(dzb - (1.0 - lam) * dz, w), 1e-300))
            lam = max(0.1 * lam, min(0.5 * lam, pred))
        if accepted:
            z, ev = zt, evt
            if lam == 1.0 and theta < opts.theta_reuse and not lin.singular:
                fresh = False  # keep the Jacobian: simplified Newton step next
                lam_next = 1.0
            else:
                lam_next = min(1.0, 4.0 * lam) if lam < 1.0 else 1.0
                ev = evaluate(sh, z, True)
                if not ev.ok:
                    st, det = failure_status(ev)
                    return Outcome(st, det, z, ev, sh, niter)
            continue
        if not fresh:
            niter -= 1  # the stale Jacobian failed: refresh it and redo this iteration
            ev = evaluate(sh, z, True)
            if not ev.ok:
                st, det = failure_status(ev)
                return Outcome(st, det, z, ev, sh, niter)
            continue
        # -- damping failed with a fresh Jacobian: least squares, then more nodes ----
        log("info", f"iteration {niter}: damped Newton failed, trying least-squares steps")
        zt, evt = _lm_fallback(sh, z, ev, opts, evaluate, limiter)
        if evt is not None:
            z = zt
            lam_next = 0.25
            ev = evaluate(sh, z, True)
            if not ev.ok:
                st, det = failure_status(ev)
                return Outcome(st, det, z, ev, sh, niter)
            continue
        if lin.singular:
            return Outcome(2, f"reciprocal condition number {lin.rcond:.1e}", z, ev, sh, niter)
        if not opts.refine or refinements >= opts.max_refinements:
            return Outcome(3, f"residual norm {nF:.3e} after {niter} iterations", z, ev, sh, niter)
        segs = _worst_segments(sh, ev)
        if sh.m + len(segs) > opts.max_nodes:
            return Outcome(7, f"{sh.m} nodes, {len(segs)} more needed, max_nodes={opts.max_nodes}",
                           z, ev, sh, niter)
        log("info", f"iteration {niter}: inserting {len(segs)} node(s)")
        sh, z = sh.split(z, segs)
        refinements += 1
        lam_next = 1.0
        ev = evaluate(sh, z, True)
        if not ev.ok:
            st, det = failure_status(ev)
            return Outcome(st, det, z, ev, sh, niter)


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


def _lm_fallback(sh, z, ev, opts, evaluate, limiter):
    """A few Levenberg-Marquardt trials; the first that reduces ``|F|`` is returned."""
    J, F = ev.J, ev.F
    nF = float(np.linalg.norm(F))
    mu = 1e-3
    for _ in range(opts.lm_tries):
        dz = _lm_step(J, F, mu)
        lam = limiter(sh, z, dz, 1.0)
        zt = z + lam * dz
        evt = evaluate(sh, zt, False)
        if evt.ok and float(np.linalg.norm(evt.F)) < (1.0 - 1e-4) * nF:
            return zt, evt
        mu *= 10.0
    return z, None
