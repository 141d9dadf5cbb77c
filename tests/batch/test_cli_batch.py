"""The ``run`` and ``batch`` commands: JSON results on stdout, exit status, summary file."""

from __future__ import annotations

import json

from click.testing import CliRunner

from durumi_fdi.cli import main


def test_run_writes_the_output_and_reports_it_as_json(tmp_path, make_logs):
    (log,) = make_logs(tmp_path / "in", 1)
    res = CliRunner().invoke(main, ["run", str(log), "-o", str(tmp_path / "out"), "--stages", "ingest", "--json"])
    assert res.exit_code == 0, res.output
    s = json.loads(res.stdout)
    assert s["status"] == "ok" and (tmp_path / "out" / "f00.mcap").is_file()
    again = CliRunner().invoke(main, ["run", str(log), "-o", str(tmp_path / "out"), "--stages", "ingest", "--json"])
    assert json.loads(again.stdout)["status"] == "skipped"


def test_run_on_a_bad_log_exits_non_zero_naming_the_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("# durumi-fdi csv log 1\ntime[s],airspeed[m/s]\n0,1\n")
    res = CliRunner().invoke(main, ["run", str(bad), "-o", str(tmp_path / "out"), "--stages", "ingest"])
    assert res.exit_code == 2
    assert "bad.csv" in res.stderr and "missing columns" in res.stderr
    assert not (tmp_path / "out" / "bad.mcap").exists()


def test_run_rejects_an_unknown_stage(tmp_path, make_logs):
    (log,) = make_logs(tmp_path / "in", 1)
    res = CliRunner().invoke(main, ["run", str(log), "-o", str(tmp_path / "out"), "--stages", "nonsense"])
    assert res.exit_code == 2 and "unknown stage" in res.output


def test_batch_exits_non_zero_when_a_log_failed_and_prints_the_summary(tmp_path, make_logs):
    make_logs(tmp_path / "in", 2)
    (tmp_path / "in" / "bad.csv").write_text("# durumi-fdi csv log 1\ntime[s],airspeed[m/s]\n0,1\n")
    res = CliRunner().invoke(main, ["batch", str(tmp_path / "in"), "-o", str(tmp_path / "out"), "--workers", "2",
                                    "--stages", "ingest", "--no-progress", "--json"])
    assert res.exit_code == 1, res.output
    s = json.loads(res.stdout)
    assert (s["logs"], s["ok"], s["failed"]) == (3, 2, 1)
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["run_id"] == s["run_id"]


def test_batch_shows_a_progress_bar_with_rate_on_stderr(tmp_path, make_logs):
    make_logs(tmp_path / "in", 2)
    res = CliRunner().invoke(main, ["batch", str(tmp_path / "in"), "-o", str(tmp_path / "out"), "--workers", "1",
                                    "--stages", "ingest"])
    assert res.exit_code == 0, res.output
    assert "2/2" in res.stderr and "log/s" in res.stderr and "2 ok" in res.stderr
    assert res.stdout == ""


def test_batch_of_nothing_is_one_clear_error(tmp_path):
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "notes.txt").write_text("x")
    res = CliRunner().invoke(main, ["batch", str(tmp_path / "in"), "-o", str(tmp_path / "out")])
    assert res.exit_code == 2 and "no flight logs found" in res.stderr
