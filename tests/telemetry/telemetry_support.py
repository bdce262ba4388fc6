"""Helpers of the telemetry tests (a uniquely named module: ``conftest`` is not importable reliably)."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

NAMES = ["h_m", "V_m_s", "gamma_rad", "α_rad", "throttle", "m_kg"]  # unicode on purpose


DEMO_SOLVER = Path(__file__).with_name("demo_solver.py")


def demo_process(tmp_path, *extra):
    """Start ``python demo_solver.py`` writing to tmp_path; return (proc, mcap, rrd, ready)."""
    mcap, rrd, ready = tmp_path / "run.mcap", tmp_path / "run.rrd", tmp_path / "ready"
    cmd = [sys.executable, str(DEMO_SOLVER), "--mcap", str(mcap), "--rrd", str(rrd),
           "--ready-file", str(ready), *map(str, extra)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=str(tmp_path))
    return proc, mcap, rrd, ready


def wait_for(path: Path, proc, timeout=30.0):
    """Wait until ``path`` exists (the demo writes it once an iterate is flushed)."""
    t0 = time.monotonic()
    while not path.exists():
        if proc.poll() is not None:
            raise AssertionError(f"demo exited early ({proc.returncode}): {proc.stderr.read()}")
        if time.monotonic() - t0 > timeout:
            proc.kill()
            raise AssertionError("demo did not become ready")
        time.sleep(0.02)
    return int(path.read_text())
