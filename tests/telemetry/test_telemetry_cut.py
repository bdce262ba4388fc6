"""A recording cut at any byte (a killed writer) is replayed up to its last complete record."""
from __future__ import annotations

import numpy as np
import pytest

from logging_tools import load
from logging_tools.errors import LogFileError
from logging_tools.replay import rrd_complete_prefix


def _offsets(size: int, seed: int, n: int = 20) -> list[int]:
    """``n`` distinct cut offsets in (0, size): a few in the header, the rest anywhere."""
    rng = np.random.default_rng(seed)
    picks = {1, 5, 11, 13}
    while len(picks) < n:
        picks.add(int(rng.integers(1, size)))
    return sorted(picks)


@pytest.mark.parametrize("fmt", ["mcap", "rrd"])
def test_cut_at_random_offsets_replays_a_prefix_with_a_warning(logged, tmp_path, capsys, fmt):
    from shooting.cli import main

    _, mcap, rrd = logged
    path = mcap if fmt == "mcap" else rrd
    full = load(path)
    data = path.read_bytes()
    for k, cut in enumerate(_offsets(len(data), seed=12 if fmt == "mcap" else 13)):
        part = tmp_path / f"cut{k}.{fmt}"
        part.write_bytes(data[:cut])
        rec = load(part)  # never raises on a cut file
        assert not rec.complete, cut
        assert rec.warning and "\n" not in rec.warning and str(part) in rec.warning
        if rec.runs:
            its = [r["iteration"] for r in rec.records]
            assert its == [r["iteration"] for r in full.records[: len(its)]], cut
            if rec.final is not None:
                assert rec.final["trajectory"]["y"].tobytes() == full.final["trajectory"]["y"].tobytes()
        code = main(["replay", str(part)])
        out = capsys.readouterr()
        assert code in (0, 2) and "Traceback" not in out.err, cut
        assert code == (0 if rec.runs else 2)
        assert len([line for line in out.err.splitlines() if line]) == 1  # one warning, or one error


def test_rrd_cut_inside_a_frame_keeps_the_frames_before_it(logged, tmp_path):
    _, _, rrd = logged
    data = rrd.read_bytes()
    good, frames, end = rrd_complete_prefix(data)
    assert end and good == len(data) and frames > 3
    half, frames_half, end_half = rrd_complete_prefix(data[: len(data) // 2])
    assert not end_half and 0 < half <= len(data) // 2 and frames_half < frames
    # the last frames hold the blueprint (sent at close): cut 7 bytes into the last one
    starts, pos = [], 12
    while True:
        kind, length = int.from_bytes(data[pos:pos + 8], "little"), int.from_bytes(data[pos + 8:pos + 16], "little")
        if kind == 0:
            break
        starts.append(pos)
        pos += 16 + length
    part = tmp_path / "late.rrd"
    part.write_bytes(data[: starts[-1] + 7])
    rec = load(part)
    assert not rec.complete and "incomplete rerun recording" in rec.warning
    assert rec.final is not None and rec.final["trajectory"]["y"].tobytes() == load(rrd).final["trajectory"]["y"].tobytes()
    assert "7 byte(s) of a partial frame" in rec.warning


def test_empty_and_foreign_files_still_raise(tmp_path):
    for content in (b"", b"RRF9 not rerun at all", b"PK\x03\x04zip"):
        p = tmp_path / "x.rrd"
        p.write_bytes(content)
        with pytest.raises(LogFileError):
            load(p)
