"""The monitors' settings: the ``[command]``, ``[thrust]`` and ``[response]`` sections of ``pipeline/detect.toml``.

The reason for each value is its comment in ``pipeline/detect.toml``; the defaults here are the same
numbers (a test keeps them equal). The monitors' *thresholds* are not settings: each monitor derives them
from the reference's normal flights by the rule its module states (:mod:`durumi_fdi.fdi.command`,
:mod:`durumi_fdi.fdi.thrust`, :mod:`durumi_fdi.fdi.response`). A fitted normal model stores the settings it
was fitted with (``ThrustModel.params``, ``NormalResponseModel.params``); :func:`differences` names the
settings in which a parameter file departs from them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from durumi_fdi import paramfile


@dataclass(frozen=True)
class CommandParams:
    """Settings of the command monitor (:mod:`durumi_fdi.fdi.command`): ``alpha`` [1] per normal flight and
    actuator, ``min_axis_rate_dps`` [deg/s], ``split_steps`` [servo steps], ``min_samples`` [samples],
    ``aileron_signs`` [1] (left, right)."""

    alpha: float = 1e-3
    min_axis_rate_dps: float = 0.5
    split_steps: float = 2.0
    min_samples: int = 2
    aileron_signs: tuple[float, float] = (1.0, -1.0)


@dataclass(frozen=True)
class ThrustParams:
    """Settings of the thrust monitor (:mod:`durumi_fdi.fdi.thrust`): ``idle_throttle`` [1], windows [s],
    ``false_alarm_probability`` [1] per healthy flight, ``min_flights``, ``min_drop`` [m/s^2] the smallest
    thrust deficit called an engine failure, ``air_scaling`` and ``air_max_scale`` [1] the rough-air widening
    (:mod:`durumi_fdi.fdi.thrust_air`)."""

    idle_throttle: float = 0.02
    cut_window_s: float = 0.7
    residual_window_s: float = 2.0
    baseline_window_s: float = 30.0
    baseline_gap_s: float = 2.0
    min_baseline_s: float = 10.0
    rate_window_s: float = 1.0
    false_alarm_probability: float = 0.001
    min_flights: int = 4
    min_drop: float = 0.098
    air_scaling: bool = True
    air_max_scale: float = 3.0

    @classmethod
    def from_json(cls, d: Mapping) -> ThrustParams:
        """The settings a stored thrust model records (keys and types checked)."""
        return paramfile.from_dict(cls, d, section="thrust")


@dataclass(frozen=True)
class ResponseParams:
    """Settings of the response evidence (:mod:`durumi_fdi.fdi.response`): ``grid_hz`` [Hz], ``max_delay``
    [samples], times [s], ``llr_clip`` [nats], ``false_alarm_per_h`` [1/h per side], quantiles and shares
    [1], ``groups``, ``smoothing`` [groups], ``pad`` [share of the normal range], throttles [1],
    ``gust_max_scale`` [1] (:mod:`durumi_fdi.fdi.response.gust`)."""

    grid_hz: float = 10.0
    max_delay: int = 5
    window_s: float = 3.0
    sideslip_s: float = 0.5
    pitch_g1: float = 0.0
    roll_g1: float = 0.5
    llr_clip: float = 2.0
    false_alarm_per_h: float = 0.01
    tail_quantile: float = 0.95
    min_peaks: int = 10
    groups: int = 8
    smoothing: float = 1.0
    pad: float = 0.25
    persist_s: float = 0.2
    isolation_s: float = 1.0
    idle_throttle: float = 0.05
    max_throttle_margin: float = 0.01
    max_throttle_share: float = 0.2
    airspeed_low_quantile: float = 0.01
    gate_hold_s: float = 2.0
    envelope_gates: bool = True
    gust_scaling: bool = True
    gust_window_s: float = 30.0
    gust_max_scale: float = 3.0

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, d: Mapping) -> ResponseParams:
        """The settings a stored response model records (keys and types checked)."""
        return paramfile.from_dict(cls, d, section="response")


@dataclass(frozen=True)
class MonitorParams:
    """The three monitors' settings, as the detect stage passes them to the monitors' alarms."""

    command: CommandParams = field(default_factory=CommandParams)
    thrust: ThrustParams = field(default_factory=ThrustParams)
    response: ResponseParams = field(default_factory=ResponseParams)


#: Section of ``pipeline/detect.toml`` -> the settings it holds.
SECTIONS: dict[str, type] = {"command": CommandParams, "thrust": ThrustParams, "response": ResponseParams}


def differences(given: Any, fitted: Any) -> list[str]:
    """``key given (fitted)`` for every setting in which ``given`` departs from the settings a model was
    fitted with (the model's limits hold for its own settings)."""
    return [f"{f.name} {getattr(given, f.name)!r} (fitted with {getattr(fitted, f.name)!r})"
            for f in fields(given) if getattr(given, f.name) != getattr(fitted, f.name)]
