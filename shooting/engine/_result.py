"""Result object, dense output and the status vocabulary of the engine."""
from __future__ import annotations

from enum import IntEnum

import numpy as np
from scipy.optimize import OptimizeResult

__all__ = ["Status", "BVPResult", "DenseSolution", "NodeInterpolant", "PPolyInterface", "values_ppoly",
           "MESSAGES", "STATUS_NAMES",
           "message_for"]


class Status(IntEnum):
    """What a solve of :func:`shooting.engine.solve_bvp` ended with (``BVPResult.status``).

    0-3 have the numbers and meanings of :func:`scipy.integrate.solve_bvp`
    (converged, maximum number of nodes exceeded, singular Jacobian, boundary
    conditions not satisfied); the engine's other outcomes follow from 4 on.
    The values are those of ``result.status`` and of the ``status`` of the sinks'
    ``finish`` event; :data:`MESSAGES` holds the name and the message of each.
    ``INTERRUPTED`` and ``INTERNAL_ERROR`` never reach a result: they are only the
    ``finish`` event of a solve whose exception propagates to the caller.
    Compare with the names (``res.status == Status.MAX_ITER``), not the numbers.
    """

    INTERNAL_ERROR = -2
    INTERRUPTED = -1
    CONVERGED = 0
    MAX_NODES = 1
    SINGULAR = 2
    BC_NOT_SATISFIED = 3
    MAX_ITER = 4
    NO_PROGRESS = 5
    INTEGRATION_FAILED = 6
    NONFINITE = 7
    EXCEPTION = 8
    CORRECTOR_STOPPED = 9


#: status -> (name, message template).  Templates may use {detail}.  The messages of 0-3
#: begin with scipy's ``TERMINATION_MESSAGES``.
MESSAGES = {
    Status.INTERNAL_ERROR: ("internal_error", "The solver itself raised an exception ({detail}); it "
                            "propagates to the caller and the sinks get a finish event with this status. "
                            "Try: rerun with verbose=2 and report the problem with the exception."),
    Status.INTERRUPTED: ("interrupted", "The solve was interrupted ({detail}: SIGINT or SIGTERM); the "
                         "exception propagates and the sinks get a finish event with this status. Try: "
                         "a smaller max_iter or a looser tol for a shorter run."),
    Status.CONVERGED: ("converged", "The algorithm converged to the desired accuracy."),
    Status.MAX_NODES: ("max_nodes", "The maximum number of mesh nodes is exceeded ({detail}). Try: a larger "
                       "max_nodes, a looser tol, or a better initial guess."),
    Status.SINGULAR: ("singular", "A singular Jacobian encountered when solving the shooting system "
                      "({detail}). Try: check that bc gives n + k independent conditions; an autonomous "
                      "periodic problem needs the period as a parameter and a phase condition transversal "
                      "to the flow (see shooting.engine.solve_periodic); perturb the initial guess away "
                      "from an equilibrium."),
    Status.BC_NOT_SATISFIED: ("bc_not_satisfied", "The solver was unable to satisfy boundary conditions "
                              "tolerance ({detail}): the differential equation holds to tol, the boundary "
                              "residual does not reach bc_tol. Try: a larger max_iter, a looser bc_tol, or "
                              "check bc for inconsistent or badly scaled conditions."),
    Status.MAX_ITER: ("max_iter", "The maximum number of Newton iterations was reached ({detail}). Try: a "
                      "larger max_iter, a better initial guess, more nodes, or continuation in a problem "
                      "parameter (shooting.engine.continuation)."),
    Status.NO_PROGRESS: ("no_progress", "No progress: damped Newton steps, least-squares steps and node "
                         "insertion did not reduce the residual ({detail}). Try: a better initial guess, "
                         "more nodes, or continuation from an easier problem "
                         "(shooting.engine.continuation)."),
    Status.INTEGRATION_FAILED: ("integration_failed", "The integration of a segment failed ({detail}). "
                                "Try: more nodes (shorter segments), a looser rtol/atol, a larger "
                                "max_steps, or check the right-hand side for singularities and stiffness "
                                "near that interval."),
    Status.NONFINITE: ("nonfinite", "fun or bc returned non-finite values (NaN or inf) ({detail}). Try: a "
                       "better initial guess, more nodes, or guard the right-hand side against leaving "
                       "its domain."),
    Status.CORRECTOR_STOPPED: ("corrector_stopped", "The continuation corrector stopped: Newton will not "
                               "converge from this guess ({detail}). Try: a shorter continuation step (a guess "
                               "nearer the solution), or corrector=False for the engine's restart on the given "
                               "nodes, trust-region steps and fallback."),
    Status.EXCEPTION: ("exception", "fun or bc raised an exception ({detail}). Try: fix the function, or "
                       "keep the iterates in its domain with a better guess or more nodes."),
}
#: status -> name (``"converged"``, ``"max_iter"``, ...), the ``status_name`` of a result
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
        A :class:`Status` value (see :data:`MESSAGES`), scipy's 0-3: 0 converged,
        1 maximum number of nodes exceeded, 2 singular Jacobian, 3 boundary
        conditions not satisfied; then 4 max_iter, 5 no progress, 6 integration
        failed, 7 non-finite values, 8 exception in fun/bc.
    status_name : str
        Its name, ``STATUS_NAMES[status]``.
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
    rms_residuals : (m - 1,) ndarray
        scipy's measure of accuracy: on each interval of ``x`` the RMS of the
        relative residual ``(sol(x, 1) - f) / (1 + |f|)`` of the dense output
        (5-point Lobatto quadrature, normalized by the interval length).
    switch_points : (n_switch,) ndarray
        Multi-arc problems: the switching points.
    integrator : str
        The ``integrator`` asked for (``"auto"``, ``"dop853"`` or ``"radau"``).
    implicit_segments : int
        How many segments of the last residual evaluation Radau IIA integrated (all
        of them for ``"radau"``, 0 for ``"dop853"``; for ``"auto"`` those switched
        after their stiff steps).
    """


def values_ppoly(c, breakpoints):
    """A :class:`scipy.interpolate.PPoly` of vector values, evaluated as scipy's ``sol`` is:
    ``c`` (degree + 1, pieces, n), highest power first, ``breakpoints`` (pieces + 1,); the values
    come out (n, q) (``axis=1``), and it extrapolates."""
    from scipy.interpolate import PPoly

    return PPoly(np.moveaxis(c, 2, 0), breakpoints, extrapolate=True, axis=1)


class PPolyInterface:
    """scipy's ``PPoly`` methods for a dense output with a ``to_ppoly()`` (scipy's ``sol`` is a PPoly)."""

    def derivative(self, nu=1):
        """The ``nu``-th derivative as a PPoly (``to_ppoly()``), as scipy's ``sol.derivative``."""
        return self.to_ppoly().derivative(nu)

    def antiderivative(self, nu=1):
        """The ``nu``-th antiderivative as a PPoly (``to_ppoly()``), as scipy's ``sol.antiderivative``."""
        return self.to_ppoly().antiderivative(nu)

    def integrate(self, a, b, extrapolate=None):
        """The integral of the solution over ``[a, b]``: (n,) (``to_ppoly()``)."""
        return self.to_ppoly().integrate(a, b, extrapolate)

    def roots(self, discontinuity=True, extrapolate=None):
        """PPoly's ``roots`` (a scalar problem, n = 1, as for scipy's ``sol``)."""
        return self.to_ppoly().roots(discontinuity, extrapolate)

    def solve(self, y=0.0, discontinuity=True, extrapolate=None):
        """PPoly's ``solve`` (a scalar problem, n = 1, as for scipy's ``sol``)."""
        return self.to_ppoly().solve(y, discontinuity, extrapolate)

    @property
    def c(self):
        """The PPoly's coefficients (degree + 1, pieces, n) (``to_ppoly()``)."""
        return self.to_ppoly().c

    axis = 1  #: the interpolation axis of the values, (n, q), as scipy's ``sol``
    extrapolate = True


class DenseSolution(PPolyInterface):
    """Piecewise order-7 interpolant over all integrator steps of all segments.

    ``sol(x)`` is the state, ``sol(x, 1)`` its derivative in x (scipy's ``nu``; higher
    ``nu`` from :meth:`to_ppoly`).  scipy's ``sol`` is a ``PPoly``: its methods
    (``derivative``, ``antiderivative``, ``integrate``, ``roots``, ``solve``, ``c``) are
    those of :meth:`to_ppoly`.
    Inside the interval the step starting at or before ``x`` is used, so
    ``sol(x_i) = y_i`` at every node; at the last node the node state itself
    (``end``), which differs from the flow of the last segment by its defect.

    Parameters
    ----------
    x : (m,) ndarray
        Nodes.
    dense : shooting.engine._rk.DenseSegments
        Per-step interpolants in normalized segment time.
    end : tuple of two (n,) ndarrays, optional
        State and slope at ``x[-1]`` (the last node and ``fun`` there).
    """

    def __init__(self, x, dense, end=None):
        self.x = np.asarray(x, float)
        self.dense = dense
        self.h = np.diff(self.x)
        xl = self.x[dense.seg] + dense.tau0 * self.h[dense.seg]
        order = np.lexsort((dense.tau0, dense.seg))
        self._xl = xl[order]
        self._order = order
        self.end = end

    def __call__(self, x, nu=0):
        if nu not in (0, 1):
            if isinstance(nu, (int, np.integer)) and nu >= 0:
                return self.to_ppoly()(x, nu)
            raise ValueError(f"nu must be a non-negative integer, got {nu!r}")
        return self._at(x, nu)

    # -- scipy's PPoly interface (scipy.integrate.solve_bvp's ``sol`` is a PPoly) ------------
    def to_ppoly(self):
        """The same interpolant as a :class:`scipy.interpolate.PPoly` (``axis=1``: values (n, q)).

        Its breakpoints are the starts of all integrator steps and ``x[-1]`` (not the nodes:
        ``sol.x`` stays the nodes), its pieces the steps' interpolants expanded exactly in
        the power basis (degree 7 for DOP853 steps, 4 for Radau IIA).  It differs from
        ``sol`` only at ``x[-1]``, where ``sol`` gives the node state and the PPoly the end
        of the last segment's flow (they differ by that segment's continuity defect).
        Built on first use and kept; :meth:`derivative`, :meth:`antiderivative`,
        :meth:`integrate`, :meth:`roots`, :meth:`solve`, ``c``, ``axis`` and ``extrapolate``
        are those of this PPoly.
        """
        if getattr(self, "_ppoly", None) is None:
            d = self.dense
            k = self._order
            length = d.dtau[k] * self.h[d.seg[k]]
            keep = length > 0
            k, length = k[keep], length[keep]
            cs = d.power_coefficients()[:, k]  # (deg + 1, K, n), in the step's local s
            deg = cs.shape[0] - 1
            cs = cs / length[None, :, None] ** np.arange(deg, -1, -1)[:, None, None]
            bp = np.append(self._xl[keep], self.x[-1])
            self._ppoly = values_ppoly(cs, bp)
        return self._ppoly


    def value_and_derivative(self, x):
        """``(sol(x), sol(x, 1))`` for ``x`` (q,) from one search of the steps, (n, q) each."""
        return self._at(x, 2)

    def _at(self, x, nu):
        """``nu`` = 0 the state, 1 its derivative, 2 both (a tuple)."""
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
        if nu == 2:
            both = getattr(d, "value_and_derivative", None)  # DOP853's; Radau's: two passes
            y, dy = both(k, s) if both is not None else (d.evaluate(k, s), d.derivative(k, s))
            out = [y.T, (dy / (d.dtau[k] * h)[:, None]).T]
        elif nu == 0:
            out = [d.evaluate(k, s).T]
        else:
            out = [(d.derivative(k, s) / (d.dtau[k] * h)[:, None]).T]
        if self.end is not None:
            at_end = xs == self.x[-1]
            if np.any(at_end):
                for i, v in enumerate(out):
                    v[:, at_end] = self.end[i if nu == 2 else nu][:, None]
        out = [v[:, 0] if scalar else v for v in out]
        return tuple(out) if nu == 2 else out[0]


class NodeInterpolant(PPolyInterface):
    """Fallback dense output when the final integration failed: cubic Hermite at the nodes."""

    def __init__(self, x, y, yp):
        from scipy.interpolate import CubicHermiteSpline

        self.x = np.asarray(x, float)
        self._s = CubicHermiteSpline(x, y, yp, axis=1)

    def __call__(self, x, nu=0):
        return self._s(x, nu)

    def to_ppoly(self):
        """The cubic Hermite spline itself (a PPoly)."""
        return self._s
