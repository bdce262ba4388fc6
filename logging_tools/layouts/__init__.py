"""Viewer layouts of a recording: a Foxglove layout (``.foxglove.json``) and a rerun blueprint (``.rbl``).

``solve.foxglove.json`` (shipped here, :data:`FOXGLOVE_SOLVE`) is the layout of a cruise solve:
four tabs, "Trajectory" (altitude, Mach, flight-path angle, mass/fuel against range in km),
"Controls" (alpha, throttle, switching function), "Convergence" (log10 residual, continuity,
boundary and step norms against iteration; the number of nodes apart) and "Log" (``/log``), all
read from the plain-number ``/plot/*`` channels (:mod:`logging_tools.plain`).  Import it in
Foxglove with *Layouts → Import from file*.  :func:`write_layout` writes, beside a recording,
the Foxglove layout made for its quantities (MCAP) or the rerun blueprint of its runs (.rrd,
opened with ``rerun FILE.rrd FILE.rbl``).
"""
from __future__ import annotations

import json
from pathlib import Path

from ..labels import CONTROL_NAMES, PHYSICAL_KEY, entity_prefix, field_name, label

__all__ = ["FOXGLOVE_SOLVE", "foxglove_layout", "write_layout", "blueprint_runs"]

#: the shipped Foxglove layout of a cruise solve
FOXGLOVE_SOLVE = Path(__file__).with_name("solve.foxglove.json")

_CRUISE = ["altitude_km", "mach", "gamma_deg", "V_m_s", "mass_kg", "fuel_burnt_kg", "heating_W_cm2",
           "load_factor", "specific_energy_MJ_kg", "ke_pe", "alpha_deg", "throttle", "switching_function"]


def _plot(title: str, ys: list[tuple[str, str]], x_path: str | None, x_label: str) -> dict:
    """A Plot panel: ``ys`` (message path, legend label); x from ``x_path`` of the current
    message ("path (current)") or, when None, the accumulated ``iteration`` field."""
    return {
        "title": title,
        "paths": [{"value": v, "enabled": True, "timestampMethod": "receiveTime", "label": lab} for v, lab in ys],
        "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "top",
        "showPlotValuesInLegend": False, "isSynced": False, "sidebarDimension": 200,
        "xAxisVal": "currentCustom" if x_path else "custom",
        "xAxisPath": {"value": x_path or "/plot/convergence.iteration", "enabled": True},
        "xAxisLabel": x_label,
    }


def _stack(ids: list[str], direction: str = "column"):
    """A binary split tree of panel ids (Foxglove's mosaic layout)."""
    if len(ids) == 1:
        return ids[0]
    half = len(ids) // 2
    return {"first": _stack(ids[:half], "row" if direction == "column" else "column"),
            "second": _stack(ids[half:], "row" if direction == "column" else "column"),
            "direction": direction, "splitPercentage": 100.0 * half / len(ids)}


def foxglove_layout(quantities: list[str] | None = None, x_field: str = "range_km",
                    blocks: tuple[str, ...] = ("continuity", "boundary"), counts: tuple[str, ...] = ("n_nodes",)) -> dict:
    """The Foxglove layout JSON of a solve whose final trajectory has the fields ``quantities``
    (default: the cruise quantities) against ``x_field``."""
    quantities = list(_CRUISE if quantities is None else quantities)
    x_path = f"/plot/final.{field_name(x_field)}[:]"
    x_label = label(x_field)
    config, tabs = {}, []

    def plots(names, prefix):
        ids = []
        for i, n in enumerate(names):
            pid = f"Plot!{prefix}{i}"
            f = field_name(n)
            config[pid] = _plot(label(n), [(f"/plot/final.{f}[:]", "final"), (f"/plot/trajectory.{f}[:]",
                                                                              "current iterate")], x_path, x_label)
            ids.append(pid)
        return ids

    traj = [n for n in quantities if n not in CONTROL_NAMES]
    ctrl = [n for n in quantities if n in CONTROL_NAMES]
    conv_paths = [("/plot/convergence.log10_residual_norm", "log10 residual norm")]
    conv_paths += [(f"/plot/convergence.log10_{field_name(b)}", f"log10 {label(b)}") for b in blocks]
    conv_paths.append(("/plot/convergence.log10_step_norm", "log10 step norm"))
    config["Plot!conv"] = _plot("log10 norms vs iteration", conv_paths, None, "iteration")
    conv = ["Plot!conv"]
    if counts:
        config["Plot!counts"] = _plot("counts vs iteration",
                                      [(f"/plot/convergence.{field_name(c)}", label(c)) for c in counts],
                                      None, "iteration")
        conv.append("Plot!counts")
    config["RawMessages!final"] = {"topicPath": "/solver/final.message", "diffEnabled": False,
                                   "diffMethod": "custom", "diffTopicPath": "", "showFullMessageForDiff": False}
    conv.append("RawMessages!final")
    config["RosOut!log"] = {"searchTerms": [], "minLogLevel": 1, "topicToRender": "/log"}
    for name, ids in (("Trajectory", plots(traj, "t")), ("Controls", plots(ctrl, "c")),
                      ("Convergence", conv), ("Log", ["RosOut!log"])):
        if ids:
            tabs.append({"title": name, "layout": _stack(ids)})
    config["Tab!main"] = {"activeTabIdx": 0, "tabs": tabs}
    return {"configById": config, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": "Tab!main"}


def blueprint_runs(rec) -> list[dict]:
    """The per-run bookkeeping :func:`logging_tools.blueprint.layout_blueprint` needs, rebuilt from
    a loaded recording (the entity prefixes follow the sink's naming, :func:`labels.entity_prefix`)."""
    out, used = [], set()
    for run in rec.runs:
        key, k = entity_prefix(run.label), 1
        while key in used:
            k += 1
            key = f"{entity_prefix(run.label)}_{k}"
        used.add(key)
        fin = run.final or {}
        phys = fin.get(PHYSICAL_KEY)
        if isinstance(phys, dict):
            groups = {"trajectory": [n for n in phys if n != "range_km"], "states": list(run.state_names)}
            timeline = "range_mm"
        elif isinstance(fin.get("trajectory"), dict):
            groups = {"trajectory": list(run.state_names)}
            from ..rerun_sink import x_timeline

            timeline = "range_mm" if "range_m" in fin["trajectory"] else x_timeline(str(run.config.get("x_name", "x")))[0]
        else:
            groups, timeline = {}, None
        blocks = list((run.records[0].get("residual_norms") or {}) if run.records else [])
        counts = [c for c in ("n_nodes",) if run.records and c in run.records[0]]
        tab = run.label if key == entity_prefix(run.label) else f"{run.label} ({k})"
        out.append({"prefix": key, "tab": tab, "label": run.label,
                    "groups": groups, "timeline": timeline,
                    "series": {"blocks": blocks, "reals": [], "counts": counts, "residual": "residual norm"}})
    return out


def _application_id(path) -> str:
    """The rerun application id of a recording (a blueprint applies to recordings of that id)."""
    try:
        from rerun.chunk import RrdReader

        return str(RrdReader(path).recordings()[0].application_id)
    except Exception:  # noqa: BLE001 - a cut file: the sinks' default name
        return "solve"


def write_layout(rec) -> Path:
    """Write the layout of a loaded recording beside its file; returns the path written."""
    stem = rec.path.with_suffix("")
    if rec.format == "mcap":
        last = rec.runs[-1]
        fin = last.final or {}
        phys = fin.get(PHYSICAL_KEY)
        if isinstance(phys, dict):
            layout = foxglove_layout([n for n in phys if n != "range_km"])
        else:
            names = [n for n in last.state_names]
            x_field = "range_km" if isinstance(fin.get("trajectory"), dict) and "range_m" in fin["trajectory"] \
                else str(last.config.get("x_name") or "x")
            layout = foxglove_layout(names, x_field)
        out = Path(f"{stem}.foxglove.json")
        out.write_text(json.dumps(layout, indent=2) + "\n")
        return out
    from ..blueprint import save_blueprint

    out = Path(f"{stem}.rbl")
    save_blueprint(blueprint_runs(rec), _application_id(rec.path), out)
    return out
