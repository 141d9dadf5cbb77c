"""The flight's MCAP metadata records (source, aircraft, truth, provenance of each stage) as documents.

Static, one Markdown document per record at ``/metadata/<record>``, so the reviewer sees where the
data came from and with which parameters every stage ran.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

import rerun as rr

from durumi_fdi.flight import Flight
from durumi_fdi.review.paths import METADATA, join


def _cell(value: str) -> str:
    return value.replace("|", "\\|").replace("\n", " ")


def record_markdown(name: str, record: Mapping[str, str]) -> str:
    """One metadata record as Markdown: short values in a table, JSON values pretty-printed below it."""
    rows, blocks = [], []
    for k, v in record.items():
        text = str(v)
        try:
            parsed = json.loads(text) if text[:1] in "[{" else None
        except json.JSONDecodeError:
            parsed = None
        if parsed is not None:
            blocks.append(f"**{k}**\n\n```json\n{json.dumps(parsed, indent=2, sort_keys=True)}\n```")
        else:
            rows.append(f"| {_cell(k)} | {_cell(text)} |")
    table = ["| key | value |", "|---|---|", *rows] if rows else []
    return "\n".join([f"# {name}", "", *table, "", *blocks]).rstrip() + "\n"


def log_metadata(rec: rr.RecordingStream, flight: Flight) -> dict[str, int]:
    """Every metadata record as a static text document; returns entity -> 1."""
    sent = {}
    for name, record in flight.metadata.items():
        entity = join(METADATA, *name.split("/"))
        rec.log(entity, rr.TextDocument(record_markdown(name, record), media_type=rr.MediaType.MARKDOWN),
                static=True)
        sent[entity] = 1
    return sent
