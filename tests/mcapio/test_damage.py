"""A damaged MCAP file is an error naming the file, never a silently wrong number."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from mcap.reader import make_reader

from durumi_fdi.errors import McapError
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio import read_flight, write_flight
from durumi_fdi.mcapio.filereader import read_mcap
from durumi_fdi.mcapio.filewriter import write_mcap
from durumi_fdi.mcapio.write import LIBRARY, PROFILE, encode_channels


def small_flight() -> Flight:
    t = np.arange(40, dtype=np.int64) * 10_000_000
    f = Flight()
    f.add(Channel("/attitude", "Attitude", t, {"roll": np.arange(40.0), "pitch": -np.arange(40.0),
                                               "yaw": np.full(40, 0.5)}))
    f.add(Channel("/labels", "Label", t[:2], {"condition": np.array(["normal", "ep5"], dtype=object),
                                              "surface": np.array(["none", "elevator"], dtype=object),
                                              "stuck_angle": np.array([np.nan, 0.087]),
                                              "fault_active": np.array([0, 1], dtype=np.uint8)}))
    f.metadata["source"] = {"format": "test"}
    f.attachments["raw.csv"] = b"time[s]\n0\n"
    return f


def test_every_single_bit_flip_anywhere_in_the_file_is_detected(tmp_path, write_chunked):
    """One flipped bit per byte position (header, chunks, indexes, attachment, metadata, summary, footer)."""
    path = write_chunked(tmp_path / "f.mcap", small_flight(), chunk_size=512)
    good = path.read_bytes()
    assert read_mcap(good) is not None
    undetected = []
    for pos in range(len(good)):
        bad = bytearray(good)
        bad[pos] ^= 1 << (pos % 8)
        try:
            read_mcap(bytes(bad))
        except McapError:
            continue
        undetected.append(pos)
    assert not undetected, f"{len(undetected)} of {len(good)} flipped bytes read without error: {undetected[:20]}"


@pytest.mark.parametrize("where", [0.05, 0.3, 0.5, 0.7, 0.95])
def test_a_flipped_bit_in_a_large_file_names_the_file(tmp_path, where, mixed, write_chunked):
    out = write_chunked(tmp_path / "f.mcap", mixed())
    data = bytearray(out.read_bytes())
    data[int(len(data) * where)] ^= 0x04
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(McapError, match="bad.mcap"):
        read_flight(bad)


def test_a_damaged_chunk_under_a_matching_data_crc_is_caught_by_the_chunk_crc(tmp_path):
    """Uncompressed chunks, a payload byte flipped and the data CRC recomputed: only the chunk CRC can tell."""
    f = small_flight()
    path = tmp_path / "f.mcap"
    with open(path, "wb") as out:
        write_mcap(out, encode_channels(f.channels.values()), f.metadata, {}, profile=PROFILE, library=LIBRARY,
                   compression="")
    assert read_mcap(path.read_bytes()) is not None
    with open(path, "rb") as fh:
        ci = make_reader(fh).get_summary().chunk_indexes[0]
    data = bytearray(path.read_bytes())
    data[ci.chunk_start_offset + ci.chunk_length - 5] ^= 0x01  # last payload byte of the chunk
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 20)
    struct.pack_into("<I", data, summary_start - 4, zlib.crc32(bytes(data[:summary_start - 13])))
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(McapError, match="bad.mcap.*chunk CRC"):
        read_flight(bad)


@pytest.mark.parametrize("keep", [0, 7, 100, 0.5, -9, -1])
def test_truncated_files_are_an_error_naming_the_file(tmp_path, keep):
    out = write_flight(tmp_path / "f.mcap", small_flight(), stage="test")
    data = out.read_bytes()
    n = int(len(data) * keep) if isinstance(keep, float) else (keep if keep >= 0 else len(data) + keep)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:n])
    with pytest.raises(McapError, match="cut.mcap"):
        read_flight(cut)


def test_a_file_that_is_not_mcap_is_an_error_naming_the_file(tmp_path):
    p = tmp_path / "notes.mcap"
    p.write_text("time[s],alpha\n0,0\n" * 10)
    with pytest.raises(McapError, match="notes.mcap.*not an MCAP"):
        read_flight(p)
