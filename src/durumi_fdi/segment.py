"""Find trimmed level-flight windows and excitation windows in a flight.

The flight is put on one uniform grid (``grid_hz``, linear interpolation of each field's finite samples),
then every sample gets

* **control activity** per surface (elevator = mean of halves, aileron per the aircraft's signs, rudder =
  mean of twins): the commanded value band-passed to the estimation band (zero-phase low-pass at
  ``band_hz[1]``, minus a running median over ``trim_median_s`` that tracks the trim), its power averaged
  over ``activity_window_s``, less the white-noise floor extrapolated from the content above the band (the
  FCC's own command jitter, which a servo does not follow and which is not an excitation); activity is
  the square root of what remains [rad];
* **steadiness** figures over ``stat_window_s``: airspeed standard deviation, climb rate, bank angle, body
  rate RMS, heading rate.

Excitation windows are runs of activity above ``min_activity_rad`` and above ``baseline_factor`` times the
flight's ``baseline_percentile`` of that surface's activity (the autopilot's own level) (gaps up to
``max_gap_s`` bridged, edges sharpened with a ``edge_window_s`` average, runs shorter than
``min_active_s`` dropped), surfaces active together merged
(``aileron+rudder``), padded by ``pad_before_s`` / ``pad_after_s``, at least ``min_excitation_s`` long and
never banked beyond ``max_excitation_roll_rad`` (that is a turn).
Trim windows are runs of steady samples with activity below ``max_trim_activity_rad`` on every surface,
at least ``min_trim_s`` long, away from excitation windows.

Real logs differ (ALFA: 10 Hz gyros, 3 Hz servos, autopilot turns at 50 deg of bank, no designed
inputs): the ``real`` profile of ``pipeline/segment.toml`` loosens the steadiness limits, turns the noise
floor off (no band above 1 Hz at 3 Hz), and with ``natural_excitation`` also offers each long straight
trim window whose autopilot activity exceeds ``natural_min_activity_rad`` as an excitation window.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.ndimage import median_filter, uniform_filter1d
from scipy.signal import butter, sosfiltfilt

from durumi_fdi import names
from durumi_fdi.errors import ConfigError
from durumi_fdi.estimate.params import profile_values, read_doc
from durumi_fdi.estimate.types import EXCITATION, TRIM, Window
from durumi_fdi.flight import Flight

SURFACE_ORDER = ("elevator", "aileron", "rudder")

#: Quality figures every window carries (NaN when a signal is missing); units in ``schemas/msg/Window.msg``.
QUALITY_FIELDS = ("airspeed_mean", "airspeed_std", "altitude_rate", "roll_max", "pitch_std", "rate_rms",
                  "heading_rate", "excitation_rms", "excitation_peak", "activity_elevator",
                  "activity_aileron", "activity_rudder")


@dataclass(frozen=True)
class SegmentParams:
    """Segmenter thresholds (SI: s, Hz, rad, m/s); see ``pipeline/segment.toml`` for the reasons."""

    grid_hz: float = 50.0
    band_hz: tuple[float, float] = (0.05, 2.0)
    trim_median_s: float = 10.0
    activity_window_s: float = 4.0
    edge_window_s: float = 1.0
    noise_floor: bool = True
    stat_window_s: float = 4.0
    min_activity_rad: float = 0.010
    baseline_percentile: float = 25.0
    baseline_factor: float = 2.5
    max_gap_s: float = 3.0
    min_active_s: float = 2.0
    pad_before_s: float = 1.0
    pad_after_s: float = 3.0
    min_excitation_s: float = 10.0
    max_excitation_roll_rad: float = 0.52
    max_trim_activity_rad: float = 0.007
    max_airspeed_std: float = 1.0
    max_climb_rate: float = 1.5
    max_roll_rad: float = 0.087
    max_rate_rms: float = 0.12
    max_heading_rate: float = 0.087
    min_trim_s: float = 5.0
    trim_guard_s: float = 2.0
    natural_excitation: bool = False
    natural_min_activity_rad: float = 0.002
    min_natural_s: float = 15.0

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["band_hz"] = list(self.band_hz)
        return d


def load_segment_params(path: str | Path | None = None, profile: str | None = None,
                        overrides: dict[str, Any] | None = None, flight: Flight | None = None) -> SegmentParams:
    """``[segment]`` of a TOML file (default ``pipeline/segment.toml``), then ``[profiles.<profile>]``
    (default the file's ``profile`` key; ``auto`` chooses from the flight's source), then ``overrides``."""
    doc, p = read_doc(path, "segment.toml")
    return params_from_doc(doc, profile, overrides, flight, source=p)


def params_from_doc(doc: dict[str, Any], profile: str | None = None, overrides: dict[str, Any] | None = None,
                    flight: Flight | None = None, source: str | Path | None = None) -> SegmentParams:
    """Parameters from a parsed ``segment.toml`` document (as the stage runner passes it)."""
    values, _ = profile_values(doc, "segment", profile, flight, source)
    values.update(overrides or {})
    known = {f.name for f in fields(SegmentParams)}
    base = SegmentParams()
    kw: dict[str, Any] = {}
    for k, v in values.items():
        if k not in known:
            raise ConfigError(f"unknown segment parameter {k!r}", path=source, place=f"key {k}")
        default = getattr(base, k)
        try:
            if isinstance(default, tuple):
                kw[k] = tuple(float(x) for x in v)
                if len(kw[k]) != 2 or not 0 <= kw[k][0] < kw[k][1]:
                    raise ValueError
            elif isinstance(default, bool):
                if not isinstance(v, bool):
                    raise TypeError
                kw[k] = v
            else:
                kw[k] = float(v)
                if kw[k] < 0:
                    raise ValueError
        except (TypeError, ValueError):
            raise ConfigError(f"bad value {v!r} for {k}", path=source, place=f"key {k}") from None
    return replace(base, **kw)


@dataclass
class _Grid:
    t_ns: np.ndarray
    fs: float
    data: dict[str, np.ndarray]  # NaN where a signal is missing
    control_rate_hz: float


def _grid(flight: Flight, rate_hz: float, aileron_signs: tuple[float, float]) -> _Grid | None:
    want = {
        names.AIR_DATA: ("airspeed",), names.IMU: ("p", "q", "r"), names.ATTITUDE: ("roll", "pitch", "yaw"),
        names.POSITION: ("vd", "down"), names.CONTROLS: names.ACTUATORS,
    }
    chans = {t: flight.channel(t) for t in want if flight.has(t) and len(flight.channel(t)) > 1}
    if not chans:
        return None
    fastest = max(c.rate_hz() for c in chans.values())
    fs = min(rate_hz, fastest) if fastest > 0 else rate_hz
    t0, t1 = flight.start_ns, flight.end_ns
    n = int((t1 - t0) * 1e-9 * fs) + 1
    if n < 4:
        return None
    t_ns = t0 + np.round(np.arange(n) / fs * 1e9).astype(np.int64)
    tg = (t_ns - t0) * 1e-9
    data: dict[str, np.ndarray] = {}
    for topic, flds in want.items():
        ch = chans.get(topic)
        for f in flds:
            v = np.asarray(ch.fields[f], dtype=np.float64) if ch is not None and f in ch.fields else None
            ok = np.isfinite(v) if v is not None else None
            if v is None or ok.sum() < 2:
                data[f] = np.full(n, np.nan)
                continue
            tv = (ch.time_ns[ok] - t0) * 1e-9
            vv = np.unwrap(v[ok]) if f == "yaw" else v[ok]
            data[f] = np.interp(tg, tv, vv)
    sl, sr = aileron_signs
    data["elevator"] = 0.5 * (data["elevator_left"] + data["elevator_right"])
    data["aileron"] = 0.5 * (sl * data["aileron_left"] + sr * data["aileron_right"])
    data["rudder"] = 0.5 * (data["rudder_left"] + data["rudder_right"])
    if np.all(np.isnan(data["vd"])) and not np.all(np.isnan(data["down"])):
        data["vd"] = np.gradient(data["down"], 1.0 / fs)
    ctl = chans.get(names.CONTROLS)
    return _Grid(t_ns, fs, data, ctl.rate_hz() if ctl is not None else 0.0)


def _odd(n: float) -> int:
    k = max(1, int(round(n)))
    return k if k % 2 else k + 1


def activity(u: np.ndarray, fs: float, params: SegmentParams, use_floor: bool) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample band activity [rad] of a command ``u`` and its band-passed signal (see module doc)."""
    if np.all(np.isnan(u)):
        return np.zeros(len(u)), np.zeros(len(u))
    f_hi = params.band_hz[1]
    low = u
    if f_hi < 0.45 * fs and len(u) > 30:
        sos = butter(4, f_hi / (fs / 2), output="sos")
        low = sosfiltfilt(sos, u)
    trim = median_filter(u, size=_odd(params.trim_median_s * fs), mode="nearest")
    band = low - trim
    win = max(1, int(round(params.activity_window_s * fs)))
    power = uniform_filter1d(band * band, win, mode="nearest")
    if use_floor and f_hi < 0.45 * fs:
        hf = u - low
        hf_power = uniform_filter1d(hf * hf, win, mode="nearest")
        # white floor: power per Hz above the band times the band's width
        power = power - hf_power * (f_hi - params.band_hz[0]) / (fs / 2 - f_hi)
    return np.sqrt(np.clip(power, 0.0, None)), band


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` index pairs of the True runs."""
    if not len(mask):
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _close(mask: np.ndarray, gap: int) -> np.ndarray:
    """Fill False gaps of at most ``gap`` samples between True runs."""
    out = mask.copy()
    runs = _runs(mask)
    for (_, b), (c, _) in zip(runs[:-1], runs[1:], strict=True):
        if c - b <= gap:
            out[b:c] = True
    return out


def _moving(x: np.ndarray, win: int, fn: str) -> np.ndarray:
    if fn == "mean":
        return uniform_filter1d(x, win, mode="nearest")
    m = uniform_filter1d(x, win, mode="nearest")
    return np.sqrt(np.clip(uniform_filter1d(x * x, win, mode="nearest") - m * m, 0.0, None))


def segment_flight(flight: Flight, params: SegmentParams | None = None,
                   aileron_signs: tuple[float, float] = (1.0, -1.0)) -> list[Window]:
    """Trim and excitation windows of a flight, in time order (see module doc)."""
    params = params or SegmentParams()
    g = _grid(flight, params.grid_hz, aileron_signs)
    if g is None:
        return []
    fs, d, n = g.fs, g.data, len(g.t_ns)
    use_floor = params.noise_floor and g.control_rate_hz >= 4 * params.band_hz[1]
    act, band, sharp = {}, {}, {}
    edge = replace(params, activity_window_s=params.edge_window_s)
    for s in SURFACE_ORDER:
        act[s], band[s] = activity(d[s], fs, params, use_floor)
        sharp[s] = activity(d[s], fs, edge, use_floor)[0]
    win = max(1, int(round(params.stat_window_s * fs)))
    stat = {
        "airspeed_std": _moving(d["airspeed"], win, "std"),
        "climb": np.abs(_moving(d["vd"], win, "mean")),
        "roll": np.abs(d["roll"]),
        "rate_rms": np.sqrt(_moving(d["p"] ** 2 + d["q"] ** 2 + d["r"] ** 2, win, "mean")),
        "heading_rate": np.abs(np.gradient(_moving(d["yaw"], win, "mean"), 1.0 / fs)),
    }
    limits = {"airspeed_std": params.max_airspeed_std, "climb": params.max_climb_rate,
              "roll": params.max_roll_rad, "rate_rms": params.max_rate_rms,
              "heading_rate": params.max_heading_rate}
    steady = np.ones(n, dtype=bool)
    for k, v in stat.items():
        steady &= ~(v > limits[k])  # NaN (signal missing) does not veto
    windows: list[Window] = []
    # excitation windows
    # a designed input must also stand out from the autopilot's own activity on that surface in this flight
    thr = {s: max(params.min_activity_rad,
                  params.baseline_factor * float(np.percentile(act[s], params.baseline_percentile)))
           for s in SURFACE_ORDER}
    active = {s: _close(act[s] >= thr[s], int(params.max_gap_s * fs)) for s in SURFACE_ORDER}
    spans = []
    for s in SURFACE_ORDER:
        for a, b in _runs(active[s]):
            # the averaging window spreads a run by half its length: move the edges to where the short-window
            # activity first and last reaches the threshold
            on = np.flatnonzero(sharp[s][a:b] >= thr[s])
            if len(on):
                a, b = a + int(on[0]), a + int(on[-1]) + 1
            if (b - a) / fs >= params.min_active_s:
                spans.append([a, b, {s}])
    spans.sort()
    merged: list[list] = []
    for a, b, ss in spans:
        if merged and a <= merged[-1][1]:
            merged[-1][1] = max(merged[-1][1], b)
            merged[-1][2] |= ss
        else:
            merged.append([a, b, set(ss)])
    busy = np.zeros(n, dtype=bool)
    for i, (a, b, ss) in enumerate(merged):
        lo = max(0, a - int(params.pad_before_s * fs))
        hi = min(n, b + int(params.pad_after_s * fs))
        hi = max(hi, min(n, lo + int(params.min_excitation_s * fs)))
        if i + 1 < len(merged):
            hi = min(hi, merged[i + 1][0])
        if (hi - lo) / fs < params.min_excitation_s:
            continue
        if np.nanmax(np.abs(d["roll"][lo:hi]), initial=0.0) > params.max_excitation_roll_rad:
            continue  # a turn, not an excitation about level flight
        surface = "+".join(s for s in SURFACE_ORDER if s in ss)
        windows.append(_window(g, lo, hi, EXCITATION, surface, act, band, stat))
        busy[max(0, lo - int(params.trim_guard_s * fs)):min(n, hi + int(params.trim_guard_s * fs))] = True
    # trim windows
    quiet = np.ones(n, dtype=bool)
    for s in SURFACE_ORDER:
        quiet &= act[s] <= params.max_trim_activity_rad
    trim_mask = steady & quiet & ~busy
    for a, b in _runs(trim_mask):
        if (b - a) / fs >= params.min_trim_s:
            windows.append(_window(g, a, b, TRIM, "none", act, band, stat))
            if params.natural_excitation and (b - a) / fs >= params.min_natural_s:
                ss = [s for s in SURFACE_ORDER if np.median(act[s][a:b]) >= params.natural_min_activity_rad]
                if ss:
                    windows.append(_window(g, a, b, EXCITATION, "+".join(ss), act, band, stat,
                                           natural=True))
    windows.sort(key=lambda w: (w.start_ns, w.kind))
    return windows


def _window(g: _Grid, a: int, b: int, kind: str, surface: str, act: dict, band: dict, stat: dict,
            natural: bool = False) -> Window:
    d = g.data
    sl = slice(a, b)
    surfs = [s for s in SURFACE_ORDER if s in surface.split("+")]

    def nan_or(fn: Any, x: np.ndarray) -> float:
        return float(fn(x)) if np.any(np.isfinite(x)) else float("nan")

    yaw = d["yaw"][sl]
    dur = (b - a) / g.fs
    exc = surfs or list(SURFACE_ORDER)
    quality = {
        "airspeed_mean": nan_or(np.nanmean, d["airspeed"][sl]),
        "airspeed_std": nan_or(np.nanstd, d["airspeed"][sl]),
        "altitude_rate": -nan_or(np.nanmean, d["vd"][sl]),
        "roll_max": nan_or(np.nanmax, np.abs(d["roll"][sl])),
        "pitch_std": nan_or(np.nanstd, d["pitch"][sl]),
        "rate_rms": nan_or(lambda x: np.sqrt(np.nanmean(x)), (d["p"] ** 2 + d["q"] ** 2 + d["r"] ** 2)[sl]),
        "heading_rate": abs(float(yaw[-1] - yaw[0])) / float(dur) if dur > 0 and np.all(np.isfinite(yaw[[0, -1]]))
        else float("nan"),
        "excitation_rms": float(max(np.sqrt(np.mean(act[s][sl] ** 2)) for s in exc)),
        "excitation_peak": float(max(np.max(np.abs(band[s][sl])) for s in exc)),
        **{f"activity_{s}": float(np.sqrt(np.mean(act[s][sl] ** 2))) for s in SURFACE_ORDER},
    }
    if natural:
        quality["natural"] = 1.0
    t_end = int(g.t_ns[b - 1] + round(1e9 / g.fs))
    return Window(int(g.t_ns[a]), t_end, kind, surface, quality)
