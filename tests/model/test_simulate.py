"""simulate_flight: bit-identical per seed, canonical columns, truth sidecar content, departures refused."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from durumi_fdi.errors import StageError
from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.model.excitation import Excitation
from durumi_fdi.model.faults import Fault
from durumi_fdi.model.simulate import COLUMN_UNITS, FlightPlan, simulate_flight, standard_schedule
from durumi_fdi.names import COEFFICIENTS

DEG = math.pi / 180


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("durumi2")


@pytest.fixture(scope="module")
def short_plan():
    return FlightPlan(condition="ep5", duration=20.0, faults=(Fault("elevator_right", "stuck", 5 * DEG),),
                      excitations=(Excitation(("elevator",), start_s=5.0, duration_s=10.0),))


def test_same_seed_gives_a_bit_identical_flight_and_another_seed_does_not(ac, short_plan):
    a, b, c = (simulate_flight(short_plan, ac, s) for s in (7, 7, 8))
    for name in a.columns:
        assert np.array_equal(a.columns[name], b.columns[name], equal_nan=True), name
        assert a.columns[name].tobytes() == b.columns[name].tobytes()
    assert json.dumps(a.truth) == json.dumps(b.truth)
    assert not np.array_equal(a.columns["q"], c.columns["q"])


def test_columns_are_the_canonical_csv_columns_at_the_daq_rates(ac, short_plan):
    fl = simulate_flight(short_plan, ac, 1)
    assert list(fl.columns) == list(COLUMN_UNITS) and fl.units == COLUMN_UNITS
    assert np.allclose(np.diff(fl.time_s), 0.02) and len(fl.time_s) == 1000
    gps = np.isfinite(fl.columns["north"])
    assert gps.sum() == 200 and np.all(np.isfinite(fl.columns["q"]))  # 10 Hz GPS, 50 Hz the rest
    assert -10.5 < np.mean(fl.columns["az"]) < -9.0  # specific force in level flight
    assert np.all(np.abs(fl.columns["yaw"]) <= math.pi)
    noise = fl.columns["q"] - fl.true["q"]
    assert 0.002 < np.std(noise) < 0.004  # the aircraft file's gyro sigma 0.003


def test_truth_sidecar_carries_faults_derivatives_windows_and_trim(ac, short_plan):
    tr = simulate_flight(short_plan, ac, 1).truth
    assert tr["format"] == "durumi-fdi truth 1" and tr["condition"] == "ep5" and tr["aircraft"] == "durumi2"
    assert tr["faults"] == [{"actuator": "elevator_right", "kind": "stuck", "angle_rad": 5 * DEG,
                             "loss_fraction": 0.0, "onset_s": 0.0}]
    assert set(COEFFICIENTS) <= set(tr["true_derivatives"])
    assert tr["effective_derivatives"]["Cm_de"] == pytest.approx(ac.aero.Cm_de / 2)
    kinds = [(w["kind"], w["start_s"], w["end_s"]) for w in tr["windows"]]
    assert kinds == [("trim", 0.0, 5.0), ("excitation", 5.0, 15.0)]  # no room for a trim window after
    assert tr["windows"][1]["surface"] == "elevator" and tr["windows"][1]["input"] == "multisine"
    assert tr["trim"]["elevator"] == pytest.approx(2 * (-2.238 * DEG) - 5 * DEG, abs=2e-4)
    json.dumps(tr, allow_nan=False)


def test_standard_schedule_leaves_trim_windows_between_excitations(ac):
    fl = simulate_flight(FlightPlan(duration=100.0, excitations=standard_schedule(), turbulence="none"), ac, 0)
    w = [(x["kind"], x.get("surface"), x["start_s"], x["end_s"]) for x in fl.truth["windows"]]
    assert w == [("trim", "none", 0.0, 15.0), ("excitation", "elevator", 15.0, 40.0),
                 ("trim", "none", 45.0, 55.0), ("excitation", "aileron+rudder", 55.0, 80.0),
                 ("trim", "none", 85.0, 100.0)]
    exc = (fl.time_s >= 15) & (fl.time_s < 40)
    assert np.std(fl.columns["elevator_left"][exc]) > 3 * np.std(fl.columns["elevator_left"][~exc])


def test_a_flight_that_departs_is_an_error_not_a_log(ac):
    wild = FlightPlan(duration=30.0, excitations=(Excitation(("aileron",), "doublet", 1.0, 20.0, (25.0,),
                                                             pulse_s=5.0),))
    with pytest.raises(StageError, match=r"t=\d.*departed.*bank"):
        simulate_flight(wild, ac, 0)


def test_the_autopilot_does_not_fight_the_excitation(ac):
    """In an excitation window the commanded surface is mostly the excitation, not state feedback."""
    from durumi_fdi.model.excitation import schedule_signals

    plan = FlightPlan(duration=80.0, excitations=standard_schedule(), turbulence="light")
    fl = simulate_flight(plan, ac, 4)
    exc = schedule_signals(plan.excitations, fl.time_s)
    for surface, column, sign, (a, b) in (("elevator", "elevator_left", 1, (15, 40)),
                                          ("aileron", "aileron_left", 1, (55, 80)),
                                          ("rudder", "rudder_right", 1, (55, 80))):
        m = (fl.time_s >= a) & (fl.time_s < b)
        cmd = fl.columns[column][m] - fl.columns[column][m].mean()
        r = np.corrcoef(cmd, sign * exc[surface][m])[0, 1]
        assert r > 0.9, (surface, r)
