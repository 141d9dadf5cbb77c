"""Rough air for the thrust monitor: its deficit limit widens with the flight's own air.

Gusts move the body-x specific force as a thrust loss does, so the thrust residual's short mean (the
``residual_window_s`` mean of :func:`durumi_fdi.fdi.thrust.drop_series`) scatters more in rough air, and
so does the drop. The air level at ``t`` is the standard deviation of that short mean over the baseline
window (``baseline_window_s``, ending ``baseline_gap_s`` before ``t``: the same stretch the drop's baseline
comes from, so a thrust loss under way does not widen its own limit), defined once the window covers
``min_baseline_s``. The scale is the level over the healthy flights' median level (each flight's median
over its healthy part), clipped to ``[1, air_max_scale]``: never tighter than the reference's air. The drop
is compared with ``limit * scale`` (it is a difference of means, so its scatter grows linearly with the
level). The reference's limit stays the one of the healthy flights' own drops, unscaled: the scale only ever
widens it. (Fitting it on the drops divided by their scale, as :mod:`durumi_fdi.fdi.response.gust` does for
its levels, was tried first: the healthy extremes fall where the scale is high, so the calm-air limit
tightened from -0.13 to -0.087 m/s^2, and two stuck-elevator flights of the held-out campaign, in light air,
became engine failures.)

Causal: the scale at ``t`` uses the short means up to ``t - baseline_gap_s``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from durumi_fdi.fdi.monitor_params import ThrustParams
from durumi_fdi.segment.causal import trailing_time_mean


def air_level(t_ns: np.ndarray, short: np.ndarray, params: ThrustParams) -> np.ndarray:
    """Standard deviation of the residual's short mean over the baseline window [m/s^2] (module doc); NaN
    until the window covers ``min_baseline_s``. ``t_ns`` increasing; ``short`` NaN where undefined."""
    t = np.asarray(t_ns, np.int64)
    if len(t) == 0:
        return np.zeros(0)
    width, lag = int(params.baseline_window_s * 1e9), int(params.baseline_gap_s * 1e9)
    v = np.asarray(short, float)
    good = np.isfinite(v)
    xc = v - (v[good][0] if good.any() else 0.0)  # the variance is shift-free; this keeps the sums small
    mean, covered, n = trailing_time_mean(t, xc, width, lag)
    square, *_ = trailing_time_mean(t, xc * xc, width, lag)
    level = np.sqrt(np.maximum(square - mean * mean, 0.0))
    return np.where((n >= 3) & (covered >= params.min_baseline_s * 1e9), level, np.nan)


def air_base(levels: Sequence[np.ndarray]) -> float | None:
    """The healthy flights' air: the median over flights of each one's median level (None without any)."""
    meds = [float(np.nanmedian(x)) for x in levels if np.isfinite(x).any()]
    return float(np.median(meds)) if meds and np.median(meds) > 0 else None


def air_scale(level: np.ndarray, base: float | None, params: ThrustParams) -> np.ndarray:
    """The factor the deficit limit is widened by per sample (module doc); 1 where the level is undefined,
    without a base (a model fitted without the scaling) or with ``air_scaling`` off."""
    level = np.asarray(level, float)
    if not params.air_scaling or base is None or base <= 0:
        return np.ones(len(level))
    with np.errstate(invalid="ignore"):
        return np.clip(np.nan_to_num(level / base, nan=1.0), 1.0, params.air_max_scale)
