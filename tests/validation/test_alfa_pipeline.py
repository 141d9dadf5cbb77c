"""The normal-only FDI on the nine real ALFA flights, against their ground truth (docs/alfa-results.md).

One leave-one-flight-out run of :func:`durumi_fdi.validation.alfa.run_validation` (about 10-15 s) feeds
every test.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from durumi_fdi.validation.alfa import FlightResult, Validation, run_validation

ALFA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "alfa"
FAULT_SURFACES = {"elevator": 2, "rudder": 2, "aileron": 2}


@pytest.fixture(scope="module")
def validation() -> Validation:
    if not (ALFA / "processed").is_dir():
        pytest.fail(f"ALFA data not found at {ALFA}")
    return run_validation(ALFA)


def _faults(v: Validation) -> list[FlightResult]:
    return [r for r in v.results if r.is_fault]


def test_all_nine_flights_are_evaluated_with_their_truth(validation):
    assert len(validation.results) == 9
    assert sum(not r.is_fault for r in validation.results) == 3
    counts = {s: sum(r.truth_surface == s for r in validation.results) for s in FAULT_SURFACES}
    assert counts == FAULT_SURFACES
    for r in _faults(validation):  # /labels and fault_onsets.csv agree on the onset
        assert abs(r.onset_s - r.onset_csv_s) < 0.1, r.name


@pytest.mark.parametrize("surface", sorted(FAULT_SURFACES))
def test_fault_flights_are_detected_after_onset_and_isolated_to_the_stuck_surface(validation, surface):
    flights = [r for r in _faults(validation) if r.truth_surface == surface]
    assert flights
    for r in flights:
        assert r.decision == "fault", r.name
        assert 0.0 <= r.delay_s <= r.post_s, (r.name, r.delay_s)
        assert r.surface == surface, (r.name, r.surface)
        assert set(r.actuators) == set(r.truth_actuators), (r.name, r.actuators, r.truth_actuators)
        assert r.condition == r.truth_condition, (r.name, r.condition)


def test_stuck_angle_is_the_truths_servo_calibrated_angle(validation):
    for r in _faults(validation):
        assert r.stuck_deg, r.name
        for a, deg in r.stuck_deg.items():
            assert deg == pytest.approx(r.truth_stuck_deg, abs=0.1), (r.name, a, deg)


def test_no_alarm_on_the_no_failure_flights(validation):
    for r in validation.results:
        if r.is_fault:
            continue
        assert r.decision == "normal", (r.name, r.evidence)
        assert not r.alarms and not r.sliding_alarms, r.name
        assert math.isnan(r.alarm_s)


def test_no_alarm_before_onset_in_the_fault_flights(validation):
    for r in _faults(validation):
        assert not r.alarms_before_onset, (r.name, r.alarms_before_onset)
        assert not r.sliding_alarms_before_onset, (r.name, r.sliding_alarms_before_onset)
        assert r.alarm_s >= r.onset_s


def test_each_flight_is_judged_against_a_reference_of_the_other_eight(validation):
    names = {r.name for r in validation.results}
    for r in validation.results:
        assert r.name not in r.reference_flights
        assert set(r.reference_flights) == names - {r.name}


def test_effectiveness_after_the_alarm_is_estimated_where_the_data_supports_it(validation):
    """Elevator and aileron flights get a post-alarm effectiveness on the isolated surface, lower than the
    flight's own earlier windows of the same length (mostly); the rudder's is not estimable."""
    for r in _faults(validation):
        if r.truth_surface == "rudder":
            assert r.confirmed is None, r.name
            continue
        assert r.confirmed is not None, r.name
        me = r.after_alarm[r.surface]
        assert me.s_normal < 0.5, (r.name, me.s_normal)
        assert r.history_windows > 0 and r.history_share <= 0.05, (r.name, r.history_share)
