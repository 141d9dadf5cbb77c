"""Servo PWM -> commanded surface angle, and normalised commands -> angle, from an aircraft file.

The aircraft file's ``[pwm.<actuator>]`` tables (loaded as ``Aircraft.pwm``) give the 0-based servo
output ``channel``, ``neutral_us`` and a signed ``deg_per_us`` in the sign convention of
``Controls.msg``; ``[pwm.throttle]`` uses the same two numbers as a fraction of full throttle per us.
``[actuators.<actuator>]`` limits scale normalised (-1..1) commands of ULog and ArduPilot logs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from durumi_fdi import names


@dataclass(frozen=True)
class ServoCal:
    """One servo output: value = (pwm - neutral_us) * per_us (deg for a surface, fraction for throttle)."""

    channel: int
    neutral_us: float
    per_us: float

    def to_rad(self, pwm: np.ndarray) -> np.ndarray:
        return np.deg2rad((np.asarray(pwm, float) - self.neutral_us) * self.per_us)

    def to_fraction(self, pwm: np.ndarray) -> np.ndarray:
        return np.clip((np.asarray(pwm, float) - self.neutral_us) * self.per_us, 0.0, 1.0)


@dataclass(frozen=True)
class PwmMap:
    """Servo calibrations by actuator name (``throttle`` included when known) and where they came from."""

    servos: dict[str, ServoCal]
    source: str

    def complete(self) -> bool:
        """Every actuator and the throttle has a calibration with a channel."""
        return all(a in self.servos for a in (*names.ACTUATORS, "throttle"))


def pwm_map_of(aircraft: object | None) -> PwmMap | None:
    """The servo map of a loaded aircraft (entries without a channel are left out); None if it has none."""
    tables = getattr(aircraft, "pwm", None) if aircraft is not None else None
    if not tables:
        return None
    servos = {}
    for name, cal in tables.items():
        ch = getattr(cal, "channel", None)
        if ch is None:
            continue
        servos[name] = ServoCal(int(ch), float(cal.neutral_us), float(cal.deg_per_us))
    name = getattr(aircraft, "name", "aircraft")
    return PwmMap(servos, f"aircraft {name} [pwm]") if servos else None


def default_pwm_map(aircraft_name: str) -> PwmMap:
    """The servo map of a packaged aircraft file (e.g. ``carbon_z_t28`` for ALFA)."""
    from durumi_fdi.model.aircraft import load_aircraft

    pwm = pwm_map_of(load_aircraft(aircraft_name))
    if pwm is None:
        from durumi_fdi.errors import ConfigError

        raise ConfigError(f"aircraft {aircraft_name} has no [pwm.*] tables with channels")
    return pwm


def deflection_limits(aircraft: object | None, default_deg: float = 25.0) -> tuple[dict[str, float], str]:
    """Largest deflection [rad] of each actuator (mean of |min| and max), and where the numbers came from.

    From ``aircraft.actuators[a].min_rad/max_rad``; actuators without limits get ``default_deg``.
    """
    specs = getattr(aircraft, "actuators", None) or {}
    out: dict[str, float] = {}
    found = []
    for a in names.ACTUATORS:
        spec = specs.get(a)
        if spec is not None:
            out[a] = 0.5 * (abs(float(spec.min_rad)) + abs(float(spec.max_rad)))
            found.append(a)
        else:
            out[a] = math.radians(default_deg)
    if len(found) == len(names.ACTUATORS):
        how = f"limits of aircraft {getattr(aircraft, 'name', '?')}"
    elif found:
        how = f"aircraft limits for {', '.join(found)}; {default_deg:g} deg assumed for the others"
    else:
        how = f"{default_deg:g} deg full travel assumed (no aircraft limits)"
    return out, how
