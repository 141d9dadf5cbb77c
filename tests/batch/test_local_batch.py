"""Batch on the local process pool: journal, summary, a crashing worker fails only its log, resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from durumi_fdi.batch.journal import read_journal
from durumi_fdi.batch.runner import run_batch
from durumi_fdi.batch.task import CRASH_EXIT_CODE, TEST_CRASH_ENV


def _names(records, status=None):
    return sorted(os.path.basename(r["log"]) for r in records if status is None or r["status"] == status)


def test_batch_processes_every_log_and_journals_one_line_each(tmp_path, make_logs):
    logs = make_logs(tmp_path / "in", 4)
    s = run_batch([tmp_path / "in"], tmp_path / "out", workers=2, progress=False, stages=())
    assert (s["logs"], s["ok"], s["failed"], s["skipped"]) == (4, 4, 0, 0)
    recs = read_journal(tmp_path / "out" / "batch.jsonl")
    assert _names(recs) == [p.name for p in logs]
    assert all(r["run_id"] == s["run_id"] and "ingest" in r["timings"] and r["completeness"] == "complete"
               for r in recs)
    assert all((tmp_path / "out" / f"{p.stem}.mcap").is_file() for p in logs)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["ok"] == 4


def test_a_rerun_skips_unchanged_logs_and_runs_changed_ones(tmp_path, make_logs, write_log):
    logs = make_logs(tmp_path / "in", 3)
    run_batch([tmp_path / "in"], tmp_path / "out", workers=2, progress=False, stages=())
    write_log(logs[1], rows=2100, seed=9)
    s = run_batch([tmp_path / "in"], tmp_path / "out", workers=2, progress=False, stages=())
    recs = read_journal(tmp_path / "out" / "batch.jsonl", s["run_id"])
    assert _names(recs, "skipped") == ["f00.csv", "f02.csv"] and _names(recs, "ok") == ["f01.csv"]


def test_a_bad_log_fails_alone_with_its_reason(tmp_path, make_logs):
    make_logs(tmp_path / "in", 2)
    (tmp_path / "in" / "bad.csv").write_text("# durumi-fdi csv log 1\ntime[s],airspeed[m/s]\n0,1\n")
    s = run_batch([tmp_path / "in"], tmp_path / "out", workers=2, progress=False, stages=())
    assert (s["ok"], s["failed"]) == (2, 1)
    (bad,) = s["failed_logs"]
    assert bad["log"].endswith("bad.csv") and "missing columns" in bad["error"]


@pytest.mark.parametrize("mode", ["exit", "segv"])
def test_a_log_that_kills_its_worker_is_failed_and_the_rest_finish(tmp_path, make_logs, monkeypatch, mode):
    logs = make_logs(tmp_path / "in", 6)
    monkeypatch.setenv(TEST_CRASH_ENV, f"f02:{mode}")
    s = run_batch([tmp_path / "in"], tmp_path / "out", workers=2, progress=False, stages=())
    recs = read_journal(tmp_path / "out" / "batch.jsonl")
    assert _names(recs) == [p.name for p in logs], "every log exactly once"
    assert _names(recs, "failed") == ["f02.csv"] and s["ok"] == 5
    (crash,) = s["failed_logs"]
    expected = "signal SIGSEGV" if mode == "segv" else f"code {CRASH_EXIT_CODE}"
    assert expected in crash["error"] and crash["error"].startswith(str(logs[2]))


def test_an_interrupted_batch_resumes_with_only_the_unfinished_logs(tmp_path, make_logs):
    logs = make_logs(tmp_path / "in", 10, rows=3000)
    journal = tmp_path / "out" / "batch.jsonl"
    cli = os.path.join(os.path.dirname(sys.executable), "durumi-fdi")
    cmd = [cli, "batch", str(tmp_path / "in"), "-o", str(tmp_path / "out"), "--workers", "1", "--no-progress",
           "--stages", "ingest"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    try:
        while len(read_journal(journal)) < 3:  # await the third finished log
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the batch made no progress"
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the batch driver and its pool worker
        proc.wait(timeout=60)
    first = read_journal(journal)
    done = set(_names(first))
    assert 3 <= len(done) < len(logs), "killed mid-run"
    assert not (tmp_path / "out" / "summary.json").exists()

    s = run_batch([tmp_path / "in"], tmp_path / "out", workers=1, progress=False, stages=())
    second = read_journal(journal, s["run_id"])
    assert _names(second) == [p.name for p in logs]
    ran, skipped = set(_names(second, "ok")), set(_names(second, "skipped"))
    assert done <= skipped, "finished logs are not run again"
    assert ran and not ran & done
    assert len(skipped - done) <= 1, "at most the log in flight at the kill had finished unrecorded"
    assert s["failed"] == 0


def test_an_edited_truth_sidecar_makes_its_log_run_again(tmp_path, make_logs):
    logs = make_logs(tmp_path / "in", 2)
    sidecar = logs[0].with_name("f00.truth.json")
    sidecar.write_text('{"format": "durumi-fdi truth 1", "condition": "normal", "faults": [], '
                       '"true_derivatives": {"Cm_de": -1.2}}')
    run_batch([tmp_path / "in"], tmp_path / "out", workers=1, progress=False, stages=())
    sidecar.write_text('{"format": "durumi-fdi truth 1", "condition": "normal", "faults": [], '
                       '"true_derivatives": {"Cm_de": -1.3}}')
    s = run_batch([tmp_path / "in"], tmp_path / "out", workers=1, progress=False, stages=())
    recs = read_journal(tmp_path / "out" / "batch.jsonl", s["run_id"])
    assert _names(recs, "ok") == ["f00.csv"] and _names(recs, "skipped") == ["f01.csv"]


def test_other_parameters_make_every_log_run_again(tmp_path, make_logs):
    make_logs(tmp_path / "in", 2)
    run_batch([tmp_path / "in"], tmp_path / "out", workers=1, progress=False, stages=())
    s = run_batch([tmp_path / "in"], tmp_path / "out", workers=1, progress=False, stages=(), reference="other.json")
    assert s["ok"] == 2 and s["skipped"] == 0


def test_ctrl_c_stops_the_batch_writes_the_summary_and_journals_no_false_failure(tmp_path, make_logs):
    make_logs(tmp_path / "in", 40, rows=3000)  # enough that a loaded machine cannot finish before the signal
    journal = tmp_path / "out" / "batch.jsonl"
    cli = os.path.join(os.path.dirname(sys.executable), "durumi-fdi")
    proc = subprocess.Popen([cli, "batch", str(tmp_path / "in"), "-o", str(tmp_path / "out"), "--workers", "2",
                             "--no-progress", "--stages", "ingest", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while len(read_journal(journal)) < 2:
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "the batch made no progress"
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the driver and its workers
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    s = json.loads(out)
    assert s["interrupted"] and s["failed"] == 0 and s["ok"] == len(read_journal(journal)) < 40
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["interrupted"]
