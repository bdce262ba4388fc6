"""The multiple-shooting system: unknowns, residual, Jacobian, node refinement.

Unknowns ``z = [y_0, ..., y_{m-1}, p]`` (node states, node-major, then the k
parameters), length ``N = n m + k``.  Residual ``F(z) = [c_0, ..., c_{m-2}, g]``
with the continuity defects ``c_i = phi_i(y_i, p) - y_{i+1}`` and the ``n + k``
boundary residuals ``g = bc(y_0, y_{m-1}, p[, ys])``.

Jacobian (block bidiagonal plus the boundary rows)::

    [ Phi_0  -I                 ... G_0 ]
    [        Phi_1  -I          ... G_1 ]
    [                 ...           ... ]
    [ B_a    (B_s)     ...  B_b     B_p ]

``Phi_i`` is the state-transition matrix of segment i and ``G_i`` its parameter
sensitivity, both from the variational equations
``dPhi/dx = f_y Phi``, ``dG/dx = f_y G + f_p`` integrated with the state.

Multi-arc geometry: the interval ``[a, b]`` is split at switching points
``a = s_0 < s_1 < ... < s_r = b`` (``s_1..s_{r-1}`` are entries of p); every node
sits at a fixed fraction of its arc, ``x_j = s_q + theta_j (s_{q+1} - s_q)``,
so moving a switching point moves the nodes of both adjacent arcs.  Then
``d phi_i / d s = f(x_{i+1}^-) dx_{i+1}/ds - Phi_i f(x_i^+) dx_i/ds``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import _assembly, _blocks, _implicit, _linear, _pins, _rk
from ._integrators import INTEGRATORS, IntegratorChoice, auto_flow
from ._growth import (GROWTH_SAMPLES, equal_growth, fit_pieces, fitted_blend, growth_nodes_detail, growth_ratio,
                      predicted_growth)
from ._model import FlowDifferences, UserFunctionError

__all__ = ["Geometry", "Shooting", "Evaluation"]

class Geometry:
    """Node positions as functions of the switching parameters.

    Parameters
    ----------
    a, b : float
        Interval ends (fixed).
    switches : sequence of int
        Indices into p of the interior switching points (empty: single arc).
    node_arc : (m,) int ndarray
        Arc of each node; a switching node belongs to the later arc.
    node_frac : (m,) ndarray
        Fraction ``theta`` of each node in its arc (1 only for the last node).
    x_fixed : (m,) ndarray, optional
        Exact node positions for single-arc problems.
    """

    def __init__(self, a, b, switches, node_arc, node_frac, x_fixed=None):
        self.a, self.b = float(a), float(b)
        self.switches = list(switches)
        self.node_arc = np.asarray(node_arc, int)
        self.node_frac = np.asarray(node_frac, float)
        self.x_fixed = None if x_fixed is None else np.asarray(x_fixed, float)

    @classmethod
    def single(cls, x):
        x = np.asarray(x, float)
        frac = (x - x[0]) / (x[-1] - x[0])
        return cls(x[0], x[-1], [], np.zeros(x.size, int), frac, x_fixed=x)

    @classmethod
    def multiarc(cls, x, s_interior, switches):
        """Geometry from nodes ``x`` that already contain the switching points."""
        x = np.asarray(x, float)
        s = np.concatenate([[x[0]], s_interior, [x[-1]]])
        arc = np.clip(np.searchsorted(s, x, side="right") - 1, 0, len(s) - 2)
        frac = (x - s[arc]) / (s[arc + 1] - s[arc])
        frac[-1] = 1.0
        return cls(x[0], x[-1], switches, arc, frac)

    @property
    def m(self):
        return self.node_arc.size

    @property
    def n_switch(self):
        return len(self.switches)

    def s(self, p):
        return np.concatenate([[self.a], np.asarray(p, float)[self.switches], [self.b]])

    def x(self, p):
        if self.x_fixed is not None:
            return self.x_fixed
        s = self.s(p)
        q = self.node_arc
        x = s[q] + self.node_frac * (s[np.minimum(q + 1, len(s) - 1)] - s[q])
        x[-1] = self.b
        return x

    def dx_dp(self, k):
        """(m, k) derivative of the node positions with respect to p."""
        D = np.zeros((self.m, k))
        q, th = self.node_arc, self.node_frac
        for j, idx in enumerate(self.switches):
            sj = j + 1  # index of this switching point in s
            D[:, idx] = np.where(q == sj, 1.0 - th, 0.0) + np.where(q + 1 == sj, th, 0.0)
        return D

    @property
    def seg_arc(self):
        return self.node_arc[:-1]

    @property
    def switch_nodes(self):
        """Node index of each switching point, (n_switch,)."""
        return np.array([int(np.flatnonzero((self.node_arc == j + 1) & (self.node_frac == 0.0))[0])
                         for j in range(self.n_switch)], int)

    def insert(self, segs, taus):
        """Geometry with new nodes at normalized positions ``taus`` in segments ``segs``.

        ``segs`` (K,) must be sorted, ``taus`` (K,) in (0, 1), increasing within a segment.
        """
        segs = np.asarray(segs, int)
        taus = np.asarray(taus, float)
        q = self.node_arc[segs]
        f0 = self.node_frac[segs]
        f1 = np.where(self.node_arc[segs + 1] == q, self.node_frac[segs + 1], 1.0)
        arc = np.insert(self.node_arc, segs + 1, q)
        frac = np.insert(self.node_frac, segs + 1, f0 + taus * (f1 - f0))
        xf = None
        if self.x_fixed is not None:
            x0, x1 = self.x_fixed[segs], self.x_fixed[segs + 1]
            xf = np.insert(self.x_fixed, segs + 1, x0 + taus * (x1 - x0))
        return Geometry(self.a, self.b, self.switches, arc, frac, x_fixed=xf)


@dataclass
class Evaluation:
    """One residual evaluation of the shooting system."""

    z: np.ndarray
    F: np.ndarray | None = None
    J: np.ndarray | None = None
    cont: np.ndarray | None = None  # (m-1, n) continuity defects
    bcres: np.ndarray | None = None
    failure: str | None = None  # None, "nonfinite", "underflow", "max_steps", "exception", "growth"
    failed_segment: int | None = None
    exception: BaseException | None = None
    phi: np.ndarray | None = None  # (m-1, n) segment end states
    growth: np.ndarray | None = None  # (m-1,) ||Phi_i||_inf (failure "growth": predicted, see grown)
    growth_profile: dict | None = None  # failure "growth": {segment: (tau (Q+1,), log growth (Q+1,))}
    grown: tuple | None = None  # failure "growth": (segments (K,), x where stopped (K,), ||Phi||_inf there (K,))
    n_steps: np.ndarray | None = None
    kept: list | None = None  # the integrator's accepted steps (state stages)
    x: np.ndarray | None = None  # node positions
    integrator: str = "dop853"  # the method of ``kept``: "dop853", "radau" or "mixed"
    n_explicit_kept: int | None = None  # "mixed": kept[:n_explicit_kept] are DOP853 steps
    dense: object = None  # Shooting.dense_output of this evaluation, once built
    rms: tuple | None = None  # (x, p, rms_residuals) once computed (solver._rms_of)
    pending: tuple | None = None  # sensitivities integrated without a Jacobian asked for (speculative)

    @property
    def ok(self):
        return self.failure is None


_FAILURE_NAMES = {_rk.NONFINITE: "nonfinite", _rk.UNDERFLOW: "underflow", _rk.MAX_STEPS: "max_steps",
                  _rk.GROWN: "growth"}

class Shooting:
    """The shooting system of one problem on one node geometry.

    Parameters
    ----------
    model : UserModel
    bc : BoundaryConditions
    geom : Geometry
    n, k : int
    rtol, atol : float
        Integrator tolerances.
    max_steps : int
        Lockstep step limit per integration.
    integrator : str or IntegratorChoice
        ``"dop853"`` (default), ``"radau"`` or ``"auto"`` (:class:`IntegratorChoice`);
        a choice object is shared, not copied.
    """

    def __init__(self, model, bc, geom, n, k, rtol, atol, max_steps=10000, integrator="dop853"):
        self.choice = integrator if isinstance(integrator, IntegratorChoice) else IntegratorChoice(integrator)
        self.model, self.bc, self.geom = model, bc, geom
        self.n, self.k = n, k
        self.rtol, self.atol, self.max_steps = rtol, atol, max_steps
        self.warm = None  # per-segment warm-start steps
        self.step_cap = None  # a lower step limit for trial evaluations
        # growth limit of a first pass: a segment whose ||Phi||_inf exceeds it stops there (the
        # evaluation fails with "growth" and predicts where to cut, see predicted_growth)
        self.growth_limit = None
        self.start_projection = None  # (n, n): a segment starting at x = a starts from B y (singular term)
        self.pin_boundary = False  # satisfy one-variable boundary conditions exactly (see pinned)
        self.pins = None  # (rows, columns, coefficients) of those conditions, from the last Jacobian
        # integrator="auto" without fun_jac: the explicit sensitivities by differences of the flow
        # (FlowDifferences) instead of the variational equations
        self.flow_differences = False
        self.speculative = False  # state-only evaluations integrate the sensitivities too (see evaluate)
        # ode_blocks: the ODE is n // blocks independent subsystems of `blocks` states (:mod:`._blocks`):
        # block-diagonal variational equations, grouped differences, a block-sparse Jacobian
        self.blocks = None
        self._spec = None  # (z, Evaluation) of the last such evaluation

    # -- layout -------------------------------------------------------------
    @property
    def m(self):
        return self.geom.m

    def pack(self, y, p):
        return np.concatenate([np.asarray(y, float).T.reshape(-1), np.asarray(p, float).reshape(-1)])

    def unpack(self, z):
        n, m = self.n, self.m
        return z[: n * m].reshape(m, n).T, z[n * m:]

    def with_geometry(self, geom):
        new = Shooting(self.model, self.bc, geom, self.n, self.k, self.rtol, self.atol, self.max_steps,
                       integrator=self.choice)
        new.start_projection = self.start_projection
        new.pin_boundary = self.pin_boundary
        new.flow_differences = self.flow_differences
        new.speculative = self.speculative
        new.blocks = self.blocks
        if self.pins is not None and geom.m == self.m:
            new.pins = self.pins
        elif self.pins is not None:  # the columns of y(b) move with the number of nodes
            rows, cols, coef = self.pins
            n = self.n
            cols = np.where(cols >= n, cols + n * (geom.m - self.m), cols)
            new.pins = (rows, cols, coef)
        return new

    # -- integration --------------------------------------------------------
    def _rhs(self, a, h, p, arc, sens):
        n = self.n
        model = self.model
        hc = h[:, None]
        M = a.size

        def sub(idx):  # the segments being evaluated (all of them: no copies)
            if idx.size == M:
                return a, h, hc, arc
            return a[idx], h[idx], hc[idx], arc[idx]

        if not sens:
            def rhs(tau, Z, idx):
                ai, hi, hci, arci = sub(idx)
                return model.f(ai + tau * hi, Z[:, :n].T, p, arci).T * hci
            return rhs
        if self.blocks:
            return _blocks.variational_rhs(model, sub, p, n, self.k, self.blocks)
        c = n + self.k

        def rhs(tau, Z, idx):
            ai, hi, hci, arci = sub(idx)
            Mi = idx.size
            f, J, Jp = model.f_jac(ai + tau * hi, Z[:, :n].T, p, arci)
            S = Z[:, n:].reshape(Mi, n, c)
            dS = J @ S
            dS[:, :, n:] += Jp
            out = np.empty_like(Z)
            np.multiply(f.T, hci, out=out[:, :n])
            np.multiply(dS.reshape(Mi, n * c), hci, out=out[:, n:])
            return out
        return rhs

    def _implicit_parts(self, a, h, p, arc):
        """``fun(tau, Y, idx)`` and ``fun_jac(tau, Y, idx)`` in normalized time for :mod:`._implicit`."""
        model = self.model

        def fun(tau, Y, idx):
            return model.f(a[idx] + tau * h[idx], Y.T, p, arc[idx]).T * h[idx][:, None]

        def fun_jac(tau, Y, idx):
            hi = h[idx]
            f, J, Jp = model.f_jac(a[idx] + tau * hi, Y.T, p, arc[idx])
            return f.T * hi[:, None], J * hi[:, None, None], Jp * hi[:, None, None]
        return fun, fun_jac

    @property
    def integrator(self):
        """The integrator in use: ``"dop853"``, ``"radau"`` or ``"auto"`` (not switched yet)."""
        return self.choice.name

    def flow(self, y0, x0, x1, p, arc, sens=False, warm=None):
        """Integrate segments from ``x0`` to ``x1`` (arrays (M,)) from states ``y0`` (M, n).

        Returns a :class:`~._rk.LockstepResult` (``method`` says which integrator made it).
        """
        n, k = self.n, self.k
        M = y0.shape[0]
        h = x1 - x0
        B = self.start_projection
        at_a = np.flatnonzero(x0 == self.geom.a) if B is not None else ()
        if len(at_a):  # the regularity condition S y(a) = 0 of a singular term
            y0 = np.array(y0, float)
            y0[at_a] = y0[at_a] @ B.T
        if sens:
            S0 = np.zeros((M, n, n + k))
            S0[:, np.arange(n), np.arange(n)] = 1.0
            if len(at_a):
                S0[at_a, :, :n] = B
            Z0 = np.concatenate([y0, S0.reshape(M, -1)], axis=1)
        else:
            Z0 = np.array(y0, float)
        max_steps = self.max_steps if self.step_cap is None else min(self.max_steps, self.step_cap)
        name = self.choice.name
        if name == "dop853":
            return self._explicit(Z0, x0, h, p, arc, sens, warm, max_steps)
        if name == "radau":
            return self._radau(Z0, x0, h, p, arc, sens, warm, max_steps)
        return auto_flow(self, Z0, x0, x1, h, p, arc, sens, warm, max_steps)

    def _explicit(self, Z0, x0, h, p, arc, sens, warm, max_steps, **options):
        """DOP853 in lockstep from the standard layout ``Z0`` (M, n + n (n + k)) (``options``: of
        :func:`~._rk.integrate_lockstep`); with ``flow_differences`` the sensitivities are those
        of :class:`~._model.FlowDifferences`, returned in the same layout."""
        if self.flow_differences:
            options["lazy_fsal"] = True  # the end stage only when the dense output asks for it
        n, k, c = self.n, self.k, self.n + self.k
        limit = self.growth_limit if sens else None
        b = self.blocks if sens else None
        if not (sens and self.flow_differences):
            if b:
                Z0 = _blocks.from_standard(Z0, n, k, b)
            if limit is not None:
                def measure(Z, idx):  # ||Phi||_inf of the variational columns
                    if b:
                        return _blocks.growth_measure(Z, n, b)
                    return np.abs(Z[:, n:].reshape(idx.size, n, c)[:, :, :n]).sum(axis=2).max(axis=1)
                options["growth"] = (measure, limit)
            res = _rk.integrate_lockstep(self._rhs(x0, h, p, arc, sens), Z0, self.n, rtol=self.rtol,
                                         atol=self.atol, first_step=warm, max_steps=max_steps, **options)
            if b:
                res.z = _blocks.expanded(res.z, n, k, b)
            return res
        fd = FlowDifferences(self.model, p, self.model.p_free, blocks=self.blocks)
        Zfd = fd.start(Z0)
        if limit is not None:
            options["growth"] = (fd.growth, limit)
        res = _rk.integrate_lockstep(fd.rhs(x0, h, arc), Zfd, self.n, rtol=self.rtol, atol=self.atol,
                                     first_step=warm, max_steps=max_steps, **options)
        res.z = fd.sensitivities(res.z)
        return res

    def _radau(self, Z0, x0, h, p, arc, sens, warm, max_steps):
        fun, fun_jac = self._implicit_parts(x0, h, p, arc)
        return _implicit.integrate_radau(fun, fun_jac, Z0, self.n, rtol=self.rtol, atol=self.atol, sens=sens,
                                         first_step=warm, max_steps=max_steps)

    def evaluate(self, z, jac=False):
        """Residual (and Jacobian) at ``z``; never raises for failures of ``fun``/``bc``.

        With ``speculative`` set, a state-only evaluation integrates the sensitivities too
        (cheap with :class:`~._model.FlowDifferences` and few unknowns per segment), and
        the Jacobian asked for next at the same ``z`` (the Newton iteration's refresh after
        an accepted state-only trial) is assembled from them instead of integrating again.
        """
        spec, self._spec = self._spec, None
        if jac and spec is not None and np.array_equal(spec[0], z):
            return self._from_pending(spec[1])
        ev = Evaluation(z=z)
        try:
            self._evaluate(ev, jac)
        except UserFunctionError as exc:  # a failing user function is a solver outcome
            ev.failure, ev.exception = "exception", exc
        if ev.pending is not None and ev.ok:
            self._spec = (np.array(z, copy=True), ev)
        return ev

    def _from_pending(self, spec):
        """The evaluation ``spec`` (state-only, with sensitivities integrated) with its Jacobian."""
        ev = replace(spec, pending=None)
        try:
            self._jacobian(ev, *spec.pending)
        except UserFunctionError as exc:
            ev.failure, ev.exception = "exception", exc
        return ev

    def pinned(self, z):
        """``z`` with its one-variable boundary conditions satisfied exactly (:func:`._pins.pinned`)."""
        return _pins.pinned(self, z)

    def _evaluate(self, ev, jac):
        n, k, m = self.n, self.k, self.m
        ev.z = self.pinned(ev.z)
        Y, p = self.unpack(ev.z)
        x = self.geom.x(p)
        ev.x = x
        arc = self.geom.seg_arc
        spec = self.speculative and not jac and not self.choice.switched  # Radau's are not cheap
        with np.errstate(all="ignore"):
            res = self.flow(Y[:, :-1].T, x[:-1], x[1:], p, arc, sens=jac or spec, warm=self.warm)
        if res.failure == _rk.GROWN:
            ev.failure, ev.failed_segment = "growth", res.failed_segment
            self._grown(ev, res, Y, p, x)
            return
        if res.failure != _rk.OK:
            ev.failure = _FAILURE_NAMES[res.failure]
            ev.failed_segment = res.failed_segment
            return
        self.warm = res.first_step
        ev.n_steps, ev.kept, ev.integrator = res.n_steps, res.kept, res.method
        ev.n_explicit_kept = res.n_explicit_kept
        phi = res.z[:, :n]
        ev.phi = phi
        ev.cont = phi - Y[:, 1:].T
        ys = Y[:, self.geom.switch_nodes] if self.geom.n_switch else np.zeros((n, 0))
        ev.bcres = self.bc(Y[:, 0], Y[:, -1], p, ys)
        ev.F = np.concatenate([ev.cont.reshape(-1), ev.bcres])
        if not np.all(np.isfinite(ev.F)):
            ev.failure = "nonfinite"
            bad = np.flatnonzero(~np.all(np.isfinite(ev.cont), axis=1))
            ev.failed_segment = int(bad[0]) if bad.size else None
            return
        if jac or spec:
            S = res.z[:, n:].reshape(m - 1, n, n + k)
            if spec:
                ev.pending = (S, Y, p, x, phi, ys)
                return
            self._jacobian(ev, S, Y, p, x, phi, ys)

    def _grown(self, ev, res, Y, p, x):
        """``ev.growth`` and ``ev.growth_profile`` of a first pass some segments of which were
        stopped by ``growth_limit`` (``res.failure == GROWN``): the finished segments' own
        ``||Phi||_inf``, the stopped ones' predicted by :meth:`predicted_growth`."""
        n = self.n
        S = res.z[:, n:].reshape(self.m - 1, n, n + self.k)
        with np.errstate(all="ignore"):
            ev.growth = np.abs(S[:, :, :n]).sum(axis=2).max(axis=1)
        stopped = np.flatnonzero(~np.isnan(res.grown_tau))
        total, profiles = self.predicted_growth(Y, p, x, stopped, res.grown_tau[stopped],
                                                res.grown_value[stopped])
        ev.growth[stopped] = total
        ev.growth_profile = profiles
        tau = res.grown_tau[stopped]
        ev.grown = (stopped, x[stopped] + tau * (x[stopped + 1] - x[stopped]), res.grown_value[stopped])

    def predicted_growth(self, Y, p, x, segs, tau_s, g_s, samples=GROWTH_SAMPLES):
        """Growth of segments stopped early: :func:`~._growth.predicted_growth` of this system."""
        return predicted_growth(self.model, self.geom.seg_arc, Y, p, x, segs, tau_s, g_s, samples)

    def _jacobian(self, ev, S, Y, p, x, phi, ys):
        """``ev.J`` and ``ev.growth`` from the integrated sensitivities ``S`` (M, n, n + k)."""
        n = self.n
        Phi, G = S[:, :, :n], S[:, :, n:].copy()
        ev.growth = np.abs(Phi).sum(axis=2).max(axis=1)
        if self.geom.n_switch:
            G += self._switch_sensitivity(Y, p, x, phi, Phi)
        ev.J = self._assemble(Phi, G, Y, p, ys, ev.bcres)
        if not np.all(np.isfinite(_linear.jacobian_values(ev.J))):
            ev.failure = "nonfinite"

    def _switch_sensitivity(self, Y, p, x, phi, Phi):
        """``f(x_{i+1}^-) dx_{i+1}/dp - Phi_i f(x_i^+) dx_i/dp`` for every segment, (M, n, k)."""
        arc = self.geom.seg_arc
        f0 = self.model.f(x[:-1], Y[:, :-1], p, arc).T  # (M, n)
        f1 = self.model.f(x[1:], phi.T, p, arc).T
        D = self.geom.dx_dp(self.k)
        return f1[:, :, None] * D[1:, None, :] - np.einsum("mij,mj->mi", Phi, f0)[:, :, None] * D[:-1, None, :]

    def _pattern(self):
        """The sparse Jacobian's CSC structure (:func:`~._assembly.sparse_pattern`, cached per geometry)."""
        if getattr(self, "_pat", None) is None:
            self._pat = _assembly.sparse_pattern(self.n, self.k, self.m, self.geom.switch_nodes, self.blocks)
        return self._pat

    def _assemble(self, Phi, G, Y, p, ys, r0):
        """The Jacobian as a sparse CSC matrix, (N, N) (dense, :class:`~._linear.DenseJacobian`, for
        at most :data:`~._linear.DENSE_MAX` unknowns)."""
        n, k, m = self.n, self.k, self.m
        N = n * m + k
        dya, dyb, dys, dp = self.bc.jac(Y[:, 0], Y[:, -1], p, ys, r0)
        if self.pin_boundary:
            self.pins = _pins.pins_of(self.n, self.m, dya, dyb, dys, dp)
        bc_blocks = (dya, dyb, dys, dp)
        if N <= _linear.DENSE_MAX:  # factored dense: assembled dense, no sparse pattern
            return _assembly.dense_jacobian(Phi, G, bc_blocks, n, k, m, self.geom.switch_nodes)
        return _assembly.sparse_jacobian(Phi, G, bc_blocks, n, k, m, self._pattern(), self.blocks)

    # -- dense output -----------------------------------------------------
    def dense_output(self, ev):
        """:class:`~shooting.engine._rk.DenseSegments` of a successful evaluation (3 stage calls;
        built once per evaluation, then ``ev.dense``)."""
        if ev.dense is None:
            ev.dense = self._dense_output(ev)
        return ev.dense

    def _dense_output(self, ev):
        _, p = self.unpack(ev.z)
        x = ev.x
        a, h, arc = x[:-1], np.diff(x), self.geom.seg_arc

        def rhs_at(seg, tau, y):
            return self.model.f(a[seg] + tau * h[seg], y.T, p, arc[seg]).T * h[seg][:, None]
        if ev.integrator == "radau":
            return _implicit.radau_dense_from_kept(ev.kept)
        with np.errstate(all="ignore"):
            if ev.integrator == "mixed":
                ne = ev.n_explicit_kept or 0
                explicit = _rk.dense_from_kept(rhs_at, ev.kept[:ne], self.n) if ne else None
                return _implicit.MixedDense(explicit, _implicit.radau_dense_from_kept(ev.kept[ne:]))
            return _rk.dense_from_kept(rhs_at, ev.kept, self.n)

    def trajectory(self, ev):
        """Integrator step points of an evaluation, ``{"x": (K,), "y": (n, K)}`` sorted in x."""
        x = ev.x
        h = np.diff(x)
        seg = np.concatenate([k[0] for k in ev.kept])
        tau = np.concatenate([k[1] for k in ev.kept])
        y0 = np.concatenate([k[3] for k in ev.kept])
        xs = np.concatenate([x[:-1][seg] + tau * h[seg], x[-1:]])
        ys = np.concatenate([y0, ev.phi[-1:]]).T
        order = np.argsort(xs, kind="stable")
        return {"x": xs[order], "y": ys[:, order]}

    # -- refinement ---------------------------------------------------------
    def midpoints(self, z, segs):
        """States at the middle of segments ``segs`` (flow from the node; linear on failure)."""
        Y, p = self.unpack(z)
        x = self.geom.x(p)
        segs = np.asarray(segs, int)
        ymid = 0.5 * (Y[:, segs] + Y[:, segs + 1]).T
        try:
            with np.errstate(all="ignore"):
                res = self.flow(Y[:, segs].T, x[segs], 0.5 * (x[segs] + x[segs + 1]), p,
                                self.geom.seg_arc[segs])
            if res.failure == _rk.OK and np.all(np.isfinite(res.z)):
                ymid = res.z
        except UserFunctionError:  # keep the linear interpolation
            pass
        return ymid

    def split(self, z, segs):
        """(new Shooting, new z) with a node in the middle of each segment of ``segs``."""
        segs = np.unique(np.asarray(segs, int))
        return self.insert(z, segs, np.full(segs.size, 0.5), self.midpoints(z, segs))

    def split_by_growth(self, z, segs, growth, max_growth, safety=1.5, max_pieces=64, profiles=None,
                        max_nodes=None):
        """(new Shooting, new z) with each segment of ``segs`` cut into pieces by its growth.

        A segment whose transition matrix has ``||Phi||_inf = g > max_growth``
        is cut into ``ceil(safety log g / log max_growth)`` pieces (at least 2), so
        that each piece grows by about ``max_growth^(1/safety)``: equal pieces (a
        uniform growth rate), or, for a segment with a growth profile in ``profiles``
        (``{segment: (tau, cumulative log growth)}``, :meth:`predicted_growth`), pieces
        of equal predicted growth.  The counts are computed from ``log g`` (the profile's
        last entry where ``g`` overflowed to ``inf``); a segment whose growth is unknown
        (``inf`` or NaN without a profile) gets ``max_pieces``.  With ``max_nodes``, the
        margin ``safety`` is lowered (towards pieces that grow by ``max_growth``) so that
        the new system has at most ``max_nodes`` nodes (:func:`~._growth.fit_pieces`).
        The new node states interpolate the node states linearly: the flow across a
        segment that grows this much is what cannot be trusted.

        Returns
        -------
        (Shooting, (N,) ndarray), or (None, str)
            The cut system and its unknowns; ``(None, why)`` when even pieces that grow by
            ``max_growth`` need more than ``max_nodes`` nodes (``why``: the detail of the
            ``MAX_NODES`` outcome, :func:`~._growth.growth_nodes_detail`).
        """
        segs = np.asarray(segs, int)
        profiles = profiles or {}
        with np.errstate(divide="ignore", invalid="ignore"):
            log_g = np.log(np.asarray(growth, float)[segs])
        for j, i in enumerate(segs):
            if not np.isfinite(log_g[j]) and int(i) in profiles:
                log_g[j] = profiles[int(i)][1][-1]
        ratio = growth_ratio(log_g, max_growth)
        room = np.inf if max_nodes is None else max_nodes - self.m
        pieces, least, wanted = fit_pieces(ratio, safety, room, max_pieces)
        if pieces is None:
            return None, growth_nodes_detail(self.m, least, wanted, max_nodes)
        blend = fitted_blend(pieces, ratio)
        rep = np.repeat(segs, pieces - 1)
        taus = np.concatenate([equal_growth(q, profiles.get(int(i)), b)
                               for i, q, b in zip(segs, pieces, blend)])
        Y, _ = self.unpack(z)
        y0, y1 = Y[:, rep].T, Y[:, rep + 1].T
        return self.insert(z, rep, taus, y0 + taus[:, None] * (y1 - y0))

    def insert(self, z, segs, taus, ynew):
        """(new Shooting, new z) with nodes at ``taus`` of segments ``segs`` with states ``ynew`` (K, n)."""
        Y, p = self.unpack(z)
        Ynew = np.insert(Y, segs + 1, ynew.T, axis=1)
        new = self.with_geometry(self.geom.insert(segs, taus))
        if self.warm is not None:
            counts = np.bincount(segs, minlength=self.m - 1) + 1
            new.warm = np.minimum(np.repeat(self.warm * counts, counts), 1.0)
        return new, new.pack(Ynew, p)

    def place_nodes(self, ev, steps_per_segment=1.0, safety=0.8, rtol_target=None):
        """Insert nodes so that each segment needs about ``steps_per_segment`` integrator steps.

        Equidistributes, inside every segment, the density ``1 / (safety h_opt)``
        of the controller's optimal step ``h_opt`` observed in the evaluation
        ``ev``; new node states come from the dense output, so the guess is not
        changed.  ``rtol_target``: a (tighter) tolerance the nodes are meant for;
        the step density is scaled by ``(rtol / rtol_target)^(1/8)``, the
        step-size law of the order-7 error estimator (``1/4`` for Radau).  Returns (new Shooting,
        new z), or None when no segment needs a node.
        """
        kept = ev.kept
        seg = np.concatenate([k[0] for k in kept])
        tau = np.concatenate([k[1] for k in kept])
        dtau = np.concatenate([k[2] for k in kept])
        factor = np.concatenate([k[6] for k in kept])
        law = -_implicit.ORDER_EXP if ev.integrator == "radau" else 0.125
        scale = 1.0 if rtol_target is None else (self.rtol / rtol_target) ** law
        dens = scale / (safety * steps_per_segment * np.clip(factor, 0.2, 10.0))  # pieces per step
        order = np.lexsort((tau, seg))
        seg, tau, dtau, dens = seg[order], tau[order], dtau[order], dens[order]
        total = np.bincount(seg, weights=dens, minlength=self.m - 1)
        pieces = np.maximum(np.ceil(total - 1e-9), 1).astype(int)
        if np.all(pieces == 1):
            return None
        new_seg, new_tau = [], []
        for i in np.flatnonzero(pieces > 1):
            sel = seg == i
            cum = np.concatenate([[0.0], np.cumsum(dens[sel])])
            tb = np.concatenate([tau[sel], [1.0]])
            levels = total[i] * np.arange(1, pieces[i]) / pieces[i]
            new_tau.append(np.interp(levels, cum, tb))
            new_seg.append(np.full(pieces[i] - 1, i))
        segs = np.concatenate(new_seg)
        taus = np.concatenate(new_tau)
        from ._result import DenseSolution

        x = ev.x
        ynew = DenseSolution(x, self.dense_output(ev))(x[segs] + taus * np.diff(x)[segs]).T
        new, z = self.insert(ev.z, segs, taus, ynew)
        new.warm = np.ones(new.m - 1)  # about one step per segment at the target tolerance
        return new, z

    def split_at_steps(self, ev, steps_per_segment=1):
        """Split segments that took more than ``steps_per_segment`` steps at their step points.

        The new node states are the integrator's own states at those points, so the
        residual does not change.  Returns (new Shooting, new z) or None.
        """
        target = max(1, int(np.ceil(steps_per_segment)))
        if ev.n_steps is None or ev.n_steps.max() <= target:
            return None
        seg = np.concatenate([k[0] for k in ev.kept])
        tau = np.concatenate([k[1] for k in ev.kept])
        y0 = np.concatenate([k[3] for k in ev.kept])
        order = np.lexsort((tau, seg))
        seg, tau, y0 = seg[order], tau[order], y0[order]
        rank = np.arange(seg.size) - np.searchsorted(seg, seg)  # step number within its segment
        sel = (rank > 0) & (rank % target == 0) & (ev.n_steps[seg] > target)
        new, z = self.insert(ev.z, seg[sel], tau[sel], y0[sel])
        if self.warm is not None:
            counts = np.bincount(seg[sel], minlength=self.m - 1) + 1
            new.warm = np.repeat(np.where(counts > 1, 1.0, self.warm), counts)
        return new, z

    def loosened(self, rtol, atol):
        """A copy integrating with other tolerances (for a cheap exploratory pass)."""
        new = self.with_geometry(self.geom)
        new.rtol, new.atol = rtol, atol
        return new

