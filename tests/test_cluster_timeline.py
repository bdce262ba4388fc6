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


def _pid(*deps):
    import os

    return os.getpid()


def test_a_shared_cluster_serves_every_client_opened_inside_it():
    """Inside ``shared_cluster(2)`` two ``open_client(None, 2)`` blocks run on the same worker
    processes (the cluster is not closed by the first), each client's timeline holds only its own
    tasks, and a one-worker client still runs in this process."""
    import os

    from shooting.study.cluster import shared_cluster

    with shared_cluster(2):
        with open_client(None, 2) as c1:
            pids1 = {c1.submit(_pid, i, key=f"p{i}").result() for i in range(4)}
            keys1 = {r["key"] for r in c1.timeline()}
        with open_client(None, 2) as c2:
            assert "shared" in c2.scheduler
            pids2 = {c2.submit(_pid, i, key=f"q{i}").result() for i in range(4)}
            keys2 = {r["key"] for r in c2.timeline()}
        with open_client(None, 1) as c3:
            assert c3.submit(_pid, key="here").result() == os.getpid()
    assert os.getpid() not in pids1 | pids2
    assert pids1 & pids2  # the same worker processes served both clients
    assert {f"p{i}" for i in range(4)} <= keys1 and not keys2 & keys1 and {f"q{i}" for i in range(4)} <= keys2
