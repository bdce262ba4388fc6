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


@pytest.mark.parametrize("argv, field", [
    (["solve", "--case", "damped-P5", "--periods", "7"], "--periods"),
    (["solve", "--case", "damped-P5", "--periods", "0"], "--periods"),
    (["solve", "--case", "damped-P5", "--range-km", "1000"], "--range-km"),  # without --periods: was dropped
    (["solve", "--case", "periodic-P2", "--mach-equation", "printed"], "--mach-equation"),  # was ignored
    (["sweep", "--case", "periodic-P1", "--param", "mean-mach=15", "--workers", "-1"], "--workers"),  # hung
    (["sweep", "--case", "periodic-P1", "--param", "mean-mach=15", "--workers", "0"], "--workers"),
    (["sweep", "--case", "periodic-P1", "--param", "mean-mach=nan"], "mean-mach"),
])
def test_more_bad_input_is_a_one_line_error(capsys, argv, field):
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.count("\n") == 0 and field in err and "Traceback" not in err
    assert "array(" not in err


def test_abbreviated_options_are_not_expanded(capsys):
    """``--mach`` is not an option of ``steady``: argparse must not expand it to ``--mach-equation``."""
    with pytest.raises(SystemExit) as e:
        main(["steady", "--case", "P1", "--mach", "5.9"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "unrecognized arguments: --mach 5.9" in err


def test_a_failed_continuation_carries_no_solution_numbers():
    """A continuation to a level that fails is NOT_CONVERGED with the starting solution's numbers
    moved to ``start`` (None in their own fields), and its table prints (it used to raise KeyError)."""
    from shooting.problems.cruise.result import CruiseResult
    from shooting.problems.cruise.solve import _SOLUTION_FIELDS, _not_converged
    from shooting.study.exact import format_result

    prev = CruiseResult(case="periodic-P1", kind="periodic", status=0, success=True, J_kg_m=0.00146,
                        mean_mach=14.78, r_f_m=1194041.0, seed_J_kg_m=0.0015, iterations=3, nfev=4,
                        solve_time_s=1.0, route="seed", paper=dict(J_p_kg_m=None, J_ss_kg_m=None, savings_pct=None),
                        message="")
    out = _not_converged(CruiseResult(dict(prev)), "the continuation stalled", continued=True)
    assert out["success"] is False and all(out[k] is None for k in _SOLUTION_FIELDS)
    assert out["start"] == dict(J_kg_m=0.00146, mean_mach=14.78, r_f_m=1194041.0)
    assert "stalled" in format_result(out)


@pytest.mark.parametrize("argv, field", [
    (["sweep", "--case", "periodic-P1", "--param", "mean-mach=14:15:100000000000"], "--param mean-mach"),
    (["table2", "--out", "/dev/null/x"], "/dev/null/x"),  # an output folder that cannot be made
])
def test_unusable_grids_and_paths_are_one_line_errors(capsys, argv, field):
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert rc == 2 and field in err and "Traceback" not in err
