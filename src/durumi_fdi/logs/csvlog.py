"""The generic CSV raw log: what a DAQ records, in canonical column names or in its own layout.

Layout::

    # durumi-fdi csv log 1
    # aircraft: durumi2
    time[s],airspeed[m/s],alpha[rad],...,throttle[1],north[m],...

Header lines ``# key: value`` become metadata. Column names are the canonical field names of
``schemas/msg`` (``docs/channels.md``); units in brackets may be any unit of the field's kind
(``deg``, ``kt``, ``ft``, ``g``, ``%``, ...), and a surface in ``us`` is servo PWM mapped through the
aircraft file. A log in its own layout is read with a column map (:mod:`durumi_fdi.logs.column_map`,
``--column-map MAP`` or the aircraft file's ``[log]`` table): sign, scale, offset and unit per field,
one column to several fields, constants, and ``/position`` from altitude alone. Columns nothing reads
are ignored and listed in the notes. Two groups of extra columns become channels of their own (:data:`EXTRA_COLUMNS`):
``roll_setpoint``, ``pitch_setpoint`` -> ``/attitude/setpoint`` (the autopilot's attitude setpoints, type
``Attitude``, yaw NaN) and the onboard FDI loop's ``fcc_*`` state -> ``/fcc/fdi`` and ``/fcc/events``
(:mod:`durumi_fdi.model.onboard_log`). Derived where the log lacks them: ``qbar`` from airspeed and
density, ``density`` (ISA) from altitude, ``vd`` from the backward difference of ``down`` (causal).

An empty cell means "no sample in this row" (multi-rate logs). A UTF-8 byte-order mark is accepted.
Recoverable damage (a short dropout, a short NaN run, a truncated last line) is repaired, flagged as
``completeness = recovered`` and described in the ``notes``; anything else is one
:class:`~durumi_fdi.errors.LogFormatError` naming the file, the line or column, and the problem (or a
:class:`~durumi_fdi.errors.ConfigError` naming the map file and key).

The truth of a flight (:mod:`durumi_fdi.logs.truth`): by default a ``<stem>.truth.json`` sidecar
beside the log becomes the ``/truth`` and ``/labels`` channels and the ``truth`` metadata record;
``truth=False`` ignores it, ``truth=PATH`` reads that sidecar or labels table instead.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import polars as pl

from durumi_fdi import names
from durumi_fdi.errors import LogFormatError, quoted
from durumi_fdi.flight import Channel, FileBytes, Flight
from durumi_fdi.logs import truth as truth_mod
from durumi_fdi.logs._canonical import SourceReport
from durumi_fdi.logs._textblocks import BLOCK_BYTES, BOM, TextBlocks, scan
from durumi_fdi.logs.base import Progress, register
from durumi_fdi.logs.column_map import (
    CSV_TOPICS,
    ColumnMap,
    Header,
    Layout,
    Source,
    aircraft_column_map,
    load_column_map,
    resolve,
    si_units,
)
from durumi_fdi.logs.units import PWM, UNITS, accepted_units, si_factor
from durumi_fdi.mcapio.atomic import atomic_write_text
from durumi_fdi.mcapio.msgdef import load_msg
from durumi_fdi.model import onboard_log
from durumi_fdi.model.atmosphere import density as isa_density
from durumi_fdi.names import ATTITUDE_SETPOINT

MAGIC = "# durumi-fdi csv log 1"
READER_VERSION = "2"
REQUIRED_TOPICS = (names.AIR_DATA, names.IMU, names.ATTITUDE, names.CONTROLS)
#: Fields a log may lack: derived (qbar, density, vd) or left NaN. /position needs only ``down``.
OPTIONAL_FIELDS = {"alpha", "beta", "qbar", "density", "north", "east", "vn", "ve", "vd"}
MAX_NAN_RUN = 5  # samples: a longer run of NaN in one column is an error, a shorter one a dropout
MAX_GAP_S = 1.0  # s: a longer gap in time is an error; 1.5 sample periods up to this is a dropout
#: Median sample interval [s] a flight log can have; outside it the time unit is wrong.
PLAUSIBLE_DT_S = (2e-4, MAX_GAP_S)
#: Extra columns read into channels of their own: name -> SI unit.
EXTRA_COLUMNS = {"roll_setpoint": "rad", "pitch_setpoint": "rad",
                 **{c: unit for c, (_f, unit) in onboard_log.COLUMNS.items()}}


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
        """A ``.csv``/``.txt`` file that starts with the magic line or whose header has a ``time`` column."""
        if not path.is_file() or path.suffix.lower() not in (".csv", ".txt"):
            return False
        with open(path, "rb") as f:
            head = f.read(4096).decode("utf-8", "replace").removeprefix(BOM)
        if head.startswith(MAGIC):
            return True
        first = next((ln for ln in head.splitlines() if ln.strip() and not ln.startswith("#")), "")
        return "," in first and any("time" in c.lower() for c in first.split(","))

    def read(self, path: Path, aircraft: object | None = None, progress: Progress | None = None,
             column_map: str | Path | ColumnMap | None = None, truth: str | Path | bool | None = None) -> Flight:
        return read_csv_log(path, aircraft=aircraft, column_map=column_map, truth=truth)


def effective_column_map(column_map: str | Path | ColumnMap | None, aircraft: object | None) -> ColumnMap | None:
    """The map in force: the one given, else the aircraft file's ``[log]`` layout, else None."""
    if isinstance(column_map, ColumnMap):
        return column_map
    if column_map is not None:
        return load_column_map(column_map)
    return aircraft_column_map(aircraft)


def read_csv_log(path: str | Path, aircraft: object | None = None, column_map: str | Path | ColumnMap | None = None,
                 truth: str | Path | bool | None = None, block_bytes: int = BLOCK_BYTES) -> Flight:
    """Read a CSV raw log into a canonical :class:`Flight` (see the module docstring for the rules).

    Parameters
    ----------
    aircraft
        A loaded aircraft (PWM calibrations; its ``[log]`` layout when ``column_map`` is None).
    column_map
        A column map file or a parsed :class:`ColumnMap`.
    truth
        None: the ``<stem>.truth.json`` sidecar if present; False: no truth; a path: that sidecar or
        labels table.
    block_bytes
        The text is read in blocks of about this many bytes (:mod:`._textblocks`); the result does not
        depend on it. Memory: the channels' arrays and one block.
    """
    path = Path(path)
    cmap = effective_column_map(column_map, aircraft)
    head = _HeadScan()
    text = scan(path, head.visit, block_bytes)
    meta, header_idx, header_text = head.header(path)
    head_line = header_idx + 1
    header = Header.parse(header_text)
    dup = header.duplicate()
    if dup is not None:
        raise LogFormatError(f"column {quoted(dup[0])} appears twice in the header (columns {dup[1]} and {dup[2]})",
                             path=path, place=f"line {head_line}")
    layout = resolve(cmap, header, path, head_line)
    report = SourceReport("csv", path, READER_VERSION)
    n_cols = len(header.cells)
    if head.last is None:
        raise LogFormatError("no data rows after the header", path=path, place=f"line {header_idx + 2}")
    first_row, stop = header_idx + 1, head.last[0] + 1  # body lines [first_row, stop), 0-based
    if head.last[1].count(",") != n_cols - 1:
        report.damage("recovered", f"truncated last line {stop} dropped")
        stop -= 1
        if stop == first_row:
            raise LogFormatError("the only data row is truncated", path=path, place=f"line {header_idx + 2}")
    first_line = header_idx + 2  # 1-based line number of the first data row
    n = stop - first_row
    extra = {name: i for i, name in enumerate(header.names)
             if name in EXTRA_COLUMNS and header.cells[i] in layout.ignored}
    values, raw_extra = _read_values(text, first_row, stop, header, layout, path, head_line, aircraft,
                                     sorted(extra.values()))
    t_s = values.pop("time")
    _check_time(t_s, layout.sources["time"], header.names[layout.sources["time"].index], path, first_line,
                head_line, report)
    time_ns = np.round(t_s * 1e9).astype(np.int64)
    del t_s
    home_alt = float(meta.get("home_altitude_m", 0.0) or 0.0)
    altitude = _altitude_to_down(values, report) if "altitude" in values else None
    flight = Flight()
    for topic in CSV_TOPICS:
        ch = _channel(topic, values, time_ns, first_line, layout, path, head_line, report)
        if ch is not None:
            flight.add(ch)
    del values  # the rows of sparse channels (GPS) that do not sample them
    absent = [t for t in REQUIRED_TOPICS if t not in flight.channels]
    if absent:
        need = {t: channel_fields()[t] for t in absent}
        raise _missing(layout, path, head_line, f"missing columns for {', '.join(absent)}: need {need}")
    derived = _derive(flight, report, home_alt, None if altitude is None else (time_ns, altitude))
    if extra:
        layout.ignored[:] = [c for c in layout.ignored if c not in {header.cells[i] for i in extra.values()}]
        ex = {name: _extra_si(raw_extra.pop(i), name, header.units[i], path, head_line) for name, i in extra.items()}
        for ch in _extra_channels(time_ns, ex):
            flight.add(ch)
    if layout.ignored:
        what = "not in the map" if layout.cmap else "not canonical names"
        report.note(f"{len(layout.ignored)} column(s) ignored ({what}): {', '.join(layout.ignored)}")
    report.missing = [m for m in report.missing if m not in derived]
    report.extra.update({"rows": str(n), "ignored_columns": ",".join(layout.ignored),
                         **_map_meta(layout.cmap), **{f"header.{k}": v for k, v in meta.items()}})
    flight.metadata[names.META_SOURCE] = report.metadata()
    flight.attachments[path.name] = FileBytes(path)  # streamed into the MCAP when written
    data = truth_mod.truth_for_log(path, truth)
    if data is not None:
        truth_mod.add_truth(flight, data)
    return flight


def _extra_si(v: np.ndarray, name: str, unit: str | None, path: Path, head_line: int) -> np.ndarray:
    factor = si_factor(unit or EXTRA_COLUMNS[name], EXTRA_COLUMNS[name])
    if factor is None:
        raise LogFormatError(f"unit {quoted(unit)} of column '{name}' is not a unit of {EXTRA_COLUMNS[name]}",
                             path=path, place=f"line {head_line}")
    return v * factor


def _extra_channels(time_ns: np.ndarray, values: Mapping[str, np.ndarray]) -> list[Channel]:
    """``/attitude/setpoint`` (rows where a setpoint is logged) and the onboard FDI channels."""
    out = []
    if "roll_setpoint" in values or "pitch_setpoint" in values:
        n = len(time_ns)
        roll, pitch = (values.get(k, np.full(n, np.nan)) for k in ("roll_setpoint", "pitch_setpoint"))
        keep = np.isfinite(roll) | np.isfinite(pitch)
        if keep.any():
            out.append(Channel(ATTITUDE_SETPOINT, "Attitude", time_ns[keep],
                               {"roll": roll[keep], "pitch": pitch[keep], "yaw": np.full(int(keep.sum()), np.nan)}))
    return out + onboard_log.channels_from_columns(time_ns, values)


def _map_meta(cmap: ColumnMap | None) -> dict[str, str]:
    if cmap is None:
        return {}
    return {"column_map": str(cmap.path), "column_map_sha256": cmap.digest()}


class _HeadScan:
    """Visitor of :func:`._textblocks.scan`: the ``# key: value`` lines and the column header line (the first
    line that is neither a comment nor blank), and the last non-blank line after it."""

    def __init__(self) -> None:
        self.meta: dict[str, str] = {}
        self.header_at: tuple[int, str] | None = None
        self.last: tuple[int, str] | None = None  # (index, text) of the last non-blank line after the header

    def visit(self, first: int, lines: list[str]) -> None:
        start = 0
        if self.header_at is None:
            for i, ln in enumerate(lines):
                if ln.startswith("#"):
                    key, sep, value = ln[1:].partition(":")
                    if sep:
                        self.meta[key.strip()] = value.strip()
                elif ln.strip():
                    self.header_at, start = (first + i, ln), i + 1
                    break
            else:
                return
        for i in range(len(lines) - 1, start - 1, -1):
            if lines[i].strip():
                self.last = (first + i, lines[i])
                return

    def header(self, path: Path) -> tuple[dict[str, str], int, str]:
        """The metadata, the header's line index (0-based) and its text."""
        if self.header_at is None:
            raise LogFormatError("no column header line", path=path)
        return self.meta, *self.header_at


def _read_values(text: TextBlocks, first_row: int, stop: int, header: Header, layout: Layout, path: Path,
                 head_line: int, aircraft: object | None, extra: Sequence[int] = ()
                 ) -> tuple[dict[str, np.ndarray], dict[int, np.ndarray]]:
    """Every field of ``layout`` in SI for the body lines ``[first_row, stop)``, parsed block by block, and
    the numbers of the ``extra`` columns as they are (column index -> values).

    Errors in the order of reading the whole body at once: a line with the wrong number of fields (the
    first), no time column, a cell that is not a number (the first of the first column that has one),
    then a unit problem (in field order).
    """
    n_cols, n, first_line = len(header.cells), stop - first_row, first_row + 1
    used = sorted({s.index for s in layout.sources.values() if s.index is not None} | set(extra))
    kept = {j: np.empty(n) for j in extra}
    converters: dict[str, Callable[[np.ndarray], np.ndarray] | LogFormatError] = {}
    for f, src in layout.sources.items():
        try:
            converters[f] = _si_converter(src, path, head_line, aircraft)
        except LogFormatError as e:
            converters[f] = e
    columns = {f: src for f, src in layout.sources.items()
               if src.index is not None and not isinstance(converters[f], LogFormatError)}
    values = {f: np.empty(n) for f in columns}
    not_number: dict[int, tuple[int, str]] = {}  # column -> (row, cell) of its first cell that is not a number
    for at, lines in text.lines(first_row, stop):
        for i, ln in enumerate(lines):
            if ln.count(",") != n_cols - 1:
                raise LogFormatError(f"expected {n_cols} fields, found {ln.count(',') + 1}",
                                     path=path, place=f"line {at + i + 1}")
        if "time" not in layout.sources:
            continue  # an error, once every line is checked
        r0 = at - first_row
        raw = {}
        for j, col in zip(used, _cells(lines, used, n_cols), strict=True):
            raw[j], bad = _numeric(col)
            if bad is not None and j not in not_number:
                not_number[j] = (r0 + bad[0], bad[1])
        for f, src in columns.items():
            values[f][r0:r0 + len(lines)] = converters[f](src.how.apply(raw[src.index]))  # type: ignore[operator]
        for j, v in kept.items():
            v[r0:r0 + len(lines)] = raw[j]
    if "time" not in layout.sources:
        raise _missing(layout, path, head_line, "no 'time' column (a header cell such as time[s])")
    for j in used:
        if j in not_number:
            row, cell = not_number[j]
            raise LogFormatError(f"not a number: {quoted(cell)}", path=path,
                                 place=f"line {first_line + row}, column {quoted(header.names[j])}")
    for f, src in layout.sources.items():
        conv = converters[f]
        if isinstance(conv, LogFormatError):
            raise conv
        if src.index is None:
            values[f] = conv(np.full(n, float(src.how.value)))
    return {f: values[f] for f in layout.sources}, kept


def _cells(lines: list[str], used: list[int], n_cols: int) -> list[pl.Series]:
    """The cells of columns ``used`` of one block's lines, as strings (null or "" where empty)."""
    if n_cols == 1:  # a line is its only cell (an empty line is an empty cell, not a line to skip)
        return [pl.Series(lines, dtype=pl.String)]
    df = pl.read_csv(io.StringIO("\n".join(lines)), has_header=False, infer_schema=False, quote_char=None,
                     columns=used)
    return [df.to_series(k) for k in range(len(used))]


def _hint(layout: Layout) -> str:
    """What to do about columns the reader did not recognise."""
    if layout.cmap is not None:
        return f"; add it to the column map {layout.cmap.path} (see docs/logs.md)"
    if layout.ignored:
        return (f"; the log names its columns otherwise ({', '.join(layout.ignored[:4])}"
                f"{', ...' if len(layout.ignored) > 4 else ''}): pass --column-map MAP (see docs/logs.md)")
    return ""


def _missing(layout: Layout, path: Path, head_line: int, problem: str) -> LogFormatError:
    return LogFormatError(problem + _hint(layout), path=path, place=f"line {head_line}")


def _numeric(col: pl.Series) -> tuple[np.ndarray, tuple[int, str] | None]:
    """The cells as float64 (empty cells NaN, "no sample"), and the row and text of the first that is not a
    number (None if every cell is)."""
    values = col.cast(pl.Float64, strict=False)
    bad = values.is_null() & col.is_not_null() & (col.str.strip_chars() != "")
    first = None
    if bad.any():
        row = int(bad.arg_max())
        first = (row, col[row])
    return values.to_numpy().astype(float), first


def _si_converter(src: Source, path: Path, head_line: int, aircraft: object | None
                  ) -> Callable[[np.ndarray], np.ndarray]:
    """The function taking a field's values (after the map's sign, scale and offset, in its unit; a
    constant's value) to SI; :class:`LogFormatError` when its unit cannot be."""
    fm = src.how
    if src.index is None and fm.unit is None:
        return _same  # a constant in SI
    si_unit = si_units()[src.field]
    where = None if src.mapped else f"line {head_line}, column '{src.field}'"
    if src.unit == PWM and (src.field in names.ACTUATORS or src.field == "throttle"):
        pwm = getattr(aircraft, "pwm", {}) or {}
        cal = pwm.get(src.field)
        if cal is None:
            raise LogFormatError(f"column '{src.field}' is servo PWM [us] but the aircraft file has no "
                                 f"[pwm.{src.field}] calibration (pass --aircraft)", path=path,
                                 place=f"line {head_line}")
        if src.field == "throttle":
            return lambda v: np.clip((v - cal.neutral_us) * cal.deg_per_us, 0.0, 1.0)
        return lambda v: np.deg2rad((v - cal.neutral_us) * cal.deg_per_us)
    factor = si_factor(src.unit, si_unit)
    if factor is None:
        known = ", ".join(accepted_units(si_unit)) or si_unit
        hint = "" if src.unit in UNITS else " (unknown unit)"
        problem = (f"unit {quoted(src.unit)} of column '{src.field}' is not a unit of {si_unit}{hint}; "
                   f"use one of {known}")
        if where is None and src.index is not None:
            where = f"line {head_line}, column '{fm.column}'"
        raise LogFormatError(problem, path=path, place=where)
    return lambda v: v * factor


def _same(v: np.ndarray) -> np.ndarray:
    return v


def _check_time(t_s: np.ndarray, src: Source, col: str, path: Path, first_line: int, head_line: int,
                report: SourceReport) -> None:
    nan = np.isnan(t_s)
    if nan.any():
        row = int(np.flatnonzero(nan)[0])
        raise LogFormatError("empty or NaN time", path=path, place=f"line {first_line + row}, column '{col}'")
    dt = np.diff(t_s)
    if np.any(dt <= 0):
        row = int(np.flatnonzero(dt <= 0)[0]) + 1
        what = "time goes backwards" if dt[row - 1] < 0 else "time repeats"
        raise LogFormatError(f"{what} ({t_s[row - 1]:.6g} s then {t_s[row]:.6g} s)", path=path,
                             place=f"line {first_line + row}, column '{col}'")
    if not len(dt):
        return
    step = float(np.median(dt))
    if not PLAUSIBLE_DT_S[0] <= step <= PLAUSIBLE_DT_S[1]:
        raise LogFormatError(_implausible_time(step, src), path=path, place=f"line {head_line}, column '{col}'")
    big = np.flatnonzero(dt > MAX_GAP_S)
    if len(big):
        row = int(big[0]) + 1
        raise LogFormatError(f"gap of {dt[row - 1]:.3g} s in time (more than {MAX_GAP_S} s)", path=path,
                             place=f"line {first_line + row}, column '{col}'")
    drop = np.flatnonzero(dt > 1.5 * step)
    if len(drop):
        report.damage("recovered", f"{len(drop)} dropout(s) in time, first at line {first_line + int(drop[0]) + 1}")


def _implausible_time(step_s: float, src: Source) -> str:
    """The message for a median sample interval no flight log has: which unit the column likely holds."""
    factor = si_factor(src.unit, "s") or 1.0
    raw_step = step_s / factor
    likely = [u for u in ("s", "ms", "us", "ns") if 1e-3 <= raw_step * UNITS[u][1] <= 0.5 and u != src.unit]
    where = f"the column map's {src.how.key}" if src.mapped else "the header"
    fix = f"; it probably holds {likely[0]}: fix the unit in {where}" if likely else ""
    return (f"implausible time unit {quoted(src.unit)}: the median sample interval is {step_s:.3g} s "
            f"({1.0 / step_s:.3g} Hz), outside {PLAUSIBLE_DT_S[0]:g}..{PLAUSIBLE_DT_S[1]:g} s{fix}")


def _altitude_to_down(values: dict[str, np.ndarray], report: SourceReport) -> np.ndarray:
    """Take the altitude out of ``values``; ``down`` from it (origin at the first sample) unless mapped."""
    alt = values.pop("altitude")
    finite = np.flatnonzero(np.isfinite(alt))
    alt0 = float(alt[finite[0]]) if len(finite) else 0.0
    if "down" not in values:
        values["down"] = -(alt - alt0)
        report.note(f"/position down from altitude (origin at the first sample, {alt0:.1f} m)")
    return alt


def _channel(topic: str, values: dict[str, np.ndarray], time_ns: np.ndarray, first_line: int,
             layout: Layout, path: Path, head_line: int, report: SourceReport) -> Channel | None:
    """The channel of ``topic`` from the rows that sample it; its arrays are ``values``' own (and its time
    ``time_ns``) when every row does."""
    msg = load_msg(names.TOPIC_TYPES[topic])
    present = [f.name for f in msg.fields if f.name in values]
    if not present:
        return None
    absent = [f.name for f in msg.fields if f.name not in values]
    required_absent = [n for n in absent if n not in OPTIONAL_FIELDS]
    if required_absent:
        raise _missing(layout, path, head_line, f"missing column(s) {required_absent} of {topic} (it has "
                                                f"{present})")
    all_nan = np.isnan(values[present[0]])
    any_nan = all_nan.copy()
    for f in present[1:]:
        nan = np.isnan(values[f])
        all_nan &= nan
        any_nan |= nan
    sampled = ~all_nan  # an all-empty row is "no sample" for this channel
    if not sampled.any():
        cols = [layout.sources[f].how.column or f for f in present]
        problem = f"no usable samples for {topic}: every cell of its column(s) {cols} is empty"
        if topic in REQUIRED_TOPICS:
            raise LogFormatError(problem, path=path, place=f"line {first_line}")
        report.note(problem + "; channel left out")
        return None
    partial = any_nan & sampled
    del any_nan, all_nan
    if partial.any():
        _check_nan_runs(partial, values, present, first_line, path, topic)
        report.damage("recovered", f"{topic}: {int(partial.sum())} sample(s) with NaN dropped")
    keep = sampled & ~partial
    if keep.all():
        fields, t = {f: values[f] for f in present}, time_ns
    else:
        fields, t = {f: values[f][keep] for f in present}, time_ns[keep]
    for name in absent:
        fields[name] = np.full(len(t), np.nan)
        report.missing.append(name)
    return Channel(topic, msg.name, t, fields)


def _check_nan_runs(partial: np.ndarray, values: dict[str, np.ndarray], present: list[str], first_line: int,
                    path: Path, topic: str) -> None:
    edges = np.diff(np.concatenate([[0], partial.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    longest = int(np.argmax(ends - starts))
    if ends[longest] - starts[longest] > MAX_NAN_RUN:
        row = int(starts[longest])
        col = next(f for f in present if np.isnan(values[f][row]))
        raise LogFormatError(f"run of {ends[longest] - starts[longest]} NaN samples in {topic} (more than "
                             f"{MAX_NAN_RUN})", path=path, place=f"line {first_line + row}, column '{col}'")


def _derive(flight: Flight, report: SourceReport, home_alt_m: float,
            altitude: tuple[np.ndarray, np.ndarray] | None) -> set[str]:
    """Fill what the log lacks and is well defined: density (ISA at the altitude, or at home altitude +
    height), qbar, vd. ``altitude`` is (time [ns], altitude [m]) when the log has one. Returns the fields filled.
    """
    air = flight.channels[names.AIR_DATA]
    pos = flight.channels.get(names.POSITION)
    done = set()
    if np.isnan(air["density"]).all():
        done.add("density")
        ok = np.isfinite(altitude[1]) if altitude is not None else None
        if altitude is not None and ok.sum() > 1:
            air.fields["density"] = isa_density(np.interp(air.time_ns, altitude[0][ok], altitude[1][ok]))
        elif pos is not None and len(pos):
            alt = np.interp(air.time_ns, pos.time_ns, -pos["down"])
            air.fields["density"] = isa_density(alt + home_alt_m)
        else:
            air.fields["density"] = isa_density(np.zeros(len(air)))
            report.note("density from ISA sea level (no position)")
    if np.isnan(air["qbar"]).all():
        done.add("qbar")
        air.fields["qbar"] = 0.5 * air["density"] * air["airspeed"] ** 2
    if pos is not None and np.isnan(pos["vd"]).all() and len(pos) > 1:
        vd = np.full(len(pos), np.nan)
        vd[1:] = np.diff(pos["down"]) / (np.diff(pos.time_ns) * 1e-9)
        pos.fields["vd"] = vd
        done.add("vd")
        report.note("/position vd from the backward difference of down")
    return done


register(CsvReader())
