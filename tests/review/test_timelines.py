"""Every channel reaches the recording field by field, on its own sample times, on both timelines."""

from __future__ import annotations

import numpy as np
from review_fixture import T0, canonical_flight, entity_table, log_to_rrd, read_rrd

from durumi_fdi import names
from durumi_fdi.flight import Channel
from durumi_fdi.review.paths import FLIGHT_TIME, LOG_TIME, field_entity


def test_every_numeric_field_is_a_scalar_series_on_its_own_sample_times(tmp_path):
    flight = canonical_flight(20.0)
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    for ch in flight.channels.values():
        for name, values in ch.fields.items():
            if values.dtype.kind == "O":
                continue
            tab = entity_table(ents[field_entity(ch.topic, name)])
            assert len(tab["Scalars:scalars"]) == len(ch), (ch.topic, name)
            np.testing.assert_array_equal(tab[LOG_TIME], ch.time_ns)
            np.testing.assert_array_equal(tab[FLIGHT_TIME], ch.time_ns - flight.start_ns)
            np.testing.assert_array_equal(tab["Scalars:scalars"], values.astype(float))


def test_multi_rate_channels_are_not_resampled(tmp_path):
    flight = canonical_flight(10.0)
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    imu = entity_table(ents[field_entity(names.IMU, "q")])
    air = entity_table(ents[field_entity(names.AIR_DATA, "alpha")])
    pos = entity_table(ents[field_entity(names.POSITION, "north")])
    assert (len(imu[FLIGHT_TIME]), len(air[FLIGHT_TIME]), len(pos[FLIGHT_TIME])) == (1000, 500, 100)
    assert air[FLIGHT_TIME][0] == 4_000_000 and pos[FLIGHT_TIME][0] == 50_000_000  # their own offsets
    assert imu[FLIGHT_TIME][0] == 0 and imu[LOG_TIME][0] == T0


def test_string_fields_are_text_events(tmp_path):
    flight = canonical_flight(5.0)
    log_to_rrd(flight, tmp_path / "f.rrd")
    tab = entity_table(read_rrd(tmp_path / "f.rrd")[field_entity(names.LABELS, "condition")])
    assert tab["TextLog:text"] == ["ep5"]
    assert tab[LOG_TIME] == [int(flight.channel(names.LABELS).time_ns[0])]


def test_an_unknown_channel_is_logged_generically(tmp_path):
    flight = canonical_flight(5.0)
    t = T0 + np.arange(3, dtype=np.int64) * 1_000_000_000
    flight.add(Channel("/vendor/thing", "Whatever", t, {"gain": np.array([1, 2, 3], dtype=np.int64),
                                                         "mode": np.array(["a", "b", "c"], dtype=object)}))
    log_to_rrd(flight, tmp_path / "f.rrd")
    ents = read_rrd(tmp_path / "f.rrd")
    assert entity_table(ents["/vendor/thing/gain"])["Scalars:scalars"] == [1.0, 2.0, 3.0]
    assert entity_table(ents["/vendor/thing/mode"])["TextLog:text"] == ["a", "b", "c"]


def test_only_the_flight_timelines_exist_and_static_data_has_its_own_entities(tmp_path):
    log_to_rrd(canonical_flight(5.0), tmp_path / "f.rrd")
    static, timed = set(), set()
    for entity, batches in read_rrd(tmp_path / "f.rrd").items():
        for b in batches:
            timelines = {c for c in b.column_names if c in (FLIGHT_TIME, LOG_TIME) or c.startswith("log_")}
            assert timelines <= {FLIGHT_TIME, LOG_TIME}, (entity, timelines)  # no wall-clock log_time/log_tick
            (timed if timelines else static).add(entity)
    assert static and timed and not static & timed
