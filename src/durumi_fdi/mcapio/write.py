"""Write a :class:`~durumi_fdi.flight.Flight` as one MCAP file.

Chunked (zstd), with full message and chunk indexes, summary and statistics, CRCs on chunks and data,
ROS 2 profile: every channel has a ``ros2msg`` schema from ``schemas/msg`` and CDR payloads, which
Foxglove and Rerun's MCAP importer decode into typed fields. The file is written atomically.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.writer import CompressionType, Writer

from durumi_fdi import __version__
from durumi_fdi.errors import SchemaError
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio import cdr
from durumi_fdi.mcapio.atomic import atomic_write
from durumi_fdi.mcapio.msgdef import MessageDef, load_msg
from durumi_fdi.mcapio.provenance import provenance_record

PROFILE = "ros2"
LIBRARY = f"durumi-fdi/{__version__}"


def write_flight(path: str | Path, flight: Flight, *, stage: str, params: Mapping[str, Any] | None = None,
                 inputs: Iterable[str | Path] = (), started: float | None = None,
                 extra_provenance: Mapping[str, str] | None = None) -> Path:
    """Write ``flight`` to ``path`` atomically, adding a ``provenance/<stage>`` metadata record.

    Parameters
    ----------
    path
        Output MCAP file; its folder is created if needed.
    flight
        Channels, metadata and attachments to write (metadata of earlier stages is kept).
    stage
        Name of the stage writing the file (``ingest``, ``segment``, ...).
    params
        Parameters of the stage, recorded as JSON.
    inputs
        Input files, whose digests are recorded (a stage with the same inputs and params is up to date).
    started
        ``time.perf_counter()`` when the stage started, for the recorded wall time.
    """
    path = Path(path)
    inputs = list(inputs)
    wall = time.perf_counter() - started if started is not None else 0.0
    name, rec = provenance_record(stage, dict(params or {}), inputs, wall, extra_provenance)
    metadata = {**flight.metadata, name: rec}
    with atomic_write(path) as f:
        write_stream(f, flight.channels.values(), metadata, flight.attachments)
    return path


def write_stream(stream: BinaryIO, channels: Iterable[Channel], metadata: Mapping[str, Mapping[str, str]],
                 attachments: Mapping[str, bytes] = ()) -> None:
    """Write channels, metadata and attachments as one MCAP stream, messages in log-time order."""
    writer = Writer(stream, compression=CompressionType.ZSTD, enable_crcs=True, enable_data_crcs=True)
    writer.start(profile=PROFILE, library=LIBRARY)
    schema_ids: dict[str, int] = {}
    ids, times, payloads = [], [], []
    for ch in channels:
        msg = _definition(ch)
        if msg.name not in schema_ids:
            schema_ids[msg.name] = writer.register_schema(msg.ros_name, "ros2msg", msg.text.encode())
        cid = writer.register_channel(ch.topic, "cdr", schema_ids[msg.name])
        ids.append(np.full(len(ch), cid, dtype=np.int64))
        times.append(ch.time_ns)
        payloads.extend(cdr.encode(msg, ch.fields, len(ch)))
    if ids:
        cids = np.concatenate(ids)
        t = np.concatenate(times)
        order = np.argsort(t, kind="stable")
        add = writer.add_message
        for i, cid, ts in zip(order.tolist(), cids[order].tolist(), t[order].tolist(), strict=True):
            add(channel_id=cid, log_time=ts, data=payloads[i], publish_time=ts)
    now = time.time_ns()
    for aname, data in dict(attachments).items():
        writer.add_attachment(create_time=now, log_time=now, name=aname,
                              media_type=_media_type(aname), data=data)
    for mname, values in metadata.items():
        writer.add_metadata(mname, {k: str(v) for k, v in values.items()})
    writer.finish()


def _definition(ch: Channel) -> MessageDef:
    msg = load_msg(ch.type_name)
    extra = set(ch.fields) - set(msg.field_names())
    if extra:
        raise SchemaError(f"{ch.topic}: fields {sorted(extra)} are not in schemas/msg/{msg.name}.msg")
    return msg


def _media_type(name: str) -> str:
    suffix = Path(name).suffix.lower()
    return {".csv": "text/csv", ".json": "application/json", ".toml": "application/toml"}.get(
        suffix, "application/octet-stream")
