"""The onboard Fig. 4 loop: alarm after an in-flight onset, excitation of its axis within the control limits,
real-time isolation; a healthy flight untouched; every step logged and carried by ingest into MCAP."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from durumi_fdi.cli import main
from durumi_fdi.errors import ConfigError
from durumi_fdi.estimate.types import Window
from durumi_fdi.fdi.trim_monitor import TrimObservation, check_trim
from durumi_fdi.jobs.detect import default_reference_path
from durumi_fdi.jobs.ingest import ingest
from durumi_fdi.model import onboard_log
from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.model.campaign import write_flight
from durumi_fdi.model.excitation import Excitation
from durumi_fdi.model.faults import Fault
from durumi_fdi.model.onboard import OnboardConfig, check_floors, onboard_summary
from durumi_fdi.model.onboard_params import OnboardParams, load_onboard_params
from durumi_fdi.model.simulate import FlightPlan, simulate_flight

ONSET = 20.0


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("durumi2")


@pytest.fixture(scope="module")
def cfg():
    return OnboardConfig(str(default_reference_path("durumi2")))


def stuck_plan(actuator="elevator_right", deg=5.0, duration=50.0, excitations=()):
    return FlightPlan(condition="ep5", duration=duration, excitations=excitations,
                      faults=(Fault(actuator, "stuck", math.radians(deg), onset_s=ONSET),))


@pytest.fixture(scope="module")
def stuck(ac, cfg):
    return simulate_flight(stuck_plan(), ac, seed=5, onboard=cfg)


def events(fl):
    return fl.truth["onboard_fdi"]["events"]


def test_a_stuck_elevator_is_alarmed_within_3_s_excited_and_isolated_in_flight(stuck):
    ev = events(stuck)
    assert all(e["time_s"] >= ONSET for e in ev)
    alarm = next(e for e in ev if e["kind"] == "alarm")
    assert alarm["target"] == "elevator" and alarm["time_s"] - ONSET <= 3.0
    start = next(e for e in ev if e["kind"] == "excitation_start")
    assert start["target"] == "elevator" and start["time_s"] > alarm["time_s"]
    s = onboard_summary(stuck.truth)
    assert s["true_class"] == "elevator" and s["decision_delay_s"] is not None and s["decision_delay_s"] < 15.0
    assert s["final"]["condition"] == "ep5" and abs(s["final"]["stuck_deg"]["elevator"] - 5.0) < 1.5
    assert s["early_alarms"] == 0


def test_the_autopilot_opens_the_excited_axis_and_the_window_is_in_the_truth(stuck):
    (w,) = [w for w in stuck.truth["windows"] if w.get("source") == "onboard"]
    assert w["surface"] == "elevator" and w["input"] == "multisine"
    t = stuck.time_s
    inside = (t >= w["start_s"]) & (t < w["end_s"])
    de = stuck.columns["elevator_left"]
    assert np.std(de[inside]) > 3 * np.std(de[(t > 5.0) & (t < ONSET)])
    bits = stuck.columns["fcc_excitation"]
    assert np.all(bits[inside] == onboard_log.SURFACE_BITS["elevator"]) and not bits[~inside].any()


def test_a_healthy_flight_raises_no_alarm_and_flies_exactly_as_without_the_loop(ac, cfg):
    plan = FlightPlan(duration=60.0, excitations=(Excitation(("elevator",), start_s=10.0, duration_s=20.0),))
    a = simulate_flight(plan, ac, seed=9, onboard=cfg)
    b = simulate_flight(plan, ac, seed=9)
    assert events(a) == [] and not a.columns["fcc_alarm"].any()
    for name, v in b.columns.items():
        assert np.array_equal(a.columns[name], v, equal_nan=True), name
    assert max(a.truth["onboard_fdi"]["max_deviation_ratio"].values()) < 1.0


def test_the_same_seed_gives_the_same_onboard_flight(ac, cfg, stuck):
    again = simulate_flight(stuck_plan(), ac, seed=5, onboard=cfg)
    assert json.dumps(events(again)) == json.dumps(events(stuck))
    for name, v in stuck.columns.items():
        assert again.columns[name].tobytes() == v.tobytes(), name


def test_an_excitation_is_cut_to_stay_inside_the_end_stops(ac, cfg):
    big = OnboardConfig(cfg.reference, replace(load_onboard_params(), amplitude_deg={"elevator": 30.0, "aileron": 3.0,
                                                                                       "rudder": 3.0}))
    fl = simulate_flight(stuck_plan(deg=-10.0), ac, seed=5, onboard=big)
    start = next(e for e in events(fl) if e["kind"] == "excitation_start")
    amp = float(start["detail"].split("elevator ")[1].split(" deg")[0])
    limit = math.degrees(ac.actuators["elevator_left"].max_rad)
    before = fl.columns["elevator_left"][(fl.time_s >= start["time_s"] - 2) & (fl.time_s < start["time_s"])]
    assert amp < 30.0 and math.degrees(np.max(np.abs(before))) + amp <= limit - 2.0 + 1e-3
    assert np.max(np.abs(np.degrees(fl.columns["elevator_left"]))) < limit  # never at the end stop


def test_a_card_window_that_would_overlap_the_onboard_excitation_gives_way(ac, cfg):
    card = (Excitation(("elevator",), start_s=30.0, duration_s=15.0),)
    fl = simulate_flight(stuck_plan(duration=60.0, excitations=card), ac, seed=5, onboard=cfg)
    assert [e["kind"] for e in events(fl)].count("card_window_dropped") == 1
    assert fl.truth["onboard_fdi"]["dropped_card_windows"][0]["start_s"] == 30.0
    assert not any(w.get("source") == "card" for w in fl.truth["windows"])


def test_a_stuck_aileron_excites_the_lateral_axis(ac, cfg):
    fl = simulate_flight(stuck_plan("aileron_left", 5.0), ac, seed=11, onboard=cfg)
    s = onboard_summary(fl.truth)
    assert s["alarm_delay_s"] <= 3.0 and s["isolated_class"] == "aileron"
    assert next(e for e in events(fl) if e["kind"] == "excitation_start")["target"] == "aileron+rudder"


def test_ingest_reads_the_loop_into_the_fcc_channels(stuck, tmp_path):
    csv, _ = write_flight(stuck, tmp_path, "ep5_onboard")
    flight = ingest(csv)
    state, ev = flight.channel(onboard_log.FCC_FDI), flight.channel(onboard_log.FCC_EVENTS)
    assert len(state) == len(stuck.time_s)
    kinds = list(ev["kind"])
    assert kinds[0] == "alarm" and {"excitation_start", "excitation_end", "decision"} <= set(kinds)
    isolated = [i for i, k in enumerate(kinds) if k == "decision" and ev["status"][i] == "isolated"]
    assert isolated and ev["fault_class"][isolated[0]] == "elevator"
    first = next(e for e in events(stuck) if e["kind"] == "decision" and e["status"] == "isolated")
    assert abs(ev.time_ns[isolated[0]] * 1e-9 - first["time_s"]) <= 0.021  # one sample interval
    assert flight.has("/attitude/setpoint")


def test_onboard_parameters_refuse_unknown_keys(tmp_path):
    p = tmp_path / "onboard.toml"
    p.write_text("[trim_check]\nwindow = 2.0\n")
    with pytest.raises(ConfigError, match="trim_check.window"):
        load_onboard_params(p)
    p = load_onboard_params()
    assert p == OnboardParams(check_period_s=0.02, limit_floor_deg=p.limit_floor_deg)
    assert set(p.limit_floor_deg) == {"elevator", "aileron", "rudder"}


def test_the_check_limit_does_not_dip_below_the_rate_floor_when_the_window_is_quiet(cfg):
    ref, p, dp = cfg.load()
    floors = check_floors(p, dp)
    m = ref.trim["rudder"]
    dev = 0.5 * (m.limit_factor(dp.trim_k_sigma) * m.std + floors["rudder"])  # between the two
    win = Window(0, 2_000_000_000, "trim", "none", {})
    obs = TrimObservation(win, {"rudder": m.mean + dev}, {"rudder": 1e-5}, math.nan, 22.0, math.nan)
    alone = check_trim(obs, ref.trim, {s: math.radians(v) for s, v in dp.trim_limit_deg.items()},
                       dp.trim_k_sigma, dp.trim_correlation_s)
    floored = check_trim(obs, ref.trim, floors, dp.trim_k_sigma, dp.trim_correlation_s)
    assert alone[0].flagged and not floored[0].flagged and floored[0].limit == floors["rudder"]
    assert all(floors[s] >= math.radians(v) for s, v in dp.trim_limit_deg.items())


def test_a_floor_below_zero_is_refused(tmp_path):
    p = tmp_path / "onboard.toml"
    p.write_text("[trim_check]\nlimit_floor_deg = { rudder = -1.0 }\n")
    with pytest.raises(ConfigError, match="limit_floor_deg"):
        load_onboard_params(p)


def test_simulate_onboard_fdi_writes_the_delays_to_the_manifest(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "--condition", "alp5_inflight", "--seed", "3", "--duration", "120",
                                    "--out", str(tmp_path), "--onboard-fdi", "--json"])
    assert res.exit_code == 0, res.output
    (row,) = json.loads(res.stdout)["flights"]
    assert row["onboard_fdi"]["alarm_delay_s"] <= 3.0 and row["onboard_fdi"]["isolated_class"] == "aileron"


def test_simulate_refuses_a_missing_reference_before_writing(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "--condition", "normal", "--out", str(tmp_path / "o"),
                                    "--onboard-fdi", "--reference", str(tmp_path / "none.json")])
    assert res.exit_code != 0 and "does not exist" in res.stderr and not (tmp_path / "o").exists()
