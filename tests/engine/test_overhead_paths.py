"""The cheaper per-call paths of the engine give the same numbers as the straightforward ones.

Dense assembly of small shooting Jacobians (against the sparse CSC assembly), the
central differences of ``fd_jacobian`` (against the fancy-indexed construction), the
singular-term wrapper (against its masked form), and the dense output and
``rms_residuals`` reused between the accuracy check and the result.
"""
import numpy as np
import pytest

from shooting.engine import _linear, solve_bvp
from shooting.engine._model import FD_STEP, BoundaryConditions, UserModel, fd_jacobian
from shooting.engine._shooting import Geometry, Shooting
from shooting.engine._wrappers import SingularTerm, singular_term

import engine_problems as ex


def _system(pr, jac, switches=None):
    n, k = pr.y.shape[0], 0 if pr.p is None else len(pr.p)
    model = UserModel(pr.fun, pr.fun_jac if jac else None, n, k, multiarc=switches is not None,
                      p_free=None if switches is None else [q for q in range(k) if q not in switches])
    bcs = BoundaryConditions(pr.bc, pr.bc_jac if jac else None, n, k,
                             n_switch=None if switches is None else len(switches))
    geom = Geometry.single(pr.x) if switches is None else \
        Geometry.multiarc(pr.x, np.asarray(pr.p)[switches], switches)
    sh = Shooting(model, bcs, geom, n, k, 1e-8, 1e-10)
    return sh, sh.pack(pr.y, pr.p if k else [])


@pytest.mark.parametrize("make", [ex.sturm_liouville, ex.van_der_pol, ex.kepler, ex.nonlinear_bc],
                         ids=["sturm_liouville", "van_der_pol", "kepler", "nonlinear_bc"])
def test_dense_assembly_equals_sparse(make, monkeypatch):
    pr = make()
    sh, z = _system(pr, False)
    z = z + 0.01 * np.sin(np.arange(z.size))
    ev = sh.evaluate(z, jac=True)
    assert isinstance(ev.J, _linear.DenseJacobian) and ev.J.shape[0] <= _linear.DENSE_MAX
    monkeypatch.setattr(_linear, "DENSE_MAX", -1)
    sh.warm = None
    ev_sparse = sh.evaluate(z, jac=True)
    assert not isinstance(ev_sparse.J, np.ndarray)
    assert np.array_equal(ev.J.toarray(), ev_sparse.J.toarray())
    # arithmetic on the dense Jacobian gives plain arrays
    v = ev.J @ np.ones(z.size)
    assert type(v) is np.ndarray and type(ev.J.T @ v) is np.ndarray


def test_dense_assembly_equals_sparse_multiarc(monkeypatch):
    """Switching nodes add boundary blocks in interior columns."""
    def fun(x, y, p, arc):
        return np.vstack([y[1], np.where(arc == 0, -1.0, 1.0) + 0.1 * y[0]])

    def bc(ya, yb, p, ys):
        return np.array([ya[0], yb[0] - 0.1, ys[1, 0]])

    x = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    model = UserModel(fun, None, 2, 1, multiarc=True, p_free=[])
    bcs = BoundaryConditions(bc, None, 2, 1, n_switch=1)
    sh = Shooting(model, bcs, Geometry.multiarc(x, np.array([0.5]), [0]), 2, 1, 1e-8, 1e-10)
    z = sh.pack(np.vstack([np.sin(x), np.cos(x)]), [0.5])
    ev = sh.evaluate(z, jac=True)
    monkeypatch.setattr(_linear, "DENSE_MAX", -1)
    sh.warm = None
    assert np.array_equal(ev.J.toarray(), sh.evaluate(z, jac=True).J.toarray())


def _fd_reference(call, x, y, p, arc):
    """The fancy-indexed construction of the central differences (``p`` without free entries)."""
    n, M = y.shape
    d = FD_STEP * np.maximum(1.0, np.abs(y))
    yb = np.empty((n, 2 * n + 1, M))
    yb[:] = y[:, None, :]
    i = np.arange(n)
    yb[i, 1 + i, :] += d
    yb[i, 1 + n + i, :] -= d
    dd = yb[i, 1 + i, :] - yb[i, 1 + n + i, :]
    xb = np.broadcast_to(x, (2 * n + 1, M)).reshape(-1)
    ab = np.broadcast_to(arc, (2 * n + 1, M)).reshape(-1)
    fb = call(xb, yb.reshape(n, -1), p, ab).reshape(n, 2 * n + 1, M)
    return fb[:, 0, :], (fb[:, 1:n + 1, :] - fb[:, n + 1:, :]) / dd[None, :, :]


@pytest.mark.parametrize("n, M", [(1, 1), (2, 4), (3, 7), (60, 4)])
def test_fd_jacobian_equals_fancy_indexed_reference(n, M):
    rng = np.random.default_rng(n * 100 + M)
    A = rng.standard_normal((n, n))

    def call(x, y, p, arc):
        return np.tanh(A @ y) * (1.0 + x) + arc

    x, y = rng.random(M), 10.0 ** rng.uniform(-3, 3, (n, M)) * rng.choice([-1, 1], (n, M))
    arc = rng.integers(0, 2, M)
    f, dfdy, dfdp = fd_jacobian(call, x, y, np.zeros(0), arc, [])
    f0, dfdy0 = _fd_reference(call, x, y, np.zeros(0), arc)
    assert np.array_equal(f, f0) and np.array_equal(dfdy, dfdy0) and dfdp.shape == (n, 0, M)


def test_singular_wrapper_equals_masked_form():
    S = np.array([[0.0, 0.0], [0.0, -2.0]])
    term = SingularTerm(S, 0.0, 2)

    def fun(x, y):
        return np.vstack([y[1], -np.exp(y[0]) * (1 + x)])

    fun_s, _ = singular_term(fun, None, term, 0)
    y = np.array([[0.3, 0.1, -0.2, 0.5], [1e-4, 0.2, 0.3, -0.1]])
    for x in (np.array([0.0, 0.1, 0.5, 1.0]), np.array([0.05, 0.1, 0.5, 1.0])):
        f = fun(x, y)
        at_a = x == 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            ref = f + (S @ y) / np.where(at_a, 1.0, x)
        ref[:, at_a] = term.D @ f[:, at_a]
        assert np.array_equal(fun_s(x, y), ref)


def test_result_reuses_the_accuracy_check(monkeypatch):
    """One dense output and one ``rms_residuals`` for the check and the result: the same
    numbers as computing both afresh, with fewer calls of ``fun`` (``nfun`` is read before the
    result's ``rms_residuals``: fewer by the calls of one dense output, its 3 extra stages and
    the end stage that ``lazy_fsal`` left out)."""
    from shooting.engine import solver

    def fun(x, y):
        return np.vstack((y[1], -np.exp(y[0])))

    def bc(ya, yb):
        return np.array([ya[0], yb[0]])

    kw = dict(fun=fun, bc=bc, x=np.linspace(0, 1, 5), y=np.zeros((2, 5)))
    res = solve_bvp(**kw)
    original = solver._rms_of
    monkeypatch.setattr(solver, "_rms_of", lambda sol, model, x, p, seg_arc, ev=None:
                        original(sol, model, x, p, seg_arc))  # no reuse of ev.rms
    from shooting.engine._shooting import Shooting as Sh
    costs = []

    def afresh(self, ev):  # no ev.dense; the calls of fun of each dense output
        before = self.model.ncalls
        out = self._dense_output(ev)
        costs.append(self.model.ncalls - before)
        return out
    monkeypatch.setattr(Sh, "dense_output", afresh)
    fresh = solve_bvp(**kw)
    assert len(costs) == 2 and costs[0] == costs[1] == 4  # one step per segment: 3 + the lazy end stage
    assert res.success and fresh.success
    assert np.array_equal(res.y, fresh.y) and np.array_equal(res.rms_residuals, fresh.rms_residuals)
    xs = np.linspace(0, 1, 37)
    assert np.array_equal(res.sol(xs), fresh.sol(xs)) and np.array_equal(res.sol(xs, 1), fresh.sol(xs, 1))
    assert res.nfun == fresh.nfun - costs[0]
