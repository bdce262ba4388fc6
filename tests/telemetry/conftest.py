"""Shared fixtures of the telemetry tests: a demo solve logged to both formats, the rerun CLI."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from logging_tools import open_sinks

from demo_solver import solve_demo
from telemetry_support import NAMES


@pytest.fixture
def logged(tmp_path):
    """A converged demo solve written to ``solve.mcap`` and ``solve.rrd``: (result, mcap, rrd)."""
    mcap, rrd = tmp_path / "solve.mcap", tmp_path / "solve.rrd"
    with open_sinks(mcap=mcap, rrd=rrd, name="test") as sink:
        res = solve_demo(sink, state_names=NAMES, guess_scale=3.0)
    assert res["success"]
    return res, mcap, rrd


@pytest.fixture(scope="session")
def rerun_cli(tmp_path_factory):
    """``run(*args) -> CompletedProcess`` for the rerun CLI with a temporary HOME."""
    exe = Path(sys.executable).with_name("rerun")
    exe = str(exe) if exe.exists() else shutil.which("rerun")
    if exe is None:
        pytest.skip("the rerun command-line tool is not installed")
    home = tmp_path_factory.mktemp("rerun_home")
    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home / ".config"),
           "XDG_DATA_HOME": str(home / ".local/share"), "RERUN_ANALYTICS": "0"}

    def run(*args):
        return subprocess.run([exe, *map(str, args)], env=env, capture_output=True, text=True, timeout=60)

    return run
