"""Telemetry events of solve_bvp, recorded by an in-test sink."""
import numpy as np

from shooting.engine import Status, Telemetry, solve_bvp

import engine_problems as ex


def test_events_of_a_converged_solve(sink):
    pr = ex.van_der_pol(1.0)
    res = solve_bvp(**pr.args(True), telemetry=Telemetry(sinks=[sink], state_names=["x", "v"], name="vdp",
                                                          trajectory=True))
    kinds = [k for k, _ in sink.events]
    assert kinds[0] == "start" and kinds[-1] == "finish"
    assert kinds.count("start") == 1 and kinds.count("finish") == 1
    info = sink.of("start")[0]
    assert info["solver"] == "shooting.solve_bvp"
    assert info["problem"]["n"] == 2 and info["problem"]["k"] == 1 and info["problem"]["name"] == "vdp"
    assert info["state_names"] == ["x", "v"]
    assert info["options"]["method"] == "newton"
    its = sink.of("iterate")
    assert len(its) == res.nfev == len(res.history)
    assert [r["iteration"] for r in its] == list(range(len(its)))
    for r in its:
        assert set(r) >= {"iteration", "residual_norm", "residual_norms", "step_norm", "wall_time_s",
                          "nodes", "p"}
        assert set(r["residual_norms"]) == {"continuity", "boundary"}
        n_nodes = r["nodes"]["x"].shape[0]
        assert r["nodes"]["y"].shape == (2, n_nodes)
        assert np.isclose(r["residual_norm"], np.hypot(*r["residual_norms"].values()))
        assert r["trajectory"]["y"].shape[0] == 2
    assert its[0]["step_norm"] is None
    assert np.diff([r["wall_time_s"] for r in its]).min() >= 0
    final = sink.of("finish")[0]
    assert final["status"] == 0 and final["success"] and final["niter"] == res.niter
    assert final["trajectory"]["y"].shape == (2, final["trajectory"]["x"].shape[0])
    assert np.array_equal(final["p"], res.p)


def test_finish_on_failure(sink):
    def fun(x, y):
        raise RuntimeError("model exploded")

    x = np.linspace(0, 1, 3)
    res = solve_bvp(fun, lambda ya, yb: np.array([ya[0], yb[0]]), x, np.zeros((2, 3)), sinks=sink)
    assert res.status == Status.EXCEPTION
    kinds = [k for k, _ in sink.events]
    assert kinds[0] == "start" and kinds[-1] == "finish"
    final = sink.of("finish")[0]
    assert final["status"] == Status.EXCEPTION and not final["success"] and "model exploded" in final["message"]


def test_several_sinks_get_the_same_stream(sink):
    from engine_support import RecordingSink

    other = RecordingSink()
    pr = ex.bratu(1.0)
    solve_bvp(**pr.args(False), sinks=[sink, other])
    assert [k for k, _ in sink.events] == [k for k, _ in other.events]


def test_interrupt_finishes_the_sink_and_propagates(sink):
    import pytest

    calls = {"n": 0}

    def fun(x, y):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return np.vstack([y[1], -y[0]])

    with pytest.raises(KeyboardInterrupt):
        solve_bvp(fun, lambda ya, yb: np.array([ya[0], yb[0] - 1.0]), np.linspace(0, 1, 4), np.zeros((2, 4)),
                  sinks=sink)
    kinds = [k for k, _ in sink.events]
    assert kinds[0] == "start" and kinds[-1] == "finish"
    assert sink.of("finish")[0]["status"] == -1
