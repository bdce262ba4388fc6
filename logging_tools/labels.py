"""Display names shared by the rerun blueprint, the Foxglove layout and the replay plots.

No heavy imports.  Every name a solver logs (a state with its unit, a quantity of a
``physical`` block) gets a title with the unit in brackets; anything else is shown as is
(``label(name)``), with the scaled-state tilde spelled out.
"""
from __future__ import annotations

import re

__all__ = ["LABELS", "RANGE_KEY", "PHYSICAL_KEY", "CONTROL_NAMES", "PALETTE", "label", "field_name",
           "residual_label", "entity_prefix"]

#: view and axis titles for common names
LABELS = {
    "h_m": "altitude h [m]", "V_m_s": "speed V [m/s]", "gamma_rad": "flight-path angle γ [rad]",
    "gamma_deg": "flight-path angle γ [deg]", "alpha_rad": "angle of attack α [rad]",
    "alpha_deg": "angle of attack α [deg]", "Mach": "Mach number M", "M": "Mach number M",
    "mach": "Mach number M", "throttle": "throttle s", "m_kg": "mass m [kg]", "mass_kg": "mass m [kg]",
    "range_m": "range r [m]", "range_km": "range r [km]", "altitude_km": "altitude h [km]",
    "heating_W_cm2": "heating rate [W/cm²]", "heating_rate_W_cm2": "heating rate [W/cm²]",
    "load_factor": "load factor n [g]", "fuel_burnt_kg": "fuel burnt [kg]",
    "specific_energy_MJ_kg": "specific energy e [MJ/kg]", "specific_energy_J_kg": "specific energy e [J/kg]",
    "ke_pe": "K.E./P.E.", "switching_function": "switching function Δ (burn where Δ < 0)",
    "lift_to_drag": "lift-to-drag L/D", "t_s": "time t [s]", "tau_rad": "phase τ [rad]",
    "x_nd": "displacement x (non-dimensional)", "v_nd": "velocity v (non-dimensional)",
    "tau (r / r_f)": "τ = r / r_f", "z_J": "cost accumulator z_J (J / J_s)",
    "z_M": "Mach accumulator z_M", "n_nodes": "number of nodes", "objective": "objective",
    "constraint_violation": "constraint violation", "step_norm": "step norm ‖Δz‖",
    "residual_norm": "residual norm ‖F‖₂", "objective_J_kg_m": "objective J [kg/m]",
    "continuity": "continuity defects ‖c‖₂", "boundary": "boundary residuals ‖bc‖₂",
    "constraint": "constraint |c|",
}

#: a trajectory key that, when present, is the range in metres (for problems whose x is scaled)
RANGE_KEY = "range_m"

#: the record key of the physical quantities a problem adds (``shooting.problems.cruise.telemetry``)
PHYSICAL_KEY = "physical"

#: names shown in the "controls" views rather than the "trajectory" views
CONTROL_NAMES = ("alpha_deg", "alpha_rad", "throttle", "switching_function")

#: distinct colours (RGB, the Tableau 10 set) for the series of one plot
PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def label(name: str) -> str:
    """Title of a quantity: :data:`LABELS`, else a scaled state ``h~`` as ``h / h_s``, a
    costate ``lam_h`` as ``λ_h``, anything else unchanged."""
    if name in LABELS:
        return LABELS[name]
    if name.endswith("~"):
        return f"scaled {name[:-1]} ({name[:-1]} / {name[:-1]}_s)"
    if name.startswith("lam_"):
        return f"costate λ_{name[4:]} (scaled)"
    return name


def field_name(name: str) -> str:
    """A JSON field name a Foxglove message path can address: ASCII letters, digits, ``_``
    (``h~`` -> ``h_scaled``, ``α_rad`` -> ``_rad``, a leading digit prefixed by ``_``)."""
    s = name[:-1] + "_scaled" if name.endswith("~") else name
    s = re.sub(r"[^A-Za-z0-9_]", "_", s)
    return s if s and not s[0].isdigit() else f"_{s}"


def residual_label(options: dict | None, records_have_objective: bool) -> str:
    """What ``residual_norm`` means in a run: the residual 2-norm of a shooting solve, or the
    objective of an optimizer (``options["residual_norm"]`` names it, e.g. "objective J_kg_m")."""
    meaning = (options or {}).get("residual_norm")
    if isinstance(meaning, str) and meaning:
        key = meaning.replace("objective ", "objective_") if meaning.startswith("objective ") else meaning
        return LABELS.get(key, meaning)
    return "objective" if records_have_objective else LABELS["residual_norm"]


def entity_prefix(label: str) -> str:
    """The rerun entity path part of a run labelled ``label``: letters, digits, ``.``, ``-``,
    ``_`` (``"P1 optimum, M0 fixed"`` -> ``"P1_optimum_M0_fixed"``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", str(label)).strip("_") or "run"
