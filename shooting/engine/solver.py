"""``solve_bvp``: multiple shooting for two-point boundary-value problems.

Same calling conventions as :func:`scipy.integrate.solve_bvp`; the ``x`` given
are the shooting nodes.  See :mod:`shooting.engine` for an overview and
``docs/engine.md`` for the method.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.optimize as so
from scipy.sparse.linalg import LinearOperator

from logging_tools.base import as_sink

from ..errors import InputError
from . import _newton
from ._model import BoundaryConditions, UserFunctionError, UserModel, check_fun_output
from ._result import STATUS_NAMES, BVPResult, DenseSolution, NodeInterpolant, message_for
from ._shooting import Geometry, Shooting

__all__ = ["solve_bvp", "ROOT_METHODS"]

SOLVER_NAME = "shooting.solve_bvp"
#: methods of scipy.optimize.root supported besides the built-in "newton"
ROOT_METHODS = ("hybr", "lm", "krylov", "broyden1", "broyden2", "anderson", "df-sane",
                "linearmixing", "diagbroyden", "excitingmixing")


# ---------------------------------------------------------------------------
# input checking
# ---------------------------------------------------------------------------
def _positive(name, v):
    try:
        ok = bool(np.isscalar(v) and np.isfinite(v) and v > 0)
    except TypeError:  # a string or another non-number
        ok = False
    if not ok:
        raise InputError(name, f"must be a positive number, got {v!r}", "(0, inf)")
    return float(v)


def _check_inputs(fun, bc, x, y, p, S):
    if not callable(fun):
        raise InputError("fun", "must be callable", "fun(x, y[, p[, arc]]) -> (n, m)")
    if not callable(bc):
        raise InputError("bc", "must be callable", "bc(ya, yb[, p[, ys]]) -> (n + k,)")
    if S is not None:
        raise InputError("S", "a singular term is not supported by multiple shooting", "None")
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise InputError("x", f"must be a 1-D array of at least 2 nodes, got shape {x.shape}", "m >= 2")
    if not np.all(np.isfinite(x)):
        raise InputError("x", "contains non-finite values", "finite numbers")
    if np.any(np.diff(x) <= 0):
        raise InputError("x", "must be strictly increasing", "x[0] < x[1] < ... < x[m-1]")
    y = np.asarray(y)
    if np.iscomplexobj(y):
        raise InputError("y", "complex values are not supported", "real numbers")
    y = y.astype(float)
    if y.ndim != 2 or y.shape[1] != x.size:
        raise InputError("y", f"has shape {y.shape}", f"(n, m) with m = len(x) = {x.size}")
    if not np.all(np.isfinite(y)):
        raise InputError("y", "contains non-finite values", "finite numbers")
    if p is None:
        p = np.zeros(0)
    else:
        p = np.asarray(p)
        if np.iscomplexobj(p):
            raise InputError("p", "complex values are not supported", "real numbers")
        p = p.astype(float)
        if p.ndim != 1:
            raise InputError("p", f"must be 1-D, got shape {p.shape}", "(k,)")
        if not np.all(np.isfinite(p)):
            raise InputError("p", "contains non-finite values", "finite numbers")
    return x, y, p


def _check_switches(switches, x, p):
    k = p.size
    sw = [int(s) for s in np.atleast_1d(switches)]
    if not sw:
        raise InputError("switches", "is empty", "at least one index into p")
    if len(set(sw)) != len(sw) or any(not 0 <= s < k for s in sw):
        raise InputError("switches", f"{sw} are not distinct indices into p", f"0 <= index < k = {k}")
    s = p[sw]
    if np.any(s <= x[0]) or np.any(s >= x[-1]) or np.any(np.diff(s) <= 0):
        raise InputError("switches", f"switching points p[switches] = {s.tolist()} are not increasing "
                         "inside the interval", f"{x[0]:g} < p[switches[0]] < ... < {x[-1]:g}")
    return sw


def _merge_switch_nodes(x, y, s):
    """Nodes containing the switching points ``s`` (snapped or inserted, y interpolated)."""
    x, y = x.copy(), y.copy()
    span = x[-1] - x[0]
    for sj in s:
        i = int(np.argmin(np.abs(x - sj)))
        if abs(x[i] - sj) <= 1e-9 * span and 0 < i < x.size - 1:
            x[i] = sj
            continue
        j = int(np.searchsorted(x, sj))
        yj = np.array([np.interp(sj, x, row) for row in y])
        x = np.insert(x, j, sj)
        y = np.insert(y, j, yj, axis=1)
    return x, y


def _check_first_calls(model, bcs, geom, y, p, n, k, ns):
    """Shapes of fun, fun_jac, bc, bc_jac at the initial guess (exceptions are left to the solve)."""
    x = geom.x(p)
    arc = geom.node_arc
    try:
        with np.errstate(all="ignore"):
            f0 = model.f(x, y, p, arc)
    except UserFunctionError:  # reported by the solve as status 6
        return
    check_fun_output(f0, n, x.size)
    if model.fun_jac is not None:
        try:
            f_, J, Jp = model.f_jac(x, y, p, arc)
        except UserFunctionError:
            return
        except (ValueError, TypeError) as exc:
            raise InputError("fun_jac", f"returned an unexpected value ({exc})",
                             "df_dy (n, n, m)[, df_dp (n, k, m)]") from None
        if J.shape != (x.size, n, n) or Jp.shape != (x.size, n, k):
            raise InputError("fun_jac", f"returned df_dy {J.shape[1:] + J.shape[:1]}, "
                             f"df_dp {Jp.shape[1:] + Jp.shape[:1]}", f"({n}, {n}, m) and ({n}, {k}, m)")
    ys = y[:, geom.switch_nodes] if ns else np.zeros((n, 0))
    try:
        r = bcs(y[:, 0], y[:, -1], p, ys)
    except UserFunctionError:
        return
    if r.size != n + k:
        raise InputError("bc", f"returned {r.size} residuals", f"n + k = {n} + {k} = {n + k}")
    if bcs.bc_jac is not None:
        try:
            dya, dyb, dys, dp = bcs.jac(y[:, 0], y[:, -1], p, ys)
        except UserFunctionError:
            return
        except (ValueError, TypeError) as exc:
            raise InputError("bc_jac", f"returned an unexpected value ({exc})",
                             "dbc_dya (n+k, n), dbc_dyb (n+k, n)[, dbc_dp (n+k, k)]") from None
        if dya.shape != (n + k, n) or dyb.shape != (n + k, n) or dp.shape != (n + k, k):
            raise InputError("bc_jac", f"returned shapes {dya.shape}, {dyb.shape}, {dp.shape}",
                             f"({n + k}, {n}), ({n + k}, {n}), ({n + k}, {k})")


# ---------------------------------------------------------------------------
# telemetry
# ---------------------------------------------------------------------------
class _Recorder:
    """Evaluates the shooting system and reports every evaluation (sink + history)."""

    def __init__(self, sink, verbose, trajectory):
        self.sink = sink
        self.verbose = verbose
        self.trajectory = trajectory
        self.t0 = time.perf_counter()
        self.history = []
        self.count = 0
        self.last_z = None
        self.niter = 0

    def __call__(self, sh, z, jac):
        ev = sh.evaluate(z, jac=jac)
        Y, p = sh.unpack(z)
        x = sh.geom.x(p)
        step = None
        if self.last_z is not None and self.last_z.shape == z.shape:
            step = float(np.linalg.norm(z - self.last_z))
        self.last_z = z
        if ev.F is not None:
            nc = float(np.linalg.norm(ev.cont))
            nb = float(np.linalg.norm(ev.bcres))
            nr = float(np.hypot(nc, nb))
        else:
            nc = nb = nr = float("nan")
        rec = {
            "iteration": self.count,
            "residual_norm": nr,
            "residual_norms": {"continuity": nc, "boundary": nb},
            "step_norm": step,
            "wall_time_s": time.perf_counter() - self.t0,
            "nodes": {"x": np.array(x, float), "y": np.array(Y, float)},
            "jacobian": bool(jac),
            "n_nodes": int(sh.m),
            "failure": ev.failure or "",
        }
        if sh.k:
            rec["p"] = np.array(p, float)
        if self.trajectory and ev.ok:
            rec["trajectory"] = sh.trajectory(ev)
        self.sink.iterate(rec)
        self.history.append({
            "iteration": self.count, "residual_norm": nr, "continuity": nc, "boundary": nb,
            "step_norm": step, "jacobian": bool(jac), "n_nodes": int(sh.m), "failure": ev.failure or "",
            "wall_time_s": rec["wall_time_s"],
        })
        if self.verbose >= 2:
            print(f"  eval {self.count:4d}  |F| = {nr:10.3e}  (cont {nc:9.2e}, bc {nb:9.2e})"
                  f"  nodes {sh.m}{'  J' if jac else ''}{'  ' + ev.failure if ev.failure else ''}")
        self.count += 1
        return ev

    def log(self, level, text):
        self.sink.log(level, text)
        if self.verbose >= 2:
            print(f"  [{level}] {text}")


# ---------------------------------------------------------------------------
# scipy.optimize.root
# ---------------------------------------------------------------------------
def _root_solve(sh, z0, method, opts, record, root_options, admissible=None, max_fev=None):
    """Solve with ``scipy.optimize.root``; every residual/Jacobian call is recorded.

    ``admissible(z) -> bool`` (optional): points where it is False are not
    evaluated, they get a huge residual (the fallback keeps switching points
    ordered this way).  ``max_fev``: budget of hybr/lm residual evaluations
    (default ``20 max_iter``).
    """
    state = {"ev": None, "good": None}

    def get(z, jac):
        ev = state["ev"]
        if ev is not None and np.array_equal(ev.z, z) and (ev.J is not None or not jac) and ev.ok:
            return ev
        ev = record(sh, np.array(z, float), jac)
        state["ev"] = ev
        if ev.ok:
            state["good"] = ev
        return ev

    N = z0.size
    ev0 = get(z0, True)
    if not ev0.ok:
        st, det = _newton.failure_status(ev0)
        return _newton.Outcome(st, "at the initial guess: " + det, z0, ev0, sh, 0)
    big = 1e10 * (1.0 + float(np.linalg.norm(ev0.F)))

    def fun(z):
        if admissible is not None and not admissible(z):
            return np.full(N, big)
        ev = get(z, False)
        return ev.F if ev.ok else np.full(N, big)

    def jac(z):
        if admissible is not None and not admissible(z):
            return (state["good"] if state["good"] is not None and state["good"].J is not None else ev0).J.toarray()
        ev = get(z, True)
        if not ev.ok:
            ev = state["good"] if state["good"] is not None and state["good"].J is not None else ev0
        return ev.J.toarray()

    options = dict(root_options or {})
    if method in ("hybr", "lm"):
        options.setdefault("maxfev" if method == "hybr" else "maxiter", max_fev or 20 * opts.max_iter)
        options.setdefault("xtol", 1e-13)
        res = so.root(fun, z0, jac=jac, method=method, options=options)
    else:
        if method == "krylov":
            lin = _newton.LinearSolver(ev0.J)
            jo = dict(options.pop("jac_options", {}))
            jo.setdefault("inner_M", LinearOperator((N, N), matvec=lin.solve, dtype=float))
            options["jac_options"] = jo
        options.setdefault("maxiter", opts.max_iter)
        options.setdefault("fatol", 0.1 * min(opts.tol, opts.bc_tol))
        res = so.root(fun, z0, method=method, options=options)
    z = np.asarray(res.x, float)
    ev = get(z, False)
    niter = int(getattr(res, "nit", 0) or res.get("nfev", 0) or 0)
    if not ev.ok:
        st, det = _newton.failure_status(ev)
        return _newton.Outcome(st, det, z, ev, sh, niter)
    if _newton.is_converged(sh, ev, opts.tol, opts.bc_tol):
        return _newton.Outcome(0, "", z, ev, sh, niter)
    detail = f"scipy.optimize.root({method!r}): {res.message}"
    status = 1 if ("maximum" in str(res.message).lower() or "calls" in str(res.message).lower()) else 3
    return _newton.Outcome(status, detail, z, ev, sh, niter)


def _switch_limiter(sh, z, dz, lam):
    """Largest ``lam' <= lam`` keeping every arc at least 10 % of its length."""
    _, p = sh.unpack(z)
    _, dp = sh.unpack(dz)
    s, ds = sh.geom.s(p), np.concatenate([[0.0], dp[sh.geom.switches], [0.0]])
    L, dL = np.diff(s), np.diff(ds)
    shrink = dL < 0
    if np.any(shrink):
        lam = min(lam, float(np.min(0.9 * L[shrink] / -dL[shrink])))
    return lam


# ---------------------------------------------------------------------------
# last-resort fallback (docs/engine.md, Globalization)
# ---------------------------------------------------------------------------
#: statuses of the default method after which the fallback runs (4, 5: only after iterating)
FALLBACK_STATUSES = (1, 2, 3, 4, 5, 7)
#: fallback defaults: pieces per given segment, loosest integrator tolerance of the root phase,
#: largest fallback system (unknowns; MINPACK's hybr and lm factor dense matrices without BLAS:
#: 600 unknowns cost ~0.1 s a Jacobian, 1750 about 5 s)
FALLBACK_REFINE = 6
FALLBACK_RTOL = 1e-6
FALLBACK_MAX_UNKNOWNS = 600


def _fallback_methods(fallback):
    """The root methods of the ``fallback`` option (() when disabled)."""
    if fallback is True:
        return ("hybr",)
    if fallback is False or fallback is None:
        return ()
    methods = (fallback,) if isinstance(fallback, str) else tuple(fallback)
    if not methods or any(m not in ("hybr", "lm") for m in methods):
        raise InputError("fallback", f"got {fallback!r}", "True, False, 'hybr', 'lm' or a sequence of them")
    return methods


def _uniform_reseed(sh, z, refine):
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


def _fallback_solve(sh0, z0, out, methods, opts, record, limiter, root_options):
    """Last resort after the default method failed: a robust root method on a refined grid.

    Re-seeds the user's guess (``sh0``, ``z0``) on nodes refined uniformly
    (``FALLBACK_REFINE`` pieces per segment, fewer if ``max_nodes`` or
    ``FALLBACK_MAX_UNKNOWNS`` forbid), solves there with each of ``methods``
    (MINPACK hybr / lm with the analytic shooting Jacobian) at the integrator
    tolerance ``max(rtol, FALLBACK_RTOL)`` and ``tol``, and polishes the first
    root found by the default Newton iteration at the requested tolerances.
    Returns (Outcome, info dict or None when skipped); the Outcome is ``out``
    (its detail extended, its ``niter`` that of the default method) when nothing
    converged, else ``niter`` counts all iterations.
    """
    n, m = sh0.n, sh0.m
    cap = min(opts.max_nodes, (FALLBACK_MAX_UNKNOWNS - sh0.k) // max(n, 1))
    if cap < m:  # the given nodes alone are too many for a dense root method
        record.log("info", f"fallback skipped: {n * m + sh0.k} unknowns on the given nodes, "
                   f"more than {FALLBACK_MAX_UNKNOWNS} for a dense root method")
        return out, None
    refine = max(1, min(FALLBACK_REFINE, (cap - 1) // (m - 1)))
    shf, zf = _uniform_reseed(sh0, z0, refine) if refine > 1 else (sh0, z0)
    rl = max(sh0.rtol, FALLBACK_RTOL)
    loose = shf.loosened(rl, sh0.atol * rl / sh0.rtol)
    lopts = _newton.NewtonOptions(**{**opts.__dict__, "tol": max(opts.tol, FALLBACK_RTOL),
                                     "bc_tol": max(opts.bc_tol, FALLBACK_RTOL)})
    admissible = None
    if sh0.geom.n_switch:
        def admissible(z):
            return bool(np.all(np.diff(shf.geom.s(shf.unpack(z)[1])) > 0))
    info = {"methods": list(methods), "nodes": int(shf.m), "refine": int(refine), "rtol": rl,
            "attempts": []}
    extra_iter = 0
    for method in methods:
        record.log("info", f"{STATUS_NAMES[out.status]} after {out.niter} iterations: fallback "
                   f"{method} from the guess on {shf.m} uniform nodes ({refine} per given segment), rtol {rl:g}")
        before = record.count
        root = _root_solve(loose, zf, method, lopts, record, root_options,
                           admissible=admissible, max_fev=10 * opts.max_iter)
        attempt = {"method": method, "status": int(root.status), "niter": int(root.niter),
                   "nfev": record.count - before}
        info["attempts"].append(attempt)
        extra_iter += root.niter
        if root.status != 0:
            record.log("info", f"fallback {method}: {STATUS_NAMES[root.status]} ({root.detail})")
            continue
        record.log("info", f"fallback {method} converged ({root.niter} iterations, "
                   f"{attempt['nfev']} evaluations); Newton polish at rtol {sh0.rtol:g}")
        shf.warm = loose.warm
        pol = _newton.newton(shf, root.z, opts, record, limiter=limiter, log=record.log)
        attempt["polish"] = {"status": int(pol.status), "niter": int(pol.niter)}
        extra_iter += pol.niter
        if pol.status == 0:
            info["success"] = True
            return _newton.Outcome(0, "", pol.z, pol.ev, pol.sh, out.niter + extra_iter), info
        record.log("info", f"fallback polish: {STATUS_NAMES[pol.status]} ({pol.detail})")
    info["success"] = False
    tried = ", ".join(f"{a['method']} {STATUS_NAMES[a['status']]}" for a in info["attempts"])
    detail = (out.detail + "; " if out.detail else "") + f"fallback on {shf.m} nodes: {tried}"
    return _newton.Outcome(out.status, detail, out.z, out.ev, out.sh, out.niter), info


# ---------------------------------------------------------------------------
# public entry point
# ---------------------------------------------------------------------------
def solve_bvp(fun, bc, x, y, p=None, S=None, fun_jac=None, bc_jac=None, tol=1e-10, max_nodes=1000,
              verbose=0, bc_tol=None, *, method="newton", rtol=1e-10, atol=1e-12, max_iter=50,
              max_steps=10000, switches=None, refine=True, max_growth=1e4, steps_per_segment=1.0,
              reuse_jacobian=True, root_options=None, fallback=True,
              sinks=None, trajectory=False, state_names=None, x_name="x", name=None,
              problem_info=None, model=None):
    """Solve a two-point boundary-value problem by multiple shooting.

    Finds ``y(x)`` and parameters ``p`` with ``dy/dx = f(x, y, p)`` on
    ``[x[0], x[-1]]`` and ``bc(y(a), y(b), p) = 0``, the calling conventions of
    :func:`scipy.integrate.solve_bvp` (switch by changing the import).  The
    nodes ``x`` are the shooting nodes; the unknowns are the states at the
    nodes and ``p``; the residual is the continuity defects
    ``phi_i(y_i) - y_{i+1}`` and the boundary conditions.

    Parameters
    ----------
    fun : callable
        ``fun(x, y)`` or ``fun(x, y, p)``, vectorized: ``x`` (m,), ``y`` (n, m)
        -> (n, m).  Multi-arc problems (``switches`` given): ``fun(x, y, p, arc)``
        with ``arc`` an int array (m,), the arc of each column (0 before the
        first switching point, 1 after it, ...).  ``fun`` must not depend on
        the switching-point entries of ``p`` directly.
    bc : callable
        ``bc(ya, yb)`` or ``bc(ya, yb, p)`` -> (n + k,).  Multi-arc:
        ``bc(ya, yb, p, ys)`` with ``ys`` (n, n_switch) the states at the
        switching points (state continuity there is built in; conditions such
        as a switching function ``H_u(ys[:, j]) = 0`` go here).
    x : array_like, shape (m,)
        Shooting nodes, strictly increasing, ``m >= 2``.
    y : array_like, shape (n, m)
        Initial guess of the states at the nodes.
    p : array_like, shape (k,), optional
        Initial guess of the unknown parameters.
    S : None
        scipy's singular term; not supported (must be None).
    fun_jac : callable, optional
        ``fun_jac(x, y[, p[, arc]])`` -> ``df_dy`` (n, n, m), with parameters
        ``(df_dy, df_dp)`` with ``df_dp`` (n, k, m).  Default: central
        differences vectorized over the columns.
    bc_jac : callable, optional
        ``bc_jac(ya, yb[, p[, ys]])`` -> ``dbc_dya, dbc_dyb`` (n+k, n) [,
        ``dbc_dp`` (n+k, k) [, ``dbc_dys`` (n+k, n, n_switch)]].  Default: central
        differences.
    tol : float
        Convergence: every scaled continuity defect ``|c_i| / (1 + |y_{i+1}|)``
        at most ``tol`` and (method ``"newton"``) the next Newton correction,
        scaled by ``1 + |z|``, at most ``tol``.  The error of the solution is
        then set by the integrator tolerance ``rtol``.
    max_nodes : int
        Maximum number of nodes after refinement.
    verbose : {0, 1, 2}
        0 silent, 1 a termination report, 2 every residual evaluation.
    bc_tol : float, optional
        Tolerance of the boundary residuals (default ``tol``).
    method : str
        ``"newton"`` (default: damped Newton with Jacobian reuse, least-squares
        fallback and node insertion) or a method of :func:`scipy.optimize.root`
        (``"hybr"``, ``"lm"``, ``"krylov"``, ...), which gets the analytic
        shooting Jacobian (``krylov``: as preconditioner).
    rtol, atol : float
        Local error tolerances of the DOP853 integrator.
    max_iter : int
        Maximum Newton iterations (``"newton"``) or the iteration budget of root.
    max_steps : int
        Maximum lockstep integrator steps per residual evaluation.
    switches : sequence of int, optional
        Multi-arc problems: the indices into ``p`` of the interior switching
        points (strictly increasing inside ``(x[0], x[-1])``).  The interval is
        split exactly at them; segment ``[s_j, s_{j+1}]`` is arc ``j``.
    refine : bool
        Allow node insertion: placement for speed (``steps_per_segment``),
        ill-conditioned segments, failed globalization, failed integration of
        the initial guess.  With ``refine=False`` the nodes ``x`` are kept.
    steps_per_segment : float or None
        Target number of integrator steps per segment: nodes are inserted
        (never removed) so that all segments, integrated in lockstep, finish in
        about this many steps (1 is fastest: one vectorized step for all
        segments).  None disables the placement.
    reuse_jacobian : bool
        Keep the Jacobian while the simplified Newton contraction is below 0.1
        (each such iteration costs one state-only integration).
    max_growth : float
        A segment whose transition matrix has ``||Phi||_inf > max_growth`` is split.
    root_options : dict, optional
        ``options`` passed to :func:`scipy.optimize.root`.
    fallback : bool, str or sequence of str
        Last resort of ``method="newton"``, run only after it failed (max_iter,
        singular, no_progress, max_nodes, or an integration failure after the
        first iteration): the guess re-seeded by a cubic spline on uniformly
        refined nodes (6 pieces per segment), solved by ``"hybr"`` (True, the
        default) or the given methods of ``("hybr", "lm")`` in turn with the
        analytic shooting Jacobian at ``rtol`` = max(rtol, 1e-6), then polished
        by Newton.  False disables it; it needs ``refine=True`` (it inserts
        nodes) and at most 600 unknowns on the given nodes.  ``lm`` is robust but
        slow (hundreds of Jacobians).  ``result.fallback`` records what ran.
    sinks : sink or list of sinks, optional
        Telemetry sinks (``logging_tools``): ``start``, one ``iterate`` per
        residual evaluation, ``finish`` on every path.
    trajectory : bool
        Add the integrator step points of every evaluation to the telemetry.
    state_names, x_name, name, problem_info, model : optional
        Telemetry metadata: names of the states and of x, a problem name,
        a dict of further problem metadata, the model configuration dict.

    Returns
    -------
    BVPResult
        See :class:`shooting.engine.BVPResult`; a failed solve returns a result
        with ``success=False``, a status and a message saying what to try.

    Raises
    ------
    shooting.errors.InputError
        Invalid input: shapes, non-increasing nodes, wrong number of boundary
        conditions, bad options.
    """
    x, y, p = _check_inputs(fun, bc, x, y, p, S)
    n, k = y.shape[0], p.size
    tol = _positive("tol", tol)
    bc_tol = tol if bc_tol is None else _positive("bc_tol", bc_tol)
    rtol = _positive("rtol", rtol)
    atol = _positive("atol", atol)
    max_growth = _positive("max_growth", max_growth)
    if method != "newton" and method not in ROOT_METHODS:
        raise InputError("method", f"unknown method {method!r}", "newton, " + ", ".join(ROOT_METHODS))
    for nm, v, lo in (("max_iter", max_iter, 1), ("max_steps", max_steps, 1), ("max_nodes", max_nodes, 2)):
        if not (isinstance(v, (int, np.integer)) and v >= lo):
            raise InputError(nm, f"must be an integer >= {lo}, got {v!r}", f"[{lo}, inf)")
    fallback_methods = _fallback_methods(fallback) if method == "newton" else ()
    if verbose not in (0, 1, 2):
        raise InputError("verbose", f"got {verbose!r}", "0, 1, 2")
    if state_names is not None and len(state_names) != n:
        raise InputError("state_names", f"has {len(state_names)} names", f"n = {n}")

    if switches is not None:
        sw = _check_switches(switches, x, p)
        xs, ys_ = _merge_switch_nodes(x, y, p[sw])
        order = np.argsort(p[sw])
        geom = Geometry.multiarc(xs, p[sw][order], [sw[i] for i in order])
        y = ys_
        p_free = [q for q in range(k) if q not in sw]
        ns = len(sw)
    else:
        geom = Geometry.single(x)
        p_free = None
        ns = 0
    if geom.m > max_nodes:
        raise InputError("max_nodes", f"{max_nodes} is less than the {geom.m} initial nodes", f">= {geom.m}")
    umodel = UserModel(fun, fun_jac, n, k, multiarc=switches is not None, p_free=p_free)
    bcs = BoundaryConditions(bc, bc_jac, n, k, n_switch=ns if switches is not None else None)
    _check_first_calls(umodel, bcs, geom, y, p, n, k, ns)
    sh = Shooting(umodel, bcs, geom, n, k, rtol, atol, max_steps=max_steps)

    if steps_per_segment is not None:
        steps_per_segment = _positive("steps_per_segment", steps_per_segment)
    opts = _newton.NewtonOptions(tol=tol, bc_tol=bc_tol, max_iter=int(max_iter), max_nodes=int(max_nodes),
                                 max_growth=max_growth, refine=bool(refine),
                                 steps_per_segment=steps_per_segment,
                                 theta_reuse=0.1 if reuse_jacobian else 0.0,
                                 xtol=min(1e-12, 1e-2 * tol))
    sink = as_sink(sinks)
    options = {"method": method, "tol": tol, "bc_tol": bc_tol, "rtol": rtol, "atol": atol,
               "max_iter": int(max_iter), "max_nodes": int(max_nodes), "max_steps": int(max_steps),
               "refine": bool(refine), "max_growth": max_growth, "steps_per_segment": steps_per_segment,
               "reuse_jacobian": bool(reuse_jacobian), "fallback": list(fallback_methods),
               "fun_jac": fun_jac is not None, "bc_jac": bc_jac is not None}
    problem = {"name": name or getattr(fun, "__name__", "bvp"), "n": n, "k": k, "m": int(geom.m),
               "n_switch": ns, "a": float(x[0]), "b": float(x[-1])}
    problem.update(problem_info or {})
    sink.start({"solver": SOLVER_NAME, "problem": problem, "options": options, "model": model,
                "state_names": list(state_names) if state_names is not None else [f"y{i}" for i in range(n)],
                "x_name": x_name})
    record = _Recorder(sink, verbose, trajectory)
    out = fallback_info = None
    try:
        z0 = sh.pack(y, p)
        limiter = _switch_limiter if ns else None
        if method == "newton":
            out = _newton.newton(sh, z0, opts, record, limiter=limiter, log=record.log)
            if fallback_methods and refine and out.status in FALLBACK_STATUSES and \
                    (out.status not in (4, 5) or out.niter):
                out, fallback_info = _fallback_solve(sh, z0, out, fallback_methods, opts, record, limiter,
                                                     root_options)
        else:
            out = _root_solve(sh, z0, method, opts, record, root_options)
        result = _finish_result(out, record, sh.model, bcs)
        result.fallback = fallback_info
    except (KeyboardInterrupt, SystemExit) as exc:  # SIGINT, SIGTERM (logging_tools.Terminated)
        sink.finish({"status": -1, "success": False, "message": f"interrupted ({type(exc).__name__})",
                     "niter": record.niter})
        raise
    except BaseException as exc:
        sink.finish({"status": -2, "success": False, "message": f"internal error: {exc!r}", "niter": 0})
        raise
    final = {"status": result.status, "success": result.success, "message": result.message,
             "niter": result.niter, "nfev": result.nfev, "residual_norm": result.residual_norm,
             "continuity_norm": result.continuity_norm, "boundary_norm": result.boundary_norm,
             "nodes": {"x": result.x, "y": result.y}}
    if result.p is not None:
        final["p"] = result.p
    if fallback_info is not None:
        final["fallback"] = fallback_info
    if result.sol is not None:
        final["trajectory"] = _dense_samples(result)
    sink.finish(final)
    if verbose >= 1:
        print(f"shooting.solve_bvp: {result.message} (status {result.status}, {result.niter} iterations, "
              f"{result.nfev} evaluations, |F| = {result.residual_norm:.2e}, {result.x.size} nodes)")
    return result


def _dense_samples(result, per_segment=8):
    """Dense trajectory for telemetry: the nodes plus ``per_segment`` points in each segment."""
    x = result.x
    t = np.linspace(0.0, 1.0, per_segment + 1)[:-1]
    xx = np.concatenate([(x[:-1, None] + t[None, :] * np.diff(x)[:, None]).ravel(), x[-1:]])
    return {"x": xx, "y": np.asarray(result.sol(xx), float)}


def _finish_result(out, record, model, bcs):
    """Dense output, final norms and the result object of an Outcome."""
    sh, z, ev = out.sh, out.z, out.ev
    Y, p = sh.unpack(z)
    x = sh.geom.x(p)
    sol = None
    if ev.ok and ev.kept:
        try:
            sol = DenseSolution(x, sh.dense_output(ev))
        except UserFunctionError:  # fall back to the node interpolant
            sol = None
    try:
        with np.errstate(all="ignore"):
            yp = model.f(x, Y, p, sh.geom.node_arc)
    except UserFunctionError:
        yp = np.full_like(Y, np.nan)
    if sol is None:
        if np.all(np.isfinite(yp)):
            sol = NodeInterpolant(x, Y, yp)
        else:
            sol = NodeInterpolant(x, Y, np.gradient(Y, x, axis=1))
    if ev.F is not None:
        nc, nb = float(np.linalg.norm(ev.cont)), float(np.linalg.norm(ev.bcres))
    else:
        nc = nb = float("nan")
    res = BVPResult(
        sol=sol, x=x, y=Y, yp=yp, p=p.copy() if sh.k else None, status=out.status,
        message=message_for(out.status, out.detail), success=out.status == 0, niter=out.niter,
        nfev=record.count, njev=sum(h["jacobian"] for h in record.history), nfun=model.ncalls,
        residual_norm=float(np.hypot(nc, nb)),
        continuity_norm=nc, boundary_norm=nb, history=record.history,
        status_name=STATUS_NAMES[out.status],
    )
    if sh.geom.n_switch:
        res.switch_points = p[sh.geom.switches].copy()
        res.ys = Y[:, sh.geom.switch_nodes].copy()
    return res
