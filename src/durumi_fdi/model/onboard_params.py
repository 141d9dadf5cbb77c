"""Parameters of the onboard Fig. 4 loop (``pipeline/onboard.toml``; each value's reason is in the file)."""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from durumi_fdi.errors import ConfigError
from durumi_fdi.model.excitation import INPUTS
from durumi_fdi.resources import pipeline_dir

_TABLES = {
    "trim_check": {"window_s": "trim_window_s", "check_period_s": "check_period_s", "max_bank_deg": "max_bank_deg",
                   "settle_s": "settle_s", "false_alarms_per_hour": "false_alarms_per_hour",
                   "limit_floor_deg": "limit_floor_deg"},
    "excitation": {"start_delay_s": "start_delay_s", "input": "input", "duration_s": "duration_s",
                   "amplitude_deg": "amplitude_deg", "band_hz": "band_hz", "limit_margin_deg": "limit_margin_deg",
                   "min_amplitude_deg": "min_amplitude_deg", "max_attempts": "max_attempts"},
    "decision": {"trim_update_s": "trim_update_s"},
}


@dataclass(frozen=True)
class OnboardParams:
    """When and how the FCC checks its trim and excites (times [s], angles [deg])."""

    trim_window_s: float = 2.0
    check_period_s: float = 0.5
    max_bank_deg: float = 15.0
    settle_s: float = 5.0
    false_alarms_per_hour: float = 0.02
    limit_floor_deg: dict[str, float] = field(default_factory=dict)
    start_delay_s: float = 0.5
    input: str = "multisine"
    duration_s: float = 15.0
    amplitude_deg: dict[str, float] = field(default_factory=lambda: {"elevator": 2.0, "aileron": 3.0,
                                                                     "rudder": 3.0})
    band_hz: tuple[float, float] = (0.1, 1.5)
    limit_margin_deg: float = 2.0
    min_amplitude_deg: float = 0.6
    max_attempts: int = 2
    trim_update_s: float = 10.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["band_hz"] = list(self.band_hz)
        return d


def load_onboard_params(path: str | Path | None = None) -> OnboardParams:
    """Read ``pipeline/onboard.toml`` (or ``path``); :class:`ConfigError` names the file and key."""
    p = Path(path) if path else pipeline_dir() / "onboard.toml"
    try:
        doc = tomllib.loads(p.read_text())
    except OSError as e:
        raise ConfigError(f"cannot read onboard parameters: {e.strerror or e}", path=p) from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"invalid TOML: {e}", path=p) from None
    kw: dict[str, Any] = {}
    for table, values in doc.items():
        if table not in _TABLES or not isinstance(values, dict):
            raise ConfigError(f"unknown table (known: {', '.join(_TABLES)})", path=p, place=f"[{table}]")
        for key, v in values.items():
            if key not in _TABLES[table]:
                raise ConfigError(f"unknown key (known: {', '.join(_TABLES[table])})", path=p,
                                  place=f"{table}.{key}")
            kw[_TABLES[table][key]] = v
    try:
        out = OnboardParams(**kw)
        _check(out)
    except (TypeError, ValueError) as e:
        raise ConfigError(str(e), path=p) from None
    return out


def _check(p: OnboardParams) -> None:
    for name in ("trim_window_s", "check_period_s", "duration_s", "trim_update_s"):
        v = getattr(p, name)
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    if not (isinstance(p.false_alarms_per_hour, int | float) and p.false_alarms_per_hour > 0):
        raise ValueError(f"trim_check.false_alarms_per_hour must be positive, got {p.false_alarms_per_hour!r}")
    v = p.limit_floor_deg
    if not set(v) <= {"elevator", "aileron", "rudder"} or not all(
            isinstance(x, int | float) and math.isfinite(x) and x >= 0 for x in v.values()):
        raise ValueError(f"trim_check.limit_floor_deg takes elevator, aileron, rudder >= 0 deg, got {v!r}")
    if p.input not in INPUTS:
        raise ValueError(f"excitation.input must be one of {INPUTS}, got {p.input!r}")
    if set(p.amplitude_deg) != {"elevator", "aileron", "rudder"}:
        raise ValueError("excitation.amplitude_deg needs elevator, aileron and rudder")
    if not (isinstance(p.max_attempts, int) and p.max_attempts >= 1):
        raise ValueError(f"excitation.max_attempts must be a positive integer, got {p.max_attempts!r}")
    object.__setattr__(p, "band_hz", (float(p.band_hz[0]), float(p.band_hz[1])))
