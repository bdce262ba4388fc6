"""Result object, dense output and the table of termination messages."""
from __future__ import annotations

import numpy as np
from scipy.optimize import OptimizeResult

__all__ = ["BVPResult", "DenseSolution", "MESSAGES", "STATUS_NAMES", "message_for"]

#: status -> (name, message template).  Templates may use {detail}.
MESSAGES = {
    0: ("converged", "The shooting residual converged to the requested tolerance."),
    1: ("max_iter", "The maximum number of Newton iterations was reached ({detail}). Try: a larger "
        "max_iter, a better initial guess, more nodes, or continuation in a problem parameter "
        "(shooting.engine.continuation)."),
    2: ("singular", "The Jacobian of the shooting system is singular ({detail}). Try: check that bc "
        "gives n + k independent conditions; an autonomous periodic problem needs the period as a "
        "parameter and a phase condition transversal to the flow (see shooting.engine.solve_periodic); "
        "perturb the initial guess away from an equilibrium."),
    3: ("no_progress", "No progress: damped Newton steps, least-squares steps and node insertion did "
        "not reduce the residual ({detail}). Try: a better initial guess, more nodes, or continuation "
        "from an easier problem (shooting.engine.continuation)."),
    4: ("integration_failed", "The integration of a segment failed ({detail}). Try: more nodes (shorter "
        "segments), a looser rtol/atol, a larger max_steps, or check the right-hand side for "
        "singularities and stiffness near that interval."),
    5: ("nonfinite", "fun or bc returned non-finite values (NaN or inf) ({detail}). Try: a better "
        "initial guess, more nodes, or guard the right-hand side against leaving its domain."),
    6: ("exception", "fun or bc raised an exception ({detail}). Try: fix the function, or keep the "
        "iterates in its domain with a better guess or more nodes."),
    7: ("max_nodes", "Node insertion would exceed max_nodes ({detail}). Try: a larger max_nodes or a "
        "better initial guess."),
}
STATUS_NAMES = {k: v[0] for k, v in MESSAGES.items()}


def message_for(status, detail=""):
    """The message of ``status`` with its detail filled in."""
    text = MESSAGES[status][1]
    if not detail:
        return text.replace(" ({detail})", "")
    return text.format(detail=detail)


class BVPResult(OptimizeResult):
    """Result of :func:`shooting.engine.solve_bvp`.

    Attributes
    ----------
    sol : callable
        Dense output ``sol(x) -> (n,)`` for a scalar, ``(n, len(x))`` for an array,
        accurate to the integrator tolerance on the whole interval.
    x : (m,) ndarray
        Final shooting nodes (refined nodes included; moved switching nodes).
    y : (n, m) ndarray
        States at the nodes.
    yp : (n, m) ndarray
        ``fun`` at the nodes.
    p : (k,) ndarray or None
        Unknown parameters.
    status : int
        See :data:`MESSAGES`: 0 converged, 1 max_iter, 2 singular Jacobian, 3 no
        progress, 4 integration failed, 5 non-finite values, 6 exception in fun/bc,
        7 max_nodes.
    message : str
        What happened and what to try.
    success : bool
        ``status == 0``.
    niter : int
        Newton iterations.
    nfev, njev : int
        Residual evaluations (integrations of all segments) and, among them,
        those with sensitivities.
    nfun : int
        Calls of the user's ``fun``.
    residual_norm, continuity_norm, boundary_norm : float
        2-norms of the final residual, its continuity part and its boundary part.
    history : list of dict
        One dict per residual evaluation: ``iteration``, ``residual_norm``,
        ``continuity``, ``boundary``, ``step_norm``, ``jacobian``, ``wall_time_s``.
    fallback : dict or None
        What the last-resort fallback of ``method="newton"`` did (None when it did
        not run): ``methods``, ``nodes``, ``refine``, ``rtol``, ``attempts`` (one dict
        per root method: ``method``, ``status``, ``niter``, ``nfev``, ``polish``),
        ``success``.
    switch_points : (n_switch,) ndarray
        Multi-arc problems: the switching points.
    """


class DenseSolution:
    """Piecewise order-7 interpolant over all integrator steps of all segments.

    Parameters
    ----------
    x : (m,) ndarray
        Nodes.
    dense : shooting.engine._rk.DenseSegments
        Per-step interpolants in normalized segment time.
    """

    def __init__(self, x, dense):
        self.x = np.asarray(x, float)
        self.dense = dense
        self.h = np.diff(self.x)
        xl = self.x[dense.seg] + dense.tau0 * self.h[dense.seg]
        order = np.lexsort((dense.tau0, dense.seg))
        self._xl = xl[order]
        self._order = order

    def __call__(self, x):
        xq = np.asarray(x, float)
        scalar = xq.ndim == 0
        xs = np.atleast_1d(xq).ravel()
        pos = np.clip(np.searchsorted(self._xl, xs, side="right") - 1, 0, self._xl.size - 1)
        k = self._order[pos]
        d = self.dense
        seg = d.seg[k]
        h = self.h[seg]
        tau = np.where(h != 0, (xs - self.x[seg]) / np.where(h != 0, h, 1.0), 0.0)
        s = (tau - d.tau0[k]) / d.dtau[k]
        y = d.evaluate(k, s).T
        return y[:, 0] if scalar else y


class NodeInterpolant:
    """Fallback dense output when the final integration failed: cubic Hermite at the nodes."""

    def __init__(self, x, y, yp):
        from scipy.interpolate import CubicHermiteSpline

        self._s = CubicHermiteSpline(x, y, yp, axis=1)

    def __call__(self, x):
        return self._s(x)
