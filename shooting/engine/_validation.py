"""Input validation of :func:`shooting.engine.solve_bvp`: the problem, the options, the first calls.

Every check raises :class:`shooting.errors.InputError` naming the argument, what
is wrong and what is expected; nothing here integrates or solves.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ._blocks import block_mask, off_block_size
from ._model import UserFunctionError, check_fun_output
from ._integrators import INTEGRATORS

__all__ = ["Settings", "check_inputs", "check_options", "check_switches", "check_first_calls",
           "check_state_names", "check_block_structure", "positive"]


def positive(name, v):
    """``float(v)`` if ``v`` is a finite positive number, else :class:`InputError` for ``name``."""
    try:
        ok = bool(np.isscalar(v) and np.isfinite(v) and v > 0)
    except TypeError:  # a string or another non-number
        ok = False
    if not ok:
        raise InputError(name, f"must be a positive number, got {v!r}", "(0, inf)")
    return float(v)


def _real_array(name, v):
    """``v`` as a float array; complex and non-finite values are refused."""
    v = np.asarray(v)
    if np.iscomplexobj(v):
        raise InputError(name, "complex values are not supported", "real numbers")
    return v.astype(float)


def _finite(name, v):
    if not np.all(np.isfinite(v)):
        raise InputError(name, "contains non-finite values", "finite numbers")
    return v


def check_inputs(fun, bc, x, y, p):
    """The problem in scipy's conventions: ``x`` (m,), ``y`` (n, m), ``p`` (k,) as float arrays.

    Returns
    -------
    x : (m,) ndarray
        Strictly increasing shooting nodes, ``m >= 2``.
    y : (n, m) ndarray
        The guess at the nodes.
    p : (k,) ndarray
        The parameters (``k = 0`` when ``p`` is None).
    """
    if not callable(fun):
        raise InputError("fun", "must be callable", "fun(x, y[, p[, arc]]) -> (n, m)")
    if not callable(bc):
        raise InputError("bc", "must be callable", "bc(ya, yb[, p[, ys]]) -> (n + k,)")
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise InputError("x", f"must be a 1-D array of at least 2 nodes, got shape {x.shape}", "m >= 2")
    _finite("x", x)
    if np.any(np.diff(x) <= 0):
        raise InputError("x", "must be strictly increasing", "x[0] < x[1] < ... < x[m-1]")
    y = _real_array("y", y)
    if y.ndim != 2 or y.shape[1] != x.size:
        raise InputError("y", f"has shape {y.shape}", f"(n, m) with m = len(x) = {x.size}")
    _finite("y", y)
    if p is None:
        return x, y, np.zeros(0)
    p = _real_array("p", p)
    if p.ndim != 1:
        raise InputError("p", f"must be 1-D, got shape {p.shape}", "(k,)")
    return x, y, _finite("p", p)


def integrator_tolerances(tol, rtol, atol):
    """The integrator's ``(rtol, atol)``: as given, else derived from scipy's ``tol``.

    ``rtol = clip(RTOL_PER_TOL * tol, RTOL_MIN, RTOL_MAX)`` (the interpolant's
    relative residual is then well below ``tol``), ``atol = ATOL_PER_RTOL * rtol``.
    """
    if rtol is None:
        rtol = float(np.clip(RTOL_PER_TOL * tol, RTOL_MIN, RTOL_MAX))
    if atol is None:
        atol = ATOL_PER_RTOL * rtol
    return rtol, atol


#: the derivation of the integrator tolerances from ``tol`` (:func:`integrator_tolerances`)
RTOL_PER_TOL, RTOL_MIN, RTOL_MAX, ATOL_PER_RTOL = 1e-3, 1e-13, 1e-6, 1e-2


#: the smallest ``tol`` (scipy's ``100 * EPS``): a smaller one is raised to it with a warning
TOL_MIN = 100 * np.finfo(float).eps


@dataclass(frozen=True)
class Settings:
    """The validated options of one solve (see :func:`shooting.engine.solve_bvp`).

    ``tol`` and ``bc_tol`` are those of the Newton stopping test (``newton_tol``,
    the continuity defects, and the boundary residual); ``rms_tol`` scipy's
    ``tol``, the bound on ``rms_residuals`` (None: not checked).
    """

    method: str
    tol: float
    bc_tol: float
    rtol: float
    atol: float
    max_growth: float
    max_iter: int
    max_steps: int
    max_nodes: int
    fallback: tuple
    verbose: int
    refine: bool
    steps_per_segment: float | None
    reuse_jacobian: bool
    root_options: dict | None
    rms_tol: float | None = None
    derived_rtol: bool = False  # rtol and atol derived from tol (they may be tightened)
    derived_newton_tol: bool = False  # the Newton tolerance follows rtol
    derived_bc_tol: bool = False  # bc_tol follows the Newton tolerance
    integrator: str = "auto"  # "auto", "dop853" or "radau" (_shooting.INTEGRATORS)
    early_stop: bool = True  # Newton stops once its observed rate cannot reach tol within max_iter
    corrector: bool = False  # a continuation corrector: NO_PROGRESS as soon as Newton will not converge


def _integer(name, v, lo):
    if not (isinstance(v, (int, np.integer)) and v >= lo):
        raise InputError(name, f"must be an integer >= {lo}, got {v!r}", f"[{lo}, inf)")
    return int(v)


def check_options(*, method, root_methods, tol, bc_tol, rtol, atol, max_growth, max_iter, max_steps,
                  max_nodes, fallback, verbose, refine, steps_per_segment, reuse_jacobian, root_options,
                  fallback_methods, newton_tol="tol", integrator="auto", early_stop=True, corrector=False):
    """The options of ``solve_bvp`` checked and normalized into :class:`Settings`.

    ``root_methods``: the accepted methods besides ``"newton"``;
    ``fallback_methods(fallback) -> tuple``: the parser of the ``fallback`` option.
    ``newton_tol``: the tolerance of the Newton stopping test; ``"tol"`` means
    ``tol`` itself (no residual check), None the integrator's ``rtol``.
    ``integrator``: one of :data:`~._shooting.INTEGRATORS`.
    """
    if isinstance(tol, (int, float, np.integer, np.floating)) and 0 <= tol < TOL_MIN:  # scipy's clamp
        warnings.warn(f"`tol` is too low, setting to {TOL_MIN:.2e}", stacklevel=3)
        tol = TOL_MIN
    tol = positive("tol", tol)
    derived = dict(derived_rtol=rtol is None and atol is None, derived_newton_tol=newton_tol is None,
                   derived_bc_tol=bc_tol is None)
    if rtol is not None:
        rtol = positive("rtol", rtol)
    if atol is not None:
        atol = positive("atol", atol)
    rtol, atol = integrator_tolerances(tol, rtol, atol)
    if isinstance(newton_tol, str) and newton_tol == "tol":
        ntol, rms_tol = tol, None
    else:
        ntol, rms_tol = (rtol if newton_tol is None else positive("newton_tol", newton_tol)), tol
    bc_tol = ntol if bc_tol is None else positive("bc_tol", bc_tol)
    tol = ntol
    max_growth = positive("max_growth", max_growth)
    if method != "newton" and method not in root_methods:
        raise InputError("method", f"unknown method {method!r}", "newton, " + ", ".join(root_methods))
    max_iter, max_steps = _integer("max_iter", max_iter, 1), _integer("max_steps", max_steps, 1)
    max_nodes = _integer("max_nodes", max_nodes, 2)
    methods = fallback_methods(fallback) if method == "newton" and not corrector else ()
    if verbose not in (0, 1, 2):
        raise InputError("verbose", f"got {verbose!r}", "0, 1, 2")
    if steps_per_segment is not None:
        steps_per_segment = positive("steps_per_segment", steps_per_segment)
    if not (isinstance(integrator, str) and integrator in INTEGRATORS):
        raise InputError("integrator", f"unknown integrator {integrator!r}", ", ".join(INTEGRATORS))
    return Settings(method=method, tol=tol, bc_tol=bc_tol, rtol=rtol, atol=atol, max_growth=max_growth,
                    max_iter=max_iter, max_steps=max_steps, max_nodes=max_nodes, fallback=methods,
                    verbose=verbose, refine=bool(refine), steps_per_segment=steps_per_segment,
                    reuse_jacobian=bool(reuse_jacobian), root_options=root_options, rms_tol=rms_tol,
                    integrator=integrator, early_stop=bool(early_stop), corrector=bool(corrector), **derived)


def check_state_names(state_names, n):
    """One telemetry name per state, or None."""
    if state_names is not None and len(state_names) != n:
        raise InputError("state_names", f"has {len(state_names)} names", f"n = {n}")


def check_switches(switches, x, p):
    """The ``switches`` indices as a list: distinct indices into ``p`` of increasing interior points."""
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


def check_first_calls(model, bcs, geom, y, p, n, k, ns):
    """Shapes of fun, fun_jac, bc, bc_jac at the initial guess (exceptions are left to the solve)."""
    x = geom.x(p)
    try:
        with np.errstate(all="ignore"):
            f0 = model.f(x, y, p, geom.node_arc)
    except UserFunctionError:  # reported by the solve as Status.EXCEPTION
        return
    check_fun_output(f0, n, x.size)
    if model.fun_jac is not None and not _check_fun_jac(model, geom, x, y, p, n, k):
        return
    ys = y[:, geom.switch_nodes] if ns else np.zeros((n, 0))
    try:
        r = bcs(y[:, 0], y[:, -1], p, ys)
    except UserFunctionError:
        return
    if r.size != n + k:
        raise InputError("bc", f"returned {r.size} residuals", f"n + k = {n} + {k} = {n + k}")
    if bcs.bc_jac is not None:
        _check_bc_jac(bcs, y, p, ys, n, k)


def _check_fun_jac(model, geom, x, y, p, n, k):
    """Shapes of ``fun_jac``: ``df_dy`` (n, n, m), ``df_dp`` (n, k, m); False when it raised."""
    try:
        _, J, Jp = model.f_jac(x, y, p, geom.node_arc)
    except UserFunctionError:
        return False
    except (ValueError, TypeError) as exc:
        raise InputError("fun_jac", f"returned an unexpected value ({exc})",
                         "df_dy (n, n, m)[, df_dp (n, k, m)]") from None
    if J.shape != (x.size, n, n) or Jp.shape != (x.size, n, k):
        raise InputError("fun_jac", f"returned df_dy {J.shape[1:] + J.shape[:1]}, "
                         f"df_dp {Jp.shape[1:] + Jp.shape[:1]}", f"({n}, {n}, m) and ({n}, {k}, m)")
    return True


def _check_bc_jac(bcs, y, p, ys, n, k):
    """Shapes of ``bc_jac``: ``dbc_dya``, ``dbc_dyb`` (n+k, n), ``dbc_dp`` (n+k, k)."""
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


def check_block_structure(model, geom, y, p, b):
    """``ode_blocks = b``: ``df_dy`` at the guess nodes vanishes outside the diagonal blocks.

    Analytic ``fun_jac``, or the ungrouped central differences of ``fun`` (which are exactly
    zero where a state does not enter a right-hand side); a failing call is left to the solve.
    """
    x = geom.x(p)
    try:
        with np.errstate(all="ignore"):
            if model.fun_jac is not None:
                _, J, _ = model.f_jac(x, y, p, geom.node_arc)
            else:
                _, J, _ = model.f_jac_fd(x, y, p, geom.node_arc)
    except UserFunctionError:
        return
    off = off_block_size(J, b)
    scale = float(np.max(np.abs(J[:, block_mask(J.shape[1], b)]), initial=0.0))
    if not off <= 1e-14 * max(1.0, scale):
        raise InputError("ode_blocks", f"df_dy at the guess couples the blocks of {b} states "
                         f"(|df_dy| up to {off:.3g} outside them)",
                         "a block size whose subsystems are independent, or None")
