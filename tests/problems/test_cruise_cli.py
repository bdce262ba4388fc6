"""`shooting solve`: JSON keys, table, exit codes, telemetry files."""
import json

import pytest

from shooting.cli import main


def test_solve_damped_json(capsys, tmp_path):
    mcap = tmp_path / "p5.mcap"
    rc = main(["solve", "--case", "damped-P5", "--json", "--mcap", str(mcap), "--out", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    for k in ("status", "success", "periodicity_defect", "J_kg_m", "seed_J_kg_m", "energy_corrected_J_kg_m",
              "savings_pct", "iterations"):
        assert k in out
    assert out["J_kg_m"] == 0.0 and out["status"] == 4
    assert mcap.exists() and mcap.stat().st_size > 0
    assert (tmp_path / "damped-P5.json").exists() and (tmp_path / "damped-P5.png").exists()


def test_solve_table_and_bad_case(capsys):
    rc = main(["solve", "--case", "damped-P5"])
    text = capsys.readouterr().out
    assert rc == 0 and "energy-corrected" in text
    with pytest.raises(SystemExit) as e:
        main(["solve", "--case", "periodic-P9"])
    assert e.value.code == 2


@pytest.mark.parametrize("argv, field", [(["--route", "relaxed"], "route"), (["--free-range"], "free_range"),
                                         (["--route", "periodic-P1"], "route")])
def test_solve_options_the_damped_case_rejects(capsys, argv, field):
    rc = main(["solve", "--case", "damped-P5"] + argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and field in err and "Traceback" not in err


@pytest.mark.parametrize("argv, field", [(["--mean-mach", "6.5"], "--mean-mach"), (["--mean-mach", "16.5"], "--mean-mach"),
                                         (["--range-km", "0"], "--range-km"), (["--range-km", "-100"], "--range-km")])
def test_solve_level_outside_the_envelope_is_a_one_line_error(capsys, argv, field):
    rc = main(["solve", "--case", "periodic-P2"] + argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and field in err and "Traceback" not in err
