"""Aerodynamic, propulsion and heating fits at hand-computed points (Eqs. 30-38)."""
import numpy as np
import pytest

from shooting.models import vehicle as veh
from shooting.models.config import ModelConfig


def test_lift_to_drag_check_of_model_md():
    # docs/model.md, "Angle of attack in degrees": alpha = 5.36 deg, M = 14.419 -> C_L = 0.0650,
    # K = 1.788, C_D = 0.01556, L/D = 4.179
    M, a = 14.419, 5.36
    CL = veh.lift_coefficient(M, a)
    CD = veh.drag_coefficient(M, a)
    assert CL == pytest.approx(0.0650, abs=1e-4)
    assert veh.induced_drag_factor(M) == pytest.approx(1.788, abs=1e-3)
    assert CD == pytest.approx(0.01556, abs=2e-5)
    assert CL / CD == pytest.approx(4.179, abs=1e-3)


def test_coefficients_hand_computed():
    # M = 10, alpha = 4 deg, computed by hand from Eqs. (32)-(35)
    M, a = 10.0, 4.0
    K = 1.85 * (1 - np.exp(-2.356))
    CL0 = np.arctan(90.0) / (20 * np.pi) - 0.035
    CLa = 0.057 * np.exp(-6.54) + 0.014
    assert veh.induced_drag_factor(M) == pytest.approx(K, rel=1e-15)
    assert veh.cl0(M) == pytest.approx(CL0, rel=1e-15)
    assert veh.cl_alpha_per_deg(M) == pytest.approx(CLa, rel=1e-15)
    CT = 15 * 9 ** 0.25 / 10 ** 1.15 * np.exp(-(10 ** 0.08) / 200 * (9 - 35 / 10 ** 0.6) ** 2)
    assert veh.thrust_coefficient_max(M, a) == pytest.approx(CT, rel=1e-14)
    CT_factor = 15 * 9 * 0.25 / 10 ** 1.15 * np.exp(-(10 ** 0.08) / 200 * (9 - 35 / 10 ** 0.6) ** 2)
    cfg = ModelConfig(thrust_prefactor="factor")
    assert veh.thrust_coefficient_max(M, a, cfg) == pytest.approx(CT_factor, rel=1e-14)


@pytest.mark.parametrize("pref", ["exponent", "factor"])
def test_thrust_coefficient_derivative(pref):
    cfg = ModelConfig(thrust_prefactor=pref)
    M, a = 14.8, np.array([-2.0, 3.0, 6.0, 12.0])
    d = veh.thrust_coefficient_max_dalpha(M, a, cfg)
    cs = veh.thrust_coefficient_max(M, a + 1e-30j, cfg).imag / 1e-30
    assert np.allclose(d, cs, rtol=1e-12)


def test_heating_rate_units():
    # 5.188e-8 sqrt(rho) V^3 with rho = 1e-3 kg/m^3, V = 5000 m/s
    assert veh.heating_rate_W_cm2(1e-3, 5000.0) == pytest.approx(5.188e-8 * np.sqrt(1e-3) * 5000.0 ** 3)


def test_gravity_laws():
    assert veh.gravity(0.0) == pytest.approx(9.80665)
    assert veh.gravity(6_371_000.0) == pytest.approx(9.80665 / 4)
    assert veh.gravity(40_000.0, ModelConfig(gravity="constant")) == 9.80665


def test_load_factor_level_unpowered():
    # lift equal to weight, no thrust, no drag: n = 1
    assert veh.load_factor(0.0, 0.0, 1000 * 9.80665, 5.0, 1000.0) == pytest.approx(1.0)
