"""Read an MCAP file written by this package (or any ROS 2-profile MCAP with ``ros2msg`` schemas).

Message definitions are taken from the file's own schema records, so a file is self-describing; CRCs
are validated, so a flipped bit is an error rather than a silent wrong number.
"""

from __future__ import annotations

import struct
from collections import defaultdict
from pathlib import Path
from typing import BinaryIO

import numpy as np
from mcap.exceptions import McapError as _LibMcapError
from mcap.reader import make_reader

from durumi_fdi.errors import InputError, McapError
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio import cdr
from durumi_fdi.mcapio.filereader import read_mcap
from durumi_fdi.mcapio.msgdef import parse_msg, short_name


def read_flight(path: str | Path, topics: list[str] | None = None, attachments: bool = True) -> Flight:
    """Read channels (all, or ``topics``), metadata and attachments of an MCAP file into a Flight.

    Files with a summary, chunk and message indexes (every file this package writes) are read by
    :mod:`durumi_fdi.mcapio.filereader` with numpy; anything else by the mcap library. Both validate
    CRCs (chunks, data section, summary, attachments).

    Raises
    ------
    McapError
        The file is not a readable MCAP (names the problem; e.g. a CRC mismatch).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("no such file", path=path)
    try:
        flight = read_mcap(path.read_bytes(), topics, attachments, origin=str(path))
        if flight is None:
            with open(path, "rb") as f:
                flight = _read(f, path, topics, attachments)
        return flight
    except McapError as e:
        raise McapError(e.problem, path=path, place=e.place) from None
    except (_LibMcapError, ValueError, EOFError, OSError, KeyError, IndexError, struct.error) as e:
        raise McapError(f"not a readable MCAP file: {type(e).__name__}: {e}", path=path) from None


def _read(f: BinaryIO, path: Path, topics: list[str] | None, with_attachments: bool) -> Flight:
    """The general path: the mcap library's reader (any valid MCAP, messages decoded per message)."""
    reader = make_reader(f, validate_crcs=True)
    summary = reader.get_summary()
    if summary is None:
        raise McapError("no summary section (file truncated or not finished)")
    times: dict[int, list[int]] = defaultdict(list)
    payloads: dict[int, list[bytes]] = defaultdict(list)
    for _schema, channel, message in reader.iter_messages(topics=topics, log_time_order=False):
        times[channel.id].append(message.log_time)
        payloads[channel.id].append(message.data)
    flight = Flight()
    for cid, ch in summary.channels.items():
        if topics is not None and ch.topic not in topics:
            continue
        schema = summary.schemas.get(ch.schema_id)
        if schema is None or schema.encoding != "ros2msg" or ch.message_encoding != "cdr":
            continue  # not ours to decode; left out rather than misread
        msg = parse_msg(short_name(schema.name), schema.data.decode(), f"{path}:{ch.topic}")
        t = np.array(times.get(cid, []), dtype=np.int64)
        fields = cdr.decode(msg, payloads.get(cid, []), ch.topic)
        if len(t) > 1 and np.any(np.diff(t) < 0):
            order = np.argsort(t, kind="stable")
            t = t[order]
            fields = {k: v[order] for k, v in fields.items()}
        flight.add(Channel(ch.topic, msg.name, t, fields))
    f.seek(0)
    for m in make_reader(f, validate_crcs=True).iter_metadata():
        flight.metadata[m.name] = dict(m.metadata)
    if with_attachments:
        f.seek(0)
        for a in make_reader(f, validate_crcs=True).iter_attachments():
            flight.attachments[a.name] = bytes(a.data)
    return flight
