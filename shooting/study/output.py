"""Output of the study's results: JSON text (numpy converted, NaN and inf as null), plain-text tables."""
from __future__ import annotations

import json
import math

import numpy as np

__all__ = ["dumps", "clean", "format_table"]


def clean(o):
    """``o`` with numpy arrays, scalars and booleans as plain Python values (non-finite -> None)."""
    if isinstance(o, dict):
        return {str(k): clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return clean(o.tolist())
    if isinstance(o, (np.bool_,)):
        return bool(o)
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, (float, np.floating)):
        f = float(o)
        return f if math.isfinite(f) else None
    return o


def dumps(obj, **kw) -> str:
    """JSON text of ``obj`` (numpy converted; NaN/inf become null)."""
    return json.dumps(clean(obj), **kw)


def format_table(rows, headers) -> str:
    """A plain-text table; ``rows`` is a list of sequences of already formatted strings."""
    cols = [headers] + [list(map(str, r)) for r in rows]
    w = [max(len(c[i]) for c in cols) for i in range(len(headers))]
    line = lambda r: "  ".join(s.rjust(w[i]) if i else s.ljust(w[i]) for i, s in enumerate(r))  # noqa: E731
    out = [line(headers), "  ".join("-" * x for x in w)]
    out += [line(r) for r in cols[1:]]
    return "\n".join(out)
