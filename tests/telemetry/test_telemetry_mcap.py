"""MCAP sink: CRC-validated round trip, schemas, metadata, chunking, truncation recovery."""
from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

import shooting
from logging_tools import McapSink, load_mcap
from logging_tools.provenance import git_revision
from logging_tools.schemas import TOPICS, validate

from demo_solver import solve_demo
from telemetry_support import NAMES


def test_round_trip_with_crc_validation_and_schemas(logged):
    res, path, _ = logged
    counts = {t: 0 for t in TOPICS}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count > 0
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            assert TOPICS[channel.topic] == schema.name
            validate(json.loads(message.data), json.loads(schema.data))  # the schema stored in the file
            counts[channel.topic] += 1
    rec = load_mcap(path)
    assert rec.complete and rec.warning is None
    n = len(rec.records)
    assert counts["/solver/iterate"] == n >= 5 and counts["/solver/config"] == counts["/solver/final"] == 1
    assert counts["/solver/trajectory"] == len(rec.runs[0].trajectories) > 0
    assert counts["/log"] >= 1


def test_final_trajectory_is_bit_for_bit(logged):
    res, path, _ = logged
    fin = load_mcap(path).final
    assert fin["status"] == res["status"] == 0 and fin["success"] is True
    assert fin["message"] == res["message"] and fin["niter"] == res["niter"]
    for key in ("trajectory", "nodes"):
        for k in ("x", "y"):
            got, want = fin[key][k], res[key][k]
            assert got.dtype == np.float64 and got.shape == want.shape
            assert got.tobytes() == want.tobytes()
    assert fin["trajectory"]["energy"].tobytes() == res["trajectory"]["energy"].tobytes()
    for i, name in enumerate(NAMES):  # named views of y
        assert np.array_equal(fin["trajectory"][name], res["trajectory"]["y"][i])
    assert fin["residual_norm"] == res["residual_norm"]


def test_iterates_match_what_the_solver_emitted(tmp_path):
    seen = []

    class Capture:
        def start(self, info): pass
        def log(self, level, text): pass
        def finish(self, final): pass
        def iterate(self, record): seen.append(dict(record))

    path = tmp_path / "a.mcap"
    solve_demo([McapSink(path), Capture()], guess_scale=3.0)
    rec = load_mcap(path)
    assert [r["iteration"] for r in rec.records] == [r["iteration"] for r in seen]
    it = rec.iterations
    assert it["residual_norm"].tolist() == [r["residual_norm"] for r in seen]
    assert it["iteration"].dtype == np.int64
    assert np.isnan(it["step_norm"][0]) and seen[0]["step_norm"] is None
    with_nodes = [r for r in seen if "nodes" in r]
    for r in with_nodes:
        got = rec.runs[0].trajectories[r["iteration"]]
        assert got["nodes"]["y"].tobytes() == r["nodes"]["y"].tobytes()
        assert got["trajectory"]["y"].tobytes() == r["trajectory"]["y"].tobytes()
    blocks = it["residual_norms"]
    assert set(blocks) == {"continuity", "boundary"}
    line_search = [i for i, r in enumerate(seen) if r.get("line_search")]
    assert all(np.isnan(blocks["continuity"][i]) for i in line_search)


def test_metadata_records_and_zstd_chunks_flushed_every_iterate(logged):
    _, path, _ = logged
    rec = load_mcap(path)
    pkg = rec.metadata["package"]
    assert pkg["version"] == shooting.__version__
    rev, _ = git_revision()
    assert pkg["git_revision"] == (rev or "")
    run0 = rec.metadata["runs"][0]
    assert set(run0) >= {"solver", "problem", "options", "model", "result"}
    assert run0["problem"]["name"] == "duffing_demo" and json.loads(run0["problem"]["n"]) == 6
    assert run0["result"]["success"] == "true"
    assert rec.config["state_names"] == NAMES and rec.config["version"] == shooting.__version__
    with open(path, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert {c.compression for c in chunks} == {"zstd"}
    assert len(chunks) >= len(rec.records) + 2  # config, one per iterate, final


def _cut(src, dst, n):
    dst.write_bytes(src.read_bytes()[:n])
    return dst


def test_truncated_file_is_read_to_the_last_complete_chunk(logged, tmp_path):
    _, path, _ = logged
    full = load_mcap(path)
    with open(path, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    data = path.read_bytes()
    # the offset of every chunk record, from the raw bytes (opcode 0x06, then its length)
    offsets, pos = [], 8
    while pos < len(data):
        op, ln = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        if op == 0x06:
            offsets.append(pos)
        if op == 0x02:
            break
        pos += 9 + ln
    assert len(offsets) == len(chunks)
    # cut inside the 4th iterate chunk: config chunk + 3 iterate chunks survive
    k = 4
    cut = _cut(path, tmp_path / "cut.mcap", offsets[k] + 20)
    rec = load_mcap(cut)
    assert not rec.complete and rec.final is None
    assert [r["iteration"] for r in rec.records] == [r["iteration"] for r in full.records[:k - 1]]
    assert "truncated" in rec.warning and "incomplete chunk" in rec.warning
    assert f"last recorded iteration {k - 2}" in rec.warning and "no final record" in rec.warning
    # cut in the summary section: every message is there, only the footer is lost
    cut = _cut(path, tmp_path / "cut2.mcap", len(data) - 30)
    rec = load_mcap(cut)
    assert not rec.complete and rec.final is not None and len(rec.records) == len(full.records)
    assert "every run has its final record" in rec.warning
    assert rec.final["trajectory"]["y"].tobytes() == full.final["trajectory"]["y"].tobytes()


def test_corrupt_or_foreign_files_raise_log_file_error(tmp_path, logged):
    from logging_tools.errors import LogFileError

    _, path, _ = logged
    with pytest.raises(LogFileError, match="bad magic"):
        load_mcap(_cut(path, tmp_path / "x.mcap", 0))
    early = load_mcap(_cut(path, tmp_path / "y.mcap", 40))  # cut before the first chunk: nothing, said so
    assert early.runs == [] and not early.complete and "truncated" in early.warning
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # flip a byte inside a chunk: CRC mismatch
    bad = tmp_path / "z.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(LogFileError, match="crc|corrupt"):
        load_mcap(bad)
