"""CDR (little-endian) encoding of whole channels.

Fixed-size message types encode and decode as numpy structured arrays; types with strings fall back to
a small per-message codec (they are low-rate result channels: windows, decisions).
"""

from __future__ import annotations

import struct

import numpy as np

from durumi_fdi.errors import McapError
from durumi_fdi.mcapio.msgdef import CDR_HEADER, PRIMITIVES, MessageDef

_STRUCT = {  # struct codes (standard sizes with "<")
    "float64": "d", "float32": "f", "int64": "q", "uint64": "Q", "int32": "i", "uint32": "I",
    "int16": "h", "uint16": "H", "int8": "b", "uint8": "B", "bool": "B", "byte": "B", "char": "B",
}


def encode(msg: MessageDef, fields: dict[str, np.ndarray], n: int) -> list[bytes]:
    """Encode ``n`` messages of type ``msg`` from column arrays; returns one payload per message."""
    missing = [f.name for f in msg.fields if f.name not in fields]
    if missing:
        raise McapError(f"{msg.name}: missing fields {missing}")
    if msg.fixed:
        arr = np.zeros(n, dtype=msg.dtype())
        arr["_cdr_header"] = np.frombuffer(CDR_HEADER, dtype="V4")[0]
        for f in msg.fields:
            arr[f.name] = fields[f.name]
        buf = arr.tobytes()
        size = arr.dtype.itemsize
        return [buf[i * size:(i + 1) * size] for i in range(n)]
    return [_encode_one(msg, {k: fields[k][i] for k in msg.field_names()}) for i in range(n)]


def _encode_one(msg: MessageDef, values: dict[str, object]) -> bytes:
    out = bytearray()
    for f in msg.fields:
        v = values[f.name]
        if f.type == "string":
            data = str(v).encode("utf-8") + b"\x00"
            out += b"\x00" * (-len(out) % 4)
            out += struct.pack("<I", len(data)) + data
        else:
            code = _STRUCT[f.type]
            size = struct.calcsize(code)
            out += b"\x00" * (-len(out) % size)
            out += struct.pack("<" + code, float(v) if code in "df" else int(v))
    return CDR_HEADER + bytes(out)


def decode(msg: MessageDef, payloads: list[bytes], topic: str = "") -> dict[str, np.ndarray]:
    """Decode payloads of type ``msg`` into column arrays (float/int numpy, str as object arrays)."""
    if msg.fixed:
        dt = msg.dtype()
        blob = b"".join(payloads)
        if len(blob) != dt.itemsize * len(payloads):
            raise McapError(f"{topic}: payload sizes do not match {msg.name} ({dt.itemsize} bytes each)")
        arr = np.frombuffer(blob, dtype=dt)
        return {f.name: arr[f.name].copy() for f in msg.fields}
    cols: dict[str, list] = {f.name: [] for f in msg.fields}
    for i, p in enumerate(payloads):
        try:
            for k, v in _decode_one(msg, p).items():
                cols[k].append(v)
        except (struct.error, UnicodeDecodeError, IndexError) as e:
            raise McapError(f"{topic}: message {i} is not a valid {msg.name}: {e}") from None
    out: dict[str, np.ndarray] = {}
    for f in msg.fields:
        if f.type == "string":
            out[f.name] = np.array(cols[f.name], dtype=object)
        else:
            out[f.name] = np.array(cols[f.name], dtype=PRIMITIVES[f.type])
    return out


def _decode_one(msg: MessageDef, payload: bytes) -> dict[str, object]:
    if payload[:4] != CDR_HEADER:
        raise struct.error("not little-endian CDR")
    data = memoryview(payload)[4:]
    pos = 0
    out: dict[str, object] = {}
    for f in msg.fields:
        if f.type == "string":
            pos += -pos % 4
            (length,) = struct.unpack_from("<I", data, pos)
            pos += 4
            out[f.name] = bytes(data[pos:pos + length - 1]).decode("utf-8")
            if length == 0 or pos + length > len(data):
                raise struct.error("string runs past the payload")
            pos += length
        else:
            code = _STRUCT[f.type]
            size = struct.calcsize(code)
            pos += -pos % size
            (out[f.name],) = struct.unpack_from("<" + code, data, pos)
            pos += size
    return out
