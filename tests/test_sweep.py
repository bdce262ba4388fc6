"""`shooting sweep` on Dask: a 2 x 1 sweep on a 2-worker LocalCluster equals the solves run alone."""
import json

import numpy as np
import pytest

from shooting.cli import main
from shooting.problems.cruise import solve_case
from shooting.problems.cruise.solve import solve_at_level
from shooting.study.sweep import grid_points, parse_param, run_sweep

pytest.importorskip("distributed")

_SEEDS = {}


@pytest.fixture(scope="module")
def p1():
    return solve_case("periodic-P1", both_atmospheres=False, seed_cache=_SEEDS)


def test_param_specs():
    assert parse_param("mean-mach=14.6:15.6:6")[1] == pytest.approx(np.linspace(14.6, 15.6, 6).tolist())
    assert parse_param("range-km=900,1700") == ("range_km", [900.0, 1700.0])
    assert parse_param("range-km=1200") == ("range_km", [1200.0])
    assert len(grid_points({"mean_mach": [1, 2, 3], "range_km": [4, 5]})) == 6


@pytest.mark.parametrize("spec", ["mean-mach=5:6:2", "range-km=0", "range-km=-5,10", "speed=3", "mean-mach=a:b:c"])
def test_bad_params_are_one_line_errors(spec, capsys):
    assert main(["sweep", "--case", "periodic-P1", "--param", spec]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--param" in err


def test_two_points_on_a_local_cluster_equal_the_solves_alone(p1, tmp_path):
    M = [round(p1.mean_mach, 4), round(p1.mean_mach + 0.1, 4)]
    R = p1.r_f_m / 1e3
    out = run_sweep("periodic-P1", {"mean_mach": M, "range_km": [R]}, out_dir=str(tmp_path), workers=2,
                    progress=None, start=p1)
    assert out["workers"] == 2 and out["scheduler"].startswith("LocalCluster")
    assert [p["mean_mach"] for p in out["points"]] == M
    for pt in out["points"]:
        assert pt["success"] and pt["status"] == 0, pt["message"]
        alone = solve_at_level(p1, mean_mach=pt["mean_mach"], range_m=1e3 * pt["range_km"])
        assert alone.success
        assert pt["J_kg_m"] == pytest.approx(alone.J_kg_m, rel=1e-8)
        assert pt["savings_pct"] == pytest.approx(alone.savings_pct, abs=1e-6)
        assert (tmp_path / "points" / f"{pt['key']}.mcap").stat().st_size > 0
        assert (tmp_path / "points" / f"{pt['key']}.rrd").stat().st_size > 0
    assert out["points"][1]["started_from"] == out["points"][0]["key"]  # from its converged neighbour
    assert (tmp_path / "sweep.csv").read_text().count("\n") == 3
    assert (tmp_path / "savings_heatmap.png").exists() and (tmp_path / "along_mean_mach.png").exists()
    # resumable: a rerun skips the converged points (in this process: nothing left to solve)
    again = run_sweep("periodic-P1", {"mean_mach": M, "range_km": [R]}, out_dir=str(tmp_path), workers=1,
                      progress=None, start=p1)
    assert again["skipped"] == 2
    assert [p["J_kg_m"] for p in again["points"]] == [p["J_kg_m"] for p in out["points"]]
    d = json.loads((tmp_path / "sweep.json").read_text())
    assert set(d) >= {"points", "scheduler", "workers"}
    assert set(d["points"][0]) >= {"mean_mach", "range_km", "status", "success", "J_kg_m", "steady_J_kg_m",
                                   "savings_pct"}
