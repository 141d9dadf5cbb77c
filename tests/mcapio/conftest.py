"""Helpers for the MCAP tests: a mixed flight, small-chunk writing, exact flight comparison."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio.filewriter import write_mcap
from durumi_fdi.mcapio.msgdef import load_msg
from durumi_fdi.mcapio.write import LIBRARY, PROFILE, encode_channels


def mixed_flight() -> Flight:
    """Fixed and string channels at different rates, an empty channel and a one-message channel."""
    rng = np.random.default_rng(7)
    t0 = 1_700_000_000_000_000_000  # Unix-epoch times, as real logs have
    t100 = t0 + np.arange(1500, dtype=np.int64) * 10_000_000
    f = Flight()
    f.add(Channel("/imu", "Imu", t100, {k: rng.normal(size=1500) for k in ("p", "q", "r", "ax", "ay", "az")}))
    t50 = t100[::2] + 3
    f.add(Channel("/air_data", "AirData", t50, {k: rng.normal(size=len(t50)) for k in
                                                ("airspeed", "alpha", "beta", "qbar", "density")}))
    t20 = t100[::5]  # same stamps as /imu: ties keep channel order
    f.add(Channel("/attitude", "Attitude", t20, {k: rng.normal(size=len(t20)) for k in ("roll", "pitch", "yaw")}))
    ctrl = load_msg("Controls").field_names()
    f.add(Channel("/controls", "Controls", np.empty(0, dtype=np.int64), {k: np.empty(0) for k in ctrl}))
    f.add(Channel("/position", "Position", t100[700:701], {k: rng.normal(size=1) for k in
                                                         ("north", "east", "down", "vn", "ve", "vd")}))
    f.add(Channel("/labels", "Label", t100[[0, 600, 1400]], {
        "condition": np.array(["normal", "ep5rl10", "é—unicode"], dtype=object),
        "surface": np.array(["none", "", "elevator+rudder"], dtype=object),
        "stuck_angle": np.array([np.nan, 0.0873, -0.1]),
        "fault_active": np.array([0, 1, 1], dtype=np.uint8)}))
    f.metadata["source"] = {"format": "test", "completeness": "complete", "note": "ünïcode"}
    f.metadata["empty"] = {}
    f.attachments["raw.csv"] = b"time[s]\n0\n"
    f.attachments["blob.bin"] = bytes(range(256)) * 3
    f.attachments["nothing"] = b""
    return f


def write_small_chunks(path: Path, flight: Flight, chunk_size: int = 4096) -> Path:
    with open(path, "wb") as out:
        write_mcap(out, encode_channels(flight.channels.values()), flight.metadata,
                   {k: ("application/octet-stream", v) for k, v in flight.attachments.items()},
                   profile=PROFILE, library=LIBRARY, chunk_size=chunk_size)
    return path


def assert_same_flight(got: Flight, want: Flight) -> None:
    assert list(got.channels) == list(want.channels)
    for topic, ch in want.channels.items():
        g = got.channels[topic]
        assert g.type_name == ch.type_name
        np.testing.assert_array_equal(g.time_ns, ch.time_ns, err_msg=topic)
        assert set(g.fields) == set(ch.fields)
        for k, v in ch.fields.items():
            np.testing.assert_array_equal(g[k], v, err_msg=f"{topic}.{k}")


@pytest.fixture
def mixed() -> Callable[[], Flight]:
    return mixed_flight


@pytest.fixture
def write_chunked() -> Callable[..., Path]:
    return write_small_chunks


@pytest.fixture
def same_flight() -> Callable[[Flight, Flight], None]:
    return assert_same_flight
