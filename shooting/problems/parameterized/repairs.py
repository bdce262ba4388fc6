"""Repair of a published parameter set: close the case's constraint by one variable (Brent)."""
from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from ...errors import InputError
from ...models.config import ModelConfig
from ..cases import case_spec
from .evaluation import evaluate_batch
from .params import INDEX, NAMES, as_params

__all__ = ["REPAIR_VARIABLE", "repair"]

#: The variable a published set is repaired with (1-D root of the constraint): the end of
#: the burn for the periodic cases; M0 for P5, whose constraint concerns the initial state
#: (the burn moves the energy ratio only ~0.1 over its whole length).
REPAIR_VARIABLE = {"P1": "r_d_m", "P2": "r_d_m", "P3": "r_d_m", "P4": "r_d_m", "P5": "M0"}


def repair(case: str, params: dict, cfg: ModelConfig | None = None, variable: str | None = None,
           bracket=None, xtol: float = 1e-9, **eval_options) -> dict:
    """Close the case's constraint exactly by changing one variable (1-D root, Brent).

    Parameters
    ----------
    case : {"P1", ..., "P5"}
    params : dict
        The set to repair (e.g. :func:`.params.published_params`).
    variable : str, optional
        Default :data:`REPAIR_VARIABLE` of the case.
    bracket : (lo, hi), optional
        Search interval; default r_d in [r_u, r_f], M0 in [0.85, 1.15] x its value,
        otherwise +-20 % of the value.

    Returns
    -------
    dict with ``ok``, ``params`` (repaired), ``variable``, ``change`` (new - old),
    ``constraint`` (the remaining constraint value), ``message``.
    """
    spec = case_spec(case)
    var = variable or REPAIR_VARIABLE[spec.name]
    if var not in NAMES:
        raise InputError("variable", f"unknown variable {var!r}", ", ".join(NAMES))
    p0 = dict(params)
    if bracket is None:
        if var == "r_d_m":
            bracket = (p0["r_u_m"], p0["r_f_m"])
        elif var == "M0":
            bracket = (0.85 * p0["M0"], 1.15 * p0["M0"])
        else:
            v = p0[var]
            bracket = (v - 0.2 * abs(v) - 1e-3, v + 0.2 * abs(v) + 1e-3)

    def c_of(vals):
        P = np.repeat(as_params(p0), len(vals), axis=0)
        P[:, INDEX[var]] = vals
        return evaluate_batch(P, spec.name, cfg, **eval_options).constraint

    # bracket on a vectorized scan, then Brent on the sign change next to the old value
    grid = np.linspace(bracket[0], bracket[1], 33)
    c = c_of(grid)
    ok = np.isfinite(c)
    sc = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(c[:-1]) != np.sign(c[1:])))
    if sc.size == 0:
        return dict(ok=False, params=p0, variable=var, change=0.0, constraint=float("nan"),
                    message=f"no sign change of the constraint for {var} in [{bracket[0]:g}, {bracket[1]:g}]: "
                            "try another variable or a wider bracket")
    j = sc[np.argmin(np.abs(0.5 * (grid[sc] + grid[sc + 1]) - p0[var]))]
    root = brentq(lambda v: float(c_of([v])[0]), grid[j], grid[j + 1], xtol=xtol, rtol=1e-15)
    out = dict(p0, **{var: float(root)})
    cval = float(c_of([root])[0])
    return dict(ok=True, params=out, variable=var, change=float(root - p0[var]), constraint=cval,
                message=f"{var} changed by {root - p0[var]:+.6g} to close the constraint")
