"""Normal-only FDI decision (durumi_fdi.fdi.monitor): parameters, alarms, isolation, confirmation."""

from __future__ import annotations

import math

import pytest
from _monitor_flights import S, flight

from durumi_fdi.errors import ConfigError
from durumi_fdi.fdi.effectiveness import sliding_effectiveness, window_values
from durumi_fdi.fdi.freeze import command_monitor
from durumi_fdi.fdi.monitor import decide_monitor, load_monitor_params
from durumi_fdi.fdi.normal_reference import build_normal_reference


@pytest.fixture(scope="module")
def params():
    return load_monitor_params()


@pytest.fixture(scope="module")
def reference(params):
    """Normal sets from three healthy constructed flights of different lengths and commands."""
    feats: dict[str, list[float]] = {}
    by_len: dict[float, dict[str, list[float]]] = {}
    for d in (60.0, 70.0, 80.0):
        fl = flight(duration_s=d)
        for e in sliding_effectiveness(fl, params.effectiveness):
            if e.ok:
                feats.setdefault(e.feature, []).append(e.value)
        for L, vals in window_values(fl, params.confirm.lengths[:4], 2.0, fl.end_ns, params.effectiveness).items():
            for f, v in vals.items():
                by_len.setdefault(L, {}).setdefault(f, []).extend(v)
    return build_normal_reference(feats, by_length=by_len, min_count=10)


def test_the_shipped_parameters_load_and_bad_files_name_the_file_and_key(params, tmp_path):
    assert params.decision.policy == "command_monitor" and params.freeze.window_s > 0
    assert params.confirm.lengths[0] == params.confirm.min_s
    bad = tmp_path / "m.toml"
    bad.write_text("[freeze]\nwindow = 3.0\n")
    with pytest.raises(ConfigError) as e:
        load_monitor_params(bad)
    assert "m.toml" in e.value.message and "freeze.window" in e.value.message
    bad.write_text("[nonsense]\nx = 1\n")
    with pytest.raises(ConfigError, match="unknown section"):
        load_monitor_params(bad)
    bad.write_text("[decision]\npolicy = \"vote\"\n")
    with pytest.raises(ConfigError, match="policy"):
        load_monitor_params(bad)


def test_a_healthy_flight_is_normal(params, reference):
    fl = flight(duration_s=50.0)
    dec = decide_monitor(fl, command_monitor(fl, params.freeze), sliding_effectiveness(fl, params.effectiveness),
                         reference, params)
    assert dec.decision == "normal" and not [a for a in dec.alarms if a.kind != "effectiveness"]


def test_a_frozen_aileron_half_is_detected_isolated_located_and_its_effectiveness_estimated(params, reference):
    fl = flight(duration_s=60.0, freeze_right_at_s=30.0)
    dec = decide_monitor(fl, command_monitor(fl, params.freeze), sliding_effectiveness(fl, params.effectiveness),
                         reference, params)
    assert dec.decision == "fault" and dec.surface == "aileron" and dec.actuators == ("aileron_right",)
    assert dec.condition == "arp0" and dec.stuck == {"aileron_right": 0.0}
    assert 30.0 <= dec.time_ns / S <= 30.0 + params.freeze.window_s + 0.5
    kinds = {a.kind for a in dec.alarms}
    assert {"split", "frozen"} <= kinds
    # the working half's effectiveness halves: far from the normal set of these noise-free flights
    assert dec.confirmed_by_effectiveness is True
    mine = [p for p in dec.confirmation if p.surface == "aileron"]
    assert mine and min(p.s_normal for p in mine) < params.decision.s_min
    assert math.isfinite(dec.history_share) and dec.history_windows > 0


def test_policy_either_lets_an_effectiveness_alarm_decide_alone(params):
    """A setpoint the aircraft stops following (tracking gain 1.5 -> 0.1 from 30 s) and no command anomaly."""
    from dataclasses import replace

    fl = flight(duration_s=70.0, setpoint_gain=1.5)
    weak = flight(duration_s=70.0, setpoint_gain=0.1)
    sp, sp_weak = fl.channel("/attitude/setpoint"), weak.channel("/attitude/setpoint")
    sp.fields["roll"][sp.time_ns >= 30 * S] = sp_weak.fields["roll"][sp.time_ns >= 30 * S]
    strict = replace(params, decision=replace(params.decision, weights={"track_roll": 1.0}, persist=2))
    ref = build_normal_reference(
        {"track_roll": [e.value for e in sliding_effectiveness(flight(duration_s=80.0, setpoint_gain=1.5),
                                                                params.effectiveness) if e.ok
                        and e.feature == "track_roll"]}, min_count=10)
    cm = command_monitor(fl, params.freeze)
    est = sliding_effectiveness(fl, params.effectiveness)
    only_reported = decide_monitor(fl, cm, est, ref, strict)
    assert only_reported.decision == "normal"
    assert only_reported.first_alarm("effectiveness", "aileron") is not None
    either = decide_monitor(fl, cm, est, ref, replace(strict, decision=replace(strict.decision, policy="either")))
    assert either.decision == "fault" and either.surface == "aileron" and either.time_ns >= 30 * S
