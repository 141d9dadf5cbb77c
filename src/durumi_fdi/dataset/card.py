"""The dataset card (``README.md`` of an exported dataset) and the licence of each flight's source."""

from __future__ import annotations

import json
import platform
from typing import Any

import polars as pl

from durumi_fdi import names
from durumi_fdi.flight import Flight

ALFA_LICENCE = "CC BY 4.0"
ALFA_CITATION = ("A. Keipour, M. Mousaei, S. Scherer, \"ALFA: A Dataset for UAV Fault and Anomaly Detection\", "
                 "The International Journal of Robotics Research 40(2-3):515-520, 2021; "
                 "data: KiltHub, doi:10.1184/R1/12707963")
SIMULATED_LICENCE = "simulated by durumi-fdi: no third-party data"
UNKNOWN_LICENCE = "unknown: not recorded in the log; ask the data owner before redistributing"
LICENCE_NOTE = ("Each flight keeps the licence of its source (flights.licence / flights.citation); "
                "ALFA flights are CC BY 4.0 and must cite Keipour et al., IJRR 2021, doi:10.1184/R1/12707963.")

PREFIXES = {
    "seg_": "the window from /segments (kind, surface, quality figures)",
    "est_": "derivative estimates of the window from /estimates; `est_<coef>_se` is its standard error",
    "trim_": "the trim monitor of the window (/fdi/trim_monitor)",
    "sim_": "similarities of the window's estimates to the normal and fault sets (/fdi/similarity)",
    "decision_": "the FDI decision (/fdi/decision); `decision_scope` says whether per window or per flight",
    "label_": "ground-truth label (/labels) in force at the window's midpoint",
    "truth_": "simulator ground truth (/truth averaged over the window; flight-level truth in flights)",
    "true_": "the aircraft's true derivatives (simulated flights)",
    "effective_": "derivatives referred to the commanded surfaces under the fault (simulated flights)",
}


def licence_of(flight: Flight) -> tuple[str, str | None]:
    """(licence, citation) of the flight's source, from its metadata."""
    src = flight.metadata.get(names.META_SOURCE, {})
    if src.get("format") == "alfa":
        return ALFA_LICENCE, ALFA_CITATION
    sidecar = flight.metadata.get(names.META_TRUTH, {}).get("sidecar")
    if sidecar:
        try:
            if "seed" in json.loads(sidecar):
                return SIMULATED_LICENCE, None
        except json.JSONDecodeError:
            pass
    return UNKNOWN_LICENCE, None


def sources(flights: pl.DataFrame) -> list[dict[str, Any]]:
    """Distinct (format, licence, citation) of the flights with their counts."""
    if flights.is_empty():
        return []
    g = flights.group_by(["format", "licence", "citation"], maintain_order=True).len()
    return [{"format": r["format"], "licence": r["licence"], "citation": r["citation"], "flights": r["len"]}
            for r in g.iter_rows(named=True)]


def _n(k: int, noun: str) -> str:
    return f"{k} {noun}" + ("" if k == 1 else "s")


def _columns(df: pl.DataFrame, units: dict[str, str]) -> list[str]:
    rows = ["| column | type | unit |", "|---|---|---|"]
    rows += [f"| `{c}` | {t} | {units.get(c, '')} |" for c, t in df.schema.items()]
    return rows


def dataset_card(windows: pl.DataFrame, flights: pl.DataFrame, units: dict[str, str],
                 signal_units: dict[str, dict[str, str]], info: dict[str, Any]) -> str:
    """Markdown card: what the dataset is, how it was made, versions, parameters, sources, licences."""
    import pyarrow

    from durumi_fdi import __version__

    conditions = windows["condition"].drop_nulls().value_counts(sort=True) if windows.height else None
    stages = sorted({s for s in flights["stages"].drop_nulls().to_list()}) if "stages" in flights.columns else []
    run_params = sorted({p for p in flights["run_params"].drop_nulls().to_list()}) \
        if "run_params" in flights.columns else []
    lines = [
        "# durumi-fdi labelled flight dataset",
        "",
        f"{_n(info['flights'], 'flight')}, {_n(info['windows'], 'window')}, exported {info['created_utc']} by "
        f"durumi-fdi {__version__}.",
        "",
        "## What",
        "",
        "Flight-test windows (trimmed level flight and excitation) of small fixed-wing UAVs with, where the "
        "pipeline produced them, the stability and control derivatives estimated in each window (frequency-"
        "domain equation error) with their standard errors, the fuzzy similarities to normal and fault "
        "references, the fault detection and isolation decision, and the ground truth where known.",
        "",
        "* `windows.parquet`: one row per window. Prefixes: "
        + "; ".join(f"`{k}` {v}" for k, v in PREFIXES.items()) + ".",
        "* `flights.parquet`: one row per flight: source, aircraft, times, completeness, message counts "
        "(`n_<topic>`), truth, the flight's last decision, licence and provenance.",
    ]
    if signal_units:
        lines.append("* `signals/<topic>/flight=<id>/part-0.parquet`: the flight's channels, hive-partitioned by "
                     "flight: " + ", ".join(f"`{t}`" for t in sorted(signal_units)) + ".")
    lines += [
        "",
        "Condition labels follow Table 3 of Kim et al. (2009): `normal`, `ep10` (elevator +10°), `en5` "
        "(elevator −5°), `e0rl10` (elevator 0°, rudder left 10°), ...; `condition` is the ground-truth label "
        "of the window, `decision_condition` (when present) the detector's.",
        "",
    ]
    if conditions is not None and conditions.height:
        lines += ["Windows per ground-truth condition: "
                  + ", ".join(f"`{r['condition']}` {r['count']}" for r in conditions.iter_rows(named=True)), ""]
    lines += [
        "## How it was made",
        "",
        "Raw logs were processed by `durumi-fdi run` / `durumi-fdi batch` (ingest → segment → estimate → "
        "detect, as available) into MCAP files, then exported by `durumi-fdi export`.",
        "",
        f"* stages run: {', '.join(f'`{s}`' for s in stages) or 'unknown'}",
        f"* export parameters: `{json.dumps(info['params'], sort_keys=True)}`",
        f"* versions: durumi-fdi {__version__}, polars {pl.__version__}, pyarrow {pyarrow.__version__}, "
        f"Python {platform.python_version()}",
        "* processing parameters (provenance of the MCAP files, one line per distinct set):",
        "",
        *[f"  `{p}`" for p in run_params[:20]],
        "",
        "## Sources and licences",
        "",
        "| format | licence | citation | flights |",
        "|---|---|---|---|",
        *[f"| {s['format']} | {s['licence']} | {s['citation'] or ''} | {s['flights']} |" for s in info["sources"]],
        "",
        LICENCE_NOTE,
        "",
        "## Reading it",
        "",
        "```python",
        "import polars as pl",
        "w = pl.read_parquet('windows.parquet')",
        "import duckdb",
        "duckdb.sql(\"select condition, count(*) from 'windows.parquet' group by all\")",
        *(["duckdb.sql(\"select * from read_parquet('signals/imu/*/*.parquet', hive_partitioning=true)\")",
           "pl.read_parquet('signals/imu/**/*.parquet', hive_partitioning=True)"] if signal_units else []),
        "```",
        "",
        "Units of every column are in the Parquet key/value metadata `durumi_fdi.units` (JSON) and below.",
        "",
        "## Columns of windows.parquet",
        "",
        *_columns(windows, units),
        "",
        "## Columns of flights.parquet",
        "",
        *_columns(flights, units),
        "",
    ]
    return "\n".join(lines)
