"""Golden summaries of the canonical channels a reader produces from a real log (tests/data/golden/*.json).

A summary holds, per channel, its message type, sample count, the units of its fields (from the
schemas), the first sample times and the first rows of values; plus the source metadata that matters
(format, completeness, missing fields) and the truth record. Set ``DURUMI_UPDATE_GOLDEN=1`` to rewrite
the files after an intended change, then review the diff.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from durumi_fdi.flight import Flight
from durumi_fdi.mcapio.msgdef import load_msg

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden"
ROWS = 3


def _num(x: float) -> float | None:
    return None if math.isnan(x) else float(f"{x:.10g}")


def summary(flight: Flight) -> dict:
    """JSON-able summary of ``flight`` (see the module docstring)."""
    src = flight.metadata.get("source", {})
    out: dict = {
        "format": src.get("format"),
        "completeness": src.get("completeness"),
        "missing_fields": sorted(filter(None, src.get("missing_fields", "").split(","))),
        "channels": {},
    }
    for topic in sorted(flight.channels):
        ch = flight.channels[topic]
        units = load_msg(ch.type_name).units()
        rows = {}
        for k, v in ch.fields.items():
            head = v[:ROWS]
            rows[k] = [str(x) for x in head] if head.dtype.kind in "OUS" else [_num(float(x)) for x in head]
        out["channels"][topic] = {
            "type": ch.type_name, "count": len(ch), "units": units,
            "first_time_ns": [int(t) for t in ch.time_ns[:ROWS]], "last_time_ns": int(ch.time_ns[-1]) if len(ch) else None,
            "first_rows": rows,
        }
    if "truth" in flight.metadata:
        out["truth"] = dict(sorted(flight.metadata["truth"].items()))
    return out


def _close(a, b, path: str) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        errs = [f"{path}: keys {sorted(set(a) ^ set(b))} differ"] if set(a) != set(b) else []
        for k in set(a) & set(b):
            errs += _close(a[k], b[k], f"{path}.{k}")
        return errs
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [e for i, (x, y) in enumerate(zip(a, b, strict=True)) for e in _close(x, y, f"{path}[{i}]")]
    if isinstance(a, float) and isinstance(b, float):
        return [] if np.isclose(a, b, rtol=1e-9, atol=1e-12) else [f"{path}: {a!r} != {b!r}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def check_golden(name: str, flight: Flight) -> None:
    """Assert that ``flight`` matches ``tests/data/golden/<name>.json`` (or rewrite it, see above)."""
    path = GOLDEN / f"{name}.json"
    got = summary(flight)
    if os.environ.get("DURUMI_UPDATE_GOLDEN") == "1":
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    want = json.loads(path.read_text())
    errors = _close(got, want, name)
    assert not errors, "golden mismatch (DURUMI_UPDATE_GOLDEN=1 rewrites after an intended change):\n" + "\n".join(
        sorted(errors)[:20])
