"""`shooting replay FILE [--json] [--plot DIR]`: convergence history and final trajectory of a log."""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def register(sub):
    p = sub.add_parser(
        "replay", help="print (and plot) a solve recorded in an .mcap or .rrd telemetry file",
        description="Read a telemetry file written with --mcap or --rrd (MCAP or rerun; a truncated "
                    "MCAP file is read up to its last complete chunk) and print the convergence "
                    "history and a summary of the final trajectory.")
    p.add_argument("file", metavar="FILE", help="an .mcap or .rrd file written by logging_tools")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: iterations, final (status, success, trajectory as "
                        "named arrays), metadata, runs")
    p.add_argument("--plot", metavar="DIR",
                   help="write <stem>_convergence.png and <stem>_trajectory.png into DIR")
    p.set_defaults(func=run)


def _g(v, spec=".3e"):
    if v is None:
        return "-"
    v = float(v)
    return format(v, spec) if np.isfinite(v) else str(v)


def _history(run) -> str:
    from ._common import format_table

    blocks: list[str] = []
    for r in run.records:
        blocks += [b for b in (r.get("residual_norms") or {}) if b not in blocks]
    rows = [[str(r["iteration"]), _g(r.get("residual_norm")),
             *[_g((r.get("residual_norms") or {}).get(b)) for b in blocks],
             _g(r.get("step_norm")), _g(r.get("wall_time_s"), ".3f")] for r in run.records]
    return format_table(rows, ["iter", "residual_norm", *blocks, "step_norm", "wall_s"])


def _summary(run) -> list[str]:
    from ._common import format_table

    fin = run.final
    if fin is None:
        return ["final: none recorded (the file ends before the solve finished)"]
    ok = "success" if fin.get("success") else "failed"
    out = [f"final: status {fin.get('status')} ({ok}), {fin.get('niter')} evaluations: {fin.get('message')}"]
    traj = fin.get("trajectory")
    if not isinstance(traj, dict) or "x" not in traj:
        return out + ["trajectory: none recorded"]
    x = np.asarray(traj["x"], dtype=float)
    xname = run.config.get("x_name") or "x"
    out.append(f"trajectory: {x.size} points, {xname} from {_g(x[0], '.6g')} to {_g(x[-1], '.6g')}")
    rows = []
    for k, v in traj.items():
        v = np.asarray(v)
        if k in ("x", "y") or v.shape != x.shape or v.size == 0:
            continue
        v = v.astype(float)
        rows.append([k, _g(v[0], ".6g"), _g(v[-1], ".6g"), _g(np.nanmin(v), ".6g"), _g(np.nanmax(v), ".6g")])
    if rows:
        out.append(format_table(rows, ["name", "start", "end", "min", "max"]))
    return out


def run(args) -> int:
    from logging_tools.replay import load, recording_to_json

    rec = load(args.file)
    plots = []
    if args.plot:
        from logging_tools.plots import plot_recording

        try:
            plots = plot_recording(rec, args.plot)
        except OSError as exc:
            raise InputError("--plot", f"cannot write plots to {args.plot}: {exc.strerror or exc}",
                             "a writable directory") from None
    if args.json:
        from ._common import print_json

        obj = recording_to_json(rec)
        obj["plots"] = [str(p) for p in plots]
        print_json(obj)
        return 0
    meta = rec.metadata.get("package") or {}
    rev = (meta.get("git_revision") or "")[:10] or "unknown"
    print(f"{rec.path} ({rec.format}, {'complete' if rec.complete else 'TRUNCATED'}; "
          f"shooting {meta.get('version') or '?'}, git {rev}; {len(rec.runs)} solve(s))")
    if rec.warning:
        print(f"warning: {rec.warning}")
    for r in rec.runs:
        print()
        print(f"run {r.index}: {r.label} ({r.config.get('solver', '?')}), {len(r.records)} iterate(s)")
        if r.records:
            print(_history(r))
        for line in _summary(r):
            print(line)
        for level, text in r.logs:
            if level in ("warning", "error", "fatal"):
                print(f"log {level}: {text}")
    for p in plots:
        print(f"wrote {p}")
    return 0
