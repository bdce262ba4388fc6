"""Solve the exact damped, K.E./P.E.-matched cruise TPBVP (damped-P5) with logs and figures.

Usage: python runs/solve_damped.py [--out DIR]
Writes <DIR>/exact/damped-P5.{json,png} and <DIR>/logs/solve-damped-P5.{mcap,rrd}; prints J beside
the energy change and the energy-corrected fuel (docs/model.md, "P5 is degenerate").
"""
import argparse
import os
import sys

from logging_tools import open_sinks

from shooting.problems.cruise import solve_case
from shooting.study.exact import format_result, write_outputs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("runs", "out"))
    ap.add_argument("--family", action="store_true",
                    help="also the drawdown family phi = 0, 0.5, 1 (docs/damped.md); writes <DIR>/damped_family.json "
                         "and the phi = 0 restart state used by the tests")
    ap.add_argument("--unconstrained", action="store_true",
                    help="only the baselines of phi = 0 from the cached restart state (tests/problems/data); writes "
                         "<DIR>/damped_phi0_baselines.json and the unconstrained extremal used by the tests")
    args = ap.parse_args(argv)
    if args.unconstrained:
        return unconstrained(args.out)
    logs = os.path.join(args.out, "logs")
    os.makedirs(logs, exist_ok=True)
    with open_sinks(mcap=os.path.join(logs, "solve-damped-P5.mcap"), rrd=os.path.join(logs, "solve-damped-P5.rrd"),
                    name="solve-damped-P5") as sink:
        res = solve_case("damped-P5", sinks=sink, log=lambda s: print(s, file=sys.stderr, flush=True))
    write_outputs(res, os.path.join(args.out, "exact"))
    print(format_result(res))
    if args.family:
        import json

        from shooting.study.damped import format_damped, solve_family
        from shooting.study.output import dumps

        fam = solve_family([0.0, 0.5, 1.0], log=lambda s: print(s, file=sys.stderr, flush=True))
        with open(os.path.join(args.out, "damped_family.json"), "w") as f:
            f.write(dumps([r.summary() for r in fam], indent=1))
        for r in fam:
            print(format_damped(r))
        if fam[0]["success"]:
            path = os.path.join(os.path.dirname(__file__), "..", "tests", "problems", "data", "damped_phi0_restart.json")
            with open(path, "w") as f:
                json.dump(dict(drawdown=0.0, **fam[0].summary()["restart"]), f)
    return 0 if res["success"] else 1


def unconstrained(out_dir):
    """phi = 0 from the cached restart, with both baselines; the unconstrained extremal stored as a test seed."""
    import json

    import numpy as np

    from shooting.study.damped import format_damped, solve_drawdown
    from shooting.study.output import dumps

    data = os.path.join(os.path.dirname(__file__), "..", "tests", "problems", "data")
    with open(os.path.join(data, "damped_phi0_restart.json")) as f:
        rs = json.load(f)
    guess = tuple(np.asarray(rs[k], float) for k in ("x", "y", "p"))
    res = solve_drawdown(rs["drawdown"], guess=guess, per_period=tuple(rs["throttles"]),
                         log=lambda s: print(s, file=sys.stderr, flush=True))
    os.makedirs(out_dir, exist_ok=True)
    with open(os.path.join(out_dir, "damped_phi0_baselines.json"), "w") as f:
        f.write(dumps(res.summary(), indent=1))
    print(format_damped(res))
    unc = res["baselines"]["unconstrained"]
    if unc.get("restart") is not None:
        with open(os.path.join(data, "unconstrained_phi0_restart.json"), "w") as f:
            json.dump(dict(drawdown=rs["drawdown"], throttles=unc["throttle_arcs"], status=unc["status"],
                           fuel_kg=unc["fuel_kg"], **unc["restart"]), f)
    return 0 if res["success"] else 1


if __name__ == "__main__":
    sys.exit(main())
