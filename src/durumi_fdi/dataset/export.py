"""Export processed flights (the MCAP outputs of ``run``/``batch``) as a labelled Parquet dataset.

Layout of ``DATASET/``::

    README.md                     dataset card: what, how made, versions, parameters, sources and licences
    windows.parquet               one row per window (see durumi_fdi.dataset.tables)
    flights.parquet               one row per flight
    signals/<topic>/flight=<id>/part-0.parquet    per-flight signals, hive-partitioned (optional)

Every file carries Parquet key/value metadata (``durumi_fdi.*``: table, version, units, sources,
parameters). Columns are flat and typed (no nested types), so polars, pyarrow and DuckDB read them alike.
The dataset is written to a temporary folder beside ``DATASET`` and renamed into place when complete.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import shutil
import time
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import polars as pl
import pyarrow as pa
import pyarrow.parquet as pq

from durumi_fdi import __version__, names
from durumi_fdi.dataset import card
from durumi_fdi.dataset.tables import (
    RESULT_PREFIXES,
    aircraft_of,
    empty_windows,
    signal_tables,
    slug,
    truth_metadata,
    windows_table,
)
from durumi_fdi.errors import DurumiError, InputError, McapError
from durumi_fdi.flight import Flight
from durumi_fdi.mcapio.read import read_flight

WINDOWS_FILE = "windows.parquet"
FLIGHTS_FILE = "flights.parquet"
SIGNALS_DIR = "signals"
#: Channels the windows and flights tables need (the rest only for --signals).
TABLE_TOPICS = [*RESULT_PREFIXES, names.LABELS, names.TRUTH]


def find_outputs(paths: Iterable[str | Path]) -> list[Path]:
    """The ``.mcap`` files named or found (recursively, sorted, hidden ones skipped) under ``paths``."""
    out: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if p.is_file():
            out.append(p)
        elif p.is_dir():
            out += sorted(f for f in p.rglob("*.mcap")
                          if not any(part.startswith(".") for part in f.relative_to(p).parts))
        else:
            raise InputError("no such file or folder", path=p)
    seen: set[Path] = set()
    unique = [p for p in out if not (p.resolve() in seen or seen.add(p.resolve()))]
    if not unique:
        raise InputError("no .mcap files found", path=", ".join(map(str, paths)))
    return unique


def flight_ids(files: list[Path]) -> list[str]:
    """File stem per flight; stems that occur twice get a short hash of the path appended."""
    stems = [f.stem for f in files]
    return [s if stems.count(s) == 1 else f"{s}-{hashlib.sha1(str(f.resolve()).encode()).hexdigest()[:8]}"
            for s, f in zip(stems, files, strict=True)]


def export_dataset(paths: Iterable[str | Path], dataset: str | Path, *, signals: bool = False,
                   overwrite: bool = False) -> dict[str, Any]:
    """Build the dataset from the processed flights under ``paths``; return a summary of what was written.

    Raises
    ------
    InputError
        No MCAP files, an unreadable one (named), or ``dataset`` exists and ``overwrite`` is false.
    """
    paths = list(paths)
    dataset = Path(dataset).absolute()
    if dataset.exists() and not overwrite:
        raise InputError("already exists (use --overwrite to replace it)", path=dataset)
    files = find_outputs(paths)
    ids = flight_ids(files)
    tmp = dataset.parent / f".{dataset.name}.tmp-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    try:
        summary = _build(files, ids, tmp, signals, paths)
        _replace(tmp, dataset)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    summary["dataset"] = str(dataset)
    return summary


def _build(files: list[Path], ids: list[str], tmp: Path, signals: bool, paths: list) -> dict[str, Any]:
    created = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    windows: list[pl.DataFrame] = []
    flights: list[dict[str, Any]] = []
    units: dict[str, str] = {}
    signal_units: dict[str, dict[str, str]] = {}
    for path, fid in zip(files, ids, strict=True):
        flight = _read(path, None if signals else TABLE_TOPICS)
        w, flight_results, w_units = windows_table(flight, fid)
        units.update(w_units)
        windows.append(w)
        flights.append(flight_row(flight, fid, path, w.height, flight_results))
        if signals:
            for topic, (df, u) in signal_tables(flight).items():
                signal_units[topic] = u
                target = tmp / SIGNALS_DIR / slug(topic) / f"flight={fid}" / "part-0.parquet"
                target.parent.mkdir(parents=True, exist_ok=True)
                write_parquet(df, target, _file_meta("signals", created, u, topic=topic, flight=fid))
    win = pl.concat(windows, how="diagonal_relaxed") if windows else empty_windows()
    fl = pl.DataFrame(flights, infer_schema_length=None)
    sources = card.sources(fl)
    params = {"inputs": [str(Path(p).absolute()) for p in paths], "signals": signals}
    common = {"sources": sources, "params": params}
    write_parquet(win, tmp / WINDOWS_FILE, _file_meta("windows", created, units, **common))
    write_parquet(fl, tmp / FLIGHTS_FILE, _file_meta("flights", created, _flight_units(fl, units), **common))
    info = {"created_utc": created, "version": __version__, "flights": fl.height, "windows": win.height,
            "signals": sorted(slug(t) for t in signal_units), "params": params, "sources": sources}
    (tmp / "README.md").write_text(card.dataset_card(win, fl, units, signal_units, info), encoding="utf-8")
    return {**info, "files": sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file())}


def _read(path: Path, topics: list[str] | None) -> Flight:
    try:
        return read_flight(path, topics=topics, attachments=False)
    except DurumiError:
        raise
    except Exception as e:  # the file is named in every error
        raise McapError(f"cannot read: {type(e).__name__}: {e}", path=path) from None


def flight_row(flight: Flight, flight_id: str, path: Path, n_windows: int,
               results: dict[str, Any]) -> dict[str, Any]:
    """One flights-table row: source, times, completeness, truth, the flight's decision, provenance."""
    src = flight.metadata.get(names.META_SOURCE, {})
    run = flight.metadata.get(names.META_PROVENANCE_PREFIX + "run") or \
        next((v for k, v in flight.metadata.items() if k.startswith(names.META_PROVENANCE_PREFIX)), {})
    licence, citation = card.licence_of(flight)
    stats = _channel_stats(path)
    row: dict[str, Any] = {
        "flight": flight_id, "aircraft": aircraft_of(flight), "format": src.get("format"),
        "source_path": src.get("path"), "mcap_path": str(path.absolute()),
        "completeness": flight.completeness(), "notes": src.get("notes") or None,
        "start_ns": stats.get("start_ns"), "end_ns": stats.get("end_ns"),
        "duration_s": (stats["end_ns"] - stats["start_ns"]) * 1e-9 if stats.get("start_ns") is not None else None,
        "n_windows": n_windows,
        **{f"n_{slug(t)}": n for t, n in stats["counts"].items()},
        **truth_metadata(flight), **results,
        "licence": licence, "citation": citation,
        "durumi_fdi_version": run.get("version"), "stage": run.get("stage"),
        "stages": _stages(flight.metadata),
        "run_params": run.get("params"), "inputs_digest": run.get("inputs_digest"),
        "processed_utc": run.get("created_utc"),
    }
    return row


def _stages(metadata: dict[str, dict[str, str]]) -> str | None:
    """``ingest,segment,...``: the stages that produced the file, from its provenance records."""
    run = metadata.get(names.META_PROVENANCE_PREFIX + "run")
    if run is None:
        done = [k.removeprefix(names.META_PROVENANCE_PREFIX) for k in metadata
                if k.startswith(names.META_PROVENANCE_PREFIX)]
        return ",".join(done) or None
    try:
        graph = json.loads(run.get("params", "{}")).get("graph") or []
    except json.JSONDecodeError:
        graph = []
    return ",".join(["ingest", *graph])


def _channel_stats(path: Path) -> dict[str, Any]:
    """Message counts per topic and the time span, from the MCAP summary (no message is read)."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None or summary.statistics is None:
        return {"counts": {}}
    st = summary.statistics
    counts = {ch.topic: int(st.channel_message_counts.get(cid, 0)) for cid, ch in sorted(summary.channels.items())}
    if not st.message_count:
        return {"counts": counts}
    return {"counts": counts, "start_ns": int(st.message_start_time), "end_ns": int(st.message_end_time)}


def _flight_units(fl: pl.DataFrame, window_units: dict[str, str]) -> dict[str, str]:
    u = {"start_ns": "ns", "end_ns": "ns", "duration_s": "s", "truth_onset_s": "s", "truth_stuck_angle_rad": "rad"}
    return {**u, **{c: window_units[c] for c in fl.columns if c in window_units}}


def _file_meta(table: str, created: str, units: dict[str, str], **extra: Any) -> dict[str, str]:
    meta = {"durumi_fdi.table": table, "durumi_fdi.version": __version__, "durumi_fdi.created_utc": created,
            "durumi_fdi.units": json.dumps(units, sort_keys=True), "durumi_fdi.licence": card.LICENCE_NOTE}
    meta.update({f"durumi_fdi.{k}": v if isinstance(v, str) else json.dumps(v, sort_keys=True, default=str)
                 for k, v in extra.items()})
    return meta


def write_parquet(df: pl.DataFrame, path: Path, metadata: dict[str, str]) -> None:
    """Write ``df`` with key/value metadata; plain ``large_string`` text so every reader understands it."""
    table = df.to_arrow(compat_level=pl.CompatLevel.oldest())
    table = _no_null_type(table)
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), **metadata})
    pq.write_table(table, path, compression="zstd")


def _no_null_type(table: pa.Table) -> pa.Table:
    """Columns that are null in every row get a concrete type (text), which DuckDB and Spark accept."""
    for i, field in enumerate(table.schema):
        if pa.types.is_null(field.type):
            table = table.set_column(i, pa.field(field.name, pa.large_string()),
                                     pa.nulls(len(table), pa.large_string()))
    return table


def _replace(tmp: Path, dataset: Path) -> None:
    """Move the finished ``tmp`` folder onto ``dataset`` (replacing an old one)."""
    old = None
    if dataset.exists():
        old = dataset.parent / f".{dataset.name}.old-{uuid.uuid4().hex[:8]}"
        dataset.rename(old)
    try:
        tmp.rename(dataset)
    except BaseException:
        if old is not None:
            old.rename(dataset)
        raise
    if old is not None:
        with contextlib.suppress(OSError):
            shutil.rmtree(old)
