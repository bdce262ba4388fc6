"""Range-means: the integral over range divided by the range, never the mean of the samples."""
import numpy as np
import pytest

from shooting.problems.averages import range_integral, range_mean

#: three arcs of unequal length (km), as P1's coast/burn/coast (618, 336, 240 km)
ARCS_KM = (618.0, 336.0, 240.0)


def _arc_grid(per_arc=400):
    """The histories' layout: ``per_arc`` samples on each arc, the switching points repeated."""
    edges = np.concatenate([[0.0], np.cumsum(ARCS_KM)]) * 1e3
    r = np.concatenate([np.linspace(a, b, per_arc) for a, b in zip(edges[:-1], edges[1:])])
    arc = np.repeat(np.arange(len(ARCS_KM)), per_arc)
    return edges, r, arc


def test_piecewise_constant_on_unequal_arcs_is_length_weighted():
    edges, r, arc = _arc_grid()
    values = np.array([14.5, 15.2, 14.9])  # one Mach number per arc
    f = values[arc]
    exact = float(np.dot(values, np.diff(edges)) / edges[-1])  # closed form: length-weighted
    assert range_mean(r, f, arc) == pytest.approx(exact, rel=1e-14)
    assert range_mean(r, f) == pytest.approx(exact, rel=1e-14)  # breaks found from the repeated points
    # the mean of the samples weights every arc equally: it is wrong by far more than the tolerance
    assert abs(np.mean(f) - exact) > 1e-2


def test_smooth_quantity_closed_form():
    edges, r, arc = _arc_grid()
    L = edges[-1]
    f = 14.8 + 0.3 * np.cos(2 * np.pi * r / L) + 0.1 * (r / L) ** 2  # mean = 14.8 + 0.1/3
    assert range_mean(r, f, arc) == pytest.approx(14.8 + 0.1 / 3.0, abs=1e-10)
    assert range_integral(r, f, arc) == pytest.approx((14.8 + 0.1 / 3.0) * L, rel=1e-11)


def test_unlabelled_gap_and_bad_input():
    r = np.array([0.0, 1.0, 2.0, 4.0])
    assert range_mean(r, np.array([1.0, 1.0, 1.0, 1.0]), [0, 0, 0, 1]) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        range_mean([1.0, 1.0], [2.0, 2.0])
    with pytest.raises(ValueError):
        range_mean([0.0, 1.0], [2.0])
