"""The last-resort fallback of ``method="newton"`` (docs/engine.md, "Last-resort fallback").

After the default Newton iteration failed: the user's guess re-seeded on uniformly
refined nodes, solved by MINPACK's hybr (or lm) with the analytic shooting
Jacobian at a loose integrator tolerance, the root polished by Newton at the
requested tolerances.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from . import _newton
from ._growth import GROWTH_NODES_DETAIL
from ._outcome import Outcome, failure_status
from ._result import STATUS_NAMES, Status
from ._root import root_solve
from ._switching import arcs_ordered

__all__ = ["FALLBACK_STATUSES", "FALLBACK_REFINE", "FALLBACK_RTOL", "FALLBACK_MAX_UNKNOWNS",
           "FALLBACK_FAILURES", "fallback_applies", "fallback_methods", "should_fall_back", "growth_bound",
           "uniform_reseed", "fallback_solve"]

#: statuses of the default method after which the fallback runs (the integration failures
#: INTEGRATION_FAILED and NONFINITE only after iterating: ``AFTER_ITERATING``)
FALLBACK_STATUSES = (Status.MAX_ITER, Status.SINGULAR, Status.NO_PROGRESS, Status.INTEGRATION_FAILED,
                     Status.NONFINITE, Status.MAX_NODES)
AFTER_ITERATING = (Status.INTEGRATION_FAILED, Status.NONFINITE)
#: fallback defaults: pieces per given segment, loosest integrator tolerance of the root phase,
#: largest fallback system (unknowns; MINPACK's hybr and lm factor dense matrices without BLAS:
#: 600 unknowns cost ~0.1 s a Jacobian, 1750 about 5 s)
FALLBACK_REFINE = 6
FALLBACK_RTOL = 1e-6
FALLBACK_MAX_UNKNOWNS = 600
#: hopeless evaluations in a row (integration failures, non-finite residuals or residual norms) that
#: end a root method of the fallback: its steps then land where the flow cannot be integrated, and
#: each such evaluation may cost a whole integration up to ``max_steps``
FALLBACK_FAILURES = 3
#: the default fallback (``fallback=True``) ends, when hybr on the re-seeded grid failed, with lm on
#: the given nodes (the method name :data:`GIVEN_LM`) if they hold at most
#: ``GIVEN_NODES_LM_MAX_UNKNOWNS`` unknowns (False: hybr only)
GIVEN_NODES_LM = True
GIVEN_NODES_LM_MAX_UNKNOWNS = 200
GIVEN_LM = "lm-given-nodes"


def fallback_methods(fallback):
    """The root methods of the ``fallback`` option (() when disabled)."""
    if fallback is True:
        return ("hybr", GIVEN_LM) if GIVEN_NODES_LM else ("hybr",)
    if fallback is False or fallback is None:
        return ()
    methods = (fallback,) if isinstance(fallback, str) else tuple(fallback)
    if not methods or any(m not in ("hybr", "lm") for m in methods):
        raise InputError("fallback", f"got {fallback!r}", "True, False, 'hybr', 'lm' or a sequence of them")
    return methods


def should_fall_back(out, methods, refine):
    """Whether the fallback runs after the Newton outcome ``out``."""
    return bool(methods) and refine and out.status in FALLBACK_STATUSES and \
        (out.status not in AFTER_ITERATING or bool(out.niter))


def growth_bound(out):
    """Whether ``out`` is the ``MAX_NODES`` outcome of segments whose growth needs more than
    ``max_nodes`` nodes: the fallback's re-seed on fewer nodes would integrate segments that grow
    even more, so it cannot help."""
    return out.status == Status.MAX_NODES and out.detail.startswith(GROWTH_NODES_DETAIL)


class _FailedInARow(Exception):
    """Raised by :class:`_Guarded` out of a root method: ``limit`` failed evaluations in a row."""

    def __init__(self, ev, limit):
        super().__init__("failed evaluations")
        self.ev, self.limit = ev, limit


def hopeless_evaluation(ev):
    """An evaluation a root method cannot use: failed (integration, non-finite values, exception),
    or a residual whose squared norm is not finite (``|F| > ~1e154``: the flow across a segment
    grew beyond what the shooting system can resolve in double precision)."""
    if not ev.ok:
        return True
    with np.errstate(all="ignore"):
        return not np.isfinite(float(ev.F @ ev.F))


class _Guarded:
    """The recorder ``record`` for a root method: the same calls and attributes, but the
    ``limit``-th hopeless evaluation in a row (:func:`hopeless_evaluation`), or a hopeless
    first one, raises :class:`_FailedInARow` (scipy's hybr and lm would go on shrinking their
    steps, one failing integration, up to ``max_steps``, each)."""

    def __init__(self, record, limit):
        self._record, self._limit, self._run, self._first = record, limit, 0, True

    def __call__(self, sh, z, jac):
        ev = self._record(sh, z, jac)
        bad = hopeless_evaluation(ev)
        self._run = self._run + 1 if bad else 0
        if bad and (self._first or self._run >= self._limit):
            raise _FailedInARow(ev, 1 if self._first else self._limit)
        self._first = False
        return ev

    def __getattr__(self, name):
        return getattr(self._record, name)


def _guarded_root(method, loose, zf, lopts, record, root_options, admissible, max_fev):
    """:func:`root_solve` with the fallback's early stop, stopped by a hopeless first evaluation or
    ``FALLBACK_FAILURES`` hopeless ones in a row (:class:`_Guarded`; then the Outcome of the last
    one); floating-point warnings of such evaluations silenced (the outcome says what happened)."""
    try:
        with np.errstate(all="ignore"):
            return root_solve(loose, zf, method, lopts, _Guarded(record, FALLBACK_FAILURES), root_options,
                              admissible=admissible, max_fev=max_fev, early_stop=True)
    except _FailedInARow as stop:
        ev = stop.ev
        st, det = failure_status(ev) if not ev.ok else (Status.NONFINITE, "residual norm overflows")
        what = ("at the re-seeded guess: " if stop.limit == 1 else
                f"{stop.limit} unusable evaluations in a row, the last: ")
        return Outcome(st, what + det, ev.z, ev, loose, 0)


def uniform_reseed(sh, z, refine):
    """The guess ``z`` on ``sh`` with every segment cut into ``refine`` equal pieces.

    New node states from a not-a-knot cubic spline through the given nodes (the
    dense interpolation of the user's guess); the given nodes keep their states,
    switching points stay nodes.  Returns (new Shooting, new z).
    """
    from scipy.interpolate import CubicSpline

    Y, p = sh.unpack(z)
    x = sh.geom.x(p)
    M = sh.m - 1
    segs = np.repeat(np.arange(M), refine - 1)
    taus = np.tile(np.arange(1, refine) / refine, M)
    xn = x[segs] + taus * np.diff(x)[segs]
    ynew = CubicSpline(x, Y, axis=1)(xn) if x.size > 2 else Y[:, :1] + np.outer(Y[:, 1] - Y[:, 0], taus)
    new, zn = sh.insert(z, segs, taus, np.asarray(ynew).T)
    new.warm = None
    return new, zn


def _node_cap(sh0, opts):
    """The most nodes of a fallback system (``max_nodes``, ``FALLBACK_MAX_UNKNOWNS``)."""
    return min(opts.max_nodes, (FALLBACK_MAX_UNKNOWNS - sh0.k) // max(sh0.n, 1))


def fallback_applies(sh0, opts):
    """Whether the fallback can run on the given nodes of ``sh0`` (not too many unknowns)."""
    return _node_cap(sh0, opts) >= sh0.m


def _pieces(sh0, opts, record):
    """Pieces per given segment (``FALLBACK_REFINE`` or fewer), or None when the given
    nodes alone exceed ``FALLBACK_MAX_UNKNOWNS``."""
    n, m = sh0.n, sh0.m
    cap = _node_cap(sh0, opts)
    if cap < m:  # the given nodes alone are too many for a dense root method
        record.log("info", f"fallback skipped: {n * m + sh0.k} unknowns on the given nodes, "
                   f"more than {FALLBACK_MAX_UNKNOWNS} for a dense root method")
        return None
    return max(1, min(FALLBACK_REFINE, (cap - 1) // (m - 1)))


def _attempt(method, shf, zf, loose, lopts, opts, record, limiter, root_options, admissible):
    """One root method from the re-seeded guess, then (if it converged) the Newton polish.

    Returns ``(attempt record, polished Outcome or None, iterations)``.
    """
    before = record.count
    root = _guarded_root(method, loose, zf, lopts, record, root_options, admissible, 10 * opts.max_iter)
    attempt = {"method": method, "status": int(root.status), "niter": int(root.niter),
               "nfev": record.count - before}
    if root.status != Status.CONVERGED:
        record.log("info", f"fallback {method}: {STATUS_NAMES[root.status]} ({root.detail})")
        if root.status in AFTER_ITERATING:  # the integration failures say why
            attempt["detail"] = root.detail
        return attempt, None, root.niter
    record.log("info", f"fallback {method} converged ({root.niter} iterations, "
               f"{attempt['nfev']} evaluations); Newton polish at rtol {shf.rtol:g}")
    shf.warm = loose.warm
    popts = _newton.NewtonOptions(**{**opts.__dict__, "handover": False})  # nothing left to hand over to
    pol = _newton.newton(shf, root.z, popts, record, limiter=limiter, log=record.log)
    attempt["polish"] = {"status": int(pol.status), "niter": int(pol.niter)}
    if pol.status != Status.CONVERGED:
        record.log("info", f"fallback polish: {STATUS_NAMES[pol.status]} ({pol.detail})")
        return attempt, None, root.niter + pol.niter
    return attempt, pol, root.niter + pol.niter


def admissible0(sh):
    """The admissibility test of the root methods on ``sh``: switching points kept ordered (None
    for a single-arc problem)."""
    return (lambda z: arcs_ordered(sh, z)) if sh.geom.n_switch else None


def fallback_solve(sh0, z0, out, methods, opts, record, limiter, root_options):
    """Last resort after the default method failed: a robust root method on a refined grid.

    Re-seeds the user's guess (``sh0``, ``z0``) on nodes refined uniformly
    (``FALLBACK_REFINE`` pieces per segment, fewer if ``max_nodes`` or
    ``FALLBACK_MAX_UNKNOWNS`` forbid), solves there with each of ``methods``
    (MINPACK hybr / lm with the analytic shooting Jacobian) at the integrator
    tolerance ``max(rtol, FALLBACK_RTOL)`` and ``tol``, and polishes the first
    root found by the default Newton iteration at the requested tolerances.
    Not run after a ``MAX_NODES`` outcome caused by growth (:func:`growth_bound`): ``out``
    and ``{"skipped": why, "success": False, ...}``.  A root method stops at a hopeless
    re-seeded guess or after ``FALLBACK_FAILURES`` hopeless evaluations in a row (:class:`_Guarded`).
    Returns (Outcome, info dict or None when skipped for too many unknowns); the Outcome
    is ``out`` (its detail extended, its ``niter`` that of the default method) when nothing
    converged, else ``niter`` counts all iterations.
    """
    if growth_bound(out):
        why = ("the growth of the transition matrix needs more than max_nodes nodes; a uniform "
               "re-seed on fewer nodes cannot be integrated")
        record.log("info", f"fallback skipped: {why}")
        return out, {"methods": list(methods), "skipped": why, "attempts": [], "success": False}
    refine = _pieces(sh0, opts, record)
    if refine is None:
        return out, None
    shf, zf = uniform_reseed(sh0, z0, refine) if refine > 1 else (sh0, z0)
    rl = max(sh0.rtol, FALLBACK_RTOL)
    loose = shf.loosened(rl, sh0.atol * rl / sh0.rtol)
    lopts = _newton.NewtonOptions(**{**opts.__dict__, "tol": max(opts.tol, FALLBACK_RTOL),
                                     "bc_tol": max(opts.bc_tol, FALLBACK_RTOL)})
    admissible = admissible0(shf)
    info = {"methods": list(methods), "nodes": int(shf.m), "refine": int(refine), "rtol": rl,
            "attempts": []}
    extra_iter = 0
    for method in methods:
        if method == GIVEN_LM:
            # the re-seeded grid did not help: Levenberg-Marquardt on the given nodes themselves,
            # where a few long segments let the flow carry the iterate (small systems only: lm
            # takes many Jacobians)
            if sh0.n * sh0.m + sh0.k > GIVEN_NODES_LM_MAX_UNKNOWNS:
                continue
            record.log("info", f"fallback lm on the {sh0.m} given nodes, rtol {rl:g}")
            attempt, pol, niter = _attempt("lm", sh0, z0, sh0.loosened(rl, sh0.atol * rl / sh0.rtol), lopts, opts,
                                           record, limiter, root_options, admissible0(sh0))
            attempt.update(method=GIVEN_LM, nodes=int(sh0.m))
        else:
            record.log("info", f"{STATUS_NAMES[out.status]} after {out.niter} iterations: fallback "
                       f"{method} from the guess on {shf.m} uniform nodes ({refine} per given segment), rtol {rl:g}")
            attempt, pol, niter = _attempt(method, shf, zf, loose, lopts, opts, record, limiter, root_options,
                                           admissible)
        info["attempts"].append(attempt)
        extra_iter += niter
        if pol is not None:
            info["success"] = True
            return Outcome(Status.CONVERGED, "", pol.z, pol.ev, pol.sh, out.niter + extra_iter), info
    info["success"] = False
    tried = ", ".join(f"{a['method']} {STATUS_NAMES[a['status']]}"
                      + (f" ({a['detail']})" if a.get("detail") else "") for a in info["attempts"])
    detail = (out.detail + "; " if out.detail else "") + f"fallback on {shf.m} nodes: {tried}"
    return Outcome(out.status, detail, out.z, out.ev, out.sh, out.niter), info
