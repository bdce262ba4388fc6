"""Globalized Newton iteration for the shooting system.

Damped Newton with the natural monotonicity test of Deuflhard (*Newton Methods
for Nonlinear Problems*, Springer 2004, Sec. 3.3 and 7.1): a trial
``z + lam dz`` is accepted when the simplified correction
``dz_bar = -J(z)^{-1} F(z + lam dz)`` satisfies ``|dz_bar| <= (1 - lam/4) |dz|``
(or the residual itself decreases by that factor); otherwise ``lam`` is
reduced by Deuflhard's prediction ``lam^2 |dz| / (2 |dz_bar - (1 - lam) dz|)``.
Near the solution (full step accepted with contraction ``theta < theta_reuse``)
the Jacobian is kept and the next iterate costs one state-only integration
(simplified Newton).  When damping fails: dogleg trust-region steps on
``|F|^2`` (the least-squares fallback), then node insertion in the segments
with the largest defects.  Segments whose transition matrix grows beyond
``max_growth`` are split as well.

Strategies (methods of :class:`_Newton`, one pass of :meth:`_Newton.iteration` each)
-------------------------------------------------------------------------------------
start, place_for_speed, condition_initial
    node placement for speed, then an integrable, well-conditioned first Jacobian
termination, hopeless
    the convergence test and the iteration budget; an early stop when the observed
    linear rate of the full steps cannot reach ``tol`` within the budget
damped_step, line_search, accept
    the damped (or full) Newton step; ``accept`` keeps the Jacobian after a fast
    contraction (Jacobian reuse, simplified Newton) or asks for a fresh one
trust_region_step, dogleg
    the least-squares globalization once damping has failed
insert_nodes, split_ill_conditioned, split_blow_up, stragglers
    node insertion: where the defects are, where ``Phi`` grows, where a trial's flow ran away
    (before damping below ``lam_switch``), where the lockstep lags
coarse_restart
    damping failed on the placed nodes: restart on the given nodes
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._damping import _damping_prediction, _monotone, _scaled, _wnorm
from ._growth import blow_up_cut
from ._linear import LinearSolver, factored, singular_below
from ._progress import _crawl, _hopeless, _stalled
from ._outcome import Outcome, failure_status, is_converged
from ._result import Status
from ._trust_region import dogleg_point, updated_radius

__all__ = ["NewtonOptions", "newton", "Outcome", "failure_status", "is_converged", "LinearSolver"]


@dataclass
class NewtonOptions:
    """Tolerances and limits of one Newton solve (``solve_bvp`` fills them from its options).

    ``tol``, ``bc_tol``: convergence; ``xtol``: a negligible scaled correction;
    ``lam_min``: the smallest damping factor; ``lam_switch``: damping below it
    switches to the trust region; ``theta_reuse``: contraction below which the
    Jacobian is kept (0 disables the reuse); ``residual_growth``: the guard of
    the monotonicity test; ``placement_*``: node placement for speed;
    ``stall_window``, ``stall_factor``: the trust-region phase has stalled when
    ``|F|`` is above ``stall_factor`` times its value ``stall_window`` steps
    earlier (0 disables the test); ``handover``: when damping fails before any
    step was accepted from the guess, end with ``NO_PROGRESS`` at once instead of
    trust-region steps (``solve_bvp`` sets it when a fallback will run);
    ``early_stop``: end with ``MAX_ITER`` as soon as the iteration provably cannot
    meet ``tol`` within ``max_iter`` at its observed rate (:func:`_hopeless`: at least
    ``early_rates`` successive full steps, the fastest of their contraction rates
    ``>= early_rate_min``, and the iterations that rate needs more than
    ``early_slack`` times those left; for trust-region steps, :func:`_crawl`: the mean
    factor by which ``|F|`` falls per step over ``early_rates`` steps ``>= early_crawl_min``).
    ``polish``: at convergence, up to ``polish_steps`` simplified Newton steps while the scaled
    correction exceeds ``polish_above * tol`` (:meth:`_Newton.converged`; ``solve_bvp`` sets it
    with scipy's meaning of ``tol``, where ``tol`` here is the integrator's ``rtol``).
    ``corrector``: the solve is a continuation corrector from a predicted guess (:meth:`_Newton.corrector_stop`):
    it ends with ``CORRECTOR_STOPPED`` when damping fails, and when the damping factors fall geometrically
    (``corrector_drops`` accepted steps in a row, each with a fresh Jacobian, at most
    ``corrector_drop`` times the damping factor before and with contraction theta above
    ``corrector_theta``: the iterate creeps toward a point where the Newton direction no longer
    reduces the residual), instead of restarting on the given nodes and taking trust-region steps.
    ``blow_up_growth``: when a trial's flow runs away in a segment (:data:`BLOW_UP`), the segments
    whose rate bound predicts a growth above it are cut into pieces that grow by at most about
    ``blow_up_growth ** (1 / 1.5)`` (:meth:`_Newton.split_blow_up`).
    """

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
    stall_window: int = 10
    stall_factor: float = 0.5
    handover: bool = False
    early_stop: bool = True
    early_rates: int = 3
    early_rate_min: float = 0.3
    early_slack: float = 1.5
    early_crawl_min: float = 0.8
    polish: bool = False
    polish_above: float = 1e-2
    polish_steps: int = 2
    blow_up_growth: float = 10.0
    corrector: bool = False
    corrector_drops: int = 2
    corrector_drop: float = 0.5
    corrector_theta: float = 0.8


#: a first pass stops a segment once ``||Phi||_inf > max_growth ** GROWTH_STOP``: beyond doubt a
#: segment to cut (the growth of one between ``max_growth`` and that is measured whole)
GROWTH_STOP = 2.0
#: failures of a trial integration that mean its flow ran away inside a segment (non-finite values,
#: or a step size the runaway drove to underflow): the segments are cut (:meth:`_Newton.split_blow_up`)
#: instead of damping further.  A trial stopped by the step cap (``"max_steps"``) is cut as well once a
#: step has been accepted; at the guess itself it goes to the hand-over, when there is one
#: (``NewtonOptions.handover``: a capped first trial is what a wild step such as a period of the wrong
#: sign gives, which finer segments do not cure)
BLOW_UP = ("nonfinite", "underflow")
def newton(sh, z0, opts: NewtonOptions, evaluate, limiter=None, log=None):
    """Solve ``F(z) = 0`` for the shooting system ``sh`` from ``z0``.

    Parameters
    ----------
    sh : Shooting
    z0 : (N,) ndarray
        Initial unknowns ``[y_0, ..., y_{m-1}, p]``.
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
    """State of one globalized Newton solve (see the module docstring).

    The iterate ``z`` and its evaluation ``ev``; ``lin`` the factored Jacobian,
    ``fresh`` whether it belongs to ``z`` (False during simplified Newton steps);
    ``lam_next`` the first damping factor of the next step, ``last_theta`` the
    contraction of the last accepted full step, ``radius`` the trust radius
    (scaled norm) once damping has failed, else None.
    """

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
        self.z = self.ev = self.lin = None
        self.lin_of = None  # the evaluation whose Jacobian lin factors
        self.fresh = False
        self.lam_next = 1.0
        self.last_theta = None
        self.radius = None
        self.tr_norms = []  # |F| at the start of each trust-region step since damping failed
        self.moved = False  # a step was accepted since the (re)start from the guess
        self.full_step = False  # the iterate was reached by a full (undamped) step
        self.corrections = []  # (z, |dz|) of the iterates reached by full steps in a row
        self.damping = []  # (lam, theta) of the steps accepted with a fresh Jacobian, for the corrector test

    # -- helpers -------------------------------------------------------------
    def evaluate(self, z, jac, trial=False, first=False):
        """Evaluate; trial evaluations may not take many more steps than the last good one.

        ``first``: a conditioning pass (:meth:`condition_initial`): with the Jacobian and node
        refinement allowed, a segment whose ``||Phi||_inf`` exceeds ``max_growth^GROWTH_STOP``
        stops there, and the evaluation (failure ``"growth"``) predicts its growth instead.
        """
        sh = self.sh
        sh.step_cap = self.step_cap if trial else None
        if first and jac and self.opts.refine and self.opts.max_growth > 1.0:
            sh.growth_limit = self.opts.max_growth ** GROWTH_STOP
        ev = self._evaluate(sh, z, jac)
        sh.step_cap = sh.growth_limit = None
        if ev.ok and ev.n_steps is not None and ev.n_steps.size:
            self.step_cap = max(64, 8 * int(ev.n_steps.max()))
        return ev

    def refresh(self):
        """Evaluate the iterate with its Jacobian: None, or the Outcome of a failed integration."""
        self.ev = self.evaluate(self.z, True)
        return None if self.ev.ok else self.fail(self.ev, self.z)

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

    def split_blow_up(self, z, seg):
        """Cut the segments of ``z`` whose flow a trial step made run away (segment ``seg``) or may
        (:func:`~._growth.blow_up_cut` at ``min(max_growth, blow_up_growth)``); returns the new ``z``."""
        sh, opts = self.sh, self.opts
        limit = min(opts.max_growth, opts.blow_up_growth) if opts.max_growth > 1.0 else opts.blow_up_growth
        new, z2, segs = blow_up_cut(sh, z, seg, limit, opts.max_nodes)
        self.log("info", f"iteration {self.niter}: trial integration failed in segment {seg}: cutting "
                 f"{len(segs)} segment(s) by the rate bound of f_y, {sh.m} -> {new.m} nodes")
        self.sh = new
        self.refinements += 1
        return z2

    def split_growth(self, z, ev, segs):
        """Cut the segments ``segs`` of ``ev`` into pieces by the growth of their ``Phi`` (where it
        grows, for the segments a first pass stopped: ``ev.growth_profile``): the new ``z``, or the
        ``MAX_NODES`` Outcome when the growth needs more than ``max_nodes`` nodes."""
        sh, opts = self.sh, self.opts
        new, z2 = sh.split_by_growth(z, segs, ev.growth, opts.max_growth, profiles=ev.growth_profile,
                                     max_nodes=opts.max_nodes)
        if new is None:  # the growth needs more than max_nodes nodes (z2: why)
            return self.out(Status.MAX_NODES, z2, z, ev)
        if new.m > opts.max_nodes:  # not enough room: halve them instead
            return self.split(z, segs, "ill-conditioned segments")
        self.log("info", f"ill-conditioned segments: cutting {len(segs)} segment(s) by growth, "
                 f"{sh.m} -> {new.m} nodes")
        self.sh = new
        self.refinements += 1
        return z2

    def can_split(self, count):
        return (self.opts.refine and self.refinements < self.opts.max_refinements
                and self.sh.m + count <= self.opts.max_nodes)

    # -- start ---------------------------------------------------------------
    def start(self, z):
        """Node placement, then an integrable, well-conditioned initial evaluation with J.

        Returns ``(z, ev)``, or ``(z, Outcome)`` when the guess cannot be integrated.
        """
        self.step_cap = None
        if self.initial is None:
            self.initial = (self.sh, z)
        if self.place:
            z = self.place_for_speed(z)
        self.max_placed = min(self.opts.max_nodes, 4 * self.sh.m)
        # self.evaluate (not the bare recorder): the step cap of the first trial comes from here
        ev = self.evaluate(z, True, first=True)
        if ev.ok and self.place:
            m = self.sh.m
            z = self.stragglers(z, ev)  # a segment the placement made too long
            if self.sh.m != m:
                ev = self.evaluate(z, True, first=True)
        return self.condition_initial(z, ev)

    def place_for_speed(self, z):
        """Nodes added so that every segment takes about ``steps_per_segment`` integrator steps.

        Integrates the guess at the loose ``placement_rtol`` and places the nodes
        for the requested ``rtol`` (``Shooting.place_nodes``); returns the new ``z``.
        """
        opts, sh = self.opts, self.sh
        rl = max(sh.rtol, opts.placement_rtol)
        probe = sh.loosened(rl, sh.atol * rl / sh.rtol)
        probe.warm = np.ones(sh.m - 1)
        ev = self._evaluate(probe, z, False)
        if not ev.ok:
            return z
        placed = probe.place_nodes(ev, opts.steps_per_segment, opts.placement_safety, rtol_target=sh.rtol)
        if placed is None or placed[0].m > opts.max_nodes:
            return z
        placed[0].rtol, placed[0].atol = sh.rtol, sh.atol
        self.log("info", f"node placement: {sh.m} -> {placed[0].m} nodes")
        self.sh, z = placed
        self.placed = True
        return z

    def condition_initial(self, z, ev):
        """Split segments that cannot be integrated or whose ``Phi`` grows beyond ``max_growth``.

        The passes stop a segment as soon as its growth is beyond doubt (``first`` of
        :meth:`evaluate`) and cut it where the growth is predicted; the evaluation returned is
        a whole one.
        """
        while True:
            if ev.failure == "growth":
                stopped, xs, gs = ev.grown
                self.log("info", f"first pass: {stopped.size} segment(s) stopped by growth, at x = "
                         + ", ".join(f"{a:.4g} (||Phi|| {g:.1e}, predicted {ev.growth[i]:.1e})"
                                     for i, a, g in zip(stopped, xs, gs)))
                segs = _long_segments(ev, self.opts)
                if segs and self.can_split(len(segs)):
                    z = self.split_growth(z, ev, segs)
                    if isinstance(z, Outcome):
                        return z.z, z
                    ev = self.evaluate(z, True, first=True)
                else:  # no cut allowed: the whole flow
                    ev = self.evaluate(z, True)
                continue
            if not ev.ok:
                if ev.failure == "exception" or ev.failed_segment is None or not self.can_split(1):
                    return z, self.fail(ev, z, "at the initial guess: ")
                segs = [ev.failed_segment]
                why = "initial guess not integrable"
            else:
                segs = _long_segments(ev, self.opts)
                if not segs or not self.can_split(len(segs)):
                    return z, ev
                z = self.split_growth(z, ev, segs)
                if isinstance(z, Outcome):
                    return z.z, z
                ev = self.evaluate(z, True, first=True)
                continue
            z = self.split(z, segs, why)
            ev = self.evaluate(z, True, first=True)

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

    # -- the iteration -------------------------------------------------------
    def run(self, z):
        """Iterate from ``z`` until an :class:`Outcome`."""
        z, ev = self.start(z)
        if isinstance(ev, Outcome):
            return ev
        self.z, self.ev = z, ev
        while True:
            out = self.iteration()
            if out is not None:
                return out

    def iteration(self):
        """One pass: factor a fresh Jacobian, test, then one step of the current strategy.

        Returns the :class:`Outcome` that ends the solve, or None to go on.
        """
        if self.ev.J is not None and self.lin_of is not self.ev:
            segs = _long_segments(self.ev, self.opts)
            if segs and self.can_split(len(segs)):
                return self.split_ill_conditioned(segs)
            self.lin = factored(self.ev.J, singular_below(self.sh.rtol))
            self.lin_of = self.ev  # a rejected trust-region step keeps ev: no new factorization
            self.fresh = True
        z, ev, lin = self.z, self.ev, self.lin
        w = 1.0 / (1.0 + np.abs(z))
        dz = -lin.solve(ev.F)
        if not np.all(np.isfinite(dz)):
            return self.out(Status.SINGULAR, "non-finite Newton step", z, ev)
        stop = self.termination(dz, w)
        if stop is not None:
            return stop
        self.niter += 1
        nF = float(np.linalg.norm(ev.F))
        if self.fresh and not lin.singular and _scaled(dz, w) <= self.opts.xtol:
            evt = self.evaluate(z + dz, False, trial=True)  # negligible correction: take it, stop
            if evt.ok:
                return self.out(Status.CONVERGED, "", z + dz, evt)
        if self.radius is not None and self.fresh:
            return self.trust_region_step(dz, w, nF)
        return self.damped_step(dz, w, nF)

    def converged(self, z, ev, dz):
        """The CONVERGED Outcome at ``z`` (evaluation ``ev``, Newton correction ``dz`` there).

        With ``polish``, while the scaled correction is above ``polish_above`` times ``tol``
        (at most ``polish_steps`` times): the simplified Newton step ``z + dz`` on the factored
        Jacobian (one state-only integration), kept when it meets the convergence test with a
        residual no larger; the Newton error then sinks below the integrator's instead of
        stopping at ``tol``.
        """
        opts, lin = self.opts, self.lin
        for _ in range(opts.polish_steps if opts.polish and not lin.singular else 0):
            if _scaled(dz, 1.0 / (1.0 + np.abs(z))) <= opts.polish_above * opts.tol:
                break
            evp = self.evaluate(z + dz, False, trial=True)
            if not (evp.ok and is_converged(self.sh, evp, opts.tol, opts.bc_tol) and
                    np.linalg.norm(evp.F) <= np.linalg.norm(ev.F)):
                break
            self.log("debug", f"polishing step: |F| {np.linalg.norm(ev.F):.3e} -> {np.linalg.norm(evp.F):.3e}")
            z, ev = z + dz, evp
            dz = -lin.solve(ev.F)
        return self.out(Status.CONVERGED, "", z, ev)

    def termination(self, dz, w):
        """Converged, or out of iterations: the Outcome, else None.

        Converged: small defects and a small (simplified) Newton correction, i.e.
        the estimated error of ``z``, scaled by ``1 + |z|`` (``w`` its inverse), below ``tol``.
        """
        opts, z, ev = self.opts, self.z, self.ev
        d = _scaled(dz, w)
        if is_converged(self.sh, ev, opts.tol, opts.bc_tol) and (self.lin.singular or d <= opts.tol):
            return self.converged(z, ev, dz)
        if self.niter >= opts.max_iter:
            return self.out(Status.MAX_ITER, f"{self.niter} iterations", z, ev)
        return self.hopeless(d)

    def hopeless(self, d):
        """Record the scaled correction ``d`` of the iterate; the early-stop Outcome, else None.

        The corrections of iterates reached by full steps in a row (same nodes) give
        the observed rate of linear convergence (:func:`_hopeless`); a kinked
        right-hand side or an inexact Jacobian shows as a rate far from Newton's.
        """
        opts, z = self.opts, self.z
        c = self.corrections
        if c and c[-1][0] is z:
            c[-1] = (z, d)  # the same iterate with a fresh Jacobian
        elif self.full_step and c and c[-1][0].size == z.size:
            c.append((z, d))
        else:
            c[:] = [(z, d)]
        if not opts.early_stop:
            return None
        left = opts.max_iter - self.niter
        need = _hopeless([e[1] for e in c], opts.tol, left, opts.early_rates, opts.early_rate_min,
                         opts.early_slack)
        if need is None:
            return None
        return self.stopped_early(f"converging linearly at rate {need[1]:.2f}, about {need[0]:.0f} more "
                                  f"needed to reach tol={opts.tol:.1e} from {d:.1e}")

    def stopped_early(self, why):
        """The MAX_ITER Outcome of an early stop at the iterate (``why``: the rate it saw)."""
        return self.out(Status.MAX_ITER, f"stopped early after {self.niter} of max_iter={self.opts.max_iter} "
                        f"iterations: {why}", self.z, self.ev)

    def split_ill_conditioned(self, segs):
        """Split the segments ``segs`` whose transition matrix grew beyond ``max_growth``."""
        z = self.split_growth(self.z, self.ev, segs)
        if isinstance(z, Outcome):
            return z
        self.z = z
        return self.refresh()

    # -- damped Newton -------------------------------------------------------
    def damped_step(self, dz, w, nF):
        """A damped Newton step along ``dz`` (``w`` the scaling, ``nF`` = ``|F(z)|``).

        Accepted: :meth:`accept`.  Rejected because the last trial's flow ran away in a
        segment (:data:`BLOW_UP`; or hit the step cap, unless the hand-over applies):
        :meth:`split_blow_up` and redo the iteration on the cut system.  Rejected
        with a kept Jacobian: redo the iteration with a fresh one; on nodes placed for speed:
        :meth:`coarse_restart`; else switch to the trust region (:meth:`trust_region_step`).
        """
        opts = self.opts
        ndz = _wnorm(dz, w)
        lam = self.limiter(self.sh, self.z, dz, self.lam_next if self.fresh else 1.0)
        found = self.line_search(dz, w, ndz, nF, lam)
        if isinstance(found, Outcome):
            return found
        accepted, lam, theta, zt, evt = found
        self.log("debug", f"iteration {self.niter}: lam {lam:.3g}, theta {theta:.3g}, |F| {nF:.3e}, "
                 f"{'accepted' if accepted else 'rejected'}{'' if self.fresh else ' (simplified)'}")
        if accepted:
            if opts.corrector and self.fresh:
                stop = self.corrector_stop(lam, theta)
                if stop is not None:
                    return stop
            return self.accept(lam, theta, zt, evt)
        handover = opts.handover and not self.moved
        if self.fresh and evt is not None and evt.failed_segment is not None and self.can_split(1) and \
                (evt.failure in BLOW_UP or (evt.failure == "max_steps" and not handover)):
            # the trial's flow ran away in a segment: damping further only takes steps that barely
            # move; cut the segments instead and redo this iteration on the finer system
            kept = self.sh, self.z, self.ev
            self.z = self.split_blow_up(self.z, evt.failed_segment)
            if self.refresh() is None:
                self.niter -= 1
                return None
            self.sh, self.z, self.ev = kept  # the cut system cannot be integrated: a rejected step
            self.log("info", f"iteration {self.niter}: the cut system cannot be integrated, cuts undone")
        if not self.fresh:
            self.niter -= 1  # the stale Jacobian failed: refresh it and redo this iteration
            return self.refresh()
        if opts.corrector:
            return self.out(Status.CORRECTOR_STOPPED, f"damped Newton failed at iteration {self.niter}: lam "
                            f"{lam:.2g}, theta {theta:.3g}", self.z, self.ev)
        if self.placed:
            # damping failed on the nodes placed for speed: restart from the guess on the
            # user's nodes, whose longer segments let the flow itself carry the iterate
            # (nonlinear elimination of the placed nodes; see docs/engine.md, Globalization)
            return self.coarse_restart()
        if handover:
            # the Newton direction is useless at the guess itself: the trust region has never
            # converged from there (it crawls into a local minimum of |F|^2); the fallback's
            # refined grid is the better bet (docs/engine.md, Globalization)
            why = (f"the trial at lam {lam:.2g} could not be integrated: {failure_status(evt)[1]}"
                   if evt is not None and not evt.ok else f"lam {lam:.2g}, theta {theta:.3g}")
            return self.out(Status.NO_PROGRESS, f"damped Newton failed at the initial guess ({why})",
                            self.z, self.ev)
        # damping failed with a fresh Jacobian: switch to the trust-region mode
        self.log("info", f"iteration {self.niter}: damped Newton failed, trust-region steps")
        self.radius = max(opts.lam_switch * ndz, 1e-3) * np.sqrt(self.z.size)
        self.tr_norms = []
        return None

    def line_search(self, dz, w, ndz, nF, lam):
        """Trials ``z + lam dz`` from ``lam`` down, under the natural monotonicity test.

        A kept (simplified Newton) Jacobian gets one trial.  Returns the Outcome
        when a trial meets the convergence test, else ``(accepted, lam, theta,
        z_trial, ev_trial)`` with ``theta = |dz_bar| / |dz|`` the contraction.
        """
        opts, z, lin = self.opts, self.z, self.lin
        # when the last full step contracted slowly, the next Jacobian will be needed:
        # integrate the sensitivities along with the full-step trial (optimistic)
        optimistic = self.fresh and lam == 1.0 and self.last_theta is not None and \
            self.last_theta >= opts.theta_reuse
        accepted, theta, zt, evt = False, 1.0, None, None
        while lam >= opts.lam_min:
            zt = z + lam * dz
            evt = self.evaluate(zt, optimistic, trial=True)
            optimistic = False
            if not evt.ok:  # a quarter of the step, but never below lam_switch: the step is rejected
                self.log("debug", f"iteration {self.niter}: trial at lam {lam:.3g} not integrable "
                         f"({failure_status(evt)[1]})")
                if 0.25 * lam < opts.lam_switch:
                    break
                lam *= 0.25
                continue
            dzb = -lin.solve(evt.F)
            # the trial point meets the convergence test itself (defects and its simplified
            # correction below tol): stop, even if it does not contract, which happens when
            # the residual is at the integrator's noise floor
            wt = 1.0 / (1.0 + np.abs(zt))
            if is_converged(self.sh, evt, opts.tol, opts.bc_tol) and not lin.singular and \
                    _scaled(dzb, wt) <= opts.tol:
                return self.converged(zt, evt, dzb)
            theta = _wnorm(dzb, w) / ndz if ndz > 0 else 0.0
            if _monotone(theta, lam, float(np.linalg.norm(evt.F)), nF, opts.residual_growth):
                accepted = True
                break
            if not self.fresh:
                break
            lam = _damping_prediction(lam, ndz, dzb, dz, w)
            if lam < opts.lam_switch:
                break
        return accepted, lam, theta, zt, evt

    def accept(self, lam, theta, zt, evt):
        """Move to the accepted trial; keep the Jacobian after a fast full step (simplified Newton).

        A full step with contraction ``theta < theta_reuse`` keeps the factored
        Jacobian: the next iterate costs one state-only integration.  Otherwise a
        fresh Jacobian (already there after an optimistic trial), the next first
        damping factor ``min(1, 4 lam)``.
        """
        opts = self.opts
        self.z, self.ev = zt, evt
        self.moved = True
        self.full_step = lam == 1.0
        self.last_theta = theta if lam == 1.0 else None
        if evt.J is not None:
            self.lam_next = 1.0
            return None
        if lam == 1.0 and theta < opts.theta_reuse and not self.lin.singular:
            self.fresh = False  # keep the Jacobian: simplified Newton step next
            return None
        self.lam_next = min(1.0, 4.0 * lam)
        if lam == 1.0 and theta < 0.5:
            self.z = self.stragglers(self.z, evt)
        return self.refresh()

    def corrector_stop(self, lam, theta):
        """The ``CORRECTOR_STOPPED`` Outcome of a continuation corrector whose damping factors fall
        geometrically (``NewtonOptions.corrector``), else None.

        Seen on the cruise continuations near a change of the extremals' structure: damping
        factors 0.38, 0.094, 0.0089, 0.00089 with contraction 0.91, 0.99, 0.999; the residual
        stalls while damping goes on, then the same again on the given nodes and trust-region
        steps crawl, 20-30 evaluations in all.  A converging corrector's damping factors grow
        back toward 1 (0.1, 0.4, 1).
        """
        opts = self.opts
        self.damping.append((lam, theta))
        d = self.damping[-(opts.corrector_drops + 1):]
        if len(d) <= opts.corrector_drops:
            return None
        if all(b[0] <= opts.corrector_drop * a[0] and b[1] > opts.corrector_theta for a, b in zip(d[:-1], d[1:])):
            lams = ", ".join(f"{v[0]:.2g}" for v in d)
            return self.out(Status.CORRECTOR_STOPPED, f"damping factors falling at iteration {self.niter}: "
                            f"lam {lams}, contraction theta {theta:.3g}", self.z, self.ev)
        return None

    def coarse_restart(self):
        """Back to the user's nodes and guess without placement for speed (None or an Outcome)."""
        sh0, z0 = self.initial
        self.log("info", f"iteration {self.niter}: damped Newton failed on {self.sh.m} placed nodes, "
                 f"restarting from the guess on the {sh0.m} given nodes")
        self.sh, self.place, self.placed = sh0, False, False
        self.moved = self.full_step = False
        sh0.warm = None
        z, ev = self.start(z0)
        if isinstance(ev, Outcome):
            return ev
        self.z, self.ev = z, ev
        self.lin, self.fresh, self.lam_next, self.last_theta = None, False, 1.0, None
        return None

    # -- least squares -------------------------------------------------------
    def trust_region_step(self, dz, w, nF):
        """One dogleg step; back to damped Newton once the full Newton step fits the region.

        When the region collapses (radius below ``1e-6 sqrt(N)``): :meth:`insert_nodes`;
        when it has stalled (:func:`_stalled`): ``NO_PROGRESS`` (the fallback's cue).
        """
        z, ev = self.z, self.ev
        self.tr_norms.append(nF)
        if _stalled(self.tr_norms, self.opts.stall_window, self.opts.stall_factor):
            w_ = self.opts.stall_window
            return self.out(Status.NO_PROGRESS, f"trust-region steps stalled: residual norm "
                            f"{self.tr_norms[-1 - w_]:.3e} -> {nF:.3e} in {w_} steps", z, ev)
        crawl = self.crawling(nF)
        if crawl is not None:
            return crawl
        zt, evt, self.radius, full = self.dogleg(z, ev, dz, w, self.radius)
        if evt is None:
            if self.radius < 1e-6 * np.sqrt(z.size):
                out = self.insert_nodes(nF)
                if out is not None:
                    return out
                self.radius, self.lam_next = None, 1.0
            return None
        self.z, self.ev = zt, evt
        self.full_step = False
        if full:
            self.radius = None  # the Newton step fits: back to damped Newton
            self.lam_next = 1.0
        return self.refresh()

    def crawling(self, nF):
        """The early-stop Outcome when the trust-region steps reduce ``|F|`` too slowly to reach
        ``tol`` within the budget (:func:`_crawl`), else None."""
        opts = self.opts
        if not opts.early_stop:
            return None
        left = opts.max_iter - self.niter
        need = _crawl(self.tr_norms, opts.tol * np.sqrt(self.z.size), left, opts.early_rates,
                      opts.early_crawl_min, opts.early_slack)
        if need is None:
            return None
        if self.lin.singular:  # the crawl of a singular system: say that, as node insertion would
            return self.out(Status.SINGULAR, f"reciprocal condition number {self.lin.rcond:.1e}", self.z, self.ev)
        w_ = opts.early_rates
        return self.stopped_early(f"trust-region steps reduce the residual norm by a factor {need[1]:.3f} a "
                                  f"step ({self.tr_norms[-1 - w_]:.3e} -> {nF:.3e} in {w_}), about "
                                  f"{need[0]:.0f} more needed")

    def dogleg(self, z, ev, dz, w, radius):
        """One dogleg trust-region trial on ``|F|^2/2`` in the scaled variables ``z w``.

        The step of :func:`~shooting.engine._trust_region.dogleg_point`, shortened by
        the limiter.  Returns ``(z, ev or None, new radius, full)`` with ``full`` True
        when the Newton step was taken.
        """
        J, F = ev.J, ev.F
        us, full = dogleg_point(J, F, dz, w, radius)
        step = us / w
        lam = self.limiter(self.sh, z, step, 1.0)
        step = lam * step
        nus = float(np.linalg.norm(step * w))
        pred = float(F @ F) - float(np.sum((F + J @ step) ** 2))
        evt = self.evaluate(z + step, False, trial=True)
        if not evt.ok or pred <= 0:
            return z, None, 0.25 * min(radius, nus), False
        rho = (float(F @ F) - float(evt.F @ evt.F)) / pred
        self.log("debug", f"iteration {self.niter}: trust radius {radius:.3g}, rho {rho:.3g}, "
                 f"|F| {np.sqrt(F @ F):.3e} -> {np.sqrt(evt.F @ evt.F):.3e}")
        radius = updated_radius(radius, rho, nus)
        if rho <= 1e-4:
            return z, None, radius, False
        return z + step, evt, radius, full and lam == 1.0 and rho > 0.5

    def insert_nodes(self, nF):
        """Trust region collapsed: insert nodes where the defects are (None), or the Outcome.

        Singular Jacobian: ``SINGULAR``; no more nodes allowed: ``MAX_NODES`` when
        ``max_nodes`` is the limit, else ``NO_PROGRESS``.
        """
        z, ev, lin = self.z, self.ev, self.lin
        if lin.singular:
            return self.out(Status.SINGULAR, f"reciprocal condition number {lin.rcond:.1e}", z, ev)
        segs = _worst_segments(self.sh, ev)
        if not self.can_split(len(segs)):
            if self.sh.m + len(segs) > self.opts.max_nodes:
                return self.out(Status.MAX_NODES, f"{self.sh.m} nodes, {len(segs)} more needed, "
                                f"max_nodes={self.opts.max_nodes}", z, ev)
            return self.out(Status.NO_PROGRESS, f"residual norm {nF:.3e} after {self.niter} iterations", z, ev)
        self.z = self.split(z, segs, "no progress")
        return self.refresh()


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
