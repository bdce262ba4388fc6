"""The damped energy-drawdown family: the glide end (phi = 1), an energy-neutral period from a
cached restart state (tests/problems/data/damped_phi0_restart.json, written by runs/solve_damped.py
--family), and the one-line input errors.  Heavy cases (the family by continuation, the chains)
run in ``shooting reproduce``'s damped stage."""
import json
import os

import numpy as np
import pytest

from shooting.errors import InputError
from shooting.problems.cruise.damped import damped_setup
from shooting.problems.cruise.damped_result import DampedStatus
from shooting.study.damped import solve_drawdown

RESTART = os.path.join(os.path.dirname(__file__), "data", "damped_phi0_restart.json")


@pytest.fixture(scope="module")
def setup():
    return damped_setup()


def test_phi_one_is_todays_glide(setup):
    r = solve_drawdown(1.0, setup=setup)
    assert r["status"] == DampedStatus.GLIDE and r["success"]
    assert r["J_kg_m"] == 0.0 and r["fuel_kg"] == 0.0
    c = r["cycles"][0]
    assert c["ke_pe_end"] == pytest.approx(c["ke_pe_start"], rel=1e-9)
    drawn = c["specific_energy_start_J_kg"] - c["specific_energy_end_J_kg"]
    assert drawn == pytest.approx(setup.delta_e_glide_J_kg, rel=1e-8)
    assert r["energy_corrected_J_kg_m"] > r["J_ss_kg_m"]  # the glide spends its energy: worse than steady
    b = r.summary()["baselines"]
    assert set(b) == {"glide_then_steady", "unconstrained"}
    assert b["unconstrained"]["fuel_kg"] == 0.0 and b["unconstrained"]["never_worse"]
    g = b["glide_then_steady"]
    assert g["status"] == "ok" and g["fuel_kg"] > 0.0
    wg = g["with_glide"]  # a real glide to the steady point, then steady: cheaper than the zero-range limit
    assert wg["success"] and 0.0 < wg["range_m"] < r["range_m"] and 0.0 < wg["fuel_kg"] < g["fuel_kg"]
    assert r["savings_pct"]["glide_then_steady"] == 100.0


@pytest.mark.skipif(not os.path.exists(RESTART), reason="no cached restart state")
def test_energy_neutral_period_from_restart(setup):
    with open(RESTART) as f:
        rs = json.load(f)
    per = tuple(rs["throttles"])
    guess = tuple(np.asarray(rs[k], float) for k in ("x", "y", "p"))
    r = solve_drawdown(rs["drawdown"], setup=setup, guess=guess, per_period=per, baselines=False)
    assert r["status"] == DampedStatus.OPTIMAL, r["message"]
    assert r["J_kg_m"] > 0.0
    assert r["checks"]["passed"] and r["checks"]["switching_sign_ok"]
    assert r["checks"]["dH_dalpha_max_deg"] < 1e-8
    assert r["bc_residual_max"] < 1e-9
    assert max(abs(v) for v in r["cycle_ratio_residuals"]) < 1e-9
    c = r["cycles"][0]
    assert c["specific_energy_end_J_kg"] == pytest.approx(c["specific_energy_start_J_kg"], rel=1e-9)
    assert r["cycles"][0]["burn_m"] > 0.0


@pytest.mark.parametrize("phi", [-0.1, 1.5])
def test_drawdown_out_of_range(phi, setup):
    with pytest.raises(InputError, match="drawdown"):
        solve_drawdown(phi, setup=setup)


@pytest.mark.parametrize("argv", [["--drawdown", "1.5"], ["--drawdown", "-1"], ["--periods", "0"]])
def test_cli_bad_values_exit_2(argv, capsys):
    from shooting.cli import main

    try:
        code = main(["solve", "--case", "damped-P5", *argv])
    except SystemExit as exc:  # argparse's own range check
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
