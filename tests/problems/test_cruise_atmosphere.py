"""The C-infinity fit of the 1976 standard (shooting.models.smooth_atmosphere)."""
import numpy as np
import pytest

from shooting.errors import InputError
from shooting.models import ModelConfig
from shooting.models import atmosphere as std
from shooting.models import smooth_atmosphere as smooth
from shooting.models.dynamics import air


def test_within_half_percent_over_cruise_band():
    h = np.linspace(*smooth.CRUISE_BAND_M, 6001)
    a, b = std.atmosphere(h), smooth.atmosphere(h)
    for i, name in enumerate(["T", "p", "rho", "a"]):
        assert np.max(np.abs(b[i] / a[i] - 1.0)) < 5e-3, name


def test_equals_standard_away_from_corners():
    H = np.array([5e3, 15e3, 26e3, 40e3, 61e3, 78e3])  # mid-layer, >= 4 km from a corner
    h = std.R0_GEOPOTENTIAL * H / (std.R0_GEOPOTENTIAL - H)
    a, b = std.atmosphere(h), smooth.atmosphere(h)
    for i in range(4):
        np.testing.assert_allclose(b[i], a[i], rtol=2e-5)


def test_smooth_derivatives_complex_step_and_continuity():
    # the standard's dT/dh jumps at 47 km geopotential; the fit's is continuous and its
    # complex-step derivative of rho agrees with central differences
    H = 47_000.0
    h = std.R0_GEOPOTENTIAL * H / (std.R0_GEOPOTENTIAL - H)
    e = 1e-3
    jump_std = std.atmosphere(h + e)[4] - std.atmosphere(h - e)[4]
    jump_fit = smooth.atmosphere(h + e)[4] - smooth.atmosphere(h - e)[4]
    assert abs(jump_std) > 2e-3 and abs(jump_fit) < 1e-8
    hh = np.array([30e3, h, 51.4e3, 60e3])
    d = 1e-20
    cs = smooth.atmosphere(hh + 1j * d)
    fd = [(x - y) / 2.0 for x, y in zip(smooth.atmosphere(hh + 1.0), smooth.atmosphere(hh - 1.0))]
    for i in (1, 2, 3):
        np.testing.assert_allclose(cs[i].imag / d, fd[i], rtol=1e-6)
    np.testing.assert_allclose(cs[0].imag / d, cs[4].real, rtol=1e-12)  # dT/dh returned = d T / dh


def test_second_derivative_continuous_at_knots_and_corners():
    h = np.linspace(44e3, 56e3, 24001)  # 0.5 m spacing
    rho = smooth.atmosphere(h)[2]
    d2 = np.diff(np.log(rho), 2) / 0.25
    assert np.max(np.abs(np.diff(d2))) < 1e-3 * np.max(np.abs(d2))


def test_model_dispatch_and_bad_input():
    cfg = ModelConfig(atmosphere="smooth")
    rho, a, da = air(np.array([40e3, 50e3]), cfg)
    np.testing.assert_allclose(rho, smooth.atmosphere(np.array([40e3, 50e3]))[2])
    with pytest.raises(InputError):
        ModelConfig(atmosphere="polynomial")
    with pytest.raises(InputError):
        smooth.atmosphere(90e3)
