"""Rerun's own MCAP importer (``rerun mcap convert``) decodes every pipeline channel into typed fields.

The MCAP is written by ``write_flight`` with one channel for every message type in ``schemas/msg``
(result types included, as the stages add them), so a new schema is covered as soon as it lands.
"""

from __future__ import annotations

import contextlib
import importlib
import subprocess

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from durumi_fdi import names
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio import write_flight
from durumi_fdi.mcapio.msgdef import load_msg
from durumi_fdi.resources import schemas_dir
from durumi_fdi.review.session import rerun_executable

ARROW = {"float64": pa.float64(), "float32": pa.float32(), "int64": pa.int64(), "uint64": pa.uint64(),
         "int32": pa.int32(), "uint32": pa.uint32(), "uint8": pa.uint8(), "int8": pa.int8(), "string": pa.string(),
         "uint16": pa.uint16(), "int16": pa.int16(), "bool": pa.bool_()}
N = 25
T0 = 1_700_000_000_000_000_000


def _topics() -> dict[str, str]:
    """Message type -> topic: the registered topic of each type (stage modules register theirs), else a test topic."""
    for mod in ("segment", "estimate", "detect"):
        with contextlib.suppress(ImportError):
            importlib.import_module(f"durumi_fdi.jobs.{mod}")
    by_type = {t: topic for topic, t in names.TOPIC_TYPES.items()}
    types = sorted(p.stem for p in (schemas_dir() / "msg").glob("*.msg"))
    return {t: by_type.get(t, f"/test/{t.lower()}") for t in types}


def _values(ftype: str, name: str) -> np.ndarray:
    i = np.arange(N)
    if ftype == "string":
        return np.array([f"{name}-{k}" for k in i], dtype=object)
    if ftype.startswith(("float", "double")):
        return i * 0.25 - 1.0
    if name.endswith("_ns"):
        return T0 + i.astype(np.int64) * 1_000_000
    return (i % 2).astype(np.dtype(ftype if ftype != "bool" else "uint8"))


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    d = tmp_path_factory.mktemp("mcap")
    flight = Flight()
    t = T0 + np.arange(N, dtype=np.int64) * 10_000_000
    for type_name, topic in _topics().items():
        msg = load_msg(type_name)
        flight.add(Channel(topic, type_name, t, {f.name: _values(f.type, f.name) for f in msg.fields}))
    mcap = write_flight(d / "all.mcap", flight, stage="test")
    out = d / "all.rrd"
    proc = subprocess.run([str(rerun_executable()), "mcap", "convert", str(mcap), "-o", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    chunks: dict[str, list[pa.RecordBatch]] = {}
    for chunk in RrdReader(out).stream():
        chunks.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return flight, chunks


def test_every_schema_is_covered(converted):
    flight, _ = converted
    assert {c.type_name for c in flight.channels.values()} == {p.stem for p in (schemas_dir() / "msg").glob("*.msg")}
    assert len(flight.channels) >= 10  # canonical, truth, labels and the detect stage's result types at least


def test_each_channel_arrives_as_typed_struct_fields_with_its_values(converted):
    flight, chunks = converted
    for ch in flight.channels.values():
        msg = load_msg(ch.type_name)
        component = f"durumi_fdi.msg.{ch.type_name}:message"
        batches = [b for b in chunks[ch.topic] if component in b.column_names]
        assert batches, f"{ch.topic}: no decoded {component} (only raw bytes?)"
        col = pa.concat_arrays([b.column(component) for b in batches])
        struct = col.type.value_type
        assert pa.types.is_struct(struct), f"{ch.topic}: {col.type}"
        assert [struct.field(i).name for i in range(struct.num_fields)] == msg.field_names()
        for f in msg.fields:
            assert struct.field(f.name).type == ARROW[f.type], (ch.topic, f.name, struct.field(f.name).type)
        rows = col.flatten()
        assert len(rows) == N
        for f in msg.fields:
            got = rows.field(f.name).to_pylist()
            want = ch.fields[f.name]
            if f.type == "string":
                assert got == list(want), (ch.topic, f.name)
            else:
                np.testing.assert_array_equal(np.asarray(got), want, err_msg=f"{ch.topic}.{f.name}")


def test_the_importer_keeps_the_log_time_of_every_message(converted):
    flight, chunks = converted
    ch = next(iter(flight.channels.values()))
    b = next(b for b in chunks[ch.topic] if "message_log_time" in b.column_names)
    np.testing.assert_array_equal(b.column("message_log_time").cast(pa.int64()).to_numpy(), ch.time_ns)
