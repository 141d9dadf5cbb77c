"""The DAQ model: additive white noise, fixed and per-flight random biases, sample rates.

Every measured column (``SENSOR_COLUMNS``: airspeed, alpha, beta, p, q, r, ax, ay, az, roll, pitch, yaw,
north, east, down, vn, ve, vd) is ``true + bias + bias_random + sigma * N(0, 1)`` at the DAQ rate; the
same measurements feed the FCC, so the log holds exactly what the autopilot saw. GPS columns (position
and NED velocity) are logged at ``gps_rate_hz`` only; other rows are NaN (empty cells in the CSV).
Controls are logged as COMMANDED, without noise (the FCC knows its own commands). Sensor lags,
quantisation and vane/pitot position offsets are not modelled.
"""

from __future__ import annotations

import math

import numpy as np

from durumi_fdi.model.aircraft import SENSOR_COLUMNS, SensorSpec

GPS_COLUMNS = ("north", "east", "down", "vn", "ve", "vd")


def draw_errors(spec: SensorSpec, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Additive measurement errors (n,) per column [SI]; draws a fixed amount from ``rng``.

    The draws happen in a fixed order and size (all columns, sigma 0 included), so the random
    stream does not depend on which sigmas are zero.
    """
    biases = rng.standard_normal(len(SENSOR_COLUMNS))
    noise = rng.standard_normal((n, len(SENSOR_COLUMNS)))
    out = {}
    for j, col in enumerate(SENSOR_COLUMNS):
        bias = spec.bias.get(col, 0.0) + spec.bias_sigma.get(col, 0.0) * biases[j]
        out[col] = bias + spec.noise.get(col, 0.0) * noise[:, j]
    return out


def gps_mask(n: int, rate_hz: float, gps_rate_hz: float) -> np.ndarray:
    """True at the DAQ samples that carry a GPS fix (every ``rate_hz / gps_rate_hz``-th, from 0)."""
    ratio = rate_hz / gps_rate_hz
    every = round(ratio)
    if abs(ratio - every) > 1e-9:
        raise ValueError(f"gps_rate_hz {gps_rate_hz} must divide rate_hz {rate_hz}")
    mask = np.zeros(n, dtype=bool)
    mask[::every] = True
    return mask


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    w = np.mod(np.asarray(a) + math.pi, 2 * math.pi) - math.pi
    return np.where(w == -math.pi, math.pi, w)


def measured_columns(true: dict[str, np.ndarray], errors: dict[str, np.ndarray], mask: np.ndarray) -> dict:
    """The logged sensor columns: true + errors, yaw wrapped, GPS columns NaN off their fixes."""
    out = {}
    for col in SENSOR_COLUMNS:
        v = true[col] + errors[col]
        if col == "yaw":
            v = wrap_pi(v)
        if col in GPS_COLUMNS:
            v = np.where(mask, v, np.nan)
        out[col] = v
    return out
