"""Altitude profiles (Eqs. 23, 41, 42), the throttle law and layer crossings."""
import numpy as np
import pytest

from shooting.errors import InputError
from shooting.problems.profiles import fourier_profile, harmonic_profile, layer_crossings, throttle

RF = 1_194_041.0


def _fd(f, r, d=1.0):
    return (f(r + d) - f(r - d)) / (2 * d)


@pytest.mark.parametrize("eta", [0.0, 1.809, -0.7])
def test_harmonic_profile_derivatives(eta):
    r = np.linspace(0.0, RF, 41)
    h, dh, d2h = harmonic_profile(r, 11256.0, 751.0, 45429.0, RF, eta)
    assert np.allclose(dh, _fd(lambda x: harmonic_profile(x, 11256.0, 751.0, 45429.0, RF, eta)[0], r, 10.0),
                       rtol=1e-7, atol=1e-12)
    assert np.allclose(d2h, _fd(lambda x: harmonic_profile(x, 11256.0, 751.0, 45429.0, RF, eta)[1], r, 10.0),
                       rtol=1e-6, atol=1e-16)
    assert h[0] == pytest.approx(45429.0 + 11256.0 + 751.0)
    assert h[-1] == pytest.approx(45429.0 + np.exp(-eta) * (11256.0 + 751.0))


def test_eq41_is_eq23_with_two_cosines():
    r = np.linspace(0.0, RF, 101)
    a = harmonic_profile(r, 8274.0, -753.0, 45284.0, RF)
    b = fourier_profile(r, 45284.0, [8274.0, -753.0, 0.0], [0.0, 0.0, 0.0], RF)
    for u, v in zip(a, b):
        assert np.allclose(u, v, rtol=1e-13, atol=1e-18)


def test_fourier_sine_terms_and_bad_shapes():
    r = np.linspace(0.0, RF, 33)
    h, dh, _ = fourier_profile(r, 4e4, [0.0], [1000.0], RF)
    assert np.allclose(h, 4e4 + 1000.0 * np.sin(2 * np.pi * r / RF))
    assert np.allclose(dh, 1000.0 * 2 * np.pi / RF * np.cos(2 * np.pi * r / RF))
    with pytest.raises(InputError):
        fourier_profile(r, 4e4, [1.0, 2.0], [1.0], RF)


def test_throttle_is_bang_bang():
    s = throttle([0.0, 1.0, 2.0, 3.0, 4.0], 1.0, 3.0)
    assert s.tolist() == [0.0, 1.0, 1.0, 1.0, 0.0]


def test_layer_crossings_found_exactly():
    P = np.array([[8274.0, -753.0, 45284.0, RF], [3000.0, 0.0, 40000.0, 0.9e6]])

    def prof(r):
        c = lambda i: P[:, i].reshape(-1, *([1] * (r.ndim - 1)))
        return harmonic_profile(r, c(0), c(1), c(2), c(3))
    roots, over = layer_crossings(prof, P[:, 3], [47000.0, 51000.0], max_crossings=6)
    assert not over.any()
    h = prof(roots)[0]
    n0 = np.sum(roots[0] < RF)
    assert n0 == 4  # the P1 profile crosses 47 km and 51 km twice each
    assert np.all(np.abs(np.sort(h[0, :n0]) - np.array([47000, 47000, 51000, 51000])) < 1e-6)
    assert np.all(roots[1] == 0.9e6)  # 37-43 km: no crossing, padded with r_f
