"""``save_rrd``: MCAP files in, one complete ``.rrd`` out (one recording per flight), or nothing at all."""

from __future__ import annotations

import numpy as np
import pytest
from rerun.chunk import RrdReader
from review_fixture import entity_table, read_rrd, result_flight, with_schemas

from durumi_fdi.errors import InputError, McapError
from durumi_fdi.mcapio import read_flight, write_flight
from durumi_fdi.review import APP_ID, save_rrd
from durumi_fdi.review.paths import FLIGHT_TIME, field_entity


@pytest.fixture
def mcaps(tmp_path):
    a = write_flight(tmp_path / "normal.mcap", with_schemas(result_flight(seed=1)), stage="test")
    b = write_flight(tmp_path / "ep5.mcap", with_schemas(result_flight(seed=2)), stage="test")
    return a, b


def test_one_flight_becomes_one_named_recording_with_a_blueprint(tmp_path, mcaps):
    out = tmp_path / "review.rrd"
    (review,) = save_rrd([mcaps[0]], out)
    reader = RrdReader(out)
    (store,) = reader.recordings()
    assert store.application_id == APP_ID and store.recording_id == review.recording_id
    assert len(reader.blueprints()) == 1
    ents = read_rrd(out)
    assert entity_table(ents["/__properties"])["RecordingInfo:name"] == ["normal"]
    flight = read_flight(mcaps[0])
    for ch in flight.channels.values():
        for name in ch.fields:
            assert len(entity_table(ents[field_entity(ch.topic, name)])[FLIGHT_TIME]) == len(ch)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep5.mcap", "normal.mcap", "review.rrd"]  # no temp files


def test_several_flights_are_separate_recordings_of_one_application(tmp_path, mcaps):
    out = tmp_path / "compare.rrd"
    reviews = save_rrd(mcaps, out)
    stores = RrdReader(out).recordings()
    assert {s.application_id for s in stores} == {APP_ID}
    assert {s.recording_id for s in stores} == {r.recording_id for r in reviews}
    assert [r.name for r in reviews] == ["normal", "ep5"]
    for r, path in zip(reviews, mcaps, strict=True):
        ents = read_rrd(out, r.recording_id)
        assert entity_table(ents["/__properties"])["RecordingInfo:name"] == [r.name]
        q = entity_table(ents[field_entity("/imu", "q")])["Scalars:scalars"]
        np.testing.assert_array_equal(q, read_flight(path).channel("/imu")["q"])


def test_not_an_mcap_is_one_error_naming_the_file_and_leaves_the_old_output(tmp_path, mcaps):
    out = tmp_path / "review.rrd"
    out.write_bytes(b"previous")
    bad = tmp_path / "notes.mcap"
    bad.write_text("this is not an MCAP file\n")
    with pytest.raises(McapError, match="notes.mcap"):
        save_rrd([mcaps[0], bad], out)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep5.mcap", "normal.mcap", "notes.mcap", "review.rrd"]


def test_a_missing_file_is_an_input_error_and_writes_nothing(tmp_path, mcaps):
    with pytest.raises(InputError, match="missing.mcap"):
        save_rrd([mcaps[0], tmp_path / "missing.mcap"], tmp_path / "out" / "review.rrd")
    assert not (tmp_path / "out" / "review.rrd").exists()


def test_no_flight_at_all_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no flight"):
        save_rrd([], tmp_path / "review.rrd")
