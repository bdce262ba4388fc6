"""The compiled kernel of the cruise necessary conditions computes what the numpy implementation does.

alpha* (with H_aa and ok), the right-hand side and its Jacobian of :mod:`shooting.problems.cruise.kernel`
against ``CruiseOCP._alpha_star_numpy``, ``CruiseOCP._rhs_numpy`` and
``jacobian._rhs_and_jacobian_numpy`` at states of real solves (the stored P2 and P4 states of
test_cruise_speed, the stored damped P5 period of tests/problems/data), random perturbations around
them, points whose alpha* sits on a bound and points where H_aa <= 0; every model option switched one
at a time; then a whole periodic-P1 solve both ways.  The first test compiles the kernels (or loads
them from numba's cache).
"""
import dataclasses
import json
import os

import numpy as np
import pytest

from shooting.models.config import DEFAULT
from shooting.problems.cases import case_config
from shooting.problems.cruise import kernel
from shooting.problems.cruise import ocp as ocp_module
from shooting.problems.cruise.jacobian import _rhs_and_jacobian_numpy, rhs_and_jacobian
from shooting.problems.cruise.ocp import CruiseOCP

SMOOTH = DEFAULT.replace(atmosphere="smooth")
Y_P2 = [3.9014357258795425, 4.721285969729168, 0.17145275975802532, -0.09223215255725842, -4.488368662362461,
        -0.2539560348181612, 0.0, 0.0]
Y_P4 = [3.8850401813256203, 4.844023772176126, 0.05987406337054696, 8.993, -0.10677279810482669,
        -4.540179173978741, -0.2820416042360127, 0.17841711222215365, 0.0, 0.0]
P2 = CruiseOCP(cfg=case_config("P2", DEFAULT).replace(atmosphere="smooth"), mean_mach=14.928486597849313,
               throttle=(1.0, 0.0))
P2_P = np.array([0.510709858114401, 0.26731999840802834])
P4 = CruiseOCP(cfg=case_config("P4", DEFAULT).replace(atmosphere="smooth"), mass_varying=True, free_range=True,
               mean_mach=15.25, r_f_m=1_173_226.0, throttle=(1.0, 0.0))
P4_P = np.array([0.43477, 0.24132, 1.15329])
RNG_SEED = 20240601

#: each model option switched on P2's states, one at a time
OPTIONS = {
    "smooth": SMOOTH,
    "us1976 by altitude": DEFAULT,
    "us1976 layer 4 (continued beyond it)": DEFAULT.replace(us1976_layer=4),
    "us1976 layer 2": DEFAULT.replace(us1976_layer=2),
    "constant speed of sound": SMOOTH.replace(speed_of_sound="constant"),
    "constant gravity": SMOOTH.replace(gravity="constant"),
    "factor prefactor": SMOOTH.replace(thrust_prefactor="factor"),
    "geometric altitude": SMOOTH.replace(geopotential=False),
    "us1976 geometric altitude": DEFAULT.replace(geopotential=False),
    "other isp, g0, R0": SMOOTH.replace(isp_s=1720.0, g0_m_s2=9.81, R0_m=6_378_000.0),
    "other vehicle": SMOOTH.replace(vehicle=dataclasses.replace(SMOOTH.vehicle, wing_area_m2=240.0,
                                                                engine_area_m2=9.5, cd0=0.009)),
}


def _around(y0, m, rng, spread=1.0):
    """``m`` states (n, m) around ``y0``: altitude and speed by up to +-3 %, gamma by up to 30 %,
    the costates by up to +-5 %, random; the accumulators arbitrary."""
    y0 = np.asarray(y0, float)
    nx = (y0.size - 2) // 2
    Y = np.repeat(y0[:, None], m, axis=1)
    u = rng.uniform(-1.0, 1.0, (y0.size, m)) * spread
    Y[0] *= 1.0 + 0.03 * u[0]
    Y[1] *= 1.0 + 0.03 * u[1]
    Y[2] += 0.3 * np.abs(y0[2]) * u[2]
    if nx == 4:
        Y[3] *= 1.0 + 0.01 * u[3]
    Y[nx:2 * nx] *= 1.0 + 0.05 * u[nx:2 * nx]
    Y[-2:] = rng.uniform(0.0, 5.0, (2, m))
    return Y


def _damped_states():
    """The stored damped P5 period (4 stacked arcs of 10 rows): its problem, states (10, 4 * 39),
    throttle per column."""
    from shooting.problems.cruise.damped import R_REF_DAMPED_M

    with open(os.path.join(os.path.dirname(__file__), "data", "damped_phi0_restart.json")) as f:
        rs = json.load(f)
    y = np.asarray(rs["y"], float)
    ocp = CruiseOCP(cfg=case_config("P5", DEFAULT).replace(atmosphere="smooth"), mass_varying=True,
                    mass0_kg=float(y[3, 0]) * 1e4, r_f_m=R_REF_DAMPED_M, throttle=tuple(rs["throttles"]))
    Y = np.concatenate([y[10 * a:10 * a + 10] for a in range(4)], axis=1)
    s = np.repeat(np.asarray(rs["throttles"], float), y.shape[1])
    return ocp, Y, s


def _check_alpha(ocp, Y, s, p, alpha0=None):
    ref = ocp._alpha_star_numpy(Y, s, p, alpha0=alpha0)
    got = kernel.alpha_star(ocp, Y, s, p, alpha0=alpha0)
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[1], ref[1], rtol=1e-9, atol=1e-12 * np.nanmax(np.abs(ref[1])))
    assert np.array_equal(got[2], ref[2])
    return ref


def _check_rhs(ocp, Y, s, p, alpha=None):
    ref = ocp._rhs_numpy(Y, s, p, alpha=alpha)
    got = kernel.rhs(ocp, Y, s, p, alpha=alpha)
    scale = np.abs(ref).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(got - ref) / scale) < 1e-13
    return got


def _check_jacobian(ocp, Y, s, p):
    F0, J0, P0 = _rhs_and_jacobian_numpy(ocp, Y, s, p)
    F, J, P = kernel.rhs_and_jacobian(ocp, Y, s, p)
    assert J.shape == J0.shape and P.shape == P0.shape
    assert np.max(np.abs(F - F0) / (np.abs(F0).max(axis=1, keepdims=True) + 1e-300)) < 1e-13
    assert np.array_equal(F, kernel.rhs(ocp, Y, s, p))  # the residuals of a solve: the rhs bit for bit
    col = np.abs(J0).max(axis=(0, 2), keepdims=True)  # the scale of each column dF/dY_j
    assert np.max(np.abs(J - J0) / np.maximum(col, 1e-300)) < 1e-8
    if P0.size:
        pcol = np.abs(P0).max(axis=(0, 2), keepdims=True)
        assert np.max(np.abs(P - P0) / np.maximum(pcol, 1e-300)) < 1e-8
        assert np.all(P[:, :ocp.n_switch] == 0.0)
    return J0


def test_warm_up_compiles_every_kernel():
    times = kernel.warm_up()
    assert set(times) >= {"alpha_star", "rhs", "rhs_and_jacobian"}
    assert kernel.ENABLED and ocp_module.kernel_active()


@pytest.mark.parametrize("name", ["P2", "P4"])
def test_kernel_equals_numpy_at_stored_states_and_around_them(name):
    ocp, y0, p = (P2, Y_P2, P2_P) if name == "P2" else (P4, Y_P4, P4_P)
    rng = np.random.default_rng(RNG_SEED)
    Y = np.concatenate([np.asarray(y0, float)[:, None], _around(y0, 24, rng)], axis=1)
    s = (rng.uniform(size=Y.shape[1]) < 0.5).astype(float)
    al = _check_alpha(ocp, Y, s, p)[0]
    assert np.all((al > ocp_module.ALPHA_MIN_DEG) & (al < ocp_module.ALPHA_MAX_DEG))  # interior
    _check_rhs(ocp, Y, s, p)
    J0 = _check_jacobian(ocp, Y, s, p)
    assert np.abs(J0[ocp.nx:2 * ocp.nx, :ocp.nx]).max() > 1e-3  # the H~_xx block is there
    # the alpha* the switching function starts from, and the rhs at a given alpha
    _check_alpha(ocp, Y, 1.0, p, alpha0=al + 0.5)
    _check_rhs(ocp, Y, s, p, alpha=al + 0.25)


def test_kernel_equals_numpy_on_the_stored_damped_period():
    ocp, Y, s = _damped_states()
    assert ocp.mean_mach is None and ocp.k == 3
    _check_alpha(ocp, Y, s, np.zeros(0))
    _check_rhs(ocp, Y, s, np.zeros(0))
    _check_jacobian(ocp, Y, s, np.zeros(0))


@pytest.mark.parametrize("option", list(OPTIONS))
def test_kernel_equals_numpy_for_each_model_option(option):
    rng = np.random.default_rng(RNG_SEED + 1)
    for ocp, y0, p in ((dataclasses.replace(P2, cfg=OPTIONS[option]), Y_P2, P2_P),
                       (dataclasses.replace(P4, cfg=OPTIONS[option].replace(speed_of_sound="local")), Y_P4, P4_P)):
        Y = _around(y0, 10, rng)
        Y[0, :2] = [2.9, 5.3]  # 29 and 53 km: other layers of the 1976 standard
        s = np.tile([0.0, 1.0], 5)
        _check_alpha(ocp, Y, s, p)
        _check_rhs(ocp, Y, s, p)
        _check_jacobian(ocp, Y, s, p)


def test_constant_mass_free_range_and_no_energy_level():
    """P2's states in the other layouts: free r_f, no mean-Mach multiplier."""
    rng = np.random.default_rng(RNG_SEED + 2)
    Y = _around(Y_P2, 8, rng)
    s = np.tile([1.0, 0.0], 4)
    free = dataclasses.replace(P2, free_range=True)
    assert free.i_nu == 1 and free.i_rf == 2 and free.k == 3
    _check_jacobian(free, Y, s, np.array([0.51, 0.1, 1.19]))
    plain = dataclasses.replace(P2, mean_mach=None, throttle=(1.0, 0.0, 1.0))
    assert plain.i_nu is None
    _check_jacobian(plain, Y, s, np.array([0.3, 0.6]))


def test_bounded_alpha_and_concave_points():
    """alpha* on a bound (a huge lam_gamma, either sign) and points where H~ is concave in alpha
    (lam_V reversed: H_aa <= 0, ok False), mixed with interior points."""
    rng = np.random.default_rng(RNG_SEED + 3)
    for ocp, y0, p in ((P2, Y_P2, P2_P), (P4, Y_P4, P4_P)):
        nx = ocp.nx
        Y = _around(y0, 9, rng)
        Y[nx + 2, 0:2] *= 40.0
        Y[nx + 2, 2:4] *= -40.0
        Y[nx + 1, 4:7] *= -1.0
        s = np.array([0.0, 1.0] * 4 + [1.0])
        al, Haa, ok = _check_alpha(ocp, Y, s, p)
        assert np.all((al[:4] == ocp_module.ALPHA_MIN_DEG) | (al[:4] == ocp_module.ALPHA_MAX_DEG))
        assert np.any(Haa[4:7] <= 0.0) and not np.any(ok[4:7]) and np.all(ok[7:])
        _check_rhs(ocp, Y, s, p)
        _check_jacobian(ocp, Y, s, p)


def test_switching_function_and_hamiltonian_with_the_kernel(monkeypatch):
    rng = np.random.default_rng(RNG_SEED + 4)
    Y = _around(Y_P4, 6, rng)
    got = P4.switching_function(Y, P4_P)
    H = P4.hamiltonian_value(Y, 1.0, P4_P)
    monkeypatch.setattr(kernel, "ENABLED", False)
    ref = P4.switching_function(Y, P4_P)
    np.testing.assert_allclose(got[1:], ref[1:], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-10, atol=1e-12 * np.abs(ref[0]).max())
    np.testing.assert_allclose(H, P4.hamiltonian_value(Y, 1.0, P4_P), rtol=1e-12)


def test_switched_off_gives_the_numpy_numbers_bit_for_bit(monkeypatch):
    rng = np.random.default_rng(RNG_SEED + 5)
    Y = _around(Y_P4, 5, rng)
    s = np.array([1.0, 0.0, 1.0, 0.0, 1.0])
    monkeypatch.setattr(kernel, "ENABLED", False)
    assert not ocp_module.kernel_active()
    assert np.array_equal(P4.rhs(Y, s, P4_P), P4._rhs_numpy(Y, s, P4_P))
    for a, b in zip(P4.alpha_star(Y, s, P4_P), P4._alpha_star_numpy(Y, s, P4_P)):
        assert np.array_equal(a, b)
    for a, b in zip(rhs_and_jacobian(P4, Y, s, P4_P), _rhs_and_jacobian_numpy(P4, Y, s, P4_P)):
        assert np.array_equal(a, b)
    monkeypatch.setattr(kernel, "ENABLED", True)
    monkeypatch.setattr(ocp_module, "ALPHA_NEWTON", "complex")  # a former way: the numpy path
    assert not ocp_module.kernel_active()


def test_degenerate_states_give_what_numpy_gives():
    """A column with V = 0 (a complex division by zero in the kernel: the numpy path answers) and
    one with a NaN state: no exception, the same finite columns, NaN where numpy has NaN."""
    Y = _around(Y_P2, 4, np.random.default_rng(RNG_SEED + 6))
    Y[1, 1] = 0.0
    Y[0, 2] = np.nan
    s = np.ones(4)
    with np.errstate(all="ignore"):
        ref = P2._rhs_numpy(Y, s, P2_P)
        got = P2.rhs(Y, s, P2_P)
        got_nan = kernel.rhs(P2, Y[:, 2:], s[2:], P2_P)
    assert np.array_equal(np.isnan(got), np.isnan(ref))
    np.testing.assert_allclose(got[:, [0, 3]], ref[:, [0, 3]], rtol=1e-12)
    assert np.all(np.isnan(got_nan[:, 0])) and np.all(np.isfinite(got_nan[:, 1]))


def test_periodic_p1_solve_gives_the_same_cost_with_the_kernel(monkeypatch):
    from shooting.problems.cruise.solve import solve_case

    J = {}
    for on in (False, True):
        monkeypatch.setattr(kernel, "ENABLED", on)
        r = solve_case("periodic-P1", both_atmospheres=False, floquet=False, seed_cache={})
        assert r["success"]
        J[on] = r["J_kg_m"]
    assert J[True] == pytest.approx(J[False], rel=1e-10)
