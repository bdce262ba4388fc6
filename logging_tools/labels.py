"""Display names shared by the rerun blueprint and the replay plots (no heavy imports)."""
from __future__ import annotations

__all__ = ["LABELS", "RANGE_KEY"]

#: view and axis titles for common names (anything else is shown as is)
LABELS = {
    "h_m": "altitude h [m]", "V_m_s": "speed V [m/s]", "gamma_rad": "flight-path angle γ [rad]",
    "gamma_deg": "flight-path angle γ [deg]", "alpha_rad": "angle of attack α [rad]",
    "alpha_deg": "angle of attack α [deg]", "Mach": "Mach", "M": "Mach", "throttle": "throttle",
    "m_kg": "mass [kg]", "range_m": "range [m]",
}

#: a trajectory key that, when present, is the range in metres (for problems whose x is scaled):
#: the rerun ``range`` timeline and the x axis of the replay plots use it
RANGE_KEY = "range_m"
