"""CLI: trim and steady output, and bad input (exit code 2, one line naming the field)."""
import json
import subprocess
import sys

import pytest


def run(*args):
    p = subprocess.run([sys.executable, "-m", "shooting", *args], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def test_trim_json_keys():
    rc, out, err = run("trim", "--h", "42600", "--mach", "14.419", "--json", "--speed-of-sound", "constant")
    assert rc == 0, err
    d = json.loads(out)
    for k in ("h_m", "mach", "alpha_deg", "throttle", "lift_to_drag", "heating_W_cm2", "load_factor",
              "fuel_per_range_kg_m", "model"):
        assert k in d
    assert d["model"]["speed_of_sound"] == "constant"
    assert abs(d["alpha_deg"] - 5.36) < 0.3


def test_trim_table_and_model_flags():
    rc, out, _ = run("trim", "--h", "43193", "--mach", "14.8", "--isp", "1720", "--gravity", "constant")
    assert rc == 0 and "angle of attack" in out and "I_sp 1720" in out


def test_steady_json():
    rc, out, err = run("steady", "--case", "P2", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["case"] == "P2" and d["paper"]["alpha_deg"] == 5.84
    assert all(r["within"] in (True, None) for r in d["comparison"])


@pytest.mark.parametrize("args,field,allowed", [
    (("trim", "--h", "42600", "--mach", "5.5"), "--mach", "[6, 40]"),
    (("trim", "--h", "42600", "--mach", "nan"), "--mach", "[6, 40]"),
    (("trim", "--h", "42600", "--mach", "six"), "--mach", "[6, 40]"),
    (("trim", "--h", "90000", "--mach", "10"), "--h", "[0, 86000] m"),
    (("trim", "--h", "-5", "--mach", "10"), "--h", "[0, 86000] m"),
    (("trim", "--h", "abc", "--mach", "10"), "--h", "[0, 86000] m"),
    (("trim", "--h", "40000", "--mach", "10", "--mass", "-3"), "--mass", "(0, inf] kg"),
    (("trim", "--h", "40000", "--mach", "10", "--isp", "-1"), "--isp", "(0, 100000] s"),
    (("trim", "--h", "40000", "--mach", "10", "--isp", "abc"), "--isp", "(0, 100000] s"),
    (("trim", "--h", "40000", "--mach", "10", "--R0", "1"), "--R0", "[100000, 1e+09] m"),
    (("steady", "--case", "P1", "--a-const", "0"), "--a-const", "(0, 10000] m/s"),
    (("trim", "--h", "40000", "--mach", "10", "--gravity", "flat"), "--gravity", "constant"),
    (("trim", "--h", "40000", "--mach", "10", "--bogus"), "--bogus", None),
    (("trim", "--h", "40000"), "--mach", None),
    (("steady", "--case", "P9"), "--case", "P5"),
])
def test_bad_input(args, field, allowed, capsys):
    """One line naming the field and (for values) its allowed range; exit code 2, no traceback.

    In-process (``cli.main``; argparse errors exit through SystemExit) to spare a Python start-up
    per case; :func:`test_bad_input_end_to_end` runs the console path once.
    """
    from shooting.cli import main
    try:
        rc = main(list(args))
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2
    assert "Traceback" not in err
    lines = [l for l in err.strip().splitlines() if l.strip()]
    assert len(lines) == 1, err
    assert field in lines[0]
    if allowed is not None:
        assert allowed in lines[0], lines[0]


def test_bad_input_end_to_end():
    rc, out, err = run("trim", "--h", "abc", "--mach", "10")
    assert rc == 2 and out == "" and "Traceback" not in err
    assert err.strip() == "shooting trim: error: argument --h: not a number: 'abc' (allowed: [0, 86000] m)"
