"""International Standard Atmosphere, troposphere (0–11 km), geopotential altitude.

Used by the simulator and by log readers that must derive air density and dynamic pressure. Works on
floats and numpy arrays; altitudes outside -500..11 000 m are clipped (small-UAV flight tests stay far
inside; a reader must not fail on a wild altitude sample).
"""

from __future__ import annotations

import numpy as np

T0 = 288.15  # [K] sea-level temperature
P0 = 101_325.0  # [Pa] sea-level pressure
RHO0 = 1.225  # [kg/m^3] sea-level density
LAPSE = 0.0065  # [K/m] temperature lapse rate
R_AIR = 287.053  # [J/(kg K)] gas constant of dry air
G0 = 9.80665  # [m/s^2] standard gravity
GAMMA = 1.4
_EXP = G0 / (LAPSE * R_AIR)  # 5.2559, pressure exponent


def isa(altitude_m: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Temperature [K], pressure [Pa] and density [kg/m^3] at geopotential altitude [m] (clipped 0–11 km).

    Examples
    --------
    >>> T, p, rho = isa(0.0)
    >>> round(float(rho), 3)
    1.225
    """
    h = np.clip(np.asarray(altitude_m, dtype=float), -500.0, 11_000.0)
    T = T0 - LAPSE * h
    p = P0 * (T / T0) ** _EXP
    return T, p, p / (R_AIR * T)


def density(altitude_m: np.ndarray | float) -> np.ndarray:
    """Air density [kg/m^3] at geopotential altitude [m]."""
    return isa(altitude_m)[2]


def density_scalar(altitude_m: float) -> float:
    """:func:`density` for one float, without numpy overhead (the simulator calls it every step)."""
    h = min(max(altitude_m, -500.0), 11_000.0)
    t = T0 - LAPSE * h
    return P0 * (t / T0) ** _EXP / (R_AIR * t)


def speed_of_sound(altitude_m: np.ndarray | float) -> np.ndarray:
    """Speed of sound [m/s] at geopotential altitude [m]."""
    return np.sqrt(GAMMA * R_AIR * isa(altitude_m)[0])
