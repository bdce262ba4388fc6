"""Equations of motion (Eqs. 24-27) and the inverse dynamics of a prescribed h(r)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shooting.models.config import ModelConfig
from shooting.models.dynamics import alpha_for_lift, eom_range_M, eom_range_V, inverse_dynamics

CFG = ModelConfig()
HC, HA, HB, RF = 45_000.0, 8_000.0, -700.0, 1_194_041.0
W = 2 * np.pi / RF


def profile(r):
    h = HC + HA * np.cos(W * r) + HB * np.cos(2 * W * r)
    dh = -HA * W * np.sin(W * r) - 2 * HB * W * np.sin(2 * W * r)
    d2h = -HA * W ** 2 * np.cos(W * r) - 4 * HB * W ** 2 * np.cos(2 * W * r)
    return h, dh, d2h


def test_inverse_dynamics_round_trip():
    """Forward-integrate Eqs. (24)-(27) with the recovered alpha: h(r), gamma(r) come back."""
    s = 0.4

    def rhs(r, y):
        h_p, dh, d2h = profile(r)
        alpha, _, _, ok, _ = inverse_dynamics(h_p, dh, d2h, y[1], y[3], s, CFG)
        assert ok
        return np.array(eom_range_V(y[0], y[1], y[2], y[3], alpha, s, CFG))

    h0, dh0, d2h0 = profile(0.0)
    _, g0, _, _, _ = inverse_dynamics(h0, dh0, d2h0, 4800.0, 89_930.0, s, CFG)
    r_end = 300_000.0
    sol = solve_ivp(rhs, (0, r_end), [h0, 4800.0, float(g0), 89_930.0], method="DOP853",
                    rtol=1e-13, atol=[1e-9, 1e-10, 1e-15, 1e-9], dense_output=True)
    assert sol.success
    r = np.linspace(0, r_end, 31)
    h_p, dh, d2h = profile(r)
    y = sol.sol(r)
    gam_p = np.arctan(dh / (1 + h_p / CFG.R0_m))
    assert np.max(np.abs(y[0] / h_p - 1)) < 1e-8
    assert np.max(np.abs(y[2] - gam_p)) < 1e-8 * np.max(np.abs(gam_p))


def test_alpha_for_lift_solves_equation():
    F = np.array([4e5, 6e5, 8e5])
    q = 7000.0
    al, ok = alpha_for_lift(F, q, 14.8, 1.0, CFG)
    assert ok.all()
    from shooting.models.vehicle import lift_coefficient, thrust_coefficient_max
    res = q * 250 * lift_coefficient(14.8, al) + q * 9.02 * thrust_coefficient_max(14.8, al) * np.sin(np.deg2rad(al)) - F
    assert np.max(np.abs(res / F)) < 1e-12


def test_alpha_for_lift_reports_failure():
    al, ok = alpha_for_lift(1e12, 100.0, 14.8, 0.0, CFG)  # far more lift than any alpha gives
    assert not ok


def test_mach_equation_consistent_is_derivative_of_V_over_a():
    """dM/dr (consistent) equals d(V/a(h))/dr from the V-form; 'printed' differs by the da/dh term."""
    from shooting.models.dynamics import air
    h, V, gam, m, al, s = 44_000.0, 4800.0, 0.02, 89_930.0, 6.0, 1.0
    dh, dV, dg, dm = eom_range_V(h, V, gam, m, al, s, CFG)
    rho, a, da = air(h, CFG)
    dM = eom_range_M(h, V / a, gam, m, al, s, CFG)[1]
    assert dM == pytest.approx(dV / a - V / a ** 2 * da * dh, rel=1e-13)
    dMp = eom_range_M(h, V / a, gam, m, al, s, CFG.replace(mach_equation="printed"))[1]
    assert dMp == pytest.approx(dV / a, rel=1e-13)
    assert abs(dMp - dM) > 1e-3 * abs(dM)


def test_eom_level_circular_orbit_speed():
    """No thrust, zero lift, orbital speed at gamma = 0: dgamma/dr = -g/V^2 + 1/(R0+h) = 0."""
    from shooting.models.dynamics import air
    from shooting.models.vehicle import cl0, cl_alpha_per_deg
    h = 40_000.0
    g = 9.80665 * (CFG.R0_m / (CFG.R0_m + h)) ** 2
    V = np.sqrt(g * (CFG.R0_m + h))
    M = V / air(h, CFG)[1]
    a0 = -cl0(M) / cl_alpha_per_deg(M)  # zero lift
    dgam = eom_range_V(h, V, 0.0, 1000.0, a0, 0.0, CFG)[2]
    assert abs(dgam) * (CFG.R0_m + h) < 1e-12


def test_alpha_for_lift_batch_equals_one_by_one():
    """Each element iterates on its own: a batch member does not depend on its neighbours."""
    F = np.array([3e5, 5e5, 9e5, 2e5])
    q = np.array([6000.0, 7000.0, 9000.0, 5000.0])
    al, _ = alpha_for_lift(F, q, 14.8, 1.0, CFG)
    for i in range(len(F)):
        ai, _ = alpha_for_lift(F[i], q[i], 14.8, 1.0, CFG)
        assert ai == al[i]
