"""The batch journal ``OUTDIR/batch.jsonl`` and the summary ``OUTDIR/summary.json``.

The journal gets one JSON line per finished log, appended, flushed and fsynced as soon as the log
finishes, so killing a batch loses nothing that had finished. Lines of every run accumulate; each carries
the ``run_id`` of its run. The summary describes the latest run and is written atomically at its end.
"""

from __future__ import annotations

import json
import os
import time
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TextIO

from durumi_fdi.jsonout import dumps
from durumi_fdi.mcapio import atomic_write_text

JOURNAL_NAME = "batch.jsonl"
SUMMARY_NAME = "summary.json"
STATUSES = ("ok", "skipped", "failed")


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


class Journal:
    """Append-only JSON-lines file; each :meth:`write` is durable when it returns."""

    def __init__(self, path: str | Path, run_id: str):
        self.path = Path(path)
        self.run_id = run_id
        self.path.parent.mkdir(parents=True, exist_ok=True)
        torn = _torn(self.path)
        self._f: TextIO = open(self.path, "a", encoding="utf-8")  # noqa: SIM115 (closed in close())
        if torn:  # a line cut by a kill: end it, so the next record starts on its own line
            self._f.write("\n")

    def write(self, record: dict[str, Any]) -> dict[str, Any]:
        """Append ``record`` (tagged with the run id and finish time) as one line, flushed to disk."""
        line = {"run_id": self.run_id, "finished_utc": utc_now(), **record}
        self._f.write(dumps(line, separators=(",", ":")) + "\n")
        self._f.flush()
        os.fsync(self._f.fileno())
        return line

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _torn(path: Path) -> bool:
    """True if the file's last line lacks its newline."""
    try:
        with open(path, "rb") as f:
            if f.seek(0, os.SEEK_END) == 0:
                return False
            f.seek(-1, os.SEEK_END)
            return f.read(1) != b"\n"
    except FileNotFoundError:
        return False


def read_journal(path: str | Path, run_id: str | None = None) -> list[dict[str, Any]]:
    """The records of a journal (of one run if ``run_id`` is given); a torn last line is ignored."""
    p = Path(path)
    if not p.exists():
        return []
    out = []
    for ln in p.read_text(encoding="utf-8").splitlines():
        try:
            rec = json.loads(ln)
        except json.JSONDecodeError:
            continue  # only a line being written when the process was killed can be torn
        if run_id is None or rec.get("run_id") == run_id:
            out.append(rec)
    return out


def summarize(records: Iterable[dict[str, Any]], **info: Any) -> dict[str, Any]:
    """Counts by status, total stage times, failed logs and throughput of one run's records."""
    records = list(records)
    counts = Counter(r.get("status", "failed") for r in records)
    stage_s: Counter[str] = Counter()
    for r in records:
        for k, v in (r.get("timings") or {}).items():
            stage_s[k] += float(v)
    wall = float(info.get("wall_s") or 0.0)
    return {
        **info,
        "logs": len(records),
        **{s: counts.get(s, 0) for s in STATUSES},
        "logs_per_s": round(len(records) / wall, 3) if wall > 0 else None,
        "stage_time_s": {k: round(v, 3) for k, v in stage_s.items()},
        "failed_logs": [{"log": r.get("log"), "error": r.get("error")} for r in records if r.get("status") == "failed"],
    }


def write_summary(path: str | Path, summary: dict[str, Any]) -> None:
    """Write the summary atomically as indented JSON."""
    atomic_write_text(path, dumps(summary, indent=2) + "\n")

