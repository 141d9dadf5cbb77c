"""International Standard Atmosphere, troposphere (0–11 km), geopotential altitude.

Used by the simulator and by log readers that must derive air density and dynamic pressure.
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
    p = P0 * (T / T0) ** (G0 / (LAPSE * R_AIR))
    return T, p, p / (R_AIR * T)


def density(altitude_m: np.ndarray | float) -> np.ndarray:
    """Air density [kg/m^3] at geopotential altitude [m]."""
    return isa(altitude_m)[2]
