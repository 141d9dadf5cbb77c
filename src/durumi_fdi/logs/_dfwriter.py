"""Write valid ArduPilot DataFlash logs with known values (for tests and benchmarks; vectorised).

pymavlink has no DataFlash writer, so tests that need long or damaged logs build them here: give each
message type a name, format string and column names (as an FMT record does) and column arrays in
physical units; scaled format characters (``c C e E L``) are converted back to their integers.
Records of all types are interleaved in ``TimeUS`` order, FMT records first.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from durumi_fdi.logs._dfbinary import FMT_LENGTH, FMT_TYPE, FORMAT_SCALE, HEAD1, HEAD2, MessageFormat


@dataclass(frozen=True)
class MessageSpec:
    """One record type to write: FMT fields and the column values (physical units)."""

    name: str
    format: str
    columns: tuple[str, ...]
    values: Mapping[str, np.ndarray | Sequence]


def _fmt_payload(mf: MessageFormat) -> bytes:
    name = mf.name.encode().ljust(4, b"\0")
    fmt = mf.format.encode().ljust(16, b"\0")
    cols = ",".join(mf.columns).encode().ljust(64, b"\0")
    return bytes([HEAD1, HEAD2, FMT_TYPE, mf.type, mf.length]) + name + fmt + cols


def _records(mf: MessageFormat, values: Mapping[str, np.ndarray | Sequence]) -> np.ndarray:
    """(n, length) uint8 matrix of the records of one type."""
    n = len(next(iter(values.values())))
    dt = np.dtype([("_h1", "u1"), ("_h2", "u1"), ("_type", "u1"), *mf.dtype().descr])
    rec = np.zeros(n, dtype=dt)
    rec["_h1"], rec["_h2"], rec["_type"] = HEAD1, HEAD2, mf.type
    for col, ch in zip(mf.columns, mf.format, strict=True):
        if col not in values:
            continue
        v = values[col]
        if ch in FORMAT_SCALE:
            v = np.round(np.asarray(v, float) / FORMAT_SCALE[ch])
        elif ch in "nNZ":
            v = np.array([str(s).encode("latin-1") for s in v], dtype=rec[col].dtype)
        rec[col] = v
    return rec.view(np.uint8).reshape(n, mf.length)


def build_log(messages: Sequence[MessageSpec], first_type: int = 129) -> bytes:
    """The bytes of a DataFlash log holding ``messages`` (record types numbered from ``first_type``)."""
    formats = [MessageFormat(first_type + i, m.name, 3 + MessageFormat(0, m.name, 0, m.format, m.columns)
                             .dtype().itemsize, m.format, tuple(m.columns)) for i, m in enumerate(messages)]
    head = _fmt_payload(MessageFormat(FMT_TYPE, "FMT", FMT_LENGTH, "BBnNZ",
                                      ("Type", "Length", "Name", "Format", "Columns")))
    head += b"".join(_fmt_payload(f) for f in formats)
    mats, times = [], []
    for mf, m in zip(formats, messages, strict=True):
        mat = _records(mf, m.values)
        mats.append(mat)
        t = m.values.get("TimeUS")
        times.append(np.asarray(t, np.int64) if t is not None else np.zeros(len(mat), np.int64))
    if not mats:
        return head
    lengths = np.concatenate([np.full(len(m), m.shape[1], np.int64) for m in mats])
    flat = np.concatenate([m.reshape(-1) for m in mats])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    order = np.argsort(np.concatenate(times), kind="stable")
    ln = lengths[order]
    idx = np.repeat(starts[order] - np.concatenate([[0], np.cumsum(ln)[:-1]]), ln) + np.arange(int(ln.sum()))
    return head + flat[idx].tobytes()


def write_log(path: str | Path, messages: Sequence[MessageSpec]) -> Path:
    """Write :func:`build_log` to ``path``."""
    p = Path(path)
    p.write_bytes(build_log(messages))
    return p


#: Formats of the ArduPlane messages the reader uses (as ArduPlane 3.8 logs them).
ARDUPLANE_FORMATS: dict[str, tuple[str, tuple[str, ...]]] = {
    "PARM": ("QNf", ("TimeUS", "Name", "Value")),
    "MSG": ("QZ", ("TimeUS", "Message")),
    "IMU": ("QffffffIIfBBHH", ("TimeUS", "GyrX", "GyrY", "GyrZ", "AccX", "AccY", "AccZ", "EG", "EA", "T", "GH",
                               "AH", "GHz", "AHz")),
    "ATT": ("QccccCCCC", ("TimeUS", "DesRoll", "Roll", "DesPitch", "Pitch", "DesYaw", "Yaw", "ErrRP", "ErrYaw")),
    "ARSP": ("QffcffB", ("TimeUS", "Airspeed", "DiffPress", "Temp", "RawPress", "Offset", "U")),
    "AOA": ("Qff", ("TimeUS", "AOA", "SSA")),
    "BARO": ("QffcfIff", ("TimeUS", "Alt", "Press", "Temp", "CRt", "SMS", "Offset", "GndTemp")),
    "NKF1": ("QccCfffffffccce", ("TimeUS", "Roll", "Pitch", "Yaw", "VN", "VE", "VD", "dPD", "PN", "PE", "PD", "GX",
                                 "GY", "GZ", "OH")),
    "RCOU": ("QHHHHHHHHHHHHHH", ("TimeUS", *(f"C{i}" for i in range(1, 15)))),
}


def arduplane_spec(name: str, values: Mapping[str, np.ndarray | Sequence]) -> MessageSpec:
    """A :class:`MessageSpec` of one of :data:`ARDUPLANE_FORMATS`."""
    fmt, cols = ARDUPLANE_FORMATS[name]
    return MessageSpec(name, fmt, cols, values)
