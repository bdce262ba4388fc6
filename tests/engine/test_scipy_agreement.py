"""Agreement with scipy.integrate.solve_bvp where both apply (same calling conventions)."""
import numpy as np
import pytest
from scipy.integrate import solve_bvp as scipy_solve_bvp

from shooting.engine import solve_bvp

import engine_problems as ex
from engine_support import legacy  # noqa: E402

solve_bvp = legacy(solve_bvp)  # these tests check the method at tight tolerances (LEGACY)


@pytest.mark.parametrize("make", [lambda: ex.bratu(2.0), ex.sturm_liouville, ex.nonlinear_bc, ex.van_der_pol],
                         ids=["bratu", "sturm_liouville", "nonlinear_bc", "van_der_pol"])
def test_same_solution_as_scipy(make):
    pr = make()
    ours = solve_bvp(pr.fun, pr.bc, pr.x, pr.y, pr.p)  # positional, as with scipy
    ref = scipy_solve_bvp(pr.fun, pr.bc, pr.x, pr.y, pr.p, tol=1e-8, max_nodes=100000)
    assert ours.success and ref.success
    xx = np.linspace(pr.x[0], pr.x[-1], 101)
    assert np.abs(ours.sol(xx) - ref.sol(xx)).max() < 1e-6
    if pr.p is not None:
        assert np.allclose(ours.p, ref.p, atol=1e-7)
