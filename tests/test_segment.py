"""Segmenter: trim and excitation windows on fixture, simulated and real (ALFA) flights; parameters."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "estimate"))
from linear_fixture import Excitation, simulate  # noqa: E402

from durumi_fdi.errors import ConfigError  # noqa: E402
from durumi_fdi.estimate.params import auto_profile  # noqa: E402
from durumi_fdi.estimate.types import EXCITATION, TRIM  # noqa: E402
from durumi_fdi.segment import SegmentParams, load_segment_params, segment_flight  # noqa: E402


def _rel(ff, w) -> tuple[float, float]:
    t0 = ff.flight.start_ns
    return (w.start_ns - t0) * 1e-9, (w.end_ns - t0) * 1e-9


@pytest.mark.parametrize("kind", ["multisine", "doublet", "3211"])
def test_an_excitation_is_found_on_its_surface_with_trim_before_and_after(kind):
    ff = simulate(1, 60, [Excitation("elevator", 20, 25 if kind == "multisine" else 8, 0.05, kind)])
    ws = segment_flight(ff.flight, SegmentParams())
    exc = [w for w in ws if w.kind == EXCITATION]
    assert len(exc) == 1 and exc[0].surface == "elevator"
    a, b = _rel(ff, exc[0])
    assert 18.0 <= a <= 20.0  # starts within pad_before of the input
    end_input = 20 + (25 if kind == "multisine" else {"doublet": 2.0, "3211": 4.9}[kind])
    assert b >= end_input and b - a >= SegmentParams().min_excitation_s
    trims = [_rel(ff, w) for w in ws if w.kind == TRIM]
    assert any(t1 <= a for _, t1 in trims) and any(t0 >= b for t0, _ in trims)
    assert exc[0].quality["excitation_rms"] > SegmentParams().min_activity_rad


def test_aileron_and_rudder_together_make_one_lateral_window():
    ff = simulate(2, 50, [Excitation("aileron", 10, 25, 0.05, harmonics=(0, 2)),
                          Excitation("rudder", 10, 25, 0.05, harmonics=(1, 2))])
    exc = [w for w in segment_flight(ff.flight) if w.kind == EXCITATION]
    assert [w.surface for w in exc] == ["aileron+rudder"]


def test_steady_cruise_has_trim_windows_only():
    ff = simulate(3, 60, [])
    ws = segment_flight(ff.flight)
    assert ws and all(w.kind == TRIM for w in ws)
    assert sum(w.duration_s for w in ws) > 50
    for w in ws:
        assert w.quality["roll_max"] < SegmentParams().max_roll_rad
        assert w.quality["airspeed_std"] < 1.0


def test_a_flight_without_channels_has_no_windows():
    from durumi_fdi.flight import Flight

    assert segment_flight(Flight()) == []


def test_simulated_flights_match_the_truth_windows():
    from sim_campaign import flight_of

    from durumi_fdi.model.aircraft import load_aircraft
    from durumi_fdi.model.simulate import FlightPlan, simulate_flight

    ac = load_aircraft("durumi2")
    sim = simulate_flight(FlightPlan(), ac, seed=5)
    ws = segment_flight(flight_of(sim), load_segment_params(profile="simulated"))
    truth_exc = [w for w in sim.truth["windows"] if w["kind"] == "excitation"]
    exc = [w for w in ws if w.kind == EXCITATION]
    assert len(exc) == len(truth_exc)
    for w, t in zip(exc, truth_exc, strict=True):
        a, b = w.start_ns * 1e-9, w.end_ns * 1e-9
        assert t["start_s"] - 2.0 <= a <= t["start_s"] and t["end_s"] <= b <= t["end_s"] + 8.0
        assert w.surface == t["surface"]  # same naming as the truth sidecar: "aileron+rudder"
    for w in ws:
        if w.kind == TRIM:
            mid = 0.5 * (w.start_ns + w.end_ns) * 1e-9
            assert not any(t["start_s"] <= mid <= t["end_s"] for t in truth_exc)


def test_real_alfa_log_gives_straight_legs_and_no_turns(shared_data):
    from durumi_fdi.logs import read_log

    fl = read_log(shared_data / "alfa" / "processed" / "carbonZ_2018-09-11-17-55-30_1_right_aileron_failure")
    assert auto_profile(fl) == "real"
    p = load_segment_params(flight=fl)
    assert p.natural_excitation and p.grid_hz == 10.0
    ws = segment_flight(fl, p)
    trims = [w for w in ws if w.kind == TRIM]
    assert len(trims) >= 2
    for w in ws:
        assert w.quality["roll_max"] <= p.max_roll_rad + 1e-9
        assert w.duration_s >= p.min_trim_s
    natural = [w for w in ws if w.kind == EXCITATION]
    assert natural and all(w.quality.get("natural") == 1.0 for w in natural)


def test_unknown_parameter_or_profile_is_a_config_error_naming_it(tmp_path):
    bad = tmp_path / "seg.toml"
    bad.write_text("[segment]\nmin_activity = 0.01\n")
    with pytest.raises(ConfigError, match="min_activity"):
        load_segment_params(bad)
    with pytest.raises(ConfigError, match="nosuch"):
        load_segment_params(profile="nosuch")
    bad.write_text("[segment]\nband_hz = [2.0, 1.0]\n")
    with pytest.raises(ConfigError, match="band_hz"):
        load_segment_params(bad)


def test_every_default_threshold_has_a_reason_in_the_toml():
    from durumi_fdi.resources import pipeline_dir

    text = (pipeline_dir() / "segment.toml").read_text()
    section = text.split("[segment]")[1].split("[profiles")[0]
    for line in section.strip().splitlines():
        if "=" in line.split("#")[0]:
            key = line.split("=")[0].strip()
            if key not in ("natural_min_activity_rad", "min_natural_s"):  # documented in [profiles.real]
                assert "#" in line, f"{key} has no reason"
    assert np.isfinite(load_segment_params().min_activity_rad)
