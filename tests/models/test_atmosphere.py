"""U.S. Standard Atmosphere 1976 against tabulated values, and layer-boundary continuity."""
import numpy as np
import pytest

from shooting.errors import InputError
from shooting.models import atmosphere as atm

# geometric altitude (m): (T K, p Pa), U.S. Standard Atmosphere 1976 tables
TABLE = {
    0: (288.150, 101325.0), 1000: (281.651, 8.9876e4), 5000: (255.676, 5.4048e4),
    10000: (223.252, 2.6500e4), 15000: (216.650, 1.2111e4), 20000: (216.650, 5.5293e3),
    25000: (221.552, 2.5492e3), 30000: (226.509, 1.1970e3), 40000: (250.350, 2.8714e2),
    50000: (270.650, 7.9779e1), 60000: (247.021, 2.1959e1), 70000: (219.585, 5.2209),
    80000: (198.639, 1.0524),
}


@pytest.mark.parametrize("h", sorted(TABLE))
def test_table_values(h):
    T, p, rho, a, _ = atm.atmosphere(float(h))
    T_ref, p_ref = TABLE[h]
    assert T == pytest.approx(T_ref, rel=1e-4)
    assert p == pytest.approx(p_ref, rel=1e-4)
    assert rho == pytest.approx(p / (atm.R_AIR * T), rel=1e-14)
    assert a == pytest.approx(np.sqrt(1.4 * atm.R_AIR * T), rel=1e-14)


def test_sea_level_density_and_sound_speed():
    _, _, rho, a, _ = atm.atmosphere(0.0)
    assert rho == pytest.approx(1.2250, rel=1e-4)
    assert a == pytest.approx(340.294, rel=1e-5)


def test_continuity_at_layer_boundaries():
    H = atm.H_BASE_GP_M[1:-1]
    h = atm.R0_GEOPOTENTIAL * H / (atm.R0_GEOPOTENTIAL - H)  # geometric altitude of each boundary
    eps = 1e-6
    lo = np.array(atm.atmosphere(h - eps)[:4])
    hi = np.array(atm.atmosphere(h + eps)[:4])
    assert np.all(np.abs(hi / lo - 1) < 1e-9)


def test_vectorized_equals_scalar():
    h = np.linspace(0, 86_000, 57)
    vec = atm.atmosphere(h)
    for i in (0, 13, 56):
        sc = atm.atmosphere(h[i])
        for v, s in zip(vec, sc):
            assert v[i] == s


def test_complex_step_derivative_of_density():
    h, dh = 42_000.0, 1e-30
    drho_cs = atm.atmosphere(h + 1j * dh)[2].imag / dh
    drho_fd = (atm.density(h + 1.0) - atm.density(h - 1.0)) / 2.0
    assert drho_cs == pytest.approx(drho_fd, rel=1e-6)


@pytest.mark.parametrize("h", [-1.0, 86_001.0, np.nan])
def test_out_of_range(h):
    with pytest.raises(InputError, match="altitude"):
        atm.atmosphere(h)
