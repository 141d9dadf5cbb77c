"""Windows, estimates with ±2σ bands, and per-window values line up with the MCAP channels."""

from __future__ import annotations

import numpy as np
from review_fixture import COEFS, T0, WINDOWS, S, entity_table, log_to_rrd, read_rrd

from durumi_fdi import names
from durumi_fdi.review.paths import FLIGHT_TIME
from durumi_fdi.review.results import channel_windows, coefficient_fields


def test_windows_are_read_from_the_segments_channel(flight):
    ws = channel_windows(flight.channel(names.SEGMENTS))
    assert [(w.start_ns, w.end_ns, w.kind, w.surface) for w in ws] == [
        (T0 + int(a * S), T0 + int(b * S), k, s) for a, b, k, s in WINDOWS]
    assert ws[0].quality["airspeed_mean"] == 22.0 and ws[0].quality["duration"] == 10.0


def test_window_lanes_steps_and_edge_events(tmp_path, flight):
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    trim = entity_table(ents["/review/windows/trim"])
    assert trim[FLIGHT_TIME] == [2 * S, 12 * S, 34 * S, 44 * S]
    assert trim["StateChange:state"] == ["trim", None, "trim", None]  # None: the lane is empty (a gap)
    exc = entity_table(ents["/review/windows/excitation"])
    # The excitation at 12 s starts where the first trim window ends; window 2 ends at 32 s.
    assert exc["StateChange:state"] == ["elevator excitation", None, "aileron excitation", None]
    step = entity_table(ents["/review/windows/trim_active"])
    assert step["Scalars:scalars"] == [0.0, 1.0, 0.0, 1.0, 0.0, 0.0]
    assert step[FLIGHT_TIME][0] == 0 and step[FLIGHT_TIME][-1] == flight.end_ns - flight.start_ns
    events = entity_table(ents["/review/windows/events"])
    assert len(events["TextLog:text"]) == 2 * len(WINDOWS)
    assert events["TextLog:text"][0].startswith("start of trim window 1: 10.0 s; airspeed_mean 22, airspeed_std 0.")


def test_adjacent_windows_end_before_the_next_starts(tmp_path, flight):
    seg = flight.channel(names.SEGMENTS)
    seg.fields["kind"][:] = "trim"  # 2-12, 12-32, 34-44, 44-58 s: two pairs of touching windows
    log_to_rrd(flight, tmp_path / "f.rrd")
    trim = entity_table(read_rrd(tmp_path / "f.rrd")["/review/windows/trim"])
    at_12 = [s for t, s in zip(trim[FLIGHT_TIME], trim["StateChange:state"], strict=True) if t == 12 * S]
    assert at_12 == [None, "trim"]  # the later row wins: the lane stays on


def _without_gaps(tab: dict) -> tuple[np.ndarray, np.ndarray]:
    keep = [v is not None for v in tab["Scalars:scalars"]]
    return (np.array(tab[FLIGHT_TIME])[keep], np.array([v for v in tab["Scalars:scalars"] if v is not None]))


def test_streaming_estimates_carry_a_two_sigma_band(tmp_path, flight):
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    stream = flight.channel(names.ESTIMATES_STREAM)
    t, est = _without_gaps(entity_table(ents["/review/estimates/Cm_de/estimate"]))
    _, up = _without_gaps(entity_table(ents["/review/estimates/Cm_de/upper"]))
    _, lo = _without_gaps(entity_table(ents["/review/estimates/Cm_de/lower"]))
    np.testing.assert_array_equal(t, stream.time_ns - flight.start_ns)
    np.testing.assert_array_equal(est, stream["cm_de"])
    np.testing.assert_allclose(up, stream["cm_de"] + 2 * stream["cm_de_se"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(lo, stream["cm_de"] - 2 * stream["cm_de_se"], rtol=0, atol=1e-15)


def test_streaming_estimates_break_between_windows(tmp_path, flight):
    log_to_rrd(flight, tmp_path / "f.rrd")
    tab = entity_table(read_rrd(tmp_path / "f.rrd")["/review/estimates/Cl_p/estimate"])
    gaps = [t for t, v in zip(tab[FLIGHT_TIME], tab["Scalars:scalars"], strict=True) if v is None]
    assert gaps == [int((32.0 + 44.5) / 2 * S)]  # half-way between the two windows' re-solves


def test_window_estimates_are_points_at_the_window_end_with_one_event_each(tmp_path, flight):
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    est = flight.channel(names.ESTIMATES)
    pts = entity_table(ents["/review/estimates/CL_alpha/window"])
    np.testing.assert_array_equal(pts[FLIGHT_TIME], est["end_ns"] - flight.start_ns)
    np.testing.assert_array_equal(pts["Scalars:scalars"], est["cl_alpha"])
    events = entity_table(ents["/review/estimates/events"])
    assert events["TextLog:level"] == ["INFO", "INFO", "INFO", "WARN"]
    assert events["TextLog:text"][3] == "estimate of window 4 [insufficient_excitation]: no values"
    assert f"Cm_de {est['cm_de'][0]:.4g} ± 0.02" in events["TextLog:text"][0]


def test_coefficients_are_found_by_their_standard_error_companions(flight):
    fields = coefficient_fields(flight.channel(names.ESTIMATES_STREAM))
    assert fields == {{"cm_de": "Cm_de", "cm_alpha": "Cm_alpha", "cl_alpha": "CL_alpha", "croll_p": "Cl_p"}[k]:
                      (k, k + "_se") for k in COEFS}
