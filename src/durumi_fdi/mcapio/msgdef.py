"""ROS 2 ``.msg`` message definitions: parse them, and lay out fixed-size ones as numpy dtypes.

The files in ``schemas/msg`` are the single source of truth for channel layouts. Each field line is
``<type> <name>  # [unit] comment``. Supported types: the fixed-size primitives below and ``string``.
A definition whose fields are all fixed-size has a constant CDR payload size, so a whole channel
encodes and decodes as one numpy structured array (no per-message Python).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from durumi_fdi.errors import SchemaError
from durumi_fdi.flight import Channel
from durumi_fdi.names import ros_type
from durumi_fdi.resources import schemas_dir

#: ROS 2 primitive -> numpy little-endian dtype (CDR alignment equals the size).
PRIMITIVES: dict[str, str] = {
    "float64": "<f8", "float32": "<f4", "int64": "<i8", "uint64": "<u8", "int32": "<i4",
    "uint32": "<u4", "int16": "<i2", "uint16": "<u2", "int8": "i1", "uint8": "u1", "bool": "u1",
    "byte": "u1", "char": "u1",
}
CDR_HEADER = b"\x00\x01\x00\x00"  # CDR little-endian encapsulation
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
_UNIT = re.compile(r"\[([^\]]*)\]")


@dataclass(frozen=True)
class FieldDef:
    name: str
    type: str
    unit: str = ""


@dataclass(frozen=True)
class MessageDef:
    """A parsed message type.

    Attributes
    ----------
    name
        Short name, e.g. ``Imu``; :attr:`ros_name` is ``durumi_fdi/msg/Imu``.
    fields
        Field definitions in order.
    text
        The definition text as stored in MCAP schema records (encoding ``ros2msg``).
    """

    name: str
    fields: tuple[FieldDef, ...]
    text: str

    @property
    def ros_name(self) -> str:
        return ros_type(self.name)

    @property
    def fixed(self) -> bool:
        return all(f.type in PRIMITIVES for f in self.fields)

    def field_names(self) -> list[str]:
        return [f.name for f in self.fields]

    def units(self) -> dict[str, str]:
        return {f.name: f.unit for f in self.fields}

    def dtype(self) -> np.dtype:
        """Numpy dtype of one whole CDR payload (header + fields), for fixed-size definitions."""
        if not self.fixed:
            raise SchemaError(f"{self.name} has variable-size fields; no fixed layout")
        names, formats, offsets = ["_cdr_header"], ["V4"], [0]
        pos = 0
        for f in self.fields:
            dt = np.dtype(PRIMITIVES[f.type])
            pos = (pos + dt.itemsize - 1) // dt.itemsize * dt.itemsize  # align from after the header
            names.append(f.name)
            formats.append(dt.str)
            offsets.append(4 + pos)
            pos += dt.itemsize
        return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": 4 + pos})


def parse_msg(name: str, text: str, source: str = "<schema>") -> MessageDef:
    """Parse ``.msg`` text; :class:`SchemaError` names the line of anything unsupported."""
    fields = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        body, _, comment = raw.partition("#")
        body = body.strip()
        if not body:
            continue
        parts = body.split()
        if len(parts) != 2 or "=" in body:
            raise SchemaError(f"line {lineno}: expected '<type> <name>', got {body!r}", path=source)
        ftype, fname = parts
        if ftype not in PRIMITIVES and ftype != "string":
            raise SchemaError(f"line {lineno}: unsupported type {ftype!r}", path=source)
        if not _NAME.match(fname):
            raise SchemaError(f"line {lineno}: field name {fname!r} is not lower-case snake_case", path=source)
        unit = _UNIT.search(comment)
        fields.append(FieldDef(fname, ftype, unit.group(1) if unit else ""))
    if not fields:
        raise SchemaError("no fields", path=source)
    return MessageDef(name, tuple(fields), text)


def schema_path(type_name: str) -> Path:
    return schemas_dir() / "msg" / f"{type_name}.msg"


@cache
def load_msg(type_name: str) -> MessageDef:
    """The definition of ``type_name`` from ``schemas/msg``."""
    path = schema_path(type_name)
    if not path.exists():
        raise SchemaError(f"no message definition for {type_name}", path=path)
    return parse_msg(type_name, path.read_text(), str(path))


def channel_units(channel: Channel) -> dict[str, str]:
    """Field -> unit from the channel's message schema (empty when this install lacks the schema)."""
    try:
        return load_msg(channel.type_name).units()
    except SchemaError:
        return {}


def time_field_ns(channel: Channel, candidates: tuple[str, ...]) -> np.ndarray | None:
    """The first of ``candidates`` present in ``channel``, as log time [ns].

    A field whose schema unit is ``s`` (or any float field not named ``*_ns``) is in seconds.
    """
    unit = channel_units(channel)
    for name in candidates:
        if name in channel.fields:
            v = np.asarray(channel.fields[name])
            if unit.get(name) == "s" or (v.dtype.kind == "f" and not name.endswith("_ns")):
                return np.round(v.astype(np.float64) * 1e9).astype(np.int64)
            return v.astype(np.int64)
    return None


def short_name(ros_name: str) -> str:
    """``durumi_fdi/msg/Imu`` -> ``Imu``."""
    return ros_name.rsplit("/", 1)[-1]
