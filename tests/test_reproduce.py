"""`shooting reproduce` writes a report and a summary; a failing stage is reported, not hidden."""
import json
import os

from shooting.study import reproduce as rep


def test_reproduce_steady_stage(tmp_path):
    s = rep.reproduce(str(tmp_path), stages=["steady"], progress=None)
    assert s["ok"] and s["stages"]["steady"]["status"] == "ok"
    text = (tmp_path / "report.md").read_text()
    assert "paper (reference)" in text and "| P5 | J_ss_kg_m |" in text
    d = json.loads((tmp_path / "steady.json").read_text())
    assert set(d) == {"P1", "P2", "P3", "P4", "P5"}


def test_reproduce_failed_stage_is_reported(tmp_path, monkeypatch):
    def boom(out_dir, cfg, progress):
        raise RuntimeError("deliberate")

    monkeypatch.setitem(rep.STAGES, "steady", boom)
    s = rep.reproduce(str(tmp_path), stages=["steady"], progress=None)
    assert not s["ok"] and s["stages"]["steady"]["status"] == "failed"
    assert "deliberate" in (tmp_path / "report.md").read_text()
    assert os.path.exists(tmp_path / "reproduce.json")


def test_reproduce_exact_stage_writes_json_and_logs(tmp_path, monkeypatch):
    """The exact stage end to end on its cheapest case (the degenerate damped P5 glide)."""
    monkeypatch.setattr(rep, "EXACT_CASES", ["damped-P5"])
    s = rep.reproduce(str(tmp_path), stages=["exact"], progress=None)
    assert s["ok"], s["stages"]
    d = json.loads((tmp_path / "exact.json").read_text())
    assert d["damped-P5"]["status"] == 4 and d["damped-P5"]["J_kg_m"] == 0.0
    assert (tmp_path / "exact" / "damped-P5.json").exists()
    assert (tmp_path / "logs" / "solve-damped-P5.mcap").stat().st_size > 0
    assert (tmp_path / "logs" / "solve-damped-P5.rrd").stat().st_size > 0
    assert "damped-P5" in (tmp_path / "report.md").read_text()
