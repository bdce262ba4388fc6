"""rerun sink: read back through rerun.chunk.RrdReader, `rerun rrd verify`, replay equals MCAP."""
from __future__ import annotations

import numpy as np
import rerun as rr
from rerun.chunk import RrdReader

from logging_tools import RerunSink, load, load_mcap, load_rrd
from logging_tools.rerun_sink import x_timeline

from demo_solver import solve_demo
from telemetry_support import NAMES


def _chunks(path):
    by_entity = {}
    for ch in RrdReader(path).stream().to_chunks():
        by_entity.setdefault(ch.entity_path, []).append(ch)
    return by_entity


def _column(chunks, name, static=False):
    """The values of column ``name`` over the (non-)static chunks of an entity."""
    out = []
    for ch in chunks:
        if ch.is_static != static:
            continue
        rb = ch.to_record_batch()
        out += rb.column(rb.schema.names.index(name)).to_pylist()
    return out


P = "/duffing_demo"  # entity prefix of the demo's run: its label


def test_round_trip_through_rrd_reader(logged):
    res, _, rrd = logged
    chunks = _chunks(rrd)
    reader = RrdReader(rrd)
    assert len(reader.recordings()) == 1 and reader.recordings()[0].application_id == "test"
    assert reader.blueprints(), "a default blueprint is stored"
    # final trajectory: Scalars against the range timeline in millimetres, one entity per state name
    x = res["trajectory"]["x"]
    for i, name in enumerate(NAMES):
        ent = f"{P}/trajectory/{rr.escape_entity_path_part(name)}/final"
        assert ent in chunks, sorted(chunks)
        vals = np.array([v[0] for v in _column(chunks[ent], "Scalars:scalars")])
        rng = np.array(_column(chunks[ent], "range_mm"))
        order = np.argsort(rng, kind="stable")
        assert np.array_equal(vals[order], res["trajectory"]["y"][i])
        assert np.array_equal(rng[order], np.rint(x * 1e3).astype(np.int64))
        assert all(ch.timeline_names == ["range_mm"] for ch in chunks[ent] if not ch.is_static)
        seed = f"{P}/trajectory/{rr.escape_entity_path_part(name)}/seed"
        assert seed in chunks  # the first iterate's states, always
    assert f"{P}/trajectory/energy/final" in chunks  # a further named array of the trajectory
    # residual norms against the iteration timeline: one batch per iterate, series named once
    rec = load_mcap(logged[1])
    conv = chunks[f"{P}/convergence"]
    its = np.array(_column(conv, "iteration"))
    vals = np.array(_column(conv, "Scalars:scalars"))  # (N, 1 + blocks + 1)
    assert sorted(its) == [r["iteration"] for r in rec.records]
    vals = vals[np.argsort(its)]
    assert np.allclose(vals[:, 0], np.log10(rec.iterations["residual_norm"]))
    assert np.allclose(vals[:, 1], np.log10(rec.iterations["residual_norms"]["continuity"]), equal_nan=True)
    assert np.isnan(vals[0, -1]) and np.allclose(vals[1:, -1], np.log10(rec.iterations["step_norm"][1:]))
    names = _column(conv, "SeriesLines:names", static=True)
    assert names[0][0] == "log10 residual norm ‖F‖₂" and len(names[0]) == vals.shape[1]
    colors = _column(conv, "SeriesLines:colors", static=True)[0]
    assert len(set(colors)) == len(colors)  # distinct colours
    # by default no per-iterate trajectories in the recording (the MCAP file has them)
    assert not any("/iter_" in e for e in chunks)
    texts = [t[0] for t in _column(chunks[f"{P}/log"], "TextLog:text")]
    assert res["message"] in texts
    assert f"{P}/metadata" in chunks and f"{P}/solver/config" in chunks and f"{P}/convergence_bars" in chunks


def test_rerun_rrd_verify_passes(logged, rerun_cli):
    _, _, rrd = logged
    out = rerun_cli("rrd", "verify", rrd)
    assert out.returncode == 0, out.stderr
    assert "without error" in out.stdout + out.stderr


def test_replay_of_both_files_agrees(logged):
    res, mcap, rrd = logged
    a, b = load(mcap), load(rrd)
    assert (a.format, b.format) == ("mcap", "rrd")
    assert len(a.records) == len(b.records) == len(load_rrd(rrd).iterations["iteration"])
    for key in ("iteration", "residual_norm", "step_norm", "wall_time_s"):
        assert np.array_equal(a.iterations[key], b.iterations[key], equal_nan=True), key
    for key in ("status", "success", "message", "niter"):
        assert a.final[key] == b.final[key]
    for k, v in a.final["trajectory"].items():
        assert v.tobytes() == b.final["trajectory"][k].tobytes(), k
    assert b.final["trajectory"]["y"].tobytes() == res["trajectory"]["y"].tobytes()
    assert a.config["state_names"] == b.config["state_names"] == NAMES
    assert a.metadata["package"]["version"] == b.metadata["package"]["version"]


def test_direct_sink_iterate_trajectories_and_timelines(tmp_path, rerun_cli):
    path = tmp_path / "direct.rrd"
    sink = RerunSink(path, iterate_trajectories=True, flush_interval_s=0.0)
    res = solve_demo(sink, max_iter=2)  # not converged: status 1
    assert sink.closed and res["status"] == 1
    assert rerun_cli("rrd", "verify", path).returncode == 0
    chunks = _chunks(path)
    iters = sorted(e for e in chunks if e.startswith(f"{P}/trajectory/y0/iter_"))
    assert iters == [f"{P}/trajectory/y0/iter_0000", f"{P}/trajectory/y0/iter_0001"]
    vals = np.array([v[0] for v in _column(chunks[iters[1]], "Scalars:scalars")])
    assert vals.size == 501
    got = load_rrd(path)
    assert got.final["status"] == 1 and got.final["success"] is False
    assert x_timeline("range_m") == ("range_mm", "millimetres")
    assert x_timeline("t_s") == ("t", "seconds") and x_timeline("tau_rad") == ("tau_rad", "index")


def test_scaled_x_with_range_m_uses_metres(tmp_path):
    """A problem whose x is scaled (tau = r / r_f) gives its range in metres as ``range_m``: the
    range timeline has millimetre resolution."""
    path = tmp_path / "scaled.rrd"
    tau = np.linspace(0.0, 1.0, 11)
    traj = {"x": tau, "y": np.vstack([np.sin(tau), np.cos(tau)]), "range_m": 5e5 * tau, "Mach": 8 + tau}
    sink = RerunSink(path)
    sink.start({"solver": "s", "problem": {"name": "scaled"}, "state_names": ["h~", "V~"],
                "x_name": "tau (r / r_f)"})
    sink.iterate({"iteration": 0, "residual_norm": 1.0})
    sink.finish({"status": 0, "success": True, "message": "ok", "niter": 1, "trajectory": traj})
    chunks = _chunks(path)
    assert "/scaled/trajectory/range_m/final" not in chunks  # the index, not a series
    for name in ("h~", "Mach"):
        ent = f"/scaled/trajectory/{rr.escape_entity_path_part(name)}/final"
        assert np.array_equal(np.sort(_column(chunks[ent], "range_mm")), np.rint(5e8 * tau).astype(np.int64))
    fin = load_rrd(path).final["trajectory"]
    assert fin["range_m"].tobytes() == traj["range_m"].tobytes() and np.array_equal(fin["h~"], traj["y"][0])


def test_blueprint_opens_on_range_with_a_tab_per_run(tmp_path):
    from logging_tools.blueprint import layout_blueprint

    path = tmp_path / "two.rrd"
    sink = RerunSink(path, close_on_finish=False)
    solve_demo(sink, max_iter=3)
    solve_demo(sink, max_iter=3)  # same label twice: its own tab and prefix
    runs = sink._runs
    sink.close()
    assert [r["prefix"] for r in runs] == ["duffing_demo", "duffing_demo_2"]
    bp = layout_blueprint(runs)
    assert bp.time_panel.timeline == "range_mm"  # trajectories show at once
    tabs = bp.root_container.contents
    assert [t.name for t in tabs] == ["duffing_demo", "duffing_demo (2)"]
    inner = [v.name for v in tabs[0].contents]
    assert inner[0].startswith("Trajectory (timeline: range_mm)") and "Convergence (timeline: iteration)" in inner
    chunks = _chunks(path)
    assert "/duffing_demo_2/convergence" in chunks and "/duffing_demo/counts" not in chunks


def test_states_on_other_points_than_the_physical_trajectory(tmp_path, recwarn):
    """A chain logs its stacked arcs' states (n arcs, m) beside a physical trajectory over all
    arcs (n m points): the states get their own index, nothing is dropped or warned about."""
    path = tmp_path / "stacked.rrd"
    sigma = np.linspace(0.0, 1.0, 6)
    y = np.vstack([np.sin(sigma), np.cos(sigma), sigma, 2 * sigma])  # two arcs of two states, stacked
    r_km = np.concatenate([400.0 * sigma, 400.0 + 600.0 * sigma])  # 12 physical points
    sink = RerunSink(path)
    sink.start({"solver": "s", "problem": {"name": "stacked"}, "state_names": ["a0", "a1", "b0", "b1"],
                "x_name": "sigma (fraction of each arc)"})
    sink.iterate({"iteration": 0, "residual_norm": 1.0})
    sink.finish({"status": 0, "success": True, "message": "ok", "niter": 1,
                 "trajectory": {"x": sigma, "y": y},
                 "physical": {"range_km": r_km, "mach": 15.0 + 0.0 * r_km}})
    assert sink._runs[-1]["timeline"] == "range_mm" or sink._runs[-1]["timeline"].startswith("range")
    assert not [w for w in recwarn.list if "send_columns" in str(w.message)]
    chunks = _chunks(path)
    mach = np.array([v[0] for v in _column(chunks["/stacked/trajectory/mach/final"], "Scalars:scalars")])
    assert mach.size == 12
    b1 = np.array([v[0] for v in _column(chunks["/stacked/states/b1/final"], "Scalars:scalars")])
    assert np.array_equal(np.sort(b1), np.sort(2 * sigma))
