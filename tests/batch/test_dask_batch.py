"""Batch on a real local Dask cluster (two worker processes): completes, survives a killed worker,
and reports a log that keeps killing its workers as failed while the rest finish."""

from __future__ import annotations

import os
import signal
import time

import pytest

from durumi_fdi.batch.journal import read_journal
from durumi_fdi.batch.runner import run_batch
from durumi_fdi.batch.task import TEST_CRASH_ENV
from durumi_fdi.errors import ConfigError

pytest.importorskip("distributed")


def _names(records, status=None):
    return sorted(os.path.basename(r["log"]) for r in records if status is None or r["status"] == status)


def _worker_pids(client) -> dict[str, int]:
    return client.run(os.getpid)


def test_a_batch_on_the_cluster_completes(tmp_path, make_logs, dask_cluster):
    cluster, client = dask_cluster
    logs = make_logs(tmp_path / "in", 4)
    s = run_batch([tmp_path / "in"], tmp_path / "out", scheduler=cluster.scheduler_address, progress=False, stages=())
    assert (s["executor"], s["ok"], s["failed"]) == ("dask", 4, 0)
    recs = read_journal(tmp_path / "out" / "batch.jsonl")
    assert _names(recs) == [p.name for p in logs]
    workers = {r["worker"].rsplit(":", 1)[1] for r in recs}
    assert workers <= {str(p) for p in _worker_pids(client).values()}, "tasks ran on the cluster's workers"


def test_killing_a_worker_mid_run_still_processes_every_log_exactly_once(tmp_path, make_logs, dask_cluster):
    cluster, client = dask_cluster
    client.wait_for_workers(2, timeout=120)
    logs = make_logs(tmp_path / "in", 8, rows=3000)
    killed: list[int] = []
    seen: list[str] = []
    killed_after: list[int] = []

    def kill_a_busy_worker(record):
        seen.append(record["log"])
        if killed:
            return
        busy = [addr for addr, keys in client.processing().items() if keys]
        pids = _worker_pids(client)
        if busy and busy[0] in pids:
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed.append(pids[busy[0]])
            killed_after.append(len(seen))

    s = run_batch([tmp_path / "in"], tmp_path / "out", scheduler=cluster.scheduler_address, progress=False, stages=(),
                  on_record=kill_a_busy_worker)
    assert killed and killed_after[0] < len(logs) - 1, "a worker was killed while it ran a task, mid-run"
    recs = read_journal(tmp_path / "out" / "batch.jsonl")
    assert _names(recs) == [p.name for p in logs], "every log exactly once"
    # a log whose output was written just before its worker died is re-run by Dask and then found up to date
    assert s["failed"] == 0 and s["ok"] + s["skipped"] == len(logs)
    assert all((tmp_path / "out" / f"{p.stem}.mcap").is_file() for p in logs)
    deadline = time.monotonic() + 60
    while killed[0] in _worker_pids(client).values():
        assert time.monotonic() < deadline
        time.sleep(0.1)


def test_a_log_that_keeps_killing_workers_is_failed_and_the_rest_finish(tmp_path, make_logs, dask_cluster,
                                                                         monkeypatch):
    cluster, client = dask_cluster
    client.wait_for_workers(2, timeout=120)
    logs = make_logs(tmp_path / "in", 5)
    monkeypatch.setenv(TEST_CRASH_ENV, "f01")
    s = run_batch([tmp_path / "in"], tmp_path / "out", scheduler=cluster.scheduler_address, progress=False, stages=())
    recs = read_journal(tmp_path / "out" / "batch.jsonl")
    assert _names(recs) == [p.name for p in logs]
    assert _names(recs, "failed") == ["f01.csv"]
    # an innocent log's result held by a dying worker is recomputed by Dask: then found up to date
    assert s["ok"] + s["skipped"] == 4
    assert "KilledWorker" in s["failed_logs"][0]["error"]
    assert all((tmp_path / "out" / f"{p.stem}.mcap").is_file() for p in logs if p.name != "f01.csv")


def test_an_unreachable_scheduler_is_one_clear_error_and_journals_nothing(tmp_path, make_logs):
    import dask

    make_logs(tmp_path / "in", 1)
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}), \
            pytest.raises(ConfigError, match="tcp://127.0.0.1:9: cannot connect to the Dask scheduler"):
        run_batch([tmp_path / "in"], tmp_path / "out", scheduler="tcp://127.0.0.1:9", progress=False, stages=())
    assert not (tmp_path / "out" / "batch.jsonl").exists()


def test_without_dask_installed_the_scheduler_option_says_how_to_get_it(tmp_path, make_logs, monkeypatch):
    import sys

    make_logs(tmp_path / "in", 1)
    monkeypatch.setitem(sys.modules, "distributed", None)  # what an install without the [dask] extra sees
    with pytest.raises(ConfigError, match=r"pip install 'durumi-fdi\[dask\]'"):
        run_batch([tmp_path / "in"], tmp_path / "out", scheduler="tcp://127.0.0.1:9", progress=False, stages=())
