"""Trailing (causal) statistics and filters on a uniform grid: the value at sample ``i`` uses samples ``<= i``
(:func:`trailing_time_mean`: over a time window, on any increasing time stamps).

Every function is prefix-stable: its output on ``x[:k]`` equals the first ``k`` values of its output on
``x``, bit for bit (sequential sums, sequential IIR filters, windows that never reach past ``i``). The
segmenter's causality test relies on that. Windows shorter than ``win`` at the start of a series are
expanding (the statistic of the samples so far); NaN marks a missing sample and is skipped.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import maximum_filter1d, median_filter
from scipy.signal import butter, sosfilt, sosfilt_zi


def trailing_mean(x: np.ndarray, win: int) -> np.ndarray:
    """Mean of the finite samples among ``x[i-win+1 .. i]`` (NaN where there is none)."""
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    if not ok.any():
        return np.full(len(x), np.nan)
    ref = x[np.argmax(ok)]  # the first finite sample: centring keeps the running sums small
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, x - ref, 0.0))])
    k = np.concatenate([[0], np.cumsum(ok)])
    i = np.arange(1, len(x) + 1)
    j = np.maximum(0, i - max(1, int(win)))
    cnt = k[i] - k[j]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, (c[i] - c[j]) / np.maximum(cnt, 1) + ref, np.nan)


def trailing_time_mean(t_ns: np.ndarray, v: np.ndarray, width_ns: int, lag_ns: int = 0
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Over ``(t - lag - width, t - lag]`` of increasing time stamps ``t_ns`` [ns]: the mean of the finite ``v``,
    the time that window covers [ns] (0 where it holds none) and how many finite samples it holds."""
    t = t_ns
    good = np.isfinite(v)
    c = np.concatenate([[0.0], np.cumsum(np.where(good, v, 0.0))])
    k = np.concatenate([[0], np.cumsum(good)])
    i1 = np.searchsorted(t, t - lag_ns, side="right")
    i0 = np.searchsorted(t, t - lag_ns - width_ns, side="right")
    n = k[i1] - k[i0]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, (c[i1] - c[i0]) / np.maximum(n, 1), np.nan)
    covered = np.clip((t - lag_ns) - np.maximum(t[0], t - lag_ns - width_ns), 0, None) if len(t) else t
    return mean, np.where(n > 0, covered, 0), n


def trailing_std(x: np.ndarray, win: int) -> np.ndarray:
    """Population standard deviation of ``x[i-win+1 .. i]`` (finite samples)."""
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    if not ok.any():
        return np.full(len(x), np.nan)
    xc = x - x[np.argmax(ok)]
    m = trailing_mean(xc, win)
    return np.sqrt(np.clip(trailing_mean(xc * xc, win) - m * m, 0.0, None))


def _padded(x: np.ndarray, win: int, fill: float) -> tuple[np.ndarray, int]:
    k = max(1, int(win))
    k += 1 - k % 2  # odd: a centred window of k on the left-padded series is the trailing window
    return np.concatenate([np.full(k - 1, fill), x]), k


def trailing_max(x: np.ndarray, win: int) -> np.ndarray:
    """Maximum of ``x[i-win+1 .. i]`` (NaN samples ignored; NaN where all are NaN)."""
    x = np.asarray(x, dtype=np.float64)
    y, k = _padded(np.where(np.isfinite(x), x, -np.inf), win, -np.inf)
    out = maximum_filter1d(y, k, mode="nearest")[k // 2: k // 2 + len(x)]
    return np.where(np.isfinite(out), out, np.nan)


def trailing_median(x: np.ndarray, win: int) -> np.ndarray:
    """Median of ``x[i-win+1 .. i]`` with the first sample held before the start (finite ``x``)."""
    x = np.asarray(x, dtype=np.float64)
    if not len(x):
        return x.copy()
    y, k = _padded(x, win, float(x[0]))
    return median_filter(y, size=k, mode="nearest")[k // 2: k // 2 + len(x)]


def trailing_level(x: np.ndarray, win: int, percentile: float, step: int) -> np.ndarray:
    """The ``percentile`` of ``x`` over the trailing ``win`` samples, re-computed every ``step`` samples.

    Between updates the last value holds (the value at ``i`` uses samples up to the last update ``<= i``);
    the update at ``i`` uses every ``max(1, step // 4)``-th sample of the window, counted from the start.
    """
    x = np.asarray(x, dtype=np.float64)
    n = len(x)
    out = np.full(n, np.nan)
    step = max(1, int(step))
    sub = max(1, step // 4)
    for i in range(0, n, step):
        lo = max(0, i - int(win) + 1)
        lo += (-lo) % sub  # sub-sample on a grid fixed from the start of the series
        v = x[lo:i + 1:sub]
        v = v[np.isfinite(v)]
        if len(v):
            out[i:i + step] = np.percentile(v, percentile)
    return out


def butter_causal(x: np.ndarray, fs: float, lo_hz: float, hi_hz: float, order_lo: int = 2,
                  order_hi: int = 4) -> np.ndarray:
    """Butterworth high-pass at ``lo_hz`` (order ``order_lo``) and low-pass at ``hi_hz`` (``order_hi``), run
    forwards only.

    ``lo_hz = 0`` leaves the high-pass out, ``hi_hz`` at or above 0.45 ``fs`` the low-pass; the filter starts
    in its steady state for the first sample held (no start-up transient).
    """
    x = np.asarray(x, dtype=np.float64)
    nyq = fs / 2.0
    parts = []
    if lo_hz > 0:
        parts.append(butter(order_lo, lo_hz / nyq, btype="highpass", output="sos"))
    if hi_hz < 0.9 * nyq:
        parts.append(butter(order_hi, hi_hz / nyq, output="sos"))
    if not parts or not len(x):
        return x.copy()
    sos = np.vstack(parts)
    y, _ = sosfilt(sos, x, zi=sosfilt_zi(sos) * x[0])
    return y


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` index pairs of the True runs."""
    if not len(mask):
        return []
    d = np.diff(np.concatenate([[0], np.asarray(mask).astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))
