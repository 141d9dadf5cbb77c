"""The journal: one durable line per record, readable by run, robust to a line torn by a kill."""

from __future__ import annotations

from durumi_fdi.batch.journal import Journal, read_journal, summarize


def test_records_of_each_run_are_kept_apart(tmp_path):
    path = tmp_path / "batch.jsonl"
    with Journal(path, "r1") as j:
        j.write({"log": "a", "status": "ok", "timings": {"ingest": 0.5}})
    with Journal(path, "r2") as j:
        j.write({"log": "a", "status": "skipped", "timings": {}})
        j.write({"log": "b", "status": "failed", "error": "b: bad", "timings": {}})
    assert [r["log"] for r in read_journal(path)] == ["a", "a", "b"]
    s = summarize(read_journal(path, "r2"), wall_s=2.0)
    assert (s["logs"], s["ok"], s["skipped"], s["failed"], s["logs_per_s"]) == (2, 0, 1, 1, 1.0)
    assert s["failed_logs"] == [{"log": "b", "error": "b: bad"}]


def test_a_line_torn_by_a_kill_costs_only_that_line(tmp_path):
    path = tmp_path / "batch.jsonl"
    with Journal(path, "r1") as j:
        j.write({"log": "a", "status": "ok"})
    with open(path, "a") as f:
        f.write('{"run_id": "r1", "log": "b", "sta')  # the process was killed mid-write
    with Journal(path, "r2") as j:
        j.write({"log": "c", "status": "ok"})
    assert [r["log"] for r in read_journal(path)] == ["a", "c"]
