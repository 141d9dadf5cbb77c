"""run_log: one summary per log, failed logs reported not raised, re-runs skipped, atomic output."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from durumi_fdi.cli import main
from durumi_fdi.jobs.run import run_log
from durumi_fdi.logs.csvlog import MAGIC, channel_fields, write_csv_log


def _log(path, n=300):
    rng = np.random.default_rng(3)
    cols = {f: rng.normal(scale=0.01, size=n) for fs in channel_fields().values() for f in fs
            if f not in ("qbar", "density")}
    cols["airspeed"] += 20
    return write_csv_log(path, np.arange(n) * 0.02, cols)


def test_run_writes_one_file_and_a_rerun_is_skipped(tmp_path):
    log = _log(tmp_path / "f.csv")
    first = run_log(log, tmp_path / "out")
    assert first["status"] == "ok", first
    assert "ingest" in first["timings"]
    again = run_log(log, tmp_path / "out")
    assert again["status"] == "skipped"
    forced = run_log(log, tmp_path / "out", force=True)
    assert forced["status"] == "ok"


def test_changed_input_reruns(tmp_path):
    log = _log(tmp_path / "f.csv")
    run_log(log, tmp_path / "out")
    _log(log, n=310)
    assert run_log(log, tmp_path / "out")["status"] == "ok"


def test_bad_log_is_reported_failed_with_the_reason_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text(f"{MAGIC}\ntime[s],airspeed[m/s]\n0,1\n")
    s = run_log(bad, tmp_path / "out")
    assert s["status"] == "failed" and "bad.csv" in s["error"] and "missing columns" in s["error"]
    assert not (tmp_path / "out" / "bad.mcap").exists()


def test_inspect_lists_channels_and_provenance(tmp_path):
    log = _log(tmp_path / "f.csv")
    out = run_log(log, tmp_path / "out")["output"]
    res = CliRunner().invoke(main, ["inspect", out, "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["channels"]["/imu"]["messages"] == 300 and "provenance/run" in d["metadata"]


def test_a_rebuilt_reference_makes_the_result_out_of_date(tmp_path):
    log = _log(tmp_path / "f.csv")
    ref = tmp_path / "ref.json"
    ref.write_text("{}")
    first = run_log(log, tmp_path / "out", reference=str(ref), stages=[])
    assert first["status"] == "ok", first
    assert run_log(log, tmp_path / "out", reference=str(ref), stages=[])["status"] == "skipped"
    ref.write_text('{"rebuilt": true}')
    assert run_log(log, tmp_path / "out", reference=str(ref), stages=[])["status"] == "ok"


def test_folders_of_results_are_expanded_recursively(tmp_path):
    from durumi_fdi.cli.reference import expand_inputs

    (tmp_path / "a" / "sub").mkdir(parents=True)
    for p in ("a/x.mcap", "a/sub/y.mcap", "a/notes.txt"):
        (tmp_path / p).write_bytes(b"")
    assert [p.name for p in expand_inputs((tmp_path / "a",))] == ["y.mcap", "x.mcap"]
