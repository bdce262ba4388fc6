"""The steady-state reference of each case: the paper's steady point evaluated in our model.

P1, P2: level trim at the paper's (h, M) with constant mass (Eq. 40).  P3-P5: mass-varying
steady cruise at the paper's (h, M) over the case's published r_f (range-average of Eq. 39).
Also the optimal altitude at the paper's Mach.  The paper's values are attached as
references with the differences, never as computed numbers.
"""
from __future__ import annotations

import numpy as np

from ..models.config import DEFAULT, ModelConfig
from ..models.steady import optimal_altitude, steady_cruise_mass_varying, trim
from .cases import case_config, case_spec
from .paper import STEADY_TEXT, TABLE5

__all__ = ["steady_reference", "STEADY_TOLERANCES"]

#: Tolerances of the comparison with the paper's steady points: alpha absolute (deg), L/D relative,
#: heating relative, optimal altitude absolute (m).  J_ss is compared without a pass/fail bound
#: (I_sp is backed out of it).
STEADY_TOLERANCES = dict(alpha_deg=0.3, lift_to_drag_rel=0.005, heating_rel=0.10, h_opt_m=800.0)


def _point(tr):
    return dict(alpha_deg=tr.alpha_deg, throttle=tr.throttle, lift_to_drag=tr.lift_to_drag,
                heating_W_cm2=tr.heating_W_cm2, load_factor=tr.load_factor, mass_kg=tr.mass_kg,
                fuel_per_range_kg_m=tr.fuel_per_range_kg_m, feasible=tr.feasible)


def steady_reference(case: str, base: ModelConfig = DEFAULT) -> dict:
    """Steady-state reference of ``case`` ("P1" ... "P5") in the model ``base``.

    Returns
    -------
    dict
        ``case``, ``h_m``, ``mach``, ``range_m`` (None for constant mass), ``start`` and
        ``end`` (trim points: alpha_deg, throttle, lift_to_drag, heating_W_cm2, load_factor,
        mass_kg, fuel_per_range_kg_m), ``J_ss_kg_m``, ``optimal_altitude_m`` (at the paper's
        Mach, initial mass), ``feasible``, ``message``, ``paper`` (references) and
        ``comparison`` (rows of quantity, ours, paper, difference, tolerance, within).
    """
    spec = case_spec(case)
    cfg = case_config(spec.name, base)
    ref = TABLE5[spec.name]
    h, M = ref["h_m"], ref["mach"]
    if spec.mass_varying:
        sc = steady_cruise_mass_varying(h, M, ref["r_f_m"], cfg)
        start, end, J, rng, ok, msg = sc.start, sc.end, sc.fuel_per_range_kg_m, sc.range_m, sc.feasible, sc.message
    else:
        start = end = trim(h, M, cfg)
        J, rng, ok, msg = start.fuel_per_range_kg_m, None, start.feasible, str(start.message)
    hopt = optimal_altitude(M, cfg)
    text = STEADY_TEXT[spec.name]
    paper = dict(text, h_m=h, mach=M, J_ss_kg_m=ref["J_ss_kg_m"])
    tol = STEADY_TOLERANCES
    rows = [
        _row("alpha_deg", start.alpha_deg, text["alpha_deg"], tol["alpha_deg"], rel=False),
        _row("lift_to_drag", start.lift_to_drag, text["lift_to_drag"], tol["lift_to_drag_rel"]),
        _row("heating_W_cm2", start.heating_W_cm2, text["heating_W_cm2"], tol["heating_rel"]),
        _row("J_ss_kg_m", J, ref["J_ss_kg_m"], None),
        _row("optimal_altitude_m", hopt.h_m, h, tol["h_opt_m"], rel=False),
    ]
    if "alpha_end_deg" in text:
        rows += [
            _row("alpha_end_deg", end.alpha_deg, text["alpha_end_deg"], tol["alpha_deg"], rel=False),
            _row("lift_to_drag_end", end.lift_to_drag, text["lift_to_drag_end"], tol["lift_to_drag_rel"]),
            _row("heating_end_W_cm2", end.heating_W_cm2, text["heating_end_W_cm2"], tol["heating_rel"]),
        ]
    return dict(case=spec.name, h_m=h, mach=M, range_m=rng, start=_point(start), end=_point(end),
                J_ss_kg_m=J, optimal_altitude_m=hopt.h_m, feasible=bool(ok), message=msg,
                paper=paper, comparison=rows, model=cfg.as_dict())


def _row(name, ours, paper, tol, rel=True):
    diff = ours - paper
    within = None
    if tol is not None and np.isfinite(ours):
        within = bool(abs(diff / paper) <= tol) if rel else bool(abs(diff) <= tol)
    return dict(quantity=name, ours=float(ours), paper=float(paper), difference=float(diff),
                relative_difference=float(diff / paper), tolerance=tol,
                tolerance_kind=None if tol is None else ("relative" if rel else "absolute"),
                within=within)
