"""Find the flight logs under the paths a user gives: files, folders walked recursively, formats detected.

A folder that a reader recognises as one log (an ALFA ``processed/<sequence>/`` folder of per-topic CSVs)
is one log and is not descended into. Files no reader recognises are ignored when found by walking, and
reported as failed logs when named explicitly (a typo must not pass silently). Each log gets the output
folder its result goes to: ``out_dir``, or a sub-folder when two logs would otherwise share an output name.
"""

from __future__ import annotations

import hashlib
import os
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from durumi_fdi.errors import DurumiError
from durumi_fdi.jobs.run import output_path
from durumi_fdi.logs import detect_format

#: Companion files that belong to a log (the truth sidecar of a simulated CSV log), not logs themselves.
SIDECAR_SUFFIX = ".truth.json"


@dataclass(frozen=True)
class FoundLog:
    """One log to process.

    Attributes
    ----------
    path
        Absolute path of the log file or log folder.
    format
        Detected format name (``csv``, ``alfa``, ...), or ``None`` when ``error`` says why there is none.
    out_dir
        Folder the log's ``<stem>.mcap`` goes to.
    error
        Why this explicitly named path cannot be processed (``None`` for a good log).
    """

    path: Path
    format: str | None
    out_dir: Path
    error: str | None = None

    @property
    def output(self) -> Path:
        return output_path(self.path, self.out_dir)


@dataclass
class Discovery:
    """The logs found, and the files seen but not recognised as logs (walked folders only)."""

    logs: list[FoundLog] = field(default_factory=list)
    ignored: list[Path] = field(default_factory=list)


def sniff(path: Path) -> str | None:
    """The format of ``path`` if a reader recognises it, else ``None``."""
    try:
        return detect_format(path)
    except DurumiError:
        return None
    except OSError:
        return None


def discover(paths: Iterable[str | Path], out_dir: str | Path, fmt: str | None = None) -> Discovery:
    """Walk ``paths`` (files or folders, recursively, sorted) and return the logs with their output folders.

    Hidden files and folders (``.name``) and the output folder itself are skipped; a log reached twice
    (e.g. named and also inside a named folder) is listed once. With ``fmt``, a path named explicitly is
    taken as a log of that format without sniffing, and walked folders yield only logs of that format.
    """
    out_root = Path(out_dir).resolve()
    found: list[tuple[Path, str | None, str | None]] = []
    seen: set[Path] = set()
    result = Discovery()

    def add(p: Path, log_fmt: str | None, error: str | None = None) -> None:
        if p not in seen:
            seen.add(p)
            found.append((p, log_fmt, error))

    def walk(folder: Path, visited: set[Path]) -> None:
        real = folder.resolve()
        if real in visited or real == out_root:
            return
        visited = visited | {real}
        try:
            entries = sorted(os.scandir(folder), key=lambda e: e.name)
        except OSError:
            result.ignored.append(folder)
            return
        for entry in entries:
            if entry.name.startswith(".") or entry.name.endswith(SIDECAR_SUFFIX):
                continue
            p = Path(entry.path).absolute()
            found_fmt = sniff(p)
            if found_fmt is not None and fmt in (None, found_fmt):
                add(p, found_fmt)
            elif found_fmt is None and entry.is_dir():
                walk(p, visited)
            else:
                result.ignored.append(p)  # not a log, or a log of another format than ``fmt``

    for raw in paths:
        p = Path(raw).absolute()
        if not p.exists():
            add(p, None, "no such file or folder")
            continue
        found_fmt = sniff(p)
        if p.is_file() and fmt is not None:
            add(p, fmt)
        elif found_fmt is not None and fmt in (None, found_fmt):
            add(p, found_fmt)
        elif p.is_dir():
            walk(p, set())
        else:
            add(p, None, "not a log format this tool reads")
    result.logs = _assign_outputs(found, Path(out_dir).absolute())
    return result


def _assign_outputs(found: list[tuple[Path, str | None, str | None]], out_dir: Path) -> list[FoundLog]:
    """``out_dir`` for each log, or ``out_dir/<parent>-<hash>`` for logs whose output names collide."""
    names = Counter(output_path(p, out_dir).name for p, _, _ in found)
    logs = []
    for p, log_fmt, err in found:
        target = out_dir
        if names[output_path(p, out_dir).name] > 1:
            tag = hashlib.sha1(str(p.parent).encode()).hexdigest()[:8]
            target = out_dir / f"{p.parent.name}-{tag}"
        logs.append(FoundLog(p, log_fmt, target, err))
    return logs
