"""The real ALFA flights through the README's commands: ``batch --aircraft carbon_z_t28`` with the shipped
reference (every flight judged without its own samples), then ``evaluate`` with no other flag.

The default suite runs three sequences (a no-failure flight, a stuck rudder, an engine failure); the
slow test runs all fourteen, with every evidence source and with ``--no-surface-outputs``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from durumi_fdi.jobs.detect import default_reference_path

CLI = [str(Path(sys.executable).with_name("durumi-fdi"))]
FEW = ("carbonZ_2018-09-11-14-41-38_no_failure", "carbonZ_2018-09-11-15-06-34_1_rudder_right_failure",
       "carbonZ_2018-10-05-15-52-12_3_engine_failure_with_emr_traj")


def _cli(*args: object) -> subprocess.CompletedProcess:
    proc = subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _batch_and_evaluate(paths: list[Path], out: Path, *extra: str) -> dict:
    _cli("batch", *paths, "-o", out, "--aircraft", "carbon_z_t28", "--workers", "2", "--no-progress", *extra)
    return json.loads(_cli("evaluate", out, "--json").stdout)["methods"]["detect"]


@pytest.fixture(scope="module")
def processed(shared_data) -> Path:
    assert default_reference_path("carbon_z_t28") is not None, "the shipped carbon_z_t28 reference is missing"
    return shared_data / "alfa" / "processed"


def _targets(s: dict) -> dict[tuple[str, str], dict]:
    return {(Path(r["flight"]).stem, r["target"]): r for r in s["target_rows"]}


def test_three_alfa_sequences_are_judged_leave_one_out_by_the_shipped_reference(processed, tmp_path):
    s = _batch_and_evaluate([processed / n for n in FEW], tmp_path / "out")
    rows = _targets(s)
    assert set(rows) == {(FEW[1], "rudder"), (FEW[2], "engine")}
    assert all(r["detected"] and r["isolated"] and not r["wrong_surface"] for r in rows.values())
    assert s["false_alarm_flights"] == [] and s["pre_onset_alarm_flights"] == []
    for mcap in (tmp_path / "out").rglob("*.mcap"):  # the detect stage recorded the flight it left out
        from durumi_fdi.mcapio import read_flight

        fdi = read_flight(mcap, topics=[], attachments=False).metadata["fdi"]
        assert mcap.stem in json.loads(fdi["left_out"])  # with the other sequences of its recording


@pytest.mark.slow
def test_every_alfa_fault_is_detected_after_its_onset_and_isolated_with_all_evidence(processed, tmp_path):
    s = _batch_and_evaluate([processed], tmp_path / "full")
    rows = s["target_rows"]
    assert len(rows) == 10  # six surface faults, four engine failures
    assert all(r["detected"] and r["isolated"] and not r["wrong_surface"] for r in rows), rows
    assert s["false_alarm_flights"] == [] and s["pre_onset_alarm_flights"] == []
    assert s["surface_isolation_rate"] == 1.0 and s["engine_detection_rate"] == 1.0
    assert s["mean_delay_s"] <= 1.5  # the RLS method of Keipour et al. 2019: 2.02 s


@pytest.mark.slow
def test_without_the_surface_outputs_the_faults_are_still_found_and_never_on_a_healthy_flight(processed, tmp_path):
    s = _batch_and_evaluate([processed], tmp_path / "nso", "--no-surface-outputs")
    assert s["recall"] >= 0.9 and s["precision"] >= 0.9  # the anchor: 88.2 % / 88.2 %
    assert s["surface_isolation_rate"] >= 0.8 and s["wrong_surface"] == 0
    assert s["false_alarm_flights"] == [] and s["pre_onset_alarm_flights"] == []
    assert s["engine_detection_rate"] == 1.0
    # why the aileron is slow (docs/alfa-results.md): 5 s after the onset its roll loop holds less gain-loss
    # evidence than some healthy 5-s stretch, so no threshold could alarm that early without a false alarm
    from durumi_fdi.fdi.reference import load_reference
    from durumi_fdi.jobs.detect import default_reference_path
    from durumi_fdi.validation.onset_evidence import flight_evidence

    ref = load_reference(default_reference_path("carbon_z_t28"))
    ev = [flight_evidence(m, ref, (5.0,))
          for m in sorted((tmp_path / "nso").glob("*.mcap"))]
    healthy = max(e.healthy_max["roll"][5.0] for e in ev)
    ailerons = [e for e in ev if e.axis == "roll"]
    assert len(ailerons) == 2 and all(e.after[5.0] < healthy for e in ailerons)
