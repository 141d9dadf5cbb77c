"""MCAP files round-trip, pass independent strict readers, and are written atomically."""

from __future__ import annotations

import numpy as np
import pytest

from durumi_fdi.errors import McapError
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio import is_up_to_date, read_flight, write_flight


def _flight(n: int = 2000) -> Flight:
    rng = np.random.default_rng(0)
    t = np.arange(n, dtype=np.int64) * 20_000_000 + 5_000_000_000
    f = Flight()
    f.add(Channel("/imu", "Imu", t, {k: rng.normal(size=n) for k in ("p", "q", "r", "ax", "ay", "az")}))
    f.add(Channel("/attitude", "Attitude", t[::5], {k: rng.normal(size=len(t[::5])) for k in ("roll", "pitch", "yaw")}))
    f.add(Channel("/labels", "Label", t[:2], {"condition": np.array(["normal", "ep5"], dtype=object),
                                              "surface": np.array(["none", "elevator"], dtype=object),
                                              "stuck_angle": np.array([np.nan, 0.087]),
                                              "fault_active": np.array([0, 1], dtype=np.uint8)}))
    f.metadata["source"] = {"format": "test", "completeness": "complete"}
    f.attachments["raw.csv"] = b"time[s]\n0\n"
    return f


def test_roundtrip_keeps_every_value_time_metadata_and_attachment(tmp_path):
    f = _flight()
    out = write_flight(tmp_path / "f.mcap", f, stage="test", params={"k": 1})
    g = read_flight(out)
    assert set(g.channels) == set(f.channels)
    for topic, ch in f.channels.items():
        assert np.array_equal(g.channels[topic].time_ns, ch.time_ns)
        for k, v in ch.fields.items():
            np.testing.assert_array_equal(g.channels[topic][k], v)
    assert g.metadata["source"] == f.metadata["source"]
    assert g.metadata["provenance/test"]["stage"] == "test"
    assert g.attachments == f.attachments


def test_written_files_pass_strict_independent_readers(tmp_path, check_mcap):
    out = write_flight(tmp_path / "f.mcap", _flight(), stage="test")
    (py, *rest) = check_mcap(out)
    assert py["ok"] and py["messages"] == 2000 + 400 + 2
    assert all(r["ok"] for r in rest)


def test_a_flipped_bit_is_an_error_not_a_wrong_number(tmp_path):
    out = write_flight(tmp_path / "f.mcap", _flight(), stage="test")
    data = bytearray(out.read_bytes())
    data[len(data) // 3] ^= 0x10
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(McapError, match="bad.mcap"):
        read_flight(bad)


def test_truncated_file_is_an_error_naming_the_file(tmp_path):
    out = write_flight(tmp_path / "f.mcap", _flight(), stage="test")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(out.read_bytes()[: out.stat().st_size // 2])
    with pytest.raises(McapError, match="cut.mcap"):
        read_flight(cut)


def test_failed_write_leaves_previous_file_intact_and_no_temp(tmp_path):
    target = tmp_path / "f.mcap"
    write_flight(target, _flight(), stage="test")
    before = target.read_bytes()
    broken = _flight()
    broken.add(Channel("/imu", "Imu", np.arange(3), {"p": np.zeros(3)}))  # missing fields
    with pytest.raises(McapError):
        write_flight(target, broken, stage="test")
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["f.mcap"]


def test_provenance_makes_a_rerun_with_same_inputs_a_noop(tmp_path):
    src = tmp_path / "in.bin"
    src.write_bytes(b"abc")
    out = write_flight(tmp_path / "f.mcap", _flight(), stage="segment", params={"a": 1}, inputs=[src])
    meta = read_flight(out).metadata
    assert is_up_to_date(meta, "segment", {"a": 1}, [src])
    assert not is_up_to_date(meta, "segment", {"a": 2}, [src])
    src.write_bytes(b"abd")
    assert not is_up_to_date(meta, "segment", {"a": 1}, [src])
