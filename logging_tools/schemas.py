"""JSON Schemas of the MCAP channels, and a small validator for them.

Topics (message encoding ``json``, schema encoding ``jsonschema``):

==========================  ====================  =====================================
topic                       schema name           one message per
==========================  ====================  =====================================
``/solver/config``          ``shooting.Config``   solve (``start``)
``/solver/iterate``         ``shooting.Iterate``  iterate: iteration, norms, step, time
``/solver/trajectory``      ``shooting.Trajectory``  iterate with node/dense states
``/solver/final``           ``shooting.Final``    solve (``finish``, or an abort)
``/log``                    ``foxglove.Log``      ``log(level, text)`` call
``/plot/convergence``       ``shooting.PlotConvergence``  iterate, plain numbers
``/plot/trajectory``        ``shooting.PlotTrajectory``   iterate with states, plain numbers
``/plot/final``             ``shooting.PlotTrajectory``   solve: final trajectory, plain numbers
==========================  ====================  =====================================

The ``/plot/*`` channels (:mod:`logging_tools.plain`) repeat, as JSON numbers Foxglove can
plot, what the exact ``/solver/*`` records hold as base64.

Every message carries ``run`` (0-based index of the solve within the file).
Arrays are ``{"dtype", "shape", "data"}`` objects (see :mod:`logging_tools.encoding`).

The validator implements the subset of JSON Schema used here: ``type``,
``properties``, ``required``, ``additionalProperties``, ``items``, ``const``,
``enum``, ``oneOf``, ``anyOf``, ``minimum``, ``maximum``, ``minItems``, local
``$ref`` and ``contentEncoding: base64``.  The stored schemas have their
references inlined, so that readers without ``$ref`` support understand them.  (A full ``jsonschema`` dependency is
not worth it for a few fixed schemas.)
"""
from __future__ import annotations

import base64
import binascii
import copy
import json
from typing import Any

from .errors import SchemaError

__all__ = ["SCHEMAS", "TOPICS", "LOG_LEVELS", "schema_bytes", "validate", "SchemaError"]

_DEFS = {
    "real": {
        "description": "a float; non-finite values as the strings NaN, Infinity, -Infinity",
        "type": ["number", "string"],
        "anyOf": [{"type": "number"}, {"enum": ["NaN", "Infinity", "-Infinity"]}],
    },
    "array": {
        "description": "numpy array: little-endian C-ordered bytes, base64",
        "type": "object",
        "properties": {
            "dtype": {"enum": ["<f8", "<f4", "<i8", "<i4", "<i2", "|i1", "<u8", "<u4", "|u1", "|b1"]},
            "shape": {"type": "array", "items": {"type": "integer", "minimum": 0}},
            "data": {"type": "string", "contentEncoding": "base64"},
        },
        "required": ["dtype", "shape", "data"],
        "additionalProperties": False,
    },
    "states": {
        "description": "states along x: x (K,), y (n, K), further named (K,) arrays",
        "type": "object",
        "properties": {"x": {"$ref": "#/$defs/array"}, "y": {"$ref": "#/$defs/array"}},
        "required": ["x", "y"],
        "additionalProperties": {"$ref": "#/$defs/array"},
    },
    "value": {
        "anyOf": [
            {"$ref": "#/$defs/real"},
            {"type": ["integer", "boolean", "string", "null", "array"]},
            {"$ref": "#/$defs/array"},
            {"type": "object"},
        ]
    },
}


def _inline(node):
    """Replace every ``{"$ref": "#/$defs/<name>"}`` by a copy of the definition."""
    if isinstance(node, dict):
        if "$ref" in node:
            return _inline(copy.deepcopy(_DEFS[node["$ref"].rsplit("/", 1)[1]]))
        return {k: _inline(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_inline(v) for v in node]
    return node


def _schema(title: str, description: str, properties: dict, required: list, extra=False) -> dict:
    """A self-contained object schema (references inlined, for readers without ``$ref`` support)."""
    return _inline({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": {"run": {"type": "integer", "minimum": 0}, **properties},
        "required": ["run", *required],
        "additionalProperties": {"$ref": "#/$defs/value"} if extra else False,
    })


_INT = {"type": "integer", "minimum": 0}
_NUMBERS = {"type": "array", "items": {"type": ["number", "null"]}}
_OBJ = {"type": "object"}

SCHEMAS: dict[str, dict] = {
    "shooting.Config": _schema(
        "shooting.Config",
        "Solve metadata sent once at start: problem, options, model, names, provenance",
        {
            "solver": {"type": "string"},
            "label": {"type": "string"},
            "problem": _OBJ,
            "options": _OBJ,
            "model": {"type": ["object", "null"]},
            "state_names": {"type": "array", "items": {"type": "string"}},
            "x_name": {"type": "string"},
            "package": {"type": "string"},
            "version": {"type": "string"},
            "git_revision": {"type": ["string", "null"]},
            "started_utc": {"type": "string"},
        },
        ["solver", "problem", "options", "model", "state_names", "x_name", "version"],
        extra=True,
    ),
    "shooting.Iterate": _schema(
        "shooting.Iterate",
        "One residual evaluation (or optimizer iteration): norms by block, step, wall time",
        {
            "iteration": _INT,
            "residual_norm": {"$ref": "#/$defs/real"},
            "residual_norms": {"type": "object", "additionalProperties": {"$ref": "#/$defs/real"}},
            "step_norm": {"anyOf": [{"$ref": "#/$defs/real"}, {"type": "null"}]},
            "wall_time_s": {"$ref": "#/$defs/real"},
        },
        ["iteration", "residual_norm", "residual_norms", "step_norm", "wall_time_s"],
        extra=True,
    ),
    "shooting.Trajectory": _schema(
        "shooting.Trajectory",
        "States of one iterate: node states, dense trajectory, unknown parameters",
        {
            "iteration": _INT,
            "nodes": {"$ref": "#/$defs/states"},
            "trajectory": {"$ref": "#/$defs/states"},
            "p": {"$ref": "#/$defs/array"},
        },
        ["iteration"],
    ),
    "shooting.Final": _schema(
        "shooting.Final",
        "Result of the solve; status null means the solve was aborted before finishing",
        {
            "status": {"type": ["integer", "null"]},
            "success": {"type": "boolean"},
            "message": {"type": "string"},
            "niter": {"type": ["integer", "null"], "minimum": 0},
            "trajectory": {"$ref": "#/$defs/states"},
            "nodes": {"$ref": "#/$defs/states"},
            "p": {"$ref": "#/$defs/array"},
        },
        ["status", "success", "message", "niter"],
        extra=True,
    ),
    "shooting.PlotConvergence": _schema(
        "shooting.PlotConvergence",
        "Plain numbers of one iterate for plotting: norms and their log10, further numeric keys "
        "(null where not finite)",
        {"label": {"type": "string"}, "iteration": _INT},
        ["label", "iteration"],
        extra=True,
    ),
    "shooting.PlotTrajectory": _schema(
        "shooting.PlotTrajectory",
        "Plain numbers of a trajectory for plotting: one array of numbers per quantity (units in "
        "the names; x_name names the abscissa field), states: the solver's own states by name",
        {"label": {"type": "string"}, "iteration": _INT, "x_name": {"type": "string"},
         "states": {"type": "object", "additionalProperties": _NUMBERS}},
        ["label", "x_name"],
        extra=True,
    ),
    "foxglove.Log": {
        "title": "foxglove.Log",
        "description": "A log message",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object",
                "properties": {
                    "sec": {"type": "integer", "minimum": 0},
                    "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
                },
                "required": ["sec", "nsec"],
            },
            "level": {"oneOf": [{"title": t, "const": i} for i, t in
                                enumerate(["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"])]},
            "message": {"type": "string"},
            "name": {"type": "string"},
            "file": {"type": "string"},
            "line": {"type": "integer", "minimum": 0},
        },
        "required": ["timestamp", "level", "message", "name", "file", "line"],
    },
}

#: topic -> schema name
TOPICS: dict[str, str] = {
    "/solver/config": "shooting.Config",
    "/solver/iterate": "shooting.Iterate",
    "/solver/trajectory": "shooting.Trajectory",
    "/solver/final": "shooting.Final",
    "/log": "foxglove.Log",
    "/plot/convergence": "shooting.PlotConvergence",
    "/plot/trajectory": "shooting.PlotTrajectory",
    "/plot/final": "shooting.PlotTrajectory",
}

#: ``log(level, text)`` level names -> foxglove.LogLevel values (unknown names: 0)
LOG_LEVELS = {"debug": 1, "info": 2, "warning": 3, "warn": 3, "error": 4, "critical": 5, "fatal": 5}


def schema_bytes(name: str) -> bytes:
    """The schema ``name`` as the UTF-8 JSON bytes stored in the MCAP Schema record."""
    return json.dumps(SCHEMAS[name], separators=(",", ":")).encode()


_TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
}


def _errors(v: Any, s: dict, root: dict, path: str):
    """Yield the first reason (as a string) why ``v`` fails ``s``; nothing if it passes."""
    if "$ref" in s:
        node = root
        for part in s["$ref"].lstrip("#/").split("/"):
            node = node[part]
        yield from _errors(v, node, root, path)
        return
    if "type" in s:
        types = s["type"] if isinstance(s["type"], list) else [s["type"]]
        if not any(_TYPES[t](v) for t in types):
            yield f"{path}: expected {'/'.join(types)}, got {type(v).__name__} {v!r:.60}"
            return
    if "const" in s and not (v == s["const"] and type(v) is type(s["const"])):
        yield f"{path}: expected {s['const']!r}, got {v!r:.60}"
    if "enum" in s and v not in s["enum"]:
        yield f"{path}: {v!r:.60} not one of {s['enum']}"
    for key, cmp in (("minimum", lambda a, b: a >= b), ("maximum", lambda a, b: a <= b)):
        if key in s and _TYPES["number"](v) and not cmp(v, s[key]):
            yield f"{path}: {v} violates {key} {s[key]}"
    if s.get("contentEncoding") == "base64" and isinstance(v, str):
        try:
            base64.b64decode(v, validate=True)
        except (binascii.Error, ValueError):
            yield f"{path}: not valid base64"
    if "anyOf" in s and not any(not list(_errors(v, sub, root, path)) for sub in s["anyOf"]):
        yield f"{path}: matches none of anyOf ({v!r:.60})"
    if "oneOf" in s and sum(not list(_errors(v, sub, root, path)) for sub in s["oneOf"]) != 1:
        yield f"{path}: must match exactly one of oneOf ({v!r:.60})"
    if isinstance(v, dict):
        for key in s.get("required", ()):
            if key not in v:
                yield f"{path}: missing required key {key!r}"
        props = s.get("properties", {})
        extra = s.get("additionalProperties", True)
        for key, val in v.items():
            if key in props:
                yield from _errors(val, props[key], root, f"{path}.{key}")
            elif extra is False:
                yield f"{path}: unexpected key {key!r}"
            elif isinstance(extra, dict):
                yield from _errors(val, extra, root, f"{path}.{key}")
    if isinstance(v, list):
        if "minItems" in s and len(v) < s["minItems"]:
            yield f"{path}: fewer than {s['minItems']} items"
        if "items" in s:
            for i, item in enumerate(v):
                yield from _errors(item, s["items"], root, f"{path}[{i}]")


def validate(value: Any, schema: dict | str) -> None:
    """Raise :class:`SchemaError` unless ``value`` (parsed JSON) matches ``schema``.

    Parameters
    ----------
    value : JSON value (dicts, lists, str, int, float, bool, None)
    schema : dict or str
        A schema, or the name of one in :data:`SCHEMAS`.
    """
    s = SCHEMAS[schema] if isinstance(schema, str) else schema
    for err in _errors(value, s, s, "$"):
        raise SchemaError(err)
