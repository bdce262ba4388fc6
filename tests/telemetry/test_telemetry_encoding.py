"""Exact array encoding, non-finite scalars, and the schema validator."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from logging_tools import encoding
from logging_tools.schemas import SCHEMAS, TOPICS, SchemaError, validate


def test_arrays_round_trip_bit_for_bit():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((6, 37)) * 10.0 ** rng.integers(-300, 300, (6, 37))
    a[0, :4] = [-0.0, 5e-324, np.inf, -np.inf]
    a[1, 0] = np.frombuffer(np.uint64(0x7FF8DEADBEEF0001).tobytes(), float)[0]  # NaN payload
    for arr in (a, a.T, a[:, ::3], np.arange(5), np.array([True, False]), a.astype(">f8"), np.empty((0, 3))):
        back = encoding.loads(encoding.dumps({"v": arr}))["v"]
        assert back.shape == arr.shape and back.dtype == arr.dtype.newbyteorder("=")
        assert back.tobytes() == np.ascontiguousarray(arr, dtype=back.dtype).tobytes()


def test_arrays_are_base64_strings_not_lists():
    obj = json.loads(encoding.dumps({"y": np.ones((2, 3))}))
    assert obj["y"]["dtype"] == "<f8" and obj["y"]["shape"] == [2, 3]
    assert isinstance(obj["y"]["data"], str) and len(obj["y"]["data"]) == 4 * 48 // 3


def test_nonfinite_scalars_are_strict_json_and_restored():
    text = encoding.dumps({"residual_norm": math.nan, "step_norm": math.inf, "message": "NaN",
                           "residual_norms": {"a": -math.inf, "b": np.float64(2.5)}, "k": np.int64(3)})
    assert "NaN" in text and json.loads(text)["residual_norm"] == "NaN"  # parses as strict JSON
    rec = encoding.decode_record(text)
    assert math.isnan(rec["residual_norm"]) and rec["step_norm"] == math.inf
    assert rec["residual_norms"] == {"a": -math.inf, "b": 2.5}
    assert rec["message"] == "NaN" and rec["k"] == 3 and type(rec["k"]) is int


def test_validator_accepts_a_good_iterate_and_rejects_bad_ones():
    good = json.loads(encoding.dumps({"run": 0, "iteration": 2, "residual_norm": 1e-3, "residual_norms":
                                      {"continuity": 1e-3}, "step_norm": None, "wall_time_s": 0.1,
                                      "objective": 4.0}))
    validate(good, "shooting.Iterate")
    bad = [
        {k: v for k, v in good.items() if k != "residual_norm"},  # missing
        {**good, "iteration": -1},  # minimum
        {**good, "iteration": 1.5},  # type
        {**good, "residual_norm": "big"},  # not a real
        {**good, "residual_norms": {"x": "oops"}},
        {**good, "iteration": True},  # bool is not an integer
    ]
    for b in bad:
        with pytest.raises(SchemaError):
            validate(b, "shooting.Iterate")
    arr = encoding.to_jsonable(np.ones(3))
    validate({"run": 0, "iteration": 0, "nodes": {"x": arr, "y": arr}}, "shooting.Trajectory")
    with pytest.raises(SchemaError, match="base64"):
        validate({"run": 0, "iteration": 0, "p": {**arr, "data": "***"}}, "shooting.Trajectory")
    with pytest.raises(SchemaError, match="unexpected key"):
        validate({"run": 0, "iteration": 0, "junk": 1}, "shooting.Trajectory")


def test_every_topic_has_a_schema_and_log_levels_are_foxglove():
    assert set(TOPICS.values()) <= set(SCHEMAS)
    log = {"timestamp": {"sec": 1, "nsec": 2}, "level": 3, "message": "m", "name": "n", "file": "", "line": 0}
    validate(log, "foxglove.Log")
    with pytest.raises(SchemaError):
        validate({**log, "level": 9}, "foxglove.Log")
