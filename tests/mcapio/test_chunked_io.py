"""Files built with numpy chunks round-trip exactly and read the same in independent readers.

Readers used as referees: the mcap library (CRCs validated), mcap_ros2's CDR decoder, the TypeScript
@mcap/core (through check-mcap) and Rerun's MCAP importer (``rerun mcap convert``).
"""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer
from mcap_ros2.decoder import DecoderFactory

from durumi_fdi.errors import McapError
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio import cdr, read_flight, write_flight
from durumi_fdi.mcapio.filereader import read_mcap
from durumi_fdi.mcapio.msgdef import load_msg


def summary_of(path: Path):
    with open(path, "rb") as fh:
        return make_reader(fh).get_summary()


@pytest.fixture
def many_chunks(tmp_path, mixed, write_chunked) -> Path:
    return write_chunked(tmp_path / "many.mcap", mixed())


def test_mixed_channels_round_trip_exactly_across_many_chunks(many_chunks, mixed, same_flight):
    f = mixed()
    g = read_flight(many_chunks)
    same_flight(g, f)
    assert g.metadata == f.metadata
    assert g.attachments == f.attachments
    assert len(summary_of(many_chunks).chunk_indexes) > 10


def test_chunks_stay_near_the_target_size(many_chunks):
    summary = summary_of(many_chunks)
    sizes = [ci.uncompressed_size for ci in summary.chunk_indexes]
    assert max(sizes) <= 4096 and min(sizes[:-1]) > 4096 - 200


def test_write_flight_passes_the_strict_python_and_typescript_readers(tmp_path, check_mcap, mixed, write_chunked):
    f = mixed()
    out = write_flight(tmp_path / "f.mcap", f, stage="test")
    small = write_chunked(tmp_path / "small.mcap", f)
    results = check_mcap(out, small)
    n = sum(len(c) for c in f.channels.values())
    assert all(r["ok"] for r in results), results
    assert [r["messages"] for r in results] == [n] * len(results)


def test_mcap_library_reads_the_same_messages_and_statistics(many_chunks, mixed):
    f = mixed()
    with open(many_chunks, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        got: dict[str, list] = {t: [] for t in f.channels}
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            got[channel.topic].append((message.log_time, message.publish_time, message.sequence, message.data))
        stats = reader.get_summary().statistics
    for topic, ch in f.channels.items():
        payloads = cdr.encode(load_msg(ch.type_name), ch.fields, len(ch))
        want = [(t, t, i, p) for i, (t, p) in enumerate(zip(ch.time_ns.tolist(), payloads, strict=True))]
        assert got[topic] == want, topic
    assert stats.message_count == sum(len(c) for c in f.channels.values())
    assert stats.message_start_time == f.start_ns and stats.message_end_time == f.end_ns
    ids = {c.topic: c.id for c in reader.get_summary().channels.values()}
    assert {t: stats.channel_message_counts[ids[t]] for t in f.channels} == {t: len(c) for t, c in f.channels.items()}


def test_mcap_ros2_decodes_every_payload_to_the_written_values(many_chunks, mixed):
    f = mixed()
    with open(many_chunks, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        seen = {t: 0 for t in f.channels}
        for _schema, channel, message, obj in reader.iter_decoded_messages(log_time_order=False):
            ch = f.channels[channel.topic]
            i = seen[channel.topic]
            assert message.log_time == ch.time_ns[i]
            for k, v in ch.fields.items():
                got = getattr(obj, k)
                assert got == v[i] or (isinstance(got, float) and np.isnan(got) and np.isnan(v[i])), (channel.topic, k)
            seen[channel.topic] += 1
    assert seen == {t: len(c) for t, c in f.channels.items()}


def test_rerun_imports_typed_struct_fields(tmp_path, mixed):
    import rerun.chunk as rrc

    f = mixed()
    src = write_flight(tmp_path / "f.mcap", f, stage="test")
    rrd = tmp_path / "f.rrd"
    exe = Path(sys.executable).with_name("rerun")
    proc = subprocess.run([str(exe), "mcap", "convert", str(src), "-o", str(rrd)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    check = subprocess.run([str(exe), "mcap", "check", str(src)], capture_output=True, text=True, timeout=120)
    assert check.returncode == 0 and "ok" in check.stdout, check.stdout + check.stderr
    rows: dict[str, list] = {}
    for chunk in rrc.RrdReader(rrd).stream().to_chunks():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith(":message"):
                assert name == f"durumi_fdi.msg.{f.channels[chunk.entity_path].type_name}:message"
                rows.setdefault(chunk.entity_path, []).extend(r[0] for r in batch.column(name).to_pylist())
    assert {t: len(v) for t, v in rows.items()} == {t: len(c) for t, c in f.channels.items() if len(c)}
    imu = rows["/imu"]
    assert [r["q"] for r in imu] == f.channels["/imu"]["q"].tolist()
    assert [r["condition"] for r in rows["/labels"]] == list(f.channels["/labels"]["condition"])


def test_files_written_by_the_mcap_library_read_the_same_on_the_fast_path(tmp_path, mixed, same_flight):
    """Library files hold schema/channel records inside chunks: the fast path must step over them."""
    f = mixed()
    data = io.BytesIO()
    w = Writer(data, chunk_size=2048, compression=CompressionType.ZSTD, enable_crcs=True, enable_data_crcs=True)
    w.start(profile="ros2")
    for ch in f.channels.values():
        msg = load_msg(ch.type_name)
        cid = w.register_channel(ch.topic, "cdr", w.register_schema(msg.ros_name, "ros2msg", msg.text.encode()))
        for t, p in zip(ch.time_ns.tolist(), cdr.encode(msg, ch.fields, len(ch)), strict=True):
            w.add_message(cid, log_time=t, data=p, publish_time=t)
    for k, v in f.metadata.items():
        w.add_metadata(k, v)
    w.finish()
    g = read_mcap(data.getvalue())
    assert g is not None  # no fallback needed
    same_flight(g, f)
    assert g.metadata == f.metadata


def test_chunks_without_message_indexes_fall_back_to_the_library_and_still_read_right(tmp_path, mixed, same_flight):
    f = mixed()
    path = tmp_path / "noindex.mcap"
    with open(path, "wb") as out:
        w = Writer(out, chunk_size=2048, index_types=IndexType.CHUNK | IndexType.METADATA, enable_data_crcs=True)
        w.start(profile="ros2")
        for ch in f.channels.values():
            msg = load_msg(ch.type_name)
            cid = w.register_channel(ch.topic, "cdr", w.register_schema(msg.ros_name, "ros2msg", msg.text.encode()))
            for t, p in zip(ch.time_ns.tolist(), cdr.encode(msg, ch.fields, len(ch)), strict=True):
                w.add_message(cid, log_time=t, data=p, publish_time=t)
        w.finish()
    assert read_mcap(path.read_bytes()) is None
    same_flight(read_flight(path), f)


def test_times_going_backwards_are_written_sorted(tmp_path):
    t = np.array([30, 10, 20, 10], dtype=np.int64)
    f = Flight({"/attitude": Channel("/attitude", "Attitude", t, {"roll": np.arange(4.0), "pitch": np.zeros(4),
                                                                  "yaw": np.zeros(4)})})
    g = read_flight(write_flight(tmp_path / "f.mcap", f, stage="test"))
    assert g.channels["/attitude"].time_ns.tolist() == [10, 10, 20, 30]
    assert g.channels["/attitude"]["roll"].tolist() == [1.0, 3.0, 2.0, 0.0]


def test_negative_times_are_an_error_not_a_wrapped_number(tmp_path):
    f = Flight({"/attitude": Channel("/attitude", "Attitude", np.array([-1, 0]),
                                     {k: np.zeros(2) for k in ("roll", "pitch", "yaw")})})
    with pytest.raises(McapError, match="negative time"):
        write_flight(tmp_path / "f.mcap", f, stage="test")
    assert not list(tmp_path.iterdir())


def test_topic_selection_and_metadata_only_reads(many_chunks, mixed, same_flight):
    g = read_flight(many_chunks, topics=["/attitude", "/labels"], attachments=False)
    assert list(g.channels) == ["/attitude", "/labels"] and not g.attachments
    same_flight(g, Flight({t: mixed().channels[t] for t in ("/attitude", "/labels")}))
    meta = read_flight(many_chunks, topics=[], attachments=False)
    assert not meta.channels and meta.metadata == mixed().metadata


def test_a_flight_without_messages_round_trips(tmp_path, check_mcap):
    f = Flight({"/imu": Channel("/imu", "Imu", np.empty(0, dtype=np.int64),
                                {k: np.empty(0) for k in ("p", "q", "r", "ax", "ay", "az")})})
    f.metadata["m"] = {"a": "1"}
    g = read_flight(write_flight(tmp_path / "f.mcap", f, stage="test"))
    assert len(g.channels["/imu"]) == 0 and g.channels["/imu"]["p"].dtype == np.float64
    assert g.metadata["m"] == {"a": "1"}
    with open(tmp_path / "f.mcap", "rb") as fh:
        assert list(make_reader(fh, validate_crcs=True).iter_messages()) == []
