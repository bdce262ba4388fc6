"""The clients of ``shooting.study.cluster`` record when each task ran (``timeline()``), in this
process and on a 2-worker LocalCluster (from the scheduler's task stream), and the exact stage
turns it into its task table."""
import time

from shooting.study import exact
from shooting.study.cluster import open_client


def _sleep(t, *deps):
    time.sleep(t)
    return t


def test_serial_and_dask_timelines_follow_the_dependencies():
    for workers in (1, 2):
        with open_client(None, workers) as client:
            a = client.submit(_sleep, 1.0, key="a")
            b = client.submit(_sleep, 0.1, a, key="b")  # waits for a
            c = client.submit(_sleep, 1.0, key="c")
            assert (a.result(), b.result(), c.result()) == (1.0, 0.1, 1.0)
            rows = {r["key"]: r for r in exact.task_timeline(client.timeline())}
        assert set(rows) == {"a", "b", "c"}
        assert rows["b"]["start_s"] >= rows["a"]["start_s"] + rows["a"]["seconds"] - 0.05  # (workers stamp their own times)
        assert all(r["seconds"] >= 0.09 for r in rows.values())
        if workers == 2:  # a and c independent: on two workers, overlapping
            assert rows["a"]["worker"] != rows["c"]["worker"]
            first, second = sorted((rows["a"], rows["c"]), key=lambda r: r["start_s"])
            assert second["start_s"] < first["start_s"] + first["seconds"]
        else:
            assert {r["worker"] for r in rows.values()} == {0}


def test_exact_stage_reports_its_task_timeline(monkeypatch, tmp_path):
    monkeypatch.setattr(exact, "task_case", lambda name, *a, **k: {"case": name, "success": True})
    monkeypatch.setattr(exact, "task_finish", lambda res, *a, **k: res)
    monkeypatch.setattr(exact, "task_relaxed", lambda name, *a, **k: {"case": name, "success": True})
    monkeypatch.setattr(exact, "task_free_range", lambda name, *a, **k: {"case": name, "success": True})
    monkeypatch.setattr(exact, "write_outputs", lambda res, d: None)
    timeline = []
    results, found = exact.run_exact(out_dir=str(tmp_path), jobs=1, timeline=timeline)
    keys = [r["key"] for r in timeline]
    assert len(keys) == len(results) * 2 + len(found["relaxed"]) + len(found["free_range"])
    assert keys[0].startswith("case-") and timeline[0]["start_s"] == 0.0
    md = exact.format_timeline(timeline)
    assert md.startswith("### Task timeline") and md.count("\n| ") == len(keys) + 1
    assert exact.format_timeline([]) == ""
