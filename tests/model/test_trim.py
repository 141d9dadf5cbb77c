"""Trim: steady level flight that stays steady, and the healthy half re-trimming as in Table 2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from durumi_fdi.errors import StageError
from durumi_fdi.model.aircraft import SensorSpec, load_aircraft
from durumi_fdi.model.faults import Fault
from durumi_fdi.model.simulate import FlightPlan, simulate_flight
from durumi_fdi.model.trim import trim, trim_table

DEG = math.pi / 180


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("durumi2")


def _calm(faults=(), duration=30.0) -> FlightPlan:
    return FlightPlan(faults=tuple(faults), duration=duration, excitations=(), turbulence="none",
                      sensors=SensorSpec())


@pytest.mark.parametrize("faults", [(), (Fault("elevator_right", "stuck", 10 * DEG),),
                                    (Fault("elevator_right", "stuck", -5 * DEG), Fault("rudder_left", "stuck", 5 * DEG)),
                                    (Fault("aileron_left", "stuck", 5 * DEG),)])
def test_thirty_seconds_from_trim_stay_in_steady_level_flight(ac, faults):
    fl = simulate_flight(_calm(faults), ac, seed=1)
    t = fl.true
    for rate in ("p", "q", "r"):
        assert np.max(np.abs(t[rate])) < 1e-6, rate
    assert np.ptp(t["down"]) < 1e-3 and np.ptp(t["airspeed"]) < 1e-4
    assert np.max(np.abs(t["roll"])) < 1e-6 and np.ptp(t["pitch"]) < 1e-6
    assert np.max(np.abs(t["vd"])) < 1e-5
    assert t["airspeed"][0] == pytest.approx(22.0) and -t["down"][0] == pytest.approx(150.0)


def test_normal_trim_is_level_flight_at_the_test_airspeed(ac):
    tr = trim(ac)
    assert tr.theta == tr.alpha
    assert max(abs(tr.beta), abs(tr.aileron), abs(tr.rudder)) < 1e-12
    assert 0 < tr.alpha < 5 * DEG and -5 * DEG < tr.elevator < 0 and 0.2 < tr.throttle < 0.8
    assert all(tr.commands[a] == tr.actual[a] for a in tr.commands)


def test_stuck_right_elevator_makes_the_healthy_half_retrim_the_other_way(ac):
    """Paper Table 2: +5 stuck -> healthy -1.80, -5 stuck -> +10.17 (normal 5.75): slope about -1."""
    normal = trim(ac).elevator
    healthy = {s: trim(ac, faults=[Fault("elevator_right", "stuck", s * DEG)]) for s in (-10, -5, 0, 5, 10)}
    for s, tr in healthy.items():
        assert tr.commands["elevator_left"] == tr.commands["elevator_right"] == tr.elevator  # FCC: both alike
        assert tr.actual["elevator_right"] == s * DEG and tr.actual["elevator_left"] == tr.elevator
        assert tr.elevator == pytest.approx(2 * normal - s * DEG, abs=1e-9)  # mean surface = normal trim
    trims = [healthy[s].elevator for s in (-10, -5, 0, 5, 10)]
    assert np.all(np.diff(trims) < 0)  # stuck more TE down -> healthy more TE up, as in Table 2
    # normal lies between -5 and +5 deg, so (as in Table 2: -1.80 < 5.75 < 10.17) it lies between the re-trims
    assert -5 * DEG < normal < 5 * DEG and healthy[5].elevator < normal < healthy[-5].elevator
    slope = np.polyfit(np.arange(-10, 11, 5) * DEG, trims, 1)[0]
    assert slope == pytest.approx(-1.0, abs=1e-6)  # Table 2's slope is about -1.1


def test_stuck_left_rudder_is_cancelled_by_the_right_one(ac):
    tr = trim(ac, faults=[Fault("rudder_left", "stuck", 10 * DEG)])
    assert tr.rudder == pytest.approx(-10 * DEG, abs=1e-9) and tr.beta == pytest.approx(0.0, abs=1e-9)


def test_untrimmable_faults_are_one_clear_error(ac):
    with pytest.raises(StageError, match=r"not trimmable: elevator_left would need -2\d\.\d deg"):
        trim(ac, faults=[Fault("elevator_right", "stuck", 25 * DEG)])
    with pytest.raises(StageError, match="throttle"):
        trim(ac, airspeed=60.0)


def test_trim_table_rows_have_the_reference_table_shape(ac):
    angles = [a * DEG for a in (-10, -5, 0, 5, 10)]
    tt = trim_table(ac, angles, angles, aileron_angles=[5 * DEG])
    n = 1 + 5 + 5 + 25 + 1
    assert all(len(v) == n for v in (*tt.stuck.values(), *tt.trim.values()))
    normal_row = np.isnan(tt.stuck["elevator"]) & np.isnan(tt.stuck["rudder"]) & np.isnan(tt.stuck["aileron"])
    assert normal_row.sum() == 1 and tt.trim["elevator"][normal_row][0] == pytest.approx(trim(ac).elevator)
    only_e = np.isfinite(tt.stuck["elevator"]) & np.isnan(tt.stuck["rudder"])
    assert np.all(np.diff(tt.trim["elevator"][only_e]) < 0)
    js = tt.to_json()
    assert set(js["stuck"]) == {"elevator", "rudder", "aileron"} and js["trim"]["elevator"][0] is not None
    mod = pytest.importorskip("durumi_fdi.fdi.trim_table")  # the consumer, if present
    table = mod.TrimTable.from_json(js)
    est = mod.stuck_angle(table, "elevator", tt.trim["elevator"][only_e][3])
    assert est.angle == pytest.approx(5 * DEG, abs=1e-9)
