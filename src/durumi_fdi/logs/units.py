"""Unit conversion of raw-log columns into the SI units of the canonical channels.

Each canonical field has one SI unit (from its ``# [unit]`` in ``schemas/msg``); a raw column may carry
any unit of the same kind. PWM (``us``) surfaces are converted by the aircraft's servo map instead.
"""

from __future__ import annotations

import math

#: unit -> (SI unit, factor): value_SI = value * factor.
UNITS: dict[str, tuple[str, float]] = {
    "s": ("s", 1.0), "ms": ("s", 1e-3), "us": ("s", 1e-6), "ns": ("s", 1e-9),
    "rad": ("rad", 1.0), "deg": ("rad", math.pi / 180.0),
    "rad/s": ("rad/s", 1.0), "deg/s": ("rad/s", math.pi / 180.0),
    "m/s": ("m/s", 1.0), "kt": ("m/s", 1852.0 / 3600.0), "km/h": ("m/s", 1 / 3.6), "ft/s": ("m/s", 0.3048),
    "m": ("m", 1.0), "ft": ("m", 0.3048), "km": ("m", 1000.0),
    "m/s^2": ("m/s^2", 1.0), "m/s2": ("m/s^2", 1.0), "g": ("m/s^2", 9.80665), "ft/s^2": ("m/s^2", 0.3048),
    "Pa": ("Pa", 1.0), "hPa": ("Pa", 100.0), "kPa": ("Pa", 1000.0), "psf": ("Pa", 47.880259),
    "kg/m^3": ("kg/m^3", 1.0), "slug/ft^3": ("kg/m^3", 515.378818),
    "1": ("1", 1.0), "%": ("1", 0.01),
}
PWM = "us"  # a surface column in microseconds is servo PWM, mapped through the aircraft file


def si_factor(unit: str, si_unit: str) -> float | None:
    """Factor converting ``unit`` to ``si_unit``, or None if they are not the same kind."""
    entry = UNITS.get(unit)
    if entry is None or entry[0] != si_unit:
        return None
    return entry[1]


def accepted_units(si_unit: str) -> list[str]:
    """Every unit the readers accept for a field whose SI unit is ``si_unit``."""
    return [u for u, (si, _) in UNITS.items() if si == si_unit]
