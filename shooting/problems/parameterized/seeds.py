"""Cached optima of every case (the seeds of the exact TPBVP) and their dense trajectories.

The cache (``data/parameterized_optima.json``, package data) holds the optimum parameter
sets of the default model and envelope in both modes; with another model the optimization
runs.
"""
from __future__ import annotations

import json
import os

from ...errors import InputError
from ...models.config import DEFAULT, ModelConfig
from ..cases import case_spec
from .evaluation import trajectory
from .optimizer import optimize
from .params import published_params
from .repairs import repair

__all__ = ["SEEDS_PATH", "MODES", "load_seeds", "parameterized_optimum", "write_seeds"]

#: Cached optimum parameter sets (default model, default envelope), for fast seeds and tests.
SEEDS_PATH = os.path.join(os.path.dirname(__file__), "data", "parameterized_optima.json")
#: The optimization modes: all the case's design variables free, or M0 held at the paper's.
MODES = ("envelope", "fixed_M0")


def load_seeds() -> dict:
    """The cached optima ``{case: {mode: params}}`` (empty if the file is missing or unreadable)."""
    try:
        with open(SEEDS_PATH) as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def parameterized_optimum(case: str, mode: str = "envelope", cfg: ModelConfig | None = None, *,
                          use_cache: bool = True, method: str = "chebyshev", step_m: float = 150.0):
    """An optimum of ``case`` and its dense trajectory (a seed for the exact TPBVP).

    Parameters
    ----------
    case : {"P1", ..., "P5"}
    mode : {"envelope", "fixed_M0"}
        All the paper's design variables free within :data:`DEFAULT_ENVELOPE`, or M0 held.
    cfg : ModelConfig, optional
        With the default model (and ``use_cache``) the cached optimum of
        :data:`SEEDS_PATH` is used, else the optimization runs (a few seconds).
    method, step_m : the discretization of the returned trajectory (the RK4 grid of
        ``step_m`` gives a uniform-ish dense grid; the fast method its collocation nodes).

    Returns
    -------
    dict with ``params`` (dict), ``trajectory`` (:class:`Trajectory`: r_m, h_m, V_m_s, mach,
    gamma_rad, mass_kg, alpha_deg, throttle, ...), ``summary`` (evaluation row),
    ``source`` ("cache" or "optimized") and ``result`` (the :class:`ParamOptResult` when
    optimized, else None).
    """
    spec = case_spec(case)
    if mode not in MODES:
        raise InputError("mode", f"unknown mode {mode!r}", " | ".join(MODES))
    params, res, source = None, None, "cache"
    if use_cache and (cfg is None or cfg == DEFAULT):
        params = load_seeds().get(spec.name, {}).get(mode)
    if params is None:
        source = "optimized"
        pub = published_params(spec.name)
        var = "r_d_m" if mode == "fixed_M0" else None
        rep = repair(spec.name, pub, cfg, variable=var)
        start = rep["params"] if rep["ok"] else pub
        res = optimize(spec.name, start, cfg, fixed=("M0",) if mode == "fixed_M0" else ())
        params = res.params
    tr = trajectory(params, spec.name, cfg, method=method, step_m=step_m)
    return dict(case=spec.name, mode=mode, params=dict(params), trajectory=tr, summary=tr.summary,
                source=source, result=res)


def write_seeds(path: str = SEEDS_PATH, cfg: ModelConfig | None = None) -> dict:
    """Optimize every case in both modes and write the parameter sets as JSON (small)."""
    seeds = {}
    for case in ("P1", "P2", "P3", "P4", "P5"):
        seeds[case] = {m: parameterized_optimum(case, m, cfg, use_cache=False)["params"] for m in MODES}
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        json.dump(seeds, f, indent=1)
    return seeds
