"""Similarities, trim monitor and decisions from the detect stage's channels (schemas/msg)."""

from __future__ import annotations

import math

import numpy as np
from review_fixture import entity_table, log_to_rrd, read_rrd

from durumi_fdi import names
from durumi_fdi.review.fdi import decision_texts
from durumi_fdi.review.paths import FLIGHT_TIME


def test_each_coefficient_has_one_similarity_per_window_to_each_set(tmp_path, flight):
    review = log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    sim = flight.channel(names.FDI_SIMILARITY)
    ends = flight.channel(names.ESTIMATES)["end_ns"] - flight.start_ns
    for coef in ("Cm_de", "Cm_alpha", "CL_alpha"):
        for s in ("normal", "elevator", "rudder"):
            tab = entity_table(ents[f"/review/fdi/similarity/{coef}/{s}"])
            np.testing.assert_array_equal(tab[FLIGHT_TIME], ends)
            rows = (sim["coefficient"] == coef) & ((sim["fault_set"] == s) if s != "normal" else True)
            want = sim["s_normal" if s == "normal" else "s_fault"][rows]
            # s_normal repeats on the window's rows for each fault set: one value per window.
            np.testing.assert_array_equal(tab["Scalars:scalars"], want if s != "normal" else want[1::2])
    assert review.content.similarity_coefficients == ["Cm_de", "Cm_alpha", "CL_alpha"]


def test_mixed_similarities_keep_one_value_per_window_and_set(tmp_path, flight):
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    sim = flight.channel(names.FDI_SIMILARITY)
    for s in ("elevator", "rudder"):
        tab = entity_table(ents[f"/review/fdi/similarity/mixed/{s}"])
        first = np.unique(sim.time_ns[sim["fault_set"] == s], return_index=True)[1]
        np.testing.assert_array_equal(tab["Scalars:scalars"], sim["mixed_fault"][sim["fault_set"] == s][first])
    assert len(entity_table(ents["/review/fdi/similarity/mixed/normal"])["Scalars:scalars"]) == 4


def test_decisions_read_as_one_line_each_with_the_stuck_angle_in_degrees(flight):
    texts, levels, states = decision_texts(flight.channel(names.FDI_DECISION))
    assert texts[0] == "UNDETERMINED: confidence 0.00 — no estimate yet"
    assert texts[1] == "FAULT elevator: condition ep5; elevator stuck at +5.0° ± 0.3°; confidence 0.40 — Cm_de -0.52 nearer elevator"
    assert texts[3].startswith("final decision FAULT elevator")
    assert levels == ["DEBUG", "WARN", "WARN", "WARN"]
    assert states == ["undetermined", "fault elevator", "fault elevator", "fault elevator"]


def test_decision_entities_and_stuck_angle_series(tmp_path, flight):
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    dec = flight.channel(names.FDI_DECISION)
    lane = entity_table(ents["/review/fdi/state"])
    assert lane["StateChange:state"][1] == "fault elevator"
    deg = entity_table(ents["/review/fdi/stuck_elevator_deg"])["Scalars:scalars"]
    assert math.isnan(deg[0]) and np.allclose(deg[1:], np.degrees(dec["stuck_elevator"][1:]))
    assert "/review/fdi/stuck_elevator_sigma_deg" not in ents
    assert len(entity_table(ents["/review/fdi/decision"])["TextLog:text"]) == len(dec)


def test_trim_monitor_shows_reference_band_and_flags(tmp_path, flight):
    review = log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    trim = flight.channel(names.FDI_TRIM)
    up = entity_table(ents["/review/fdi/trim/elevator/upper"])["Scalars:scalars"]
    np.testing.assert_allclose(up, trim["elevator_reference"] + trim["elevator_limit"])
    assert review.content.trim_surfaces == ["elevator", "aileron"]  # the rudder has no finite trim
    events = entity_table(ents["/review/fdi/trim/events"])
    flagged = [t for t, lv in zip(events["TextLog:text"], events["TextLog:level"], strict=True) if lv == "WARN"]
    assert flagged == ["elevator trim +1.72° vs reference -2.01° ± 0.97°: flagged"]
