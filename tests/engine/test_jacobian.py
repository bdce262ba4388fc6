"""The assembled shooting Jacobian and the convergence rate of Newton's method."""
import numpy as np
import pytest

from shooting.engine import solve_bvp
from shooting.engine._model import BoundaryConditions, UserModel
from shooting.engine._shooting import Geometry, Shooting

import engine_problems as ex


def _system(pr, jac, switches=None, rtol=1e-13):
    n, k = pr.y.shape[0], 0 if pr.p is None else len(pr.p)
    model = UserModel(pr.fun, pr.fun_jac if jac else None, n, k, multiarc=switches is not None,
                      p_free=None if switches is None else [q for q in range(k) if q not in switches])
    bcs = BoundaryConditions(pr.bc, pr.bc_jac if jac else None, n, k,
                             n_switch=None if switches is None else len(switches))
    if switches is None:
        geom = Geometry.single(pr.x)
    else:
        geom = Geometry.multiarc(pr.x, np.asarray(pr.p)[switches], switches)
    sh = Shooting(model, bcs, geom, n, k, rtol, rtol * 1e-2)
    return sh, sh.pack(pr.y, pr.p if k else [])


def fd_check(sh, z, h=1e-6):
    """Relative difference between the assembled J and central differences of F."""
    ev = sh.evaluate(z, jac=True)
    warm = sh.warm.copy()
    assert ev.ok
    J = ev.J.toarray()
    Jfd = np.empty_like(J)
    for j in range(z.size):
        d = h * max(1.0, abs(z[j]))
        zp, zm = z.copy(), z.copy()
        zp[j] += d
        zm[j] -= d
        sh.warm = warm.copy()  # the same step sequence for both sides
        Fp = sh.evaluate(zp).F
        sh.warm = warm.copy()
        Fm = sh.evaluate(zm).F
        Jfd[:, j] = (Fp - Fm) / (2 * d)
    return np.abs(J - Jfd).max() / np.abs(J).max()


@pytest.mark.parametrize("jac", [False, True], ids=["fd", "analytic"])
@pytest.mark.parametrize("make", [ex.sturm_liouville, ex.van_der_pol, ex.kepler, ex.nonlinear_bc],
                         ids=["sturm_liouville", "van_der_pol", "kepler", "nonlinear_bc"])
def test_jacobian_matches_finite_differences(make, jac):
    pr = make()
    sh, z = _system(pr, jac)
    z = z + 0.01 * np.sin(np.arange(z.size))  # away from any special point
    assert fd_check(sh, z) < 1e-6


def test_quadratic_convergence():
    pr = ex.bratu(3.0, m=8)
    res = solve_bvp(**pr.args(True), reuse_jacobian=False, steps_per_segment=None, tol=1e-13)
    assert res.success
    # residual norms of the iterates (all full steps here; re-evaluations at the same point dropped)
    r = []
    for h in res.history:
        v = h["residual_norm"]
        if v > 1e-12 and (not r or v < 0.9 * r[-1]):
            r.append(v)
    assert len(r) >= 3
    # r_{k+1} <= C r_k^2 with a moderate C, i.e. the exponent log r_{k+1} / log r_k approaches 2
    for a, b in zip(r[:-1], r[1:]):
        assert b <= 10.0 * a * a or b < 1e-11
    orders = [np.log(c / b) / np.log(b / a) for a, b, c in zip(r[:-2], r[1:-1], r[2:])]
    assert max(orders) > 1.8
