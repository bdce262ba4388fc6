"""``solve_bvp``: multiple shooting for two-point boundary-value problems.

Same calling conventions as :func:`scipy.integrate.solve_bvp`; the ``x`` given
are the shooting nodes.  See :mod:`shooting.engine` for an overview and
``docs/engine.md`` for the method.  The entry point only composes the steps:
input validation (``_validation``), the shooting system (``_switching``,
``_shooting``), the solve (``_newton``, ``_root``, ``_fallback``), the telemetry
(``_recording``) and the result (``_result``).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import _newton
from ._fallback import fallback_applies, fallback_methods, fallback_solve, should_fall_back
from ._model import BoundaryConditions, UserFunctionError, UserModel, speculation_pays
from ._residuals import rms_residuals
from ._recording import (SOLVER_NAME, Recorder, abort_record, final_record, listens, options_info,
                         residual_norms, resolve_telemetry, start_info, termination_report,
                         max_residuals)
from ._result import STATUS_NAMES, BVPResult, DenseSolution, NodeInterpolant, Status, message_for
from ._outcome import Outcome
from ._root import ROOT_METHODS, root_solve
from ._shooting import Shooting
from ._wrappers import (ComplexSolution, RealPairs, SingularTerm, is_complex_problem, real_block,
                        singular_term)
from ._switching import initial_geometry, switch_limiter
from ._blocks import check_blocks
from ._validation import (check_block_structure, check_first_calls, check_inputs, check_options, check_state_names,
                          check_switches)
from .sinks import as_sink
from ..errors import InputError

__all__ = ["solve_bvp", "ROOT_METHODS"]


def solve_bvp(fun, bc, x, y, p=None, S=None, fun_jac=None, bc_jac=None, tol=1e-3, max_nodes=1000,
              verbose=0, bc_tol=None, *, method="newton", rtol=None, atol=None, newton_tol=None, max_iter=50,
              max_steps=10000, switches=None, refine=True, max_growth=1e4, steps_per_segment=None,
              reuse_jacobian=True, root_options=None, fallback=True, early_stop=True, corrector=False,
              sinks=None, telemetry=None, trajectory=False, state_names=None, x_name="x", name=None,
              problem_info=None, model=None, integrator="auto", ode_blocks=None):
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
    S : (n, n) array_like, optional
        scipy's singular term: ``y' = S y / (x - a) + f``.  The first segment
        starts from ``B y_0`` (``B = I - pinv(S) S``, the regularity condition
        ``S y(a) = 0``); at ``x = a`` the right-hand side is ``pinv(I - S) f``.
    fun_jac : callable, optional
        ``fun_jac(x, y[, p[, arc]])`` -> ``df_dy`` (n, n, m), with parameters
        ``(df_dy, df_dp)`` with ``df_dp`` (n, k, m).  Default: central
        differences vectorized over the columns.
    bc_jac : callable, optional
        ``bc_jac(ya, yb[, p[, ys]])`` -> ``dbc_dya, dbc_dyb`` (n+k, n) [,
        ``dbc_dp`` (n+k, k) [, ``dbc_dys`` (n+k, n, n_switch)]].  Default: central
        differences.
    tol : float
        scipy's meaning (default 1e-3): a bound on ``rms_residuals``, the RMS
        of the relative residual of the dense solution on each interval.  The
        integrator tolerances are derived from it (``rtol``, ``atol``) and
        tightened while some interval exceeds it; with ``newton_tol="tol"`` (the
        legacy meaning) it is the tolerance of the Newton test instead.  As in
        scipy, a ``tol`` below ``100 * eps`` (2.2e-14) is raised to it with a warning.
    max_nodes : int
        Maximum number of nodes after refinement.  As in scipy, more initial
        nodes than ``max_nodes`` are solved on as given, and no node is added to
        them (a solve that needs more ends with status 1).
    verbose : {0, 1, 2}
        0 silent, 1 scipy's termination report ("Solved in N iterations, ..."),
        2 scipy's table, one row per residual evaluation, and the log lines.
    bc_tol : float, optional
        Tolerance of the boundary residuals (default ``tol``).
    method : str
        ``"newton"`` (default: damped Newton with Jacobian reuse, least-squares
        fallback and node insertion) or a method of :func:`scipy.optimize.root`
        (``"hybr"``, ``"lm"``, ``"krylov"``, ...), which gets the analytic
        shooting Jacobian (``krylov``: as preconditioner).
    rtol, atol : float or None
        Local error tolerances of the DOP853 integrator; None derives them from
        ``tol``: ``rtol = clip(1e-3 tol, 1e-13, 1e-6)``, ``atol = 1e-2 rtol``.
    newton_tol : float, None or "tol"
        None (default) or a number: scipy's meaning of ``tol``, a bound on
        ``rms_residuals``; the Newton test (scaled continuity defects and
        correction) uses ``newton_tol`` (None: the integrator's ``rtol``, which
        follows it when tightened).  While ``rms_residuals > tol``: derived
        ``rtol``/``atol`` are tightened by the excess and the solve restarts from
        the converged iterate; given ones (or at the floor 1e-13): nodes are
        inserted in those intervals, up to ``max_nodes``, else status 1.
        ``"tol"``: the legacy meaning, ``tol`` is the tolerance of the Newton test
        and ``rms_residuals`` is not checked (the cruise problems pass
        ``newton_tol="tol", rtol=1e-10, atol=1e-12, steps_per_segment=1.0``).
    max_iter : int
        Maximum Newton iterations (``"newton"``) or the iteration budget of root.
    max_steps : int
        Maximum lockstep integrator steps per residual evaluation.
    integrator : {"auto", "dop853", "radau"}
        The segment integrator.  ``"dop853"``: the explicit order-8 pair of
        Dormand and Prince (non-stiff problems).  ``"radau"``: Radau IIA of order 5
        (L-stable, for stiff problems; its transition matrices are under error
        control too).  ``"auto"`` (default): DOP853, and a segment on which it
        takes ``_rk.STIFF_STEPS`` stability-limited steps (Hairer's estimate
        ``|h lambda| > 3``) is integrated by Radau for the rest of the solve; a
        problem without such steps stays on DOP853 (given ``fun_jac``, exactly as
        ``"dop853"``; without it the explicit sensitivities are central differences
        of the flow, cheaper per stage than the variational equations with a
        finite-difference ``f_y``: docs/engine.md, "Lockstep integration").
        ``result.integrator`` and ``result.implicit_segments`` say what ran.
    ode_blocks : int, optional
        The ODE is ``n // ode_blocks`` independent subsystems of ``ode_blocks``
        consecutive states each (``df_i/dy_j = 0`` unless ``i // ode_blocks ==
        j // ode_blocks``; the parameters may be shared), e.g. the stacked arcs of
        a multi-phase problem on a common normalized grid.  The variational
        equations then carry the diagonal blocks only (``n ode_blocks`` entries
        per segment instead of ``n^2``), finite differences perturb one state of
        every block at once (``2 ode_blocks`` copies instead of ``2 n``), and the
        sparse shooting Jacobian stores the blocks alone (docs/engine.md,
        "Decoupled subsystems").  Checked at the guess: a ``df_dy`` with entries
        outside the blocks is an InputError.  Not with ``S``.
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
        segments).  None (default) disables the placement: the given nodes are
        used as given unless a segment cannot be integrated or its transition
        matrix grows beyond ``max_growth``.
    reuse_jacobian : bool
        Keep the Jacobian while the simplified Newton contraction is below 0.1
        (each such iteration costs one state-only integration).
    max_growth : float
        A segment whose transition matrix has ``||Phi||_inf = g > max_growth`` is
        cut into ``ceil(1.5 log g / log max_growth)`` equal pieces.
    root_options : dict, optional
        ``options`` passed to :func:`scipy.optimize.root`.
    early_stop : bool
        ``method="newton"``: end with ``status`` MAX_ITER (the message says
        "stopped early" and why) as soon as the iteration cannot meet ``tol``
        within ``max_iter`` at the rate it shows: full Newton steps whose scaled
        corrections shrink steadily by a factor of 0.3 to 1 per step, or
        trust-region steps that reduce ``|F|`` by less than 20 % a step, over 3
        steps, with more than 1.5 times the remaining iterations needed at that
        rate (docs/engine.md, "Early stop").  The fallback then runs as after
        any MAX_ITER.  False: always use the whole budget.
    corrector : bool
        ``method="newton"``: the solve is the corrector of a continuation step, from a
        guess predicted close to the solution (the last solution, or an extrapolation):
        it ends with ``status`` 9 (CORRECTOR_STOPPED: "Try: a shorter continuation
        step") as soon as Newton shows it will not converge from there: a damping
        failure, or damping factors that fall geometrically (two accepted steps in a row,
        each at most half the damping factor before, with contraction above 0.8).  No
        restart on the given nodes, no trust-region steps, no fallback: a shorter step
        is the cure (docs/engine.md, "Continuation correctors").  Default False.
    fallback : bool, str or sequence of str
        Last resort of ``method="newton"``, run only after it failed (max_iter,
        singular, no_progress, max_nodes, or an integration failure after the
        first iteration): the guess re-seeded by a cubic spline on uniformly
        refined nodes (6 pieces per segment), solved by ``"hybr"`` (True, the
        default, which then tries ``"lm"`` on the given nodes themselves when they
        hold at most 200 unknowns) or the given methods of ``("hybr", "lm")`` in turn with the
        analytic shooting Jacobian at ``rtol`` = max(rtol, 1e-6), then polished
        by Newton.  False disables it; it needs ``refine=True`` (it inserts
        nodes) and at most 600 unknowns on the given nodes.  ``lm`` is robust but
        slow (hundreds of Jacobians).  ``result.fallback`` records what ran.
    sinks : sink or list of sinks, optional
        Telemetry sinks (the protocol of :mod:`shooting.engine.sinks`, implemented
        by ``logging_tools``): ``start``, one ``iterate`` per residual evaluation,
        ``finish`` on every path.  Replaces ``telemetry.sinks`` when both are given.
    telemetry : shooting.engine.Telemetry, optional
        What the sinks are told besides the iterates (every iterate's dense
        trajectory, the names of the states and of x, the run's name, problem
        metadata, the model configuration): see :class:`~shooting.engine.Telemetry`.
    trajectory, state_names, x_name, name, problem_info, model : optional
        Deprecated aliases of the ``telemetry`` fields ``trajectory``, ``state_names``, ``x_name``,
        ``name``, ``problem``, ``model`` (given, they replace those fields).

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
    tel = resolve_telemetry(telemetry, sinks, dict(
        trajectory=trajectory, state_names=state_names, x_name=x_name, name=name,
        problem_info=problem_info, model=model))
    prob = _transformed(fun, bc, fun_jac, bc_jac, x, y, p, S, switches)
    fun, bc, fun_jac, bc_jac, y, p = prob.fun, prob.bc, prob.fun_jac, prob.bc_jac, prob.y, prob.p
    x, y, p = check_inputs(fun, bc, x, y, p)
    settings = check_options(
        method=method, root_methods=ROOT_METHODS, tol=tol, bc_tol=bc_tol, rtol=rtol, atol=atol,
        max_growth=max_growth, max_iter=max_iter, max_steps=max_steps, max_nodes=max_nodes,
        fallback=fallback, verbose=verbose, refine=refine, steps_per_segment=steps_per_segment,
        reuse_jacobian=reuse_jacobian, root_options=root_options, fallback_methods=fallback_methods,
        newton_tol=newton_tol, integrator=integrator, early_stop=early_stop, corrector=corrector)
    check_state_names(tel.state_names, y.shape[0])
    blocks = check_blocks(ode_blocks, y.shape[0])
    if blocks and (S is not None or prob.pairs is not None):
        raise InputError("ode_blocks", "cannot be combined with the singular term S or complex values",
                         "None for such problems")
    sh, y, p = _shooting_system(fun, bc, fun_jac, bc_jac, x, y, p, switches, settings, blocks)
    if sh.m > settings.max_nodes:  # scipy: the given nodes are solved on; none may be added (else status 1)
        settings = dataclasses.replace(settings, max_nodes=sh.m)
    sh.start_projection = prob.projection
    sink = as_sink(tel.sinks)
    sink.start(start_info(tel, fun, sh.n, sh.k, sh.geom, sh.geom.n_switch, x,
                          options_info(settings, fun_jac, bc_jac)))
    record = Recorder(sink, settings.verbose, tel.trajectory)
    try:
        out, fallback_info = _solve(sh, sh.pack(y, p), settings, record)
        out = _bc_outcome(out, settings)
        result = _result_of(out, record, sh.model)
        result.fallback = fallback_info
        if prob.pairs is not None:
            result = _complex_result(result, prob)
    except BaseException as exc:  # SIGINT, SIGTERM (logging_tools.Terminated), or a bug
        sink.finish(abort_record(exc, record.niter))
        raise
    if listens(sink):  # a bare NullSink gets no payload (its dense trajectory is not sampled)
        sink.finish(final_record(result))
    if settings.verbose >= 1:
        print(termination_report(result))
    return result


class _Problem:
    """The problem handed to the engine after the transformations of ``_wrappers``.

    ``fun``, ``bc``, ``fun_jac``, ``bc_jac``, ``y``, ``p`` are real (the complex
    problem as real pairs, the singular term folded into ``fun``); ``projection``
    the (real) ``B`` of the singular term or None; ``pairs`` the
    :class:`~shooting.engine._wrappers.RealPairs` of a complex problem or None;
    ``fun_c`` the right-hand side in the user's number type (for the residuals).
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _transformed(fun, bc, fun_jac, bc_jac, x, y, p, S, switches):
    """The singular term and complex values of scipy's interface mapped onto the real engine."""
    projection = None
    k = 0 if p is None else int(np.size(p))
    if S is not None:
        xa = np.asarray(x, dtype=float).ravel()
        n = int(np.shape(y)[0]) if np.ndim(y) >= 1 else 0
        if xa.size < 2:
            raise InputError("x", f"must be a 1-D array of at least 2 nodes, got shape {np.shape(x)}",
                             "m >= 2")
        term = SingularTerm(S, xa[0], n)
        fun, fun_jac = singular_term(fun, fun_jac, term, k)
        projection = term.B
    fun_c, pairs = fun, None
    if is_complex_problem(y, p) or (projection is not None and np.iscomplexobj(projection)):
        if switches is not None:
            raise InputError("y", "complex values are not supported with switches", "real numbers")
        n = int(np.shape(y)[0])
        pairs = RealPairs(fun, bc, fun_jac, bc_jac, n, k)
        fun, bc, fun_jac, bc_jac = pairs.fun, pairs.bc, pairs.fun_jac, pairs.bc_jac
        y, p = pairs.pack(y, p)
        if projection is not None:
            projection = real_block(projection)
    if projection is not None:
        projection = np.asarray(projection, dtype=float)
    return _Problem(fun=fun, bc=bc, fun_jac=fun_jac, bc_jac=bc_jac, y=y, p=p, projection=projection,
                    pairs=pairs, fun_c=fun_c, k=k)


def _complex_result(res, prob):
    """The result of the real-pair system as the complex problem's (``sol``, ``y``, ``yp``, ``p``)."""
    pairs = prob.pairs
    res.sol = ComplexSolution(res.sol, pairs.n)
    res.y, res.yp = pairs.unpack(res.y), pairs.unpack(res.yp)
    res.p = pairs.unpack_p(res.p)
    args = () if res.p is None else (res.p,)

    def rhs(xq, yq, seg):
        return np.asarray(prob.fun_c(xq, yq, *args))
    try:
        res.rms_residuals = rms_residuals(res.sol, rhs, res.x)
    except Exception:  # noqa: BLE001 - fun failed at the quadrature points
        res.rms_residuals = np.full(res.x.size - 1, np.nan)
    return res


def _shooting_system(fun, bc, fun_jac, bc_jac, x, y, p, switches, settings, blocks=None):
    """The :class:`Shooting` system of the problem on the given nodes (switching points made nodes).

    Returns ``(sh, y, p)`` with ``y`` (n, m') the guess on its nodes, ``p`` (k,).
    """
    n, k = y.shape[0], p.size
    sw = None if switches is None else check_switches(switches, x, p)
    geom, y, p_free, ns = initial_geometry(x, y, p, sw)
    umodel = UserModel(fun, fun_jac, n, k, multiarc=switches is not None, p_free=p_free)
    bcs = BoundaryConditions(bc, bc_jac, n, k, n_switch=ns if switches is not None else None)
    check_first_calls(umodel, bcs, geom, y, p, n, k, ns)
    if blocks:
        check_block_structure(umodel, geom, y, p, blocks)
        umodel.blocks = blocks
    sh = Shooting(umodel, bcs, geom, n, k, settings.rtol, settings.atol, max_steps=settings.max_steps,
                  integrator=settings.integrator)
    sh.blocks = blocks
    sh.pin_boundary = settings.rms_tol is not None
    if settings.integrator == "auto" and fun_jac is None:  # docs/engine.md, "Where the time goes"
        sh.flow_differences = True
        sh.speculative = speculation_pays(n, len(umodel.p_free))
    return sh, y, p


def _newton_options(s):
    """The :class:`~shooting.engine._newton.NewtonOptions` of the settings."""
    return _newton.NewtonOptions(tol=s.tol, bc_tol=s.bc_tol, max_iter=s.max_iter, max_nodes=s.max_nodes,
                                 max_growth=s.max_growth, refine=s.refine,
                                 steps_per_segment=s.steps_per_segment,
                                 theta_reuse=0.1 if s.reuse_jacobian else 0.0,
                                 xtol=min(1e-12, 1e-2 * s.tol), early_stop=s.early_stop,
                                 polish=s.rms_tol is not None, corrector=s.corrector)


def _solve(sh, z0, settings, record):
    """The solve, then scipy's accuracy requirement ``rms_residuals <= tol``: ``(Outcome, fallback info)``.

    While some interval has ``rms_residuals > tol``: with derived integrator
    tolerances, ``rtol`` (and ``atol``, and a derived Newton tolerance) is
    tightened by the observed excess and the solve restarts from the converged
    iterate on the same nodes (the defect of a shooting solution is the
    integrator's, not the mesh's); with ``rtol`` given, or once ``rtol`` is at
    its floor, nodes are inserted in the offending intervals.
    """
    out, info = _solve_once(sh, z0, settings, record)
    for _ in range(MAX_RMS_ROUNDS):
        if out.status != Status.CONVERGED or settings.rms_tol is None:
            break
        rms = _rms_of_outcome(out)
        if rms is None:
            break
        bad = np.flatnonzero(~(rms <= settings.rms_tol))
        if not bad.size:
            break
        worst = float(np.nanmax(rms)) if np.any(np.isfinite(rms)) else np.inf
        tighter = _tightened(settings, worst) if settings.derived_rtol else None
        if tighter is not None:
            record.log("info", f"rms residual {worst:.2e} above tol {settings.rms_tol:g}: rtol "
                       f"{settings.rtol:.1e} -> {tighter.rtol:.1e}")
            settings = tighter
            sh2, z2 = out.sh.loosened(settings.rtol, settings.atol), out.z
        elif not settings.refine:
            break
        elif out.sh.m + bad.size > settings.max_nodes:
            out = Outcome(Status.MAX_NODES, f"{out.sh.m} + {bad.size} nodes for rms_residuals <= "
                          f"{settings.rms_tol:g}, max_nodes {settings.max_nodes}", out.z, out.ev, out.sh,
                          out.niter)
            break
        else:
            record.log("info", f"rms residual above tol in {bad.size} intervals: {out.sh.m} -> "
                       f"{out.sh.m + bad.size} nodes")
            sh2, z2 = out.sh.split(out.z, bad)
        niter = out.niter
        out, info2 = _solve_once(sh2, z2, settings, record)
        out.niter += niter
        info = info2 or info
    return out, info


#: rounds of tightening or node insertion for ``rms_residuals <= tol``
MAX_RMS_ROUNDS = 10


def _tightened(settings, worst):
    """Settings with ``rtol`` (``atol``, a derived Newton tolerance) reduced by the excess
    ``worst / rms_tol`` of the rms residual (by 2 to 100), or None at the floor ``RTOL_MIN``."""
    from dataclasses import replace

    from ._validation import RTOL_MIN
    if settings.rtol <= RTOL_MIN:
        return None
    factor = float(np.clip(0.3 * settings.rms_tol / worst, 1e-2, 0.5)) if np.isfinite(worst) else 1e-2
    rtol = max(RTOL_MIN, settings.rtol * factor)
    scale = rtol / settings.rtol
    kw = dict(rtol=rtol, atol=settings.atol * scale)
    if settings.derived_newton_tol:
        kw.update(tol=settings.tol * scale, bc_tol=settings.bc_tol * scale if settings.derived_bc_tol
                  else settings.bc_tol)
    return replace(settings, **kw)


def _rms_of_outcome(out):
    """``rms_residuals`` of the dense output of a converged ``out`` (m - 1,), or None."""
    sh, ev = out.sh, out.ev
    Y, p = sh.unpack(out.z)
    x = sh.geom.x(p)
    sol = _dense_output(sh, ev, x, None)
    if sol is None:
        return None
    return _rms_of(sol, sh.model, x, p, sh.geom.seg_arc, ev)


def _solve_once(sh, z0, settings, record):
    """Newton (then the fallback when it failed) or a scipy root method: ``(Outcome, fallback info)``."""
    opts = _newton_options(settings)
    # a fallback will run: damping that fails at the guess itself hands over at once
    opts.handover = bool(settings.fallback) and settings.refine and fallback_applies(sh, opts)
    limiter = switch_limiter if sh.geom.n_switch else None
    if settings.method != "newton":
        return root_solve(sh, z0, settings.method, opts, record, settings.root_options), None
    out = _newton.newton(sh, z0, opts, record, limiter=limiter, log=record.log)
    if not should_fall_back(out, settings.fallback, settings.refine):
        return out, None
    return fallback_solve(sh, z0, out, settings.fallback, opts, record, limiter, settings.root_options)


def _bc_outcome(out, settings):
    """scipy's status 3: the iteration budget ran out with the differential equation satisfied
    (every scaled defect within ``tol``) but not the boundary conditions (``bc_tol``)."""
    if out.status != Status.MAX_ITER or out.ev is None or not out.ev.ok:
        return out
    cont, bcmax = max_residuals(out.sh, out.ev)
    if cont <= settings.tol and bcmax > settings.bc_tol:
        out.status = Status.BC_NOT_SATISFIED
    return out


def _dense_output(sh, ev, x, end):
    """DOP853 dense output of the final evaluation, or None (failed, or ``fun`` raised).

    ``end``: the state and slope at the last node, (n,) each.
    """
    if not (ev.ok and ev.kept):
        return None
    try:
        return DenseSolution(x, sh.dense_output(ev), end=end)
    except UserFunctionError:  # fall back to the node interpolant
        return None


def _interval_rhs(model, p, seg_arc):
    """``rhs(xq, yq, seg)`` of :func:`~shooting.engine._residuals.rms_residuals` for the user's model."""
    def rhs(xq, yq, seg):
        return model.f(xq, yq, p, seg_arc[seg])
    return rhs


def _rms_of(sol, model, x, p, seg_arc, ev=None):
    """scipy's ``rms_residuals`` of the dense output (m - 1,); NaN where ``fun`` fails there.

    ``ev``: the evaluation whose dense output ``sol`` is; the result is kept in ``ev.rms``
    and reused for the same nodes and parameters (the accuracy check of :func:`_solve`
    and the result ask for the same numbers).
    """
    if ev is not None and ev.rms is not None and np.array_equal(ev.rms[0], x) and \
            np.array_equal(ev.rms[1], p):
        return ev.rms[2].copy()
    try:
        rms = rms_residuals(sol, _interval_rhs(model, p, seg_arc), x)
    except UserFunctionError:
        rms = np.full(x.size - 1, np.nan)
    if ev is not None:
        ev.rms = (np.array(x, copy=True), np.array(p, copy=True), rms.copy())
    return rms


def _node_interpolant(x, Y, yp):
    """Cubic Hermite interpolant of the nodes (slopes ``yp``, or finite differences if not finite)."""
    if np.all(np.isfinite(yp)):
        return NodeInterpolant(x, Y, yp)
    return NodeInterpolant(x, Y, np.gradient(Y, x, axis=1))


def _implicit_segments(ev, n_segments):
    """Segments of the final evaluation integrated by Radau IIA (0 for DOP853 or no evaluation)."""
    if ev is None or not ev.kept or ev.integrator == "dop853":
        return 0
    if ev.integrator == "radau":
        return n_segments
    return int(np.unique(np.concatenate([k[0] for k in ev.kept[ev.n_explicit_kept or 0:]])).size)


def _result_of(out, record, model):
    """The :class:`BVPResult` of an Outcome: dense output, ``fun`` at the nodes, final norms."""
    sh, z, ev = out.sh, out.z, out.ev
    if ev is not None and ev.z is not None and ev.z.shape == z.shape and \
            np.all(np.abs(ev.z - z) <= 1e-12 * (1.0 + np.abs(z))):
        z = ev.z  # the evaluated iterate (boundary values pinned, see Shooting.pinned)
    Y, p = sh.unpack(z)
    x = sh.geom.x(p)
    if sh.start_projection is not None:  # the trajectory starts from B y_0 (S y(a) = 0), as sol(a) does
        Y = Y.copy()
        Y[:, 0] = sh.start_projection @ Y[:, 0]
    try:
        with np.errstate(all="ignore"):
            yp = model.f(x, Y, p, sh.geom.node_arc)
    except UserFunctionError:
        yp = np.full_like(Y, np.nan)
    sol = _dense_output(sh, ev, x, (Y[:, -1].copy(), yp[:, -1].copy()))
    if sol is None:
        sol = _node_interpolant(x, Y, yp)
    nc, nb, nr = residual_norms(ev)
    status = Status(out.status)
    res = BVPResult(
        sol=sol, x=x, y=Y, yp=yp, p=p.copy() if sh.k else None, status=int(status),
        message=message_for(status, out.detail), success=status == Status.CONVERGED, niter=out.niter,
        nfev=record.count, njev=sum(h["jacobian"] for h in record.history), nfun=model.ncalls,
        residual_norm=nr, continuity_norm=nc, boundary_norm=nb, history=record.history,
        status_name=STATUS_NAMES[status], rms_residuals=_rms_of(sol, model, x, p, sh.geom.seg_arc,
                                                                ev if isinstance(sol, DenseSolution) else None),
        max_bc_residual=float(np.abs(ev.bcres).max()) if ev.bcres is not None and ev.bcres.size else
        (0.0 if ev.bcres is not None else float("nan")),
    )
    res.integrator = sh.integrator
    res.implicit_segments = _implicit_segments(ev, sh.m - 1)
    if sh.geom.n_switch:
        res.switch_points = p[sh.geom.switches].copy()
        res.ys = Y[:, sh.geom.switch_nodes].copy()
    return res
