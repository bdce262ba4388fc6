"""add_log_arguments / open_sinks options, and `shooting replay`."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from logging_tools import LogTee, NullSink, add_log_arguments, default_log_paths, load, open_sinks
from shooting.cli import main
from logging_tools.errors import LogFileError

from telemetry_support import NAMES


def test_add_log_arguments_defaults_and_none():
    p = argparse.ArgumentParser()
    add_log_arguments(p, *default_log_paths("table5"))
    args = p.parse_args([])
    assert (Path(args.mcap), Path(args.rrd)) == (Path("runs/out/table5.mcap"), Path("runs/out/table5.rrd"))
    args = p.parse_args(["--mcap", "x.mcap", "--rrd", "none"])
    assert args.mcap == "x.mcap" and args.rrd == "none"
    q = argparse.ArgumentParser()
    add_log_arguments(q)
    assert q.parse_args([]).mcap is None and q.parse_args([]).rrd is None
    assert "--mcap FILE" in q.format_help() and "--rrd FILE" in q.format_help()


def test_open_sinks_kinds(tmp_path):
    with open_sinks() as s:
        assert isinstance(s, NullSink)
    with open_sinks(mcap="none", rrd="") as s:
        assert isinstance(s, NullSink)
    extra = NullSink()
    with open_sinks(extra_sinks=[extra]) as s:
        assert s is extra
    with open_sinks(mcap=tmp_path / "deep/dir/a.mcap") as s:  # parent directories are made
        assert isinstance(s, LogTee) and set(s.files) == {"mcap"}
    assert (tmp_path / "deep/dir/a.mcap").stat().st_size > 0
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(LogFileError, match=r"^--rrd: cannot write"):
        with open_sinks(mcap=tmp_path / "ok.mcap", rrd=blocker / "x.rrd"):
            pass
    assert load(tmp_path / "ok.mcap").complete  # the file opened first was finished


def test_replay_text_json_and_plots(logged, tmp_path, capsys):
    res, mcap, rrd = logged
    assert main(["replay", str(mcap)]) == 0
    out = capsys.readouterr().out
    assert "complete" in out and "residual_norm" in out and "status 0 (success)" in out
    for name in NAMES:
        assert name in out
    assert main(["replay", str(rrd), "--json", "--plot", str(tmp_path / "plots")]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert {"iterations", "final", "metadata"} <= set(obj)
    assert obj["iterations"][0]["iteration"] == 0 and "residual_norm" in obj["iterations"][0]
    assert obj["final"]["status"] == 0 and obj["final"]["success"] is True
    traj = obj["final"]["trajectory"]
    assert traj["x"] == res["trajectory"]["x"].tolist()
    assert np.array_equal(traj[NAMES[2]], res["trajectory"]["y"][2])  # exact through JSON floats
    assert obj["metadata"]["state_names"] == NAMES and obj["metadata"]["problem"]["name"] == "duffing_demo"
    assert obj["metadata"]["package"]["version"]
    pngs = sorted(Path(p).name for p in obj["plots"])
    assert pngs == ["solve_controls.png", "solve_convergence.png", "solve_trajectory.png"]  # throttle: a control
    for p in obj["plots"]:
        assert Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("content", [None, b"", b"not telemetry at all", b"\x89MCAP0\r\n\x01"])
def test_replay_bad_file_is_one_line_exit_2(tmp_path, capsys, content):
    path = tmp_path / "bad.mcap"
    if content is not None:
        path.write_bytes(content)
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and str(path) in err and err.startswith("shooting replay: error:")
