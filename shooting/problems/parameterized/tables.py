"""The rows of Table 5: the published set, repaired, optimized, beside the steady references.

:func:`case_rows` gives the honest rows of one case: the published set evaluated, repaired,
our optimum (all the paper's design variables free, within the envelope) and the optimum
with M0 held at the paper's value, each with energy accounting and savings against two
steady references (:func:`shooting.problems.steady_reference.steady_reference` and
:func:`steady_at_mach`).
"""
from __future__ import annotations

import time

import numpy as np

from ...models.config import DEFAULT, ModelConfig
from ...models.steady import optimal_altitude, steady_cruise_mass_varying, trim
from ..cases import case_config, case_spec
from ..paper import TABLE5
from ..steady_reference import steady_reference
from .envelope import envelope_for
from .evaluation import evaluate_batch
from .optimizer import ParamOptResult, optimize
from .params import NAMES, published_params
from .repairs import repair

__all__ = ["steady_at_mach", "row_summary", "case_rows"]


def steady_at_mach(case: str, mach: float, range_m: float, cfg: ModelConfig | None = None) -> dict:
    """Steady cruise at ``mach`` and its optimal altitude (the second savings reference).

    Constant mass (P1, P2): Eq. (40) at the optimal altitude.  Mass varying (P3-P5): the
    mass-varying steady cruise at that altitude over ``range_m`` (range-mean of Eq. 39).
    """
    spec = case_spec(case)
    mcfg = case_config(spec.name, DEFAULT if cfg is None else cfg)
    opt = optimal_altitude(mach, mcfg)
    if not np.isfinite(opt.h_m):
        return dict(h_m=None, mach=float(mach), J_kg_m=None, feasible=False, message=opt.message)
    if spec.mass_varying:
        sc = steady_cruise_mass_varying(opt.h_m, mach, range_m, mcfg)
        J, ok, msg = sc.fuel_per_range_kg_m, sc.feasible, sc.message
    else:
        tr = trim(opt.h_m, mach, mcfg)
        J, ok, msg = tr.fuel_per_range_kg_m, tr.feasible, str(tr.message)
    return dict(h_m=float(opt.h_m), mach=float(mach), J_kg_m=float(J), feasible=bool(ok),
                message=f"optimal altitude at this Mach; {msg}")


def _savings(J, J_ref):
    if J is None or J_ref is None or not np.isfinite(J) or not np.isfinite(J_ref):
        return None
    return float(100.0 * (1.0 - J / J_ref))


def row_summary(ev_row: dict, J_ss: float, cfg: ModelConfig | None = None) -> dict:
    """One table row from :meth:`BatchEvaluation.row`: the table's keys and the details.

    ``savings_pct`` is against ``J_ss`` (the paper's steady point in our model);
    ``savings_vs_mean_mach_pct`` against the steady cruise at the row's range-mean Mach and
    its optimal altitude; ``energy_corrected_savings_pct`` uses the energy-corrected J.
    """
    J = ev_row["J_kg_m"]
    JE = ev_row["energy_corrected_J_kg_m"]
    ref2 = (steady_at_mach(ev_row["case"], ev_row["mach_mean"], ev_row["params"]["r_f_m"], cfg)
            if ev_row["mach_mean"] is not None and np.isfinite(ev_row["mach_mean"]) else None)
    J2 = None if ref2 is None else ref2["J_kg_m"]
    keep = ("mach_defect", "energy_ratio_defect", "delta_e_J_kg", "fuel_equivalent_kg", "fuel_kg",
            "mass_final_kg", "mach0", "mach_f", "mach_min", "mach_mean", "V_mean_m_s",
            "alpha_min_deg", "alpha_max_deg", "alpha_margin_deg", "load_factor_max",
            "heating_max_W_cm2", "status", "message")
    return dict(params=ev_row["params"], J_kg_m=J, periodicity_defect=ev_row["periodicity_defect"],
                energy_corrected_J_kg_m=JE, savings_pct=_savings(J, J_ss),
                energy_corrected_savings_pct=_savings(JE, J_ss),
                savings_vs_mean_mach_pct=_savings(J, J2),
                energy_corrected_savings_vs_mean_mach_pct=_savings(JE, J2),
                steady_at_mean_mach=ref2, **{k: ev_row[k] for k in keep})


def _opt_entry(res: ParamOptResult, J_ss, cfg) -> dict:
    out = row_summary(res.evaluation, J_ss, cfg)
    out.update(success=bool(res.success), status=int(res.status), message=res.message,
               kkt_residual=res.kkt_residual, active_bounds=list(res.active_bounds),
               multipliers=res.multipliers, constraint_violation=res.constraint_violation,
               nit=int(res.nit), nfev=int(res.nfev), free=list(res.free), fixed=list(res.fixed),
               notes=list(res.notes), wall_time_s=res.wall_time_s,
               start_params=res.start)
    return out


def _paper_block(case: str) -> dict:
    ref = TABLE5[case]
    return dict(params={n: float(ref.get(n, 0.0)) for n in NAMES}, J_p_kg_m=ref["J_p_kg_m"],
                J_ss_kg_m=ref["J_ss_kg_m"], savings_pct=ref["savings_pct"], h_m=ref["h_m"],
                mach=ref["mach"], source="paper, Table 5 (reference values, not computed)")


def case_rows(case: str, cfg: ModelConfig | None = None, *, envelope: dict | None = None,
              sinks=None, progress=None, maxiter: int = 100) -> dict:
    """All rows of one case of Table 5.

    Returns
    -------
    dict with ``paper`` (references), ``steady`` (the paper's steady point in our model, the
    first savings reference), ``published`` (the published set evaluated), ``repaired`` (the
    same set with the constraint closed by :data:`REPAIR_VARIABLE`), ``optimum`` (SLSQP from
    the repaired set, all of the case's design variables free, within the envelope) and
    ``optimum_fixed_M0`` (M0 held at the paper's value), ``envelope``, ``notes`` and
    ``wall_time_s``.  Every row has ``params``, ``J_kg_m``, ``periodicity_defect``,
    ``energy_corrected_J_kg_m`` and ``savings_pct`` (plus the second reference and details).
    """
    t0 = time.perf_counter()
    spec = case_spec(case)
    name = spec.name
    st = steady_reference(name, DEFAULT if cfg is None else cfg)
    J_ss = st["J_ss_kg_m"]
    pub = published_params(name)
    notes = []
    ev = evaluate_batch(pub, name, cfg).row(0)
    out = dict(case=name, description=spec.description, paper=_paper_block(name))
    out["steady"] = dict(params=dict(h_m=st["h_m"], mach=st["mach"]), J_kg_m=J_ss, periodicity_defect=0.0,
                         energy_corrected_J_kg_m=J_ss, savings_pct=0.0, feasible=st["feasible"],
                         optimal_altitude_m=st["optimal_altitude_m"], comparison=st["comparison"],
                         meaning="steady cruise at the paper's steady point (h, M) in our model (Eq. 40; "
                                 "mass-varying over the published r_f for P3-P5)")
    out["published"] = row_summary(ev, J_ss, cfg)
    out["published"]["J_vs_paper_rel"] = ev["J_kg_m"] / TABLE5[name]["J_p_kg_m"] - 1.0
    rep = repair(name, pub, cfg)
    if rep["ok"]:
        out["repaired"] = row_summary(evaluate_batch(rep["params"], name, cfg).row(0), J_ss, cfg)
        out["repaired"].update(variable=rep["variable"], change=rep["change"], repair_message=rep["message"])
        start = rep["params"]
    else:
        out["repaired"] = dict(ok=False, message=rep["message"], params=pub, J_kg_m=None,
                               periodicity_defect=None, energy_corrected_J_kg_m=None, savings_pct=None)
        start = pub
        notes.append(f"repair failed ({rep['message']}); the optimizations start from the published set")
    env = envelope_for(name, start, envelope)
    res = optimize(name, start, cfg, envelope=env, maxiter=maxiter, sinks=_with(sinks, progress, f"{name} optimum"))
    out["optimum"] = _opt_entry(res, J_ss, cfg)
    # fixed-M0 mode starts from a repaired set that kept the paper's M0
    fstart = start
    if abs(start["M0"] - pub["M0"]) > 0:
        r2 = repair(name, pub, cfg, variable="r_d_m")
        fstart = r2["params"] if r2["ok"] else pub
    res = optimize(name, fstart, cfg, fixed=("M0",), envelope=env, maxiter=maxiter,
                   sinks=_with(sinks, progress, f"{name} optimum, M0 fixed"))
    out["optimum_fixed_M0"] = _opt_entry(res, J_ss, cfg)
    for key in ("optimum", "optimum_fixed_M0"):
        o = out[key]
        base = out["repaired"] if out["repaired"].get("J_kg_m") is not None and key == "optimum" else None
        if base is not None and o["J_kg_m"] is not None and o["J_kg_m"] > base["J_kg_m"] * (1 + 1e-12):
            notes.append(f"{key} is worse than the repaired published point (should not happen)")
    if spec.damped and out["optimum"]["J_kg_m"] == 0.0:
        notes.append("P5 as stated is degenerate: a pure glide meets the energy-ratio constraint, so "
                     "the minimum fuel is zero; compare the energy-corrected fuel instead (docs/model.md, "
                     "\"P5 is degenerate\")")
    out["envelope"] = {k: list(v) for k, v in env.items()}
    out["notes"] = notes
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _with(sinks, progress, label):
    """Sinks plus a progress sink (``progress`` is a callable label -> sink, or None)."""
    extra = None if progress is None else progress(label)
    if extra is None:
        return sinks
    if sinks is None:
        return extra
    return [*(sinks if isinstance(sinks, (list, tuple)) else [sinks]), extra]
