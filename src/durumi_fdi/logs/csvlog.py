"""The generic CSV raw log: what a DAQ records, in canonical column names with units in the header.

Layout::

    # durumi-fdi csv log 1
    # aircraft: durumi2
    time[s],airspeed[m/s],alpha[rad],...,throttle[1],north[m],...

Header lines ``# key: value`` become metadata. Column names are the canonical field names of
``schemas/msg`` (see :data:`CHANNEL_FIELDS`); units in brackets may be any unit of the field's kind
(``deg``, ``kt``, ``ft``, ``g``, ``%``, ...), and a surface in ``us`` is servo PWM mapped through the
aircraft file. A log that names its columns otherwise is read with a column map (TOML:
``[columns] their_name = "canonical[unit]"``). An empty cell means "no sample in this row"
(multi-rate logs). Recoverable damage (a short dropout, a short NaN run, a truncated last line) is
repaired, flagged as ``completeness = recovered`` and described in the ``notes``; anything else is one
:class:`~durumi_fdi.errors.LogFormatError` naming the file, the line or column, and the problem.

A simulated flight may have a truth sidecar ``<stem>.truth.json``; it becomes the ``/truth`` and
``/labels`` channels and the ``truth`` metadata record.
"""

from __future__ import annotations

import io
import tomllib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import polars as pl

from durumi_fdi import names
from durumi_fdi.errors import LogFormatError
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.logs import truth as truth_sidecar
from durumi_fdi.logs.base import Progress, register
from durumi_fdi.logs.units import PWM, UNITS, accepted_units, si_factor
from durumi_fdi.mcapio.atomic import atomic_write_text
from durumi_fdi.mcapio.msgdef import load_msg
from durumi_fdi.model.atmosphere import density as isa_density

MAGIC = "# durumi-fdi csv log 1"
CSV_TOPICS = (names.AIR_DATA, names.IMU, names.ATTITUDE, names.CONTROLS, names.POSITION)
REQUIRED_TOPICS = (names.AIR_DATA, names.IMU, names.ATTITUDE, names.CONTROLS)
#: Fields a reader may derive or leave NaN when the log lacks them.
OPTIONAL_FIELDS = {"alpha", "beta", "qbar", "density"}
MAX_NAN_RUN = 5  # samples: a longer run of NaN in one column is an error, a shorter one a dropout
MAX_GAP_S = 1.0  # s: a longer gap in time is an error; 1.5 sample periods up to this is a dropout


def channel_fields() -> dict[str, list[str]]:
    """Canonical topic -> its field names, from ``schemas/msg`` (the CSV column names)."""
    return {t: load_msg(names.TOPIC_TYPES[t]).field_names() for t in CSV_TOPICS}


def write_csv_log(path: str | Path, time_s: np.ndarray, columns: Mapping[str, np.ndarray],
                  units: Mapping[str, str] | None = None, header: Mapping[str, str] | None = None) -> Path:
    """Write a CSV raw log atomically (the simulator's DAQ output).

    Parameters
    ----------
    time_s
        Sample times [s].
    columns
        Canonical field name -> values (NaN is written as an empty cell).
    units
        Field -> unit written in the header; default the SI unit of the schema.
    header
        Extra ``# key: value`` header lines (e.g. ``aircraft``).
    """
    si = {f.name: f.unit for t in CSV_TOPICS for f in load_msg(names.TOPIC_TYPES[t]).fields}
    units = dict(units or {})
    cols = {"time": np.asarray(time_s, dtype=float), **{k: np.asarray(v, dtype=float) for k, v in columns.items()}}
    heads = [f"{k}[{'s' if k == 'time' else units.get(k, si.get(k, '1'))}]" for k in cols]
    lines = [MAGIC, *(f"# {k}: {v}" for k, v in (header or {}).items()), ",".join(heads)]
    data = np.column_stack(list(cols.values()))
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", fmt="%.9g")
    body = buf.getvalue().replace("nan", "")
    atomic_write_text(path, "\n".join(lines) + "\n" + body)
    return Path(path)


class CsvReader:
    """Reader of the generic CSV raw log (``--format csv``)."""

    name = "csv"

    def sniff(self, path: Path) -> bool:
        if not path.is_file() or path.suffix.lower() not in (".csv", ".txt"):
            return False
        with open(path, "rb") as f:
            head = f.read(4096).decode("utf-8", "replace")
        return head.startswith(MAGIC) or head.lstrip("#").lstrip().lower().startswith("time")

    def read(self, path: Path, aircraft: object | None = None, progress: Progress | None = None,
             column_map: str | Path | None = None) -> Flight:
        return read_csv_log(path, aircraft=aircraft, column_map=column_map)


def read_csv_log(path: str | Path, aircraft: object | None = None, column_map: str | Path | None = None) -> Flight:
    """Read a CSV raw log into a canonical :class:`Flight` (see the module docstring for the rules)."""
    path = Path(path)
    text = _read_text(path)
    lines = text.splitlines()
    meta, header_idx = _header(lines, path)
    mapping = _load_column_map(column_map) if column_map else {}
    raw_heads = [h.strip() for h in lines[header_idx].split(",")]
    heads = []
    for h in raw_heads:
        name = h.partition("[")[0].strip()
        heads.append(_split_head(mapping.get(name, h), path, header_idx + 1))
    notes: list[str] = []
    body_lines = lines[header_idx + 1:]
    while body_lines and not body_lines[-1].strip():
        body_lines.pop()
    if not body_lines:
        raise LogFormatError("no data rows after the header", path=path, place=f"line {header_idx + 2}")
    if body_lines[-1].count(",") != len(heads) - 1:
        notes.append(f"truncated last line {header_idx + 1 + len(body_lines)} dropped")
        body_lines.pop()
        if not body_lines:
            raise LogFormatError("the only data row is truncated", path=path, place=f"line {header_idx + 2}")
    first_line = header_idx + 2  # 1-based line number of the first data row
    for i, ln in enumerate(body_lines):
        if ln.count(",") != len(heads) - 1:
            raise LogFormatError(f"expected {len(heads)} fields, found {ln.count(',') + 1}",
                                 path=path, place=f"line {first_line + i}")
    df = pl.read_csv(io.StringIO("\n".join(body_lines)), has_header=False, infer_schema=False,
                     new_columns=[h[0] for h in heads])
    columns = {name: _numeric(df, name, path, first_line) for name, _ in heads}
    units = dict(heads)
    if "time" not in columns:
        raise LogFormatError("no 'time' column", path=path, place=f"line {header_idx + 1}")
    t = columns.pop("time")
    t_unit = units.pop("time")
    factor = si_factor(t_unit, "s")
    if factor is None:
        raise LogFormatError(f"unknown time unit {t_unit!r} (use s, ms, us or ns)", path=path,
                             place=f"line {header_idx + 1}, column 'time'")
    t_s = t * factor
    keep = _check_time(t_s, path, first_line, notes)
    time_ns = np.round(t_s[keep] * 1e9).astype(np.int64)
    columns = {k: v[keep] for k, v in columns.items()}
    line_of = np.flatnonzero(keep) + first_line
    flight = Flight()
    missing_fields: list[str] = []
    for topic in CSV_TOPICS:
        ch = _channel(topic, columns, units, time_ns, line_of, path, header_idx + 1, aircraft, notes, missing_fields)
        if ch is not None:
            flight.add(ch)
    absent = [t for t in REQUIRED_TOPICS if t not in flight.channels]
    if absent:
        need = {t: channel_fields()[t] for t in absent}
        raise LogFormatError(f"missing columns for {', '.join(absent)}: need {need}", path=path,
                             place=f"line {header_idx + 1}")
    _derive_air(flight, missing_fields, notes, float(meta.get("home_altitude_m", 0.0) or 0.0))
    flight.metadata[names.META_SOURCE] = {
        "format": "csv", "path": str(path), "completeness": "recovered" if notes else "complete",
        "notes": "; ".join(notes), "missing_fields": ",".join(missing_fields), "rows": str(len(body_lines)),
        **{f"header.{k}": v for k, v in meta.items()},
    }
    flight.attachments[path.name] = path.read_bytes()
    sidecar = path.with_name(path.stem + ".truth.json")
    if sidecar.exists():
        truth_sidecar.add_truth(flight, sidecar)
    return flight


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise LogFormatError("no such file", path=path)
    raw = path.read_bytes()
    if not raw.strip():
        raise LogFormatError("empty file", path=path)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise LogFormatError(f"not UTF-8 text (byte {e.start})", path=path, place=f"line {line}") from None


def _header(lines: list[str], path: Path) -> tuple[dict[str, str], int]:
    meta: dict[str, str] = {}
    for i, ln in enumerate(lines):
        if ln.startswith("#"):
            key, sep, value = ln[1:].partition(":")
            if sep:
                meta[key.strip()] = value.strip()
            continue
        if ln.strip():
            return meta, i
    raise LogFormatError("no column header line", path=path)


def _split_head(head: str, path: Path, lineno: int) -> tuple[str, str]:
    name, sep, rest = head.partition("[")
    name = name.strip()
    if not sep or not rest.endswith("]"):
        raise LogFormatError(f"column {head!r} has no unit in brackets, e.g. 'alpha[deg]'",
                             path=path, place=f"line {lineno}")
    return name, rest[:-1].strip()


def _load_column_map(path: str | Path) -> dict[str, str]:
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise LogFormatError(f"cannot read column map: {e}", path=p) from None
    cols = data.get("columns")
    if not isinstance(cols, dict) or not all(isinstance(v, str) for v in cols.values()):
        raise LogFormatError("expected a [columns] table of their_name = \"canonical[unit]\"", path=p)
    return cols


def _numeric(df: pl.DataFrame, name: str, path: Path, first_line: int) -> np.ndarray:
    col = df[name]
    values = col.cast(pl.Float64, strict=False)
    bad = values.is_null() & col.is_not_null() & (col.str.strip_chars() != "")
    if bad.any():
        row = int(bad.arg_max())
        raise LogFormatError(f"not a number: {col[row]!r}", path=path,
                             place=f"line {first_line + row}, column '{name}'")
    return values.to_numpy().astype(float)  # empty cells -> NaN marked below as "no sample"


def _check_time(t_s: np.ndarray, path: Path, first_line: int, notes: list[str]) -> np.ndarray:
    keep = ~np.isnan(t_s)
    if not keep.all():
        row = int(np.flatnonzero(~keep)[0])
        raise LogFormatError("empty or NaN time", path=path, place=f"line {first_line + row}, column 'time'")
    dt = np.diff(t_s)
    if np.any(dt <= 0):
        row = int(np.flatnonzero(dt <= 0)[0]) + 1
        what = "time goes backwards" if dt[row - 1] < 0 else "time repeats"
        raise LogFormatError(f"{what} ({t_s[row - 1]:.6g} s then {t_s[row]:.6g} s)", path=path,
                             place=f"line {first_line + row}, column 'time'")
    if len(dt):
        step = float(np.median(dt))
        big = np.flatnonzero(dt > MAX_GAP_S)
        if len(big):
            row = int(big[0]) + 1
            raise LogFormatError(f"gap of {dt[row - 1]:.3g} s in time (more than {MAX_GAP_S} s)", path=path,
                                 place=f"line {first_line + row}, column 'time'")
        drop = np.flatnonzero(dt > 1.5 * step)
        if len(drop):
            notes.append(f"{len(drop)} dropout(s) in time, first at line {first_line + int(drop[0]) + 1}")
    return keep


def _channel(topic: str, columns: dict[str, np.ndarray], units: dict[str, str], time_ns: np.ndarray,
             line_of: np.ndarray, path: Path, head_line: int, aircraft: object | None, notes: list[str],
             missing_fields: list[str]) -> Channel | None:
    msg = load_msg(names.TOPIC_TYPES[topic])
    present = [f for f in msg.fields if f.name in columns]
    if not present:
        return None
    absent = [f.name for f in msg.fields if f.name not in columns]
    required_absent = [n for n in absent if n not in OPTIONAL_FIELDS]
    if required_absent:
        raise LogFormatError(f"missing column(s) {required_absent} of {topic} (it has "
                             f"{[f.name for f in present]})", path=path, place=f"line {head_line}")
    values: dict[str, np.ndarray] = {}
    for f in present:
        values[f.name] = _to_si(f.name, columns[f.name], units[f.name], f.unit, path, head_line, aircraft)
    stack = np.column_stack([values[f.name] for f in present])
    nan = np.isnan(stack)
    sampled = ~nan.all(axis=1)  # an all-empty row is "no sample" for this channel
    partial = nan.any(axis=1) & sampled
    if partial.any():
        _check_nan_runs(partial, nan, present, line_of, path, topic)
        notes.append(f"{topic}: {int(partial.sum())} sample(s) with NaN dropped")
    keep = sampled & ~partial
    fields = {k: v[keep] for k, v in values.items()}
    for name in absent:
        fields[name] = np.full(int(keep.sum()), np.nan)
        missing_fields.append(name)
    return Channel(topic, msg.name, time_ns[keep], fields)


def _check_nan_runs(partial: np.ndarray, nan: np.ndarray, present: list, line_of: np.ndarray, path: Path,
                    topic: str) -> None:
    edges = np.diff(np.concatenate([[0], partial.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    longest = int(np.argmax(ends - starts))
    if ends[longest] - starts[longest] > MAX_NAN_RUN:
        row = int(starts[longest])
        col = present[int(np.flatnonzero(nan[row])[0])].name
        raise LogFormatError(f"run of {ends[longest] - starts[longest]} NaN samples in {topic} (more than "
                             f"{MAX_NAN_RUN})", path=path, place=f"line {int(line_of[row])}, column '{col}'")


def _to_si(name: str, values: np.ndarray, unit: str, si_unit: str, path: Path, head_line: int,
           aircraft: object | None) -> np.ndarray:
    if unit == PWM and name in names.ACTUATORS:
        pwm = getattr(aircraft, "pwm", {}) or {}
        cal = pwm.get(name)
        if cal is None:
            raise LogFormatError(f"column '{name}' is servo PWM [us] but the aircraft file has no [pwm.{name}] "
                                 "calibration (pass --aircraft)", path=path, place=f"line {head_line}")
        return np.deg2rad((values - cal.neutral_us) * cal.deg_per_us)
    factor = si_factor(unit, si_unit)
    if factor is None:
        known = ", ".join(accepted_units(si_unit)) or si_unit
        hint = "" if unit in UNITS else " (unknown unit)"
        raise LogFormatError(f"unit {unit!r} of column '{name}' is not a unit of {si_unit}{hint}; use one of {known}",
                             path=path, place=f"line {head_line}, column '{name}'")
    return values * factor


def _derive_air(flight: Flight, missing_fields: list[str], notes: list[str], home_alt_m: float) -> None:
    """Fill density (ISA at home altitude + height) and dynamic pressure when the log lacks them."""
    air = flight.channels[names.AIR_DATA]
    if "density" in missing_fields:
        if names.POSITION in flight.channels:
            pos = flight.channels[names.POSITION]
            alt = np.interp(air.time_ns, pos.time_ns, -pos["down"]) if len(pos) else np.zeros(len(air))
            air.fields["density"] = isa_density(alt + home_alt_m)
        else:
            air.fields["density"] = isa_density(np.zeros(len(air)))
            notes.append("density from ISA sea level (no position)")
        missing_fields.remove("density")
    if "qbar" in missing_fields:
        air.fields["qbar"] = 0.5 * air["density"] * air["airspeed"] ** 2
        missing_fields.remove("qbar")


register(CsvReader())
