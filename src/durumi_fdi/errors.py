"""One root exception with specific subclasses.

Every error names the file, the place in it (line, column, record, time) and what is wrong, so the
CLI can print it as one line and exit non-zero. Catch :class:`DurumiError` to catch them all.
"""

from __future__ import annotations

from pathlib import Path


def quoted(text: str, limit: int = 40) -> str:
    """``text`` from an input file as an error shows it: quoted, at most ``limit`` characters of quotation
    (escapes included) and its length said when cut, so that a damaged cell or header cannot turn one error
    line into megabytes.

    >>> quoted("abc")
    "'abc'"
    >>> quoted("a" * 50, limit=8)
    "'aaaaaa'... (50 characters)"
    """
    if len(repr(text)) <= limit:
        return repr(text)
    cut = text[:limit]
    while cut and len(repr(cut)) > limit:
        cut = cut[:-1]
    return f"{cut!r}... ({len(text)} characters)"


class DurumiError(Exception):
    """Root of every error this package raises on purpose.

    Parameters
    ----------
    problem
        What is wrong, in words a user can act on.
    path
        The file concerned, if any.
    place
        Where in the file: ``"line 12, column 'alpha'"``, ``"record 40"``, ``"t=12.5 s"``.

    Examples
    --------
    >>> str(DurumiError("time goes backwards", path="f.csv", place="line 7"))
    'f.csv: line 7: time goes backwards'
    """

    exit_code = 1

    def __init__(self, problem: str, *, path: str | Path | None = None, place: str | None = None):
        self.problem = problem
        self.path = str(path) if path is not None else None
        self.place = place
        super().__init__(self.message)

    @property
    def message(self) -> str:
        parts = [p for p in (self.path, self.place) if p]
        return ": ".join([*parts, self.problem])

    def about(self, path: str | Path) -> DurumiError:
        """This error, naming ``path`` if it names no file yet (for a caller that knows which file it read).

        >>> str(StageError("needs /segments").about("f.mcap"))
        'f.mcap: needs /segments'
        """
        if self.path is None:
            self.path = str(path)
            self.args = (self.message,)
        return self


class InputError(DurumiError):
    """A raw log or input file cannot be read as what it claims to be."""

    exit_code = 2


class LogFormatError(InputError):
    """A raw flight log is malformed: missing columns, bad units, time going backwards, gaps, NaN runs."""


class UnknownFormatError(InputError):
    """No reader recognises the file."""


class McapError(InputError):
    """An MCAP file is unreadable, or lacks channels a stage needs."""


class SchemaError(DurumiError):
    """Code and the message schemas in ``schemas/`` disagree."""


class ConfigError(InputError):
    """A parameter, aircraft, campaign or reference file is invalid."""


class StageError(DurumiError):
    """A pipeline stage cannot run on its input (e.g. no windows to estimate)."""


class OutputError(DurumiError):
    """An output cannot be written where asked: it is an input, a folder, or a read-only place."""

    exit_code = 2
