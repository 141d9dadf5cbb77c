"""Dryden turbulence (MIL-F-8785C, low altitude) as gust velocity time series in body axes.

Spectra (MIL-F-8785C, Sec. 3.7.2; the low-altitude model below 1000 ft AGL)::

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + L_u/V s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) L_v/V s) / (1 + L_v/V s)^2      (same form for w)

    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2          (h in ft AGL, clipped to 10..1000 ft)
    sigma_w = 0.1 W20,  sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4

``W20`` is the wind speed at 20 ft: light 15 kt, moderate 30 kt, severe 45 kt. The filters are
discretised (bilinear) at the simulation step for the nominal airspeed (the flight holds it within a
few percent), driven by unit white noise from the flight's generator, and scaled so that each series'
standard deviation is exactly its sigma. The spec defines the gusts along the aircraft's axes; the
rotational gust terms (p_g, q_g, r_g) are left out: they are small at this span against the scale
lengths (~150 m at 150 m AGL).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

FT = 0.3048
KT = 0.514444
LEVELS_W20_KT = {"none": 0.0, "light": 15.0, "moderate": 30.0, "severe": 45.0}


@dataclass(frozen=True)
class DrydenParams:
    """Intensities [m/s] and scale lengths [m] of the three gust components."""

    sigma_u: float
    sigma_v: float
    sigma_w: float
    L_u: float
    L_v: float
    L_w: float


def w20_of(level: str | float) -> float:
    """W20 [m/s] of a named level (``none``/``light``/``moderate``/``severe``) or a number in knots."""
    if isinstance(level, str):
        if level not in LEVELS_W20_KT:
            raise ValueError(f"turbulence level must be one of {', '.join(LEVELS_W20_KT)} or W20 in kt, "
                             f"got {level!r}")
        return LEVELS_W20_KT[level] * KT
    if level < 0:
        raise ValueError(f"W20 must be >= 0 kt, got {level}")
    return float(level) * KT


def dryden_params(height_agl_m: float, level: str | float = "light") -> DrydenParams:
    """MIL-F-8785C low-altitude intensities and scale lengths at ``height_agl_m``."""
    h = min(max(height_agl_m / FT, 10.0), 1000.0)
    sw = 0.1 * w20_of(level)
    su = sw / (0.177 + 0.000823 * h) ** 0.4
    Lw = h * FT
    Lu = h / (0.177 + 0.000823 * h) ** 1.2 * FT
    return DrydenParams(su, su, sw, Lu, Lu, Lw)


def _unit_series(rng: np.random.Generator, n: int, dt: float, num: list[float], den: list[float],
                 tau: float) -> np.ndarray:
    """Unit-variance output of the shape filter num/den driven by white noise, in steady state."""
    bd, ad, _ = signal.cont2discrete((num, den), dt, method="bilinear")
    bd = np.ravel(bd)
    impulse = signal.lfilter(bd, ad, np.r_[1.0, np.zeros(int(20 * tau / dt) + 100)])
    gain = 1.0 / math.sqrt(float(np.sum(impulse ** 2)))
    spin = int(10 * tau / dt)  # run over a spin-up stretch first: the series starts in steady state
    e = rng.standard_normal(n + spin)
    return gain * signal.lfilter(bd, ad, e)[spin:]


def dryden_gusts(rng: np.random.Generator, n: int, dt: float, airspeed: float, height_agl_m: float,
                 level: str | float = "light") -> np.ndarray:
    """Gust velocities (n, 3) [m/s] along body x, y, z at steps of ``dt`` seconds.

    Always draws the same amount of noise from ``rng`` for given ``n``, ``dt``, airspeed and height (also
    at level ``none``), so changing the level does not shift the flight's other random streams.
    """
    p = dryden_params(height_agl_m, level)
    V = airspeed
    out = np.zeros((n, 3))
    tu, tv, tw = p.L_u / V, p.L_v / V, p.L_w / V
    shapes = [([1.0], [tu, 1.0], tu, p.sigma_u),
              ([math.sqrt(3) * tv, 1.0], [tv * tv, 2 * tv, 1.0], tv, p.sigma_v),
              ([math.sqrt(3) * tw, 1.0], [tw * tw, 2 * tw, 1.0], tw, p.sigma_w)]
    for k, (num, den, tau, sigma) in enumerate(shapes):
        out[:, k] = sigma * _unit_series(rng, n, dt, num, den, tau)
    return out
