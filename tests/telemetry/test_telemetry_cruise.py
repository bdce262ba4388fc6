"""`shooting solve --case periodic-P1 --mcap F --rrd G`: physical quantities against range in both files.

One solve per module (about 10 s): smooth atmosphere only (``--no-us1976``).
"""
from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from logging_tools import load

pytest.importorskip("shooting.problems.cruise")


@pytest.fixture(scope="module")
def p1(tmp_path_factory):
    from shooting.cli import main

    d = tmp_path_factory.mktemp("p1")
    mcap, rrd = d / "p1.mcap", d / "p1.rrd"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["solve", "--case", "periodic-P1", "--no-us1976", "--mcap", str(mcap), "--rrd", str(rrd),
                     "--json"])
    assert code == 0
    return json.loads(out.getvalue()), mcap, rrd


def _plain_messages(path, topic):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        return [json.loads(m.data) for _, ch, m in make_reader(f).iter_messages(topics=[topic])]


def test_mcap_has_altitude_in_km_as_plain_numbers(p1):
    res, mcap, _ = p1
    finals = _plain_messages(mcap, "/plot/final")
    assert len(finals) == 1
    fin = finals[0]
    assert fin["label"] == "periodic-P1" and fin["x_name"] == "range_km"
    alt, rng = fin["altitude_km"], fin["range_km"]
    assert all(isinstance(v, float) for v in alt) and len(alt) == len(rng) > 100
    assert 30.0 < min(alt) < max(alt) < 60.0  # km, not metres, not scaled
    assert rng[0] == 0.0 and rng[-1] == pytest.approx(1194.041, abs=1e-3)
    # the same altitude as the exact (base64) record, from the scaled state h~ (h_s = 10 km)
    exact = load(mcap)
    h_scaled = exact.final["trajectory"]["h~"]
    assert np.allclose(alt, h_scaled * 10.0, rtol=0, atol=1e-12)
    assert exact.final["physical"]["altitude_km"].tobytes() == np.asarray(alt).tobytes()
    # fuel burnt at r_f is J r_f; throttle only 0 or 1 (bang-bang); Mach about the case's mean
    assert fin["fuel_burnt_kg"][-1] == pytest.approx(res["J_kg_m"] * 1194041.0, rel=1e-9)
    assert set(fin["throttle"]) == {0.0, 1.0}
    assert 14.0 < np.mean(fin["mach"]) < 15.5
    # the scaled states and costates stay, apart
    assert set(fin["states"]) >= {"h_scaled", "lam_h", "z_J"}
    # residual against iteration, plottable: log10 norms as numbers
    conv = _plain_messages(mcap, "/plot/convergence")
    assert [c["iteration"] for c in conv] == list(range(len(conv)))
    assert conv[-1]["log10_residual_norm"] < -8 and isinstance(conv[0]["n_nodes"], float)


def test_rrd_has_the_same_altitude_against_the_range_timeline(p1):
    from rerun.chunk import RrdReader

    _, mcap, rrd = p1
    fin = _plain_messages(mcap, "/plot/final")[0]
    vals, rng = [], []
    for ch in RrdReader(rrd).stream().to_chunks():
        if ch.entity_path == "/periodic-P1/trajectory/altitude_km/final" and not ch.is_static:
            rb = ch.to_record_batch()
            vals += [v[0] for v in rb.column(rb.schema.names.index("Scalars:scalars")).to_pylist()]
            rng += rb.column(rb.schema.names.index("range_mm")).to_pylist()
    order = np.argsort(rng, kind="stable")
    assert np.array_equal(np.asarray(vals)[order], fin["altitude_km"])
    assert np.allclose(np.asarray(rng)[order] * 1e-6, fin["range_km"], atol=5e-7)  # mm resolution
    rec = load(rrd)
    assert rec.final["physical"]["altitude_km"].tolist() == fin["altitude_km"]
    assert rec.runs[0].seed_plot is not None and "altitude_km" in rec.runs[0].seed_plot


def test_replay_layout_and_plots_of_the_solve(p1, tmp_path):
    from shooting.cli import main

    _, mcap, rrd = p1
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["replay", str(mcap), "--layout", "--plot", str(tmp_path)]) == 0
        assert main(["replay", str(rrd), "--layout"]) == 0
    layout = json.loads(mcap.with_suffix(".foxglove.json").read_text())
    fields = set(_plain_messages(mcap, "/plot/final")[0])
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    finals = [p for p in paths if p.startswith("/plot/final.")]
    assert finals and all(p.split(".", 1)[1].split("[")[0] in fields for p in finals)
    assert any(p.endswith("altitude_km[:]") for p in finals)
    assert rrd.with_suffix(".rbl").stat().st_size > 0
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["p1_controls.png", "p1_convergence.png", "p1_trajectory.png"]
