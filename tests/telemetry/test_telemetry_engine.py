"""End to end: shooting.engine.solve_bvp(..., telemetry=Telemetry(sinks=...)) writes both files;
replay agrees."""
from __future__ import annotations

import numpy as np
import pytest

from logging_tools import load, open_sinks

engine = pytest.importorskip("shooting.engine")

L = 20e3  # metres: the rerun range timeline is integer millimetres
LAM = 2.0  # Bratu parameter (two solutions for LAM < 3.51; Newton from 0 finds the lower)


def _bratu(x, y):
    return np.vstack([y[1], -LAM / L**2 * np.exp(y[0])])


def _bc(ya, yb):
    return np.array([ya[0], yb[0]])


def _solve(sink, **kw):
    x = np.linspace(0.0, L, 7)
    telemetry = engine.Telemetry(sinks=sink, trajectory=True, state_names=["u", "du_dx"],
                                 x_name="range_m", name="bratu")
    return engine.solve_bvp(_bratu, _bc, x, np.zeros((2, x.size)), telemetry=telemetry, **kw)


def test_solve_bvp_logs_replay_identically(tmp_path, rerun_cli):
    mcap, rrd = tmp_path / "b.mcap", tmp_path / "b.rrd"
    with open_sinks(mcap=mcap, rrd=rrd, name="e2e") as sink:
        res = _solve(sink)
    assert res.success
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    a, b = load(mcap), load(rrd)
    assert a.complete and b.complete
    assert len(a.records) == len(b.records) == res.nfev
    assert a.final["status"] == b.final["status"] == res.status == 0
    for rec in (a, b):
        assert rec.final["nodes"]["y"].tobytes() == np.asarray(res.y, float).tobytes()
        assert rec.final["nodes"]["x"].tobytes() == np.asarray(res.x, float).tobytes()
        assert rec.config["problem"]["name"] == "bratu" and rec.config["x_name"] == "range_m"
        assert np.array_equal(rec.final["trajectory"]["u"], rec.final["trajectory"]["y"][0])
    assert a.final["trajectory"]["y"].tobytes() == b.final["trajectory"]["y"].tobytes()
    hist = np.array([h["residual_norm"] for h in res.history])
    assert np.array_equal(a.iterations["residual_norm"], hist, equal_nan=True)


def test_non_converged_solve_bvp_still_writes_valid_logs(tmp_path, rerun_cli):
    mcap, rrd = tmp_path / "f.mcap", tmp_path / "f.rrd"
    with open_sinks(mcap=mcap, rrd=rrd) as sink:
        res = _solve(sink, max_iter=1, refine=False)
    assert not res.success
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    for path in (mcap, rrd):
        rec = load(path)
        assert rec.complete and rec.final["success"] is False and rec.final["status"] == res.status
        assert rec.final["message"] == res.message and len(rec.records) == res.nfev
