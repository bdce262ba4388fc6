"""Exact JSON encoding of telemetry payloads (arrays as base64 little-endian bytes).

Telemetry payloads (see :mod:`logging_tools.base`) are dicts of JSON-able values
and numpy arrays.  Both sinks store them as JSON text:

* an array becomes ``{"dtype": "<f8", "shape": [n, K], "data": "<base64>"}``,
  ``data`` being the base64 of the C-ordered little-endian bytes (JSON Schema
  ``"contentEncoding": "base64"``), so that it decodes bit for bit;
* a finite float is written with ``repr`` (shortest round-trip form, exact);
* a non-finite float becomes the string ``"NaN"``, ``"Infinity"`` or
  ``"-Infinity"`` (the protobuf JSON mapping), since JSON has no such numbers;
  :func:`decode_record` turns these back into floats in the scalar fields of
  iterate and final records;
* numpy scalars become Python numbers, tuples become lists, anything else
  (callables, paths, ...) its ``str``.

Plain JSON lists of floats are avoided: they are much slower to write and read
(``runs/bench_logging.py`` measures the ratio) and three times larger.
"""
from __future__ import annotations

import base64
import json
import math
from typing import Any, Mapping

import numpy as np

__all__ = [
    "ARRAY_KEYS",
    "encode_array",
    "decode_array",
    "to_jsonable",
    "from_jsonable",
    "dumps",
    "loads",
    "decode_record",
]

#: The keys of an encoded array object (exactly these, nothing else).
ARRAY_KEYS = frozenset(("dtype", "shape", "data"))

_NONFINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}
#: Record keys whose string values are text, never a non-finite number.
_TEXT_KEYS = frozenset(("message", "solver", "label", "name", "text"))


def encode_array(a) -> dict:
    """Encode an array as ``{"dtype", "shape", "data"}`` with base64 little-endian bytes.

    Parameters
    ----------
    a : array_like
        Any numeric or boolean array; float arrays are stored as ``<f8`` unless
        they are ``float32``.

    Returns
    -------
    dict
        ``dtype`` (numpy type string, little-endian), ``shape`` (list of int),
        ``data`` (ASCII base64 of the C-ordered bytes).
    """
    arr = np.asarray(a)
    if arr.dtype.kind not in "fiub":
        raise TypeError(f"cannot encode an array of dtype {arr.dtype} (numeric or bool only)")
    dt = arr.dtype.newbyteorder("<") if arr.dtype.byteorder == ">" else arr.dtype
    raw = np.ascontiguousarray(arr, dtype=dt).tobytes()
    return {"dtype": dt.str, "shape": list(arr.shape), "data": base64.b64encode(raw).decode("ascii")}


def decode_array(obj: Mapping[str, Any]) -> np.ndarray:
    """Inverse of :func:`encode_array`: a new writable array, bit for bit."""
    raw = base64.b64decode(obj["data"], validate=True)
    arr = np.frombuffer(raw, dtype=np.dtype(obj["dtype"])).reshape(obj["shape"])
    return arr.astype(arr.dtype.newbyteorder("="), copy=True)


def _float(x: float):
    if math.isfinite(x):
        return x
    return "NaN" if math.isnan(x) else ("Infinity" if x > 0 else "-Infinity")


def to_jsonable(obj):
    """Convert a payload to JSON-able values (arrays encoded, non-finite floats as strings)."""
    if obj is None or isinstance(obj, (bool, str, int)):
        return obj
    if isinstance(obj, float):  # includes np.float64
        return _float(float(obj))
    if isinstance(obj, np.ndarray):
        return encode_array(obj)
    if isinstance(obj, np.generic):
        if isinstance(obj, np.bool_):
            return bool(obj)
        if isinstance(obj, np.integer):
            return int(obj)
        if isinstance(obj, np.floating):
            return _float(float(obj))
        return str(obj)
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    return str(obj)


def from_jsonable(obj):
    """Decode the arrays in a JSON value back to numpy (non-finite strings stay strings)."""
    if isinstance(obj, dict):
        if obj.keys() == ARRAY_KEYS:
            return decode_array(obj)
        return {k: from_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [from_jsonable(v) for v in obj]
    return obj


def dumps(payload) -> str:
    """JSON text of a payload (compact, strict JSON: never ``NaN`` literals)."""
    return json.dumps(to_jsonable(payload), separators=(",", ":"), allow_nan=False)


def loads(text: str | bytes):
    """Parse JSON text written by :func:`dumps` and decode its arrays."""
    return from_jsonable(json.loads(text))


def _scalar(key: str, value):
    if isinstance(value, str) and key not in _TEXT_KEYS and value in _NONFINITE:
        return _NONFINITE[value]
    return value


def decode_record(text: str | bytes) -> dict:
    """Parse an iterate or final record: arrays decoded, non-finite scalars restored.

    Non-finite sentinel strings are restored at the top level and inside
    ``residual_norms`` (the places where the event contract puts numbers).
    """
    rec = loads(text)
    out = {k: _scalar(k, v) for k, v in rec.items()}
    norms = out.get("residual_norms")
    if isinstance(norms, dict):
        out["residual_norms"] = {k: _scalar(k, v) for k, v in norms.items()}
    return out
