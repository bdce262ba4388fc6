"""Every path finishes the files: failed solve, exception, SIGKILL (recovery), SIGTERM, SIGINT."""
from __future__ import annotations

import json
import os
import signal

import pytest

from logging_tools import McapSink, Terminated, load, load_mcap, open_sinks
from logging_tools import _signals
from logging_tools.schemas import validate

from demo_solver import solve_demo
from telemetry_support import demo_process, wait_for


def _assert_valid_mcap(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary() is not None  # finished: summary and footer present
        for schema, _, message in reader.iter_messages(log_time_order=False):
            validate(json.loads(message.data), json.loads(schema.data))


def test_failed_solve_writes_complete_valid_logs(tmp_path, rerun_cli):
    mcap, rrd = tmp_path / "f.mcap", tmp_path / "f.rrd"
    with open_sinks(mcap=mcap, rrd=rrd) as sink:
        res = solve_demo(sink, tol=0.0, max_iter=4)
    assert res["status"] == 1 and not res["success"]
    _assert_valid_mcap(mcap)
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    for path in (mcap, rrd):
        rec = load(path)
        assert rec.complete and len(rec.records) == 4
        assert rec.final["status"] == 1 and rec.final["success"] is False
        assert "max_iter" in rec.final["message"]
        assert ("warning", res["message"]) in rec.runs[0].logs


def test_exception_without_finish_is_recorded_as_aborted(tmp_path, rerun_cli):
    mcap, rrd = tmp_path / "e.mcap", tmp_path / "e.rrd"
    with pytest.raises(ZeroDivisionError):
        with open_sinks(mcap=mcap, rrd=rrd) as sink:
            sink.start({"solver": "broken", "problem": {"name": "p"}, "options": {}, "model": None,
                        "state_names": ["a"], "x_name": "range_m"})
            sink.iterate({"iteration": 0, "residual_norm": float("nan"), "residual_norms": {},
                          "step_norm": None, "wall_time_s": 0.0})
            1 / 0
    _assert_valid_mcap(mcap)
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    for path in (mcap, rrd):
        fin = load(path).final
        assert fin["status"] is None and fin["success"] is False
        assert "ZeroDivisionError" in fin["message"] and fin["message"].startswith("aborted")
        assert load(path).iterations["residual_norm"][0] != load(path).iterations["residual_norm"][0]


def test_solver_exception_that_finishes_itself(tmp_path):
    path = tmp_path / "x.mcap"
    with pytest.raises(RuntimeError, match="requested"):
        solve_demo(McapSink(path), raise_at=2)
    rec = load_mcap(path)
    assert rec.complete and rec.final["status"] == -1 and len(rec.records) == 3


def test_several_solves_in_one_file_are_runs(tmp_path):
    mcap, rrd = tmp_path / "m.mcap", tmp_path / "m.rrd"
    with open_sinks(mcap=mcap, rrd=rrd) as sink:
        a = solve_demo(sink)
        b = solve_demo(sink, n=4, guess_scale=2.0)
    for path in (mcap, rrd):
        rec = load(path)
        assert [r.index for r in rec.runs] == [0, 1]
        assert rec.runs[0].final["trajectory"]["y"].tobytes() == a["trajectory"]["y"].tobytes()
        assert rec.final["trajectory"]["y"].tobytes() == b["trajectory"]["y"].tobytes()
        assert rec.runs[1].config["problem"]["n"] == 4


def test_sigkill_mid_run_leaves_recoverable_iterates(tmp_path):
    proc, mcap, rrd, ready = demo_process(tmp_path, "--tol", 0, "--max-iter", 400, "--delay", 0.02,
                                          "--ready-after", 3)
    flushed = wait_for(ready, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    rec = load_mcap(mcap)
    assert not rec.complete and rec.final is None
    its = [r["iteration"] for r in rec.records]
    assert its == list(range(len(its))) and its[-1] >= flushed  # nothing flushed is lost
    assert "truncated" in rec.warning and "no final record" in rec.warning
    # the same file through the CLI: a warning, exit code 0
    from shooting.cli import main

    assert main(["replay", str(mcap), "--json"]) == 0
    # the rerun recording of a killed writer has no footer: read what is there, say so
    from logging_tools.errors import LogFileError

    try:
        part = load(rrd)
    except LogFileError as exc:  # killed before rerun's batcher wrote anything
        assert str(rrd) in str(exc)
    else:
        assert not part.complete and "no footer" in part.warning


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_finishes_both_files(tmp_path, rerun_cli, sig, code):
    proc, mcap, rrd, ready = demo_process(tmp_path, "--tol", 0, "--max-iter", 400, "--delay", 0.02,
                                          "--ready-after", 2)
    wait_for(ready, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == code, err
    _assert_valid_mcap(mcap)
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    name = "SIGTERM" if sig == signal.SIGTERM else "SIGINT"
    for path in (mcap, rrd):
        rec = load(path)
        assert rec.complete and len(rec.records) >= 3
        # the demo catches the exception, finishes with DemoStatus.RAISED (-1); the files stay valid
        assert rec.final["success"] is False
    assert name in err or "interrupted" in err


def test_signal_during_a_write_is_held_until_it_is_done():
    state = _signals.state
    with pytest.raises(Terminated) as info:
        with _signals.critical():
            _signals.handler(signal.SIGTERM, None)  # arrives mid-write: held
            assert state.pending == signal.SIGTERM
    assert info.value.code == 143 and state.pending is None
    with pytest.raises(KeyboardInterrupt):
        _signals.handler(signal.SIGINT, None)  # no write in progress: raised at once


def test_open_sinks_restores_handlers_and_raises_a_held_signal(tmp_path):
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Terminated):
        with open_sinks(mcap=tmp_path / "s.mcap") as sink:
            assert signal.getsignal(signal.SIGTERM) is _signals.handler
            sink.start({"solver": "s"})
            os.kill(os.getpid(), signal.SIGTERM)
            sink.iterate({"iteration": 0, "residual_norm": 1.0})  # never reached
    assert signal.getsignal(signal.SIGTERM) is before
    rec = load_mcap(tmp_path / "s.mcap")
    fin = rec.final
    assert "SIGTERM" in fin["message"] and fin["status"] == -1  # one interrupted status, as the engine's
    assert any(lv == "warning" and "interrupted" in t for lv, t in rec.runs[0].logs)
