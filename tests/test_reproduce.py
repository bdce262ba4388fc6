"""`shooting reproduce` writes a report and a summary; a failing stage is reported, not hidden."""
import json
import os

from shooting import reproduce as rep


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
