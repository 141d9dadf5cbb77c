"""Provenance of stage outputs, stored as MCAP metadata records ``provenance/<stage>``.

Each record holds the stage name, package version, parameters (JSON), a digest of the inputs and of
the parameters, and the wall time. A stage whose output already records the same input and parameter
digests is up to date and need not re-run (unless forced).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from durumi_fdi import __version__
from durumi_fdi.names import META_PROVENANCE_PREFIX


def file_digest(path: str | Path, chunk: int = 1 << 20) -> str:
    """SHA-256 of a file, or of every file below a folder (sorted relative paths and contents)."""
    p = Path(path)
    h = hashlib.sha256()
    files = sorted(x for x in p.rglob("*") if x.is_file()) if p.is_dir() else [p]
    for f in files:
        if p.is_dir():
            h.update(str(f.relative_to(p)).encode())
        with open(f, "rb") as fh:
            while block := fh.read(chunk):
                h.update(block)
    return h.hexdigest()


def params_digest(params: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(params, sort_keys=True, default=str).encode()).hexdigest()


def inputs_digest(inputs: Iterable[str | Path]) -> str:
    h = hashlib.sha256()
    for p in inputs:
        h.update(file_digest(p).encode())
    return h.hexdigest()


def provenance_record(stage: str, params: Mapping[str, Any], inputs: Iterable[str | Path],
                      wall_time_s: float, extra: Mapping[str, str] | None = None) -> tuple[str, dict[str, str]]:
    """The metadata record (name, key/values) for one stage run."""
    inputs = list(inputs)
    rec = {
        "stage": stage,
        "version": __version__,
        "params": json.dumps(params, sort_keys=True, default=str),
        "params_digest": params_digest(params),
        "inputs": json.dumps([str(p) for p in inputs]),
        "inputs_digest": inputs_digest(inputs),
        "wall_time_s": f"{wall_time_s:.3f}",
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    rec.update(extra or {})
    return META_PROVENANCE_PREFIX + stage, rec


def is_up_to_date(metadata: Mapping[str, Mapping[str, str]], stage: str, params: Mapping[str, Any],
                  inputs: Iterable[str | Path]) -> bool:
    """True if ``metadata`` records a run of ``stage`` with the same parameters and input digests."""
    rec = metadata.get(META_PROVENANCE_PREFIX + stage)
    if not rec:
        return False
    return rec.get("params_digest") == params_digest(params) and rec.get("inputs_digest") == inputs_digest(inputs)
