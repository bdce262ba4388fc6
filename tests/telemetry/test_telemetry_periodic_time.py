"""A periodic orbit is logged against its physical time (t_s from 0 to the period), not scaled time."""
import numpy as np
import pytest

from logging_tools import load, open_sinks
from shooting.engine import solve_periodic


def _vdp(t, y, mu=1.0):
    return np.vstack([y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]])


@pytest.mark.parametrize("ext", ["mcap", "rrd"])
def test_van_der_pol_logged_in_seconds(tmp_path, ext):
    x = np.linspace(0.0, 6.6, 21)
    w = 2.0 * np.pi / 6.6
    y = np.vstack([2.0 * np.cos(w * x), -2.0 * w * np.sin(w * x)])
    path = tmp_path / f"vdp.{ext}"
    with open_sinks(**{ext: str(path)}, name="vdp") as sink:
        res = solve_periodic(_vdp, x, y, sinks=sink, state_names=["x", "v"], rtol=1e-10, atol=1e-12)
    assert res.success
    period = float(res.x[-1] - res.x[0])
    assert period == pytest.approx(6.6632868, rel=1e-6)
    run = load(str(path)).runs[-1]
    phys = run.final["physical"]
    t = np.asarray(phys["t_s"], float)
    assert t[0] == pytest.approx(0.0, abs=1e-12) and t[-1] == pytest.approx(period, rel=1e-12)
    # the states under their own names, the same orbit as the result's dense output
    np.testing.assert_allclose(np.asarray(phys["x"], float), res.sol(t)[0], atol=1e-8)
