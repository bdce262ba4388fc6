"""The parameter sets of the parameterizations P1-P5 (the paper's Table 5 columns).

A parameter set is (h_a, h_b, h_c, r_f, M0, r_u, r_d, eta): the altitude profile of
Eqs. (41)-(42) (:func:`shooting.problems.profiles.harmonic_profile`), the initial Mach
number and the bang-on-bang-off throttle switches.  Batches are arrays (B, 8) in the order
of :data:`NAMES`; all lengths in metres.
"""
from __future__ import annotations

import numpy as np

from ...errors import InputError, check_range
from ...models.config import DEFAULT
from ..cases import case_config, case_spec
from ..paper import TABLE5
from ..profiles import harmonic_profile

__all__ = ["NAMES", "FREE", "STATE_NAMES", "INDEX", "published_params", "as_params", "params_dict",
           "check_params", "profile_of", "prepare"]

#: Parameter names (Table 5, SI units); the column order of parameter arrays (B, 8).
NAMES = ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m", "eta")
#: Column of each name in a parameter array.
INDEX = {n: i for i, n in enumerate(NAMES)}
#: Design variables of each case (the paper, "Optimization Results"); the others are held.
FREE = {
    "P1": ("h_a_m", "h_b_m", "h_c_m", "M0", "r_u_m", "r_d_m"),
    "P2": ("h_a_m", "h_b_m", "h_c_m", "M0", "r_u_m", "r_d_m"),
    "P3": ("h_a_m", "h_b_m", "h_c_m", "M0", "r_u_m", "r_d_m"),
    "P4": ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m"),
    "P5": ("h_a_m", "h_b_m", "h_c_m", "r_f_m", "M0", "r_u_m", "r_d_m", "eta"),
}
#: Telemetry state names of a trajectory (rows of ``Trajectory.as_telemetry()["y"]``).
STATE_NAMES = ["h_m", "mach", "gamma_rad", "mass_kg", "alpha_deg", "throttle"]


def published_params(case: str) -> dict:
    """The paper's Table 5 parameter set of ``case`` (eta = 0 for P1-P4)."""
    ref = TABLE5[case_spec(case).name]
    return {n: float(ref.get(n, 0.0)) for n in NAMES}


def as_params(params) -> np.ndarray:
    """Parameter sets as an array (B, 8) in the order of :data:`NAMES`.

    Accepts a dict (one set; missing ``eta`` means 0), a list of dicts, or an array (8,)
    or (B, 8).
    """
    if isinstance(params, dict):
        params = [params]
    if isinstance(params, (list, tuple)) and params and isinstance(params[0], dict):
        params = [_row_of(d) for d in params]
    P = np.atleast_2d(np.asarray(params, dtype=float))
    if P.ndim != 2 or P.shape[1] != len(NAMES):
        raise InputError("params", f"shape {P.shape}", f"(B, {len(NAMES)}) in the order {', '.join(NAMES)}")
    return P


def _row_of(d: dict) -> list:
    """One dict of named parameters as a row (8,) (InputError on unknown or missing names)."""
    unknown = set(d) - set(NAMES)
    if unknown:
        raise InputError("params", f"unknown names {sorted(unknown)}", ", ".join(NAMES))
    missing = [n for n in NAMES if n not in d and n != "eta"]
    if missing:
        raise InputError("params", f"missing {missing}", ", ".join(NAMES))
    return [float(d.get(n, 0.0)) for n in NAMES]


def params_dict(row) -> dict:
    """One parameter row (8,) as a dict of floats."""
    return {n: float(v) for n, v in zip(NAMES, row)}


def check_params(P: np.ndarray, cfg) -> None:
    """Range checks of a batch (B, 8): r_f, M0 >= the model's minimum, eta, 0 <= r_u <= r_d <= r_f."""
    check_range("r_f_m", P[:, INDEX["r_f_m"]], 1e3, 1e8, "m")
    check_range("M0", P[:, INDEX["M0"]], cfg.vehicle.mach_min, 40.0)
    check_range("eta", P[:, INDEX["eta"]], -10.0, 10.0)
    ru, rd, rf = P[:, INDEX["r_u_m"]], P[:, INDEX["r_d_m"]], P[:, INDEX["r_f_m"]]
    if np.any(ru < 0) or np.any(rd < ru) or np.any(rf < rd):
        b = int(np.flatnonzero((ru < 0) | (rd < ru) | (rf < rd))[0])
        raise InputError("r_u_m, r_d_m", f"r_u = {ru[b]:g}, r_d = {rd[b]:g}, r_f = {rf[b]:g} m",
                         "0 <= r_u <= r_d <= r_f")


def profile_of(P: np.ndarray):
    """The altitude profiles of a batch (B, 8): ``profile(r) -> (h, dh/dr, d2h/dr2)``.

    ``r`` has shape (B, ...) and broadcasts against the batch (Eqs. 41-42).
    """
    def prof(r):
        r = np.asarray(r, float)
        sh = (P.shape[0],) + (1,) * (r.ndim - 1)
        c = lambda n: P[:, INDEX[n]].reshape(sh)  # noqa: E731
        return harmonic_profile(r, c("h_a_m"), c("h_b_m"), c("h_c_m"), c("r_f_m"), c("eta"))
    return prof


def prepare(params, case: str, cfg):
    """The batch (B, 8), the case's model, the initial mass (kg) and the mass-varying flag.

    ``cfg`` None means :data:`shooting.models.config.DEFAULT`; the case's speed-of-sound
    option is applied on top (:func:`shooting.problems.cases.case_config`).
    """
    spec = case_spec(case)
    cfg = case_config(spec.name, DEFAULT if cfg is None else cfg)
    P = as_params(params)
    check_params(P, cfg)
    return P, cfg, cfg.vehicle.mass0_kg, spec.mass_varying
