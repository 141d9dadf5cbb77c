"""Air data the logs do not measure, derived the same way by every reader.

* density from the measured static pressure with the ISA temperature at that pressure altitude
  (no outside-air temperature is logged on these aircraft; a 10 K error in temperature is ~3.5 % in
  density);
* true airspeed from an equivalent airspeed (ArduPilot's airspeed and its estimate are EAS);
* angle of attack from kinematics when no vane is fitted: with zero sideslip and no vertical wind,
  ``sin(gamma) = cos(alpha) sin(theta) - sin(alpha) cos(phi) cos(theta)``, solved for alpha. Wings
  level this is ``alpha = theta - gamma``; in a 50 deg bank it is ~1.5x the wings-level value, so the
  bank term matters in the turns of autonomous waypoint flights. gamma is the air-relative flight-path
  angle ``asin(-v_down / V)``.

Also the time-alignment helpers used when a derived field combines topics sampled at different
instants (documented in each reader's notes: no silent resampling).
"""

from __future__ import annotations

import numpy as np

from durumi_fdi.model.atmosphere import G0, LAPSE, P0, R_AIR, RHO0, T0

#: Below this airspeed [m/s] (taxi, hand launch) the kinematic alpha is meaningless: NaN.
MIN_AIRSPEED_FOR_ALPHA = 5.0


def pressure_altitude(p_pa: np.ndarray) -> np.ndarray:
    """ISA pressure altitude [m] of static pressure [Pa] (troposphere)."""
    p = np.asarray(p_pa, dtype=float)
    return T0 / LAPSE * (1.0 - (p / P0) ** (LAPSE * R_AIR / G0))


def density_from_pressure(p_pa: np.ndarray) -> np.ndarray:
    """Air density [kg/m^3] from static pressure [Pa] and the ISA temperature at its pressure altitude.

    Examples
    --------
    >>> round(float(density_from_pressure(101325.0)), 4)
    1.225
    """
    p = np.asarray(p_pa, dtype=float)
    t = T0 - LAPSE * pressure_altitude(p)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = p / (R_AIR * t)
    return np.where((p > 1_000.0) & (p < 120_000.0), rho, np.nan)


def tas_from_eas(eas: np.ndarray, density: np.ndarray) -> np.ndarray:
    """True airspeed [m/s] from equivalent airspeed [m/s] and density [kg/m^3]."""
    return np.asarray(eas, float) * np.sqrt(RHO0 / np.asarray(density, float))


def dynamic_pressure(density: np.ndarray, tas: np.ndarray) -> np.ndarray:
    """0.5 rho V^2 [Pa]."""
    return 0.5 * np.asarray(density, float) * np.asarray(tas, float) ** 2


def flight_path_angle(v_down: np.ndarray, tas: np.ndarray) -> np.ndarray:
    """Air-relative flight-path angle [rad] from vertical speed (down +) [m/s] and true airspeed [m/s].

    NaN below :data:`MIN_AIRSPEED_FOR_ALPHA` (the ratio is meaningless on the ground).
    """
    v = np.asarray(tas, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.clip(-np.asarray(v_down, float) / v, -1.0, 1.0)
    return np.where(v >= MIN_AIRSPEED_FOR_ALPHA, np.arcsin(ratio), np.nan)


def alpha_kinematic(pitch: np.ndarray, roll: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """Angle of attack [rad] from pitch, roll and air-relative flight-path angle, assuming zero sideslip.

    Solves ``A cos(alpha) - B sin(alpha) = sin(gamma)`` with ``A = sin(theta)``,
    ``B = cos(phi) cos(theta)`` for the root nearest ``theta - gamma``.

    Examples
    --------
    >>> import numpy as np
    >>> round(float(np.degrees(alpha_kinematic(np.radians(5.0), 0.0, np.radians(2.0)))), 6)
    3.0
    """
    th, ph, ga = (np.asarray(a, float) for a in (pitch, roll, gamma))
    a = np.sin(th)
    b = np.cos(ph) * np.cos(th)
    r = np.hypot(a, b)
    delta = np.arctan2(b, a)
    with np.errstate(invalid="ignore"):
        c = np.arccos(np.clip(np.sin(ga) / r, -1.0, 1.0))
    # two roots: +c - delta and -c - delta; take the one nearest the wings-level answer
    guess = th - ga
    r1 = c - delta
    r2 = -c - delta
    d1 = np.abs(np.angle(np.exp(1j * (r1 - guess))))
    d2 = np.abs(np.angle(np.exp(1j * (r2 - guess))))
    alpha = np.where(d1 <= d2, r1, r2)
    return np.angle(np.exp(1j * alpha))


def hold(t_src: np.ndarray, v_src: np.ndarray, t: np.ndarray, max_age_ns: int) -> np.ndarray:
    """Zero-order hold: the latest source sample at or before each ``t`` (NaN if older than ``max_age_ns``)."""
    t_src = np.asarray(t_src, np.int64)
    v_src = np.asarray(v_src, float)
    t = np.asarray(t, np.int64)
    if len(t_src) == 0:
        return np.full(len(t), np.nan)
    i = np.searchsorted(t_src, t, side="right") - 1
    ok = i >= 0
    i = np.clip(i, 0, len(t_src) - 1)
    out = v_src[i]
    ok &= (t - t_src[i]) <= max_age_ns
    return np.where(ok, out, np.nan)


def interp(t_src: np.ndarray, v_src: np.ndarray, t: np.ndarray, max_gap_ns: int, angle: bool = False) -> np.ndarray:
    """Linear interpolation between source samples (NaN across gaps > ``max_gap_ns``).

    Beyond the first or last sample the end value is held for up to one median sample interval; further
    out the result is NaN. ``angle=True`` interpolates the unwrapped angle and wraps it into [-pi, pi).
    """
    t_src = np.asarray(t_src, np.int64)
    v = np.asarray(v_src, float)
    t = np.asarray(t, np.int64)
    if len(t_src) < 2:
        return np.full(len(t), np.nan)
    if angle:
        v = np.unwrap(v)
    x0 = t_src[0]
    out = np.interp((t - x0).astype(float), (t_src - x0).astype(float), v)
    j = np.clip(np.searchsorted(t_src, t, side="right"), 1, len(t_src) - 1)
    gap = t_src[j] - t_src[j - 1]
    edge = min(int(np.median(np.diff(t_src))), max_gap_ns)
    inside = (t >= t_src[0]) & (t <= t_src[-1])
    bad = (inside & (gap > max_gap_ns)) | (t < t_src[0] - edge) | (t > t_src[-1] + edge)
    out = np.where(bad, np.nan, out)
    if angle:
        out = (out + np.pi) % (2 * np.pi) - np.pi
    return out
