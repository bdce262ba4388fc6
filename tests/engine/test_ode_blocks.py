"""``ode_blocks``: an ODE of independent subsystems (stacked copies) solved block by block.

A family with exact solutions: ``nb`` copies of ``y'' = k_q^2 y``, ``y(0) = 1``, ``y(1) = 0``
(``y = sinh(k (1 - x)) / sinh k``), and nonlinear copies (Bratu with a shared parameter).
Block form and dense form must give the same shooting Jacobian (the block-diagonal variational
equations, the grouped differences of ``f`` and of the flow), the same solution, with and
without ``fun_jac``; the sparse Jacobian stores only the blocks; bad ``ode_blocks`` are input errors.
"""
import numpy as np
import pytest

from shooting import solve_bvp
from shooting.engine import _blocks
from shooting.engine._model import BoundaryConditions, FlowDifferences, UserModel, fd_jacobian
from shooting.engine._shooting import Geometry, Shooting
from shooting.errors import InputError

K = np.array([0.5, 1.0, 2.0, 3.0, 4.0])
NB = K.size


def _lin(x, y):
    Y = y.reshape(NB, 2, -1)
    return np.stack([Y[:, 1], K[:, None] ** 2 * Y[:, 0]], axis=1).reshape(2 * NB, -1)


def _lin_jac(x, y):
    J = np.zeros((2 * NB, 2 * NB, y.shape[1]))
    for q in range(NB):
        J[2 * q, 2 * q + 1] = 1.0
        J[2 * q + 1, 2 * q] = K[q] ** 2
    return J


def _lin_bc(ya, yb):
    return np.concatenate([ya[0::2] - 1.0, yb[0::2]])


LAM = np.linspace(0.5, 3.0, 4)


def _bratu(x, y, p):
    Y = y.reshape(LAM.size, 2, -1)
    return np.stack([Y[:, 1], -p[0] * LAM[:, None] * np.exp(Y[:, 0])], axis=1).reshape(-1, y.shape[1])


def _bratu_jac(x, y, p):
    m = y.shape[1]
    Y = y.reshape(LAM.size, 2, -1)
    J = np.zeros((y.shape[0], y.shape[0], m))
    dp = np.zeros((y.shape[0], 1, m))
    for q in range(LAM.size):
        J[2 * q, 2 * q + 1] = 1.0
        J[2 * q + 1, 2 * q] = -p[0] * LAM[q] * np.exp(Y[q, 0])
        dp[2 * q + 1, 0] = -LAM[q] * np.exp(Y[q, 0])
    return J, dp


def _bratu_bc(ya, yb, p):
    return np.concatenate([ya[0::2], yb[0::2], [p[0] - 1.0]])


@pytest.mark.parametrize("jac", [True, False], ids=["fun_jac", "differences"])
@pytest.mark.parametrize("integrator", ["dop853", "auto"])
def test_blocks_solve_the_exact_family(jac, integrator):
    x = np.linspace(0.0, 1.0, 5)
    y = np.zeros((2 * NB, x.size))
    y[0::2] = 1.0 - x
    out = {}
    for blocks in (None, 2):
        res = solve_bvp(_lin, _lin_bc, x, y, fun_jac=_lin_jac if jac else None, tol=1e-8, integrator=integrator,
                        ode_blocks=blocks)
        assert res.status == 0, res.message
        xs = np.linspace(0.0, 1.0, 17)
        exact = np.sinh(K[:, None] * (1.0 - xs)) / np.sinh(K[:, None])
        assert np.max(np.abs(res.sol(xs)[0::2] - exact)) < 1e-7
        out[blocks] = res
    assert out[None].niter == out[2].niter
    np.testing.assert_allclose(out[2].sol(0.3), out[None].sol(0.3), rtol=0, atol=1e-10)


@pytest.mark.parametrize("jac", [True, False], ids=["fun_jac", "differences"])
def test_blocks_with_a_shared_parameter(jac):
    x = np.linspace(0.0, 1.0, 6)
    y = np.zeros((2 * LAM.size, x.size))
    res = {b: solve_bvp(_bratu, _bratu_bc, x, y, p=[0.5], fun_jac=_bratu_jac if jac else None, tol=1e-8,
                        ode_blocks=b) for b in (None, 2)}
    assert res[2].status == 0 and res[None].status == 0
    assert res[2].p[0] == pytest.approx(1.0, abs=1e-10)
    np.testing.assert_allclose(res[2].sol(0.5), res[None].sol(0.5), rtol=0, atol=1e-9)


def _shooting(blocks, flow, jac):
    n, k = 2 * LAM.size, 1
    model = UserModel(_bratu, _bratu_jac if jac else None, n, k, blocks=blocks)
    x = np.linspace(0.0, 1.0, 41)  # 40 segments: N = 8 * 41 + 1 > DENSE_MAX, the sparse assembly
    sh = Shooting(model, BoundaryConditions(_bratu_bc, None, n, k), Geometry.single(x), n, k, 1e-10, 1e-12)
    sh.blocks, sh.flow_differences = blocks, flow
    rng = np.random.default_rng(1)
    z = sh.pack(0.1 * rng.standard_normal((n, x.size)), [0.8])
    return sh, z


@pytest.mark.parametrize("flow,jac", [(False, True), (False, False), (True, False)],
                         ids=["variational-analytic", "variational-differences", "flow-differences"])
def test_block_jacobian_equals_the_dense_one(flow, jac):
    dense, z = _shooting(None, flow, jac)
    blocked, _ = _shooting(2, flow, jac)
    ev_d, ev_b = dense.evaluate(z, jac=True), blocked.evaluate(z, jac=True)
    assert ev_d.ok and ev_b.ok
    np.testing.assert_array_equal(ev_b.F, ev_d.F)  # the states do not see the sensitivities
    Jd, Jb = ev_d.J.toarray(), ev_b.J.toarray()
    tol = 1e-12 if jac and not flow else 1e-8  # differences: another grouping, another rounding
    np.testing.assert_allclose(Jb, Jd, rtol=0, atol=tol * np.abs(Jd).max())
    assert ev_b.J.nnz < ev_d.J.nnz  # only the diagonal blocks of each Phi_i are stored
    n = dense.n
    assert ev_d.J.nnz - ev_b.J.nnz == (dense.m - 1) * n * (n - 2)


def test_grouped_differences_of_f():
    n = 2 * LAM.size
    rng = np.random.default_rng(2)
    x = np.linspace(0, 1, 7)
    y = rng.standard_normal((n, x.size))

    def call(xx, yy, pp, arc):
        return _bratu(xx, yy, pp)
    f1, J1, P1 = fd_jacobian(call, x, y, np.array([0.7]), None, [0])
    f2, J2, P2 = fd_jacobian(call, x, y, np.array([0.7]), None, [0], blocks=2)
    np.testing.assert_array_equal(f1, f2)
    np.testing.assert_allclose(J2, J1, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(P1, P2)
    Ja, _ = _bratu_jac(x, y, [0.7])
    np.testing.assert_allclose(J2, Ja, rtol=0, atol=1e-8)


def test_flow_difference_copies_are_grouped():
    n = 2 * LAM.size
    model = UserModel(_bratu, None, n, 1)
    assert FlowDifferences(model, [1.0], [0]).g == 1 + 2 * (n + 1)
    assert FlowDifferences(model, [1.0], [0], blocks=2).g == 1 + 2 * (2 + 1)


def test_block_views_write_through():
    J = np.zeros((3, 6, 6))
    _blocks.diagonal_blocks(J, 2)[...] = 1.0
    assert J.sum() == 3 * 3 * 4 and np.array_equal(J[0] != 0, _blocks.block_mask(6, 2))
    Z = np.arange(2 * (6 + 6 * 7), dtype=float).reshape(2, -1)
    S = Z[:, 6:].reshape(2, 6, 7)
    S[:, :, :6] *= _blocks.block_mask(6, 2)  # a block-diagonal Phi
    back = _blocks.expanded(_blocks.from_standard(Z, 6, 1, 2), 6, 1, 2)
    np.testing.assert_array_equal(back, Z)


@pytest.mark.parametrize("value", [3, 0, 2.5, "two"])
def test_bad_block_sizes_are_input_errors(value):
    x = np.linspace(0.0, 1.0, 5)
    with pytest.raises(InputError, match="ode_blocks"):
        solve_bvp(_lin, _lin_bc, x, np.zeros((2 * NB, x.size)), ode_blocks=value)


@pytest.mark.parametrize("jac", [True, False], ids=["fun_jac", "differences"])
def test_coupled_blocks_are_refused(jac):
    def fun(x, y):
        f = _lin(x, y)
        f[1] += 0.1 * y[2]  # block 0 sees block 1
        return f

    def fun_jac(x, y):
        J = _lin_jac(x, y)
        J[1, 2] = 0.1
        return J
    x = np.linspace(0.0, 1.0, 5)
    with pytest.raises(InputError, match="couples the blocks"):
        solve_bvp(fun, _lin_bc, x, np.zeros((2 * NB, x.size)), fun_jac=fun_jac if jac else None, ode_blocks=2)


def test_blocks_are_refused_with_a_singular_term():
    x = np.linspace(0.0, 1.0, 5)
    with pytest.raises(InputError, match="ode_blocks"):
        solve_bvp(_lin, _lin_bc, x, np.zeros((2 * NB, x.size)), S=np.zeros((2 * NB, 2 * NB)), ode_blocks=2)


def test_one_block_is_the_dense_case():
    assert _blocks.check_blocks(10, 10) is None and _blocks.check_blocks(5, 10) == 5
