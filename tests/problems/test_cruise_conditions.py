"""Necessary conditions of the cruise TPBVP: exact derivatives against finite differences."""
import numpy as np
import pytest

from shooting.models import ModelConfig
from shooting.models.dynamics import eom_range_V
from shooting.problems.cruise import CruiseOCP


def _states(ocp, K=7, seed=0):
    """Plausible augmented states (h, V, gamma[, m], lam, z) around the P1 seed."""
    rng = np.random.default_rng(seed)
    nx = ocp.nx
    Y = np.zeros((ocp.n, K))
    h = 45e3 + 8e3 * rng.uniform(-1, 1, K)
    V = 5000.0 + 150.0 * rng.uniform(-1, 1, K)
    g = 0.03 * rng.uniform(-1, 1, K)
    m = 89_930.0 - 1500.0 * rng.uniform(0, 1, K)
    Y[:nx] = ocp.scale_state(h, V, g, m)
    lam = np.array([-0.08, -4.45, -0.25, 0.3])[:nx]
    Y[nx:2 * nx] = lam[:, None] * (1 + 0.2 * rng.uniform(-1, 1, (nx, K)))
    return Y


OCPS = {
    "P1": CruiseOCP(cfg=ModelConfig(atmosphere="smooth", speed_of_sound="constant"), mean_mach=14.78),
    "P3": CruiseOCP(cfg=ModelConfig(atmosphere="smooth"), mass_varying=True, mean_mach=14.8),
    "P4": CruiseOCP(cfg=ModelConfig(atmosphere="smooth"), mass_varying=True, mean_mach=14.8, free_range=True),
}
P = {"P1": np.array([0.5, 0.8, 0.22]), "P3": np.array([0.5, 0.8, 0.2]), "P4": np.array([0.5, 0.8, 0.2, 1.27])}


@pytest.mark.parametrize("name", list(OCPS))
@pytest.mark.parametrize("s", [0.0, 1.0])
def test_alpha_derivative_and_minimizer(name, s):
    ocp, p = OCPS[name], P[name]
    Y = _states(ocp)
    al, Haa, ok = ocp.alpha_star(Y, s, p)
    assert ok.all() and np.all(Haa > 0)
    # analytic dH/dalpha against central differences of H
    a = al + 0.37
    Ha, _ = ocp.alpha_derivatives(Y, a, s, p)
    d = 1e-4
    fd = (ocp.hamiltonian(Y, a + d, s, p) - ocp.hamiltonian(Y, a - d, s, p)) / (2 * d)
    np.testing.assert_allclose(Ha, fd, rtol=1e-6, atol=1e-9 * np.max(np.abs(fd)))
    # alpha* is the global minimizer over the admissible range (vectorized grid of 0.01 deg)
    grid = np.arange(-4.9, 25.0, 1e-2)
    G = np.broadcast_to(grid[:, None], (grid.size, Y.shape[1]))
    Hg = ocp.hamiltonian(np.broadcast_to(Y[:, None, :], (Y.shape[0],) + G.shape), G, s, p)
    np.testing.assert_allclose(grid[np.argmin(Hg, axis=0)], al, atol=1e-2)
    assert np.all(ocp.hamiltonian(Y, al, s, p) <= Hg.min(axis=0) + 1e-12)


@pytest.mark.parametrize("name", list(OCPS))
@pytest.mark.parametrize("s", [0.0, 1.0])
def test_costates_are_minus_dH_dx(name, s):
    ocp, p = OCPS[name], P[name]
    Y = _states(ocp, seed=1)
    nx = ocp.nx
    al = ocp.alpha_star(Y, s, p)[0]
    F = ocp.rhs(Y, np.full(Y.shape[1], s), p)
    for j in range(nx):
        d = 1e-6 * max(1.0, abs(Y[j]).max())
        Yp, Ym = Y.copy(), Y.copy()
        Yp[j] += d
        Ym[j] -= d
        fd = -(ocp.hamiltonian(Yp, al, s, p) - ocp.hamiltonian(Ym, al, s, p)) / (2 * d)
        np.testing.assert_allclose(F[nx + j], fd, rtol=1e-6, atol=1e-8 * np.max(np.abs(fd)))
    # envelope theorem: d/dx of min_alpha H equals the partial derivative at alpha*
    j = 1
    d = 1e-5
    Yp, Ym = Y.copy(), Y.copy()
    Yp[j] += d
    Ym[j] -= d
    fd = -(ocp.hamiltonian_value(Yp, s, p) - ocp.hamiltonian_value(Ym, s, p)) / (2 * d)
    np.testing.assert_allclose(F[nx + j], fd, rtol=1e-6)


@pytest.mark.parametrize("name", list(OCPS))
def test_state_rates_are_the_model(name):
    ocp, p = OCPS[name], P[name]
    Y = _states(ocp, seed=2)
    s = np.array([0, 1, 0, 1, 1, 0, 1], float)
    F = ocp.rhs(Y, s, p)
    al = ocp.alpha_star(Y, s, p)[0]
    h, V, g, m = ocp.physical(Y[:ocp.nx])
    rates = eom_range_V(h, V, g, m, al, s, ocp.cfg)
    rf = ocp.r_f(p)
    D = ocp.scales.vector(ocp.nx)
    for j in range(ocp.nx):
        np.testing.assert_allclose(F[j], rf * rates[j] / D[j], rtol=1e-13)
    np.testing.assert_allclose(F[ocp.iJ], -rates[3] / ocp.scales.J_kg_m, rtol=1e-13)


def test_switching_function_is_difference_of_minimized_hamiltonians():
    ocp, p = OCPS["P3"], P["P3"]
    Y = _states(ocp, seed=3)
    D, a0, a1 = ocp.switching_function(Y, p)
    np.testing.assert_allclose(D, ocp.hamiltonian_value(Y, 1.0, p) - ocp.hamiltonian_value(Y, 0.0, p), rtol=1e-12)
    # burning where Delta < 0 is what minimizes H over (alpha, s)
    Hmin = np.minimum(ocp.hamiltonian(Y, a0, 0.0, p), ocp.hamiltonian(Y, a1, 1.0, p))
    s = (D < 0).astype(float)
    np.testing.assert_allclose(ocp.hamiltonian_value(Y, s, p), Hmin, rtol=1e-13)
