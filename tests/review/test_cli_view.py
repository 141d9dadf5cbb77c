"""``durumi-fdi view``: a thin command over the review library; bad input is one line and a non-zero exit."""

from __future__ import annotations

import json
import socket
import subprocess
import time
import urllib.request
import warnings

import pytest
from click.testing import CliRunner
from rerun.chunk import RrdReader
from review_fixture import result_flight, with_schemas

from durumi_fdi.cli import main
from durumi_fdi.mcapio import write_flight
from durumi_fdi.review.session import rerun_executable


@pytest.fixture
def mcap(tmp_path):
    return write_flight(tmp_path / "flight.mcap", with_schemas(result_flight()), stage="test")


def test_view_save_writes_an_rrd_and_reports_it_as_json(tmp_path, mcap):
    out = tmp_path / "review.rrd"
    res = CliRunner().invoke(main, ["view", str(mcap), "--save", str(out), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["mode"] == "save" and summary["target"] == str(out)
    (rec,) = summary["recordings"]
    assert rec["name"] == "flight" and rec["entities"] > 50
    assert [s.recording_id for s in RrdReader(out).recordings()] == [rec["recording_id"]]


def test_view_of_a_file_that_is_not_an_mcap_fails_cleanly(tmp_path):
    bad = tmp_path / "log.csv"
    bad.write_text("time[s],airspeed[m/s]\n0,20\n")
    out = tmp_path / "review.rrd"
    res = CliRunner().invoke(main, ["view", str(bad), "--save", str(out)])
    assert res.exit_code != 0
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("durumi-fdi: error: ") and "log.csv" in lines[0]
    assert not out.exists()


def test_view_of_a_missing_file_fails_cleanly(tmp_path):
    res = CliRunner().invoke(main, ["view", str(tmp_path / "nope.mcap"), "--save", str(tmp_path / "r.rrd")])
    assert res.exit_code != 0 and "nope.mcap" in res.stderr and "no such file" in res.stderr


def test_view_without_a_display_asks_for_another_sink(tmp_path, mcap, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    res = CliRunner().invoke(main, ["view", str(mcap)])
    assert res.exit_code != 0 and "--save" in res.stderr


def test_view_refuses_two_sinks_at_once(tmp_path, mcap):
    res = CliRunner().invoke(main, ["view", str(mcap), "--save", str(tmp_path / "r.rrd"), "--serve"])
    assert res.exit_code != 0 and "choose one of" in res.stderr
    assert not (tmp_path / "r.rrd").exists()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_view_connect_streams_to_a_running_server(tmp_path, mcap):
    port, received = _free_port(), tmp_path / "received.rrd"
    # A headless Rerun gRPC server (the wheel's CLI) that saves what it receives.
    server = subprocess.Popen([str(rerun_executable()), "--port", str(port), "--save", str(received)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(100):
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.05)
        res = CliRunner().invoke(main, ["view", str(mcap), "--connect", f"rerun+http://127.0.0.1:{port}/proxy", "--json"])
        assert res.exit_code == 0, res.output
        (rec,) = json.loads(res.stdout)["recordings"]
        size = -1
        for _ in range(100):  # until the server has written everything it got
            time.sleep(0.1)
            if received.exists() and received.stat().st_size == size:
                break
            size = received.stat().st_size if received.exists() else -1
    finally:
        server.terminate()
        server.wait(timeout=30)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a streamed file has no footer; reading it chunk by chunk is fine
        reader = RrdReader(received)
        assert [s.recording_id for s in reader.recordings()] == [rec["recording_id"]]
        entities = {c.entity_path for c in reader.stream()}
    assert {"/imu/q", "/review/windows/trim", "/review/fdi/decision"} <= entities


def test_serve_hosts_the_web_viewer_until_its_time_is_up(mcap):
    from durumi_fdi.review import serve

    grpc_port, web_port = _free_port(), _free_port()
    seen: dict[str, object] = {}

    def ready(address: str) -> None:
        seen["address"] = address
        seen["status"] = urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=10).status

    (review,) = serve([mcap], grpc_port=grpc_port, web_port=web_port, seconds=0.5, ready=ready)
    assert seen["status"] == 200
    assert seen["address"] == f"http://localhost:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc_port}%2Fproxy"
    assert review.name == "flight" and len(review.windows) == 4
