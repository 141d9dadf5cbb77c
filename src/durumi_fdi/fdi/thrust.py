"""Thrust monitor: a loss of thrust (fault class ``engine``), never a surface fault.

Two pieces of evidence, both causal (trailing windows only) and both judged against a normal model fitted
on healthy data (:func:`fit_thrust_model`):

* **Thrust deficit** (a real engine failure: the FCC keeps commanding throttle, the thrust is gone). The
  body-x specific force the accelerometer measures is ``a_x = (T + X_aero) / m``; with a propeller
  ``T ~ throttle (c1 + c2 V)`` and drag ``~ qbar`` plus induced drag ``~ n^2 / qbar`` (``n = -a_z / g`` the
  load factor) it is linear in the regressors :data:`REGRESSORS`, whose coefficients are fitted by least
  squares on healthy flight. The residual ``r = a_x - x'beta`` is averaged over the trailing
  ``residual_window_s`` and compared with the flight's own residual level over the ``baseline_window_s``
  that ends ``baseline_gap_s`` earlier (which removes a flight's accelerometer bias and mounting offset):
  ``drop = mean(r, short) - mean(r, baseline)`` [m/s^2]. An engine that stops giving thrust makes ``drop``
  fall by about ``-T / m``; the alarm is ``drop < drop_limit``, a limit never closer to 0 than
  ``-min_drop`` (a deficit below 0.01 g is not an engine failure: :func:`deficit_limit`), and widened in
  rough air by the flight's own scatter of the residual (:mod:`durumi_fdi.fdi.thrust_air`). The specific
  energy rate ``V dV/dt + g dh/dt`` [W/kg] (airspeed slope over ``rate_window_s``, climb rate from ``/position``) is
  computed beside it for review: the same quantity along the flight path, noisier (it is differentiated).
* **Throttle cut** (how ALFA's engine failures were injected: the throttle servo output goes to idle
  while the autopilot's energy demand stays). The cut depth over the trailing ``cut_window_s`` is the
  throttle lost since the window's peak times the share of that peak lost, ``fall^2 / peak`` [1]: a cut
  to idle from a level L scores L, the autopilot trimming 0.5 to 0.3 scores 0.08. The alarm is a throttle
  sample at idle (``<= idle_throttle``) whose cut depth exceeds ``cut_limit`` (deeper and faster than the
  autopilot's own throttle management), while the autopilot's specific energy error
  ``g * altitude_error + airspeed_target * airspeed_error`` [J/kg] (``/autopilot/targets``) did not fall by
  more than ``energy_limit`` over the same window (a new, lower target would explain a cut). Needs the
  autopilot's targets; without them this evidence is not used (``cut_status``).

Limits follow one rule, from healthy data only: per healthy flight the most extreme value of the statistic
(lowest ``drop``, largest cut depth, lowest energy change) under a model fitted *without* that flight; a
Gumbel distribution fitted to these per-flight extremes; the limit is its quantile at the per-flight
false-alarm probability ``false_alarm_probability``, and never inside the extremes seen.

How the settings were chosen: ``cut_window_s``, the cut-depth statistic and ``false_alarm_probability`` were
settled while looking at the 14 ALFA flights, engine failures included (first tries -- a 1 s window, the
plain fall, 1 % -- left a margin of 1-3 % on two engine failures, or gave a false alarm on a no-failure
flight and on a simulated stuck-elevator flight); for those three choices the ALFA figures are not out
of sample.

Units SI; times int64 ns; pure functions over a :class:`~durumi_fdi.flight.Flight`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from durumi_fdi import names
from durumi_fdi.errors import ConfigError, StageError
from durumi_fdi.fdi import thrust_air
from durumi_fdi.fdi.monitor_params import ThrustParams
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.model.atmosphere import G0, RHO0
from durumi_fdi.segment.causal import trailing_time_mean

TARGET = "engine"
THRUST_DEFICIT = "thrust_deficit"
THROTTLE_CUT = "throttle_cut"
#: Regressors of the normal model of the body-x specific force (``n`` load factor, ``V`` airspeed).
REGRESSORS = ("1", "throttle", "throttle*V", "qbar", "n^2/qbar", "n")
MODEL_FORMAT = "durumi-fdi thrust model 1"
_EULER_GAMMA = 0.5772156649


# -- evidence series ---------------------------------------------------------------------------------------

@dataclass
class ThrustSeries:
    """Per-``/imu``-sample regressors and responses of one flight (the thrust-deficit evidence).

    ``x``: (n, len(REGRESSORS)); ``ax`` [m/s^2]; ``energy_rate`` [W/kg]; ``throttle`` [1] and ``airspeed``
    [m/s] as held at each sample; ``ok`` where every regressor and ``ax`` is finite.
    """

    time_ns: np.ndarray
    x: np.ndarray
    ax: np.ndarray
    energy_rate: np.ndarray
    throttle: np.ndarray
    airspeed: np.ndarray
    ok: np.ndarray


@dataclass
class CutSeries:
    """Per-``/controls``-sample throttle evidence over the trailing cut window: the fall from its peak to the
    current value and the cut depth ``fall^2 / peak`` [1]; the autopilot's energy error and its change over
    the window [J/kg] (NaN without targets). ``complete``: the window lies inside the log."""

    time_ns: np.ndarray
    throttle: np.ndarray
    fall: np.ndarray
    depth: np.ndarray
    energy_error: np.ndarray
    energy_change: np.ndarray
    complete: np.ndarray


def _hold(t_src: np.ndarray, v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Latest source value at or before each ``t`` (NaN before the first): causal."""
    t_src = np.asarray(t_src, np.int64)
    if len(t_src) == 0:
        return np.full(len(t), np.nan)
    i = np.searchsorted(t_src, t, side="right") - 1
    return np.where(i >= 0, np.asarray(v, float)[np.clip(i, 0, None)], np.nan)


def _trailing_slope(t: np.ndarray, v: np.ndarray, width_ns: int) -> np.ndarray:
    """Least-squares slope of ``v`` over ``(t - width, t]`` [per s] (NaN with fewer than 3 samples)."""
    s = (t - t[0]) * 1e-9 if len(t) else t.astype(float)
    good = np.isfinite(v)
    w = good.astype(float)
    vv = np.where(good, v, 0.0)
    sums = [np.concatenate([[0.0], np.cumsum(a)]) for a in (w, w * s, w * s * s, vv, vv * s)]
    i1 = np.arange(1, len(t) + 1)
    i0 = np.searchsorted(t, t - width_ns, side="right")
    n, sx, sxx, sy, sxy = ((c[i1] - c[i0]) for c in sums)
    den = n * sxx - sx * sx
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (n * sxy - sx * sy) / den
    return np.where((n >= 3) & (den > 0), slope, np.nan)


def thrust_series(flight: Flight, params: ThrustParams | None = None) -> ThrustSeries:
    """The thrust-deficit regressors and responses at the ``/imu`` times (inputs held: causal).

    Needs ``/imu``, ``/controls`` (throttle) and ``/air_data`` (airspeed; ``qbar``, else
    ``0.5 density V^2``, else sea-level density); ``/position`` ``vd`` for the energy rate (NaN without).
    """
    params = params or ThrustParams()
    imu, ctrl, air = (flight.channel(t) for t in (names.IMU, names.CONTROLS, names.AIR_DATA))
    t = imu.time_ns
    thr = _hold(ctrl.time_ns, ctrl["throttle"], t)
    v_air = np.asarray(air["airspeed"], float)
    q_air = np.asarray(air["qbar"], float)
    rho = np.asarray(air["density"], float)
    q_air = np.where(np.isfinite(q_air), q_air, 0.5 * np.where(np.isfinite(rho), rho, RHO0) * v_air**2)
    V = _hold(air.time_ns, v_air, t)
    qbar = _hold(air.time_ns, q_air, t)
    n = -np.asarray(imu["az"], float) / G0
    with np.errstate(invalid="ignore", divide="ignore"):
        x = np.column_stack([np.ones(len(t)), thr, thr * V, qbar, n * n / qbar, n])
    ax = np.asarray(imu["ax"], float)
    ok = np.all(np.isfinite(x), axis=1) & np.isfinite(ax) & (qbar > 0)
    dv = _hold(air.time_ns, _trailing_slope(air.time_ns, v_air, int(params.rate_window_s * 1e9)), t)
    climb = np.full(len(t), np.nan)
    pos = flight.channels.get(names.POSITION)
    if pos is not None and "vd" in pos.fields:
        fin = np.isfinite(np.asarray(pos["vd"], float))
        climb = -_hold(pos.time_ns[fin], np.asarray(pos["vd"], float)[fin], t)
    return ThrustSeries(t, x, ax, V * dv + G0 * climb, thr, V, ok)


def cut_series(flight: Flight, params: ThrustParams | None = None) -> CutSeries:
    """The throttle-cut evidence at the ``/controls`` times (see the module docstring)."""
    params = params or ThrustParams()
    ctrl = flight.channel(names.CONTROLS)
    t = ctrl.time_ns
    thr = np.asarray(ctrl["throttle"], float)
    width = int(round(params.cut_window_s * 1e9))
    i0 = np.searchsorted(t, t - width, side="right")
    peak = np.array([np.nanmax(thr[a:k + 1]) for k, a in enumerate(i0)]) if len(t) else np.zeros(0)
    energy = np.full(len(t), np.nan)
    change = np.full(len(t), np.nan)
    tg = flight.channels.get(names.AUTOPILOT_TARGETS)
    if tg is not None:
        e = G0 * np.asarray(tg["altitude_error"], float) + (np.asarray(tg["airspeed_target"], float)
                                                            * np.asarray(tg["airspeed_error"], float))
        energy = _hold(tg.time_ns, e, t)
        change = energy - _hold(tg.time_ns, e, t - width)
    complete = (t - t[0] >= width) if len(t) else np.zeros(0, bool)
    fall = peak - thr
    with np.errstate(invalid="ignore", divide="ignore"):
        depth = np.where(peak > 0, fall * fall / peak, 0.0)
    return CutSeries(t, thr, fall, depth, energy, change, complete)


# -- normal model ----------------------------------------------------------------------------------------

@dataclass
class ThrustModel:
    """Normal model of the thrust monitor, fitted on healthy data (see :func:`fit_thrust_model`).

    ``coefficients`` of :data:`REGRESSORS` (``a_x = x' beta``); ``residual_std`` [m/s^2] of the healthy fit;
    ``drop_limit`` [m/s^2] (negative), ``cut_limit`` [1] (on the cut depth), ``energy_limit`` [J/kg]
    (negative): the alarm limits, None when the healthy data could not give one; ``extremes``: the
    per-flight extremes each limit was fitted to; ``flights``: the healthy flights used; ``air_base``
    [m/s^2]: the healthy flights' air level (:mod:`.thrust_air`; None: fitted without it, no scaling).
    """

    coefficients: list[float]
    residual_std: float
    drop_limit: float | None
    cut_limit: float | None
    energy_limit: float | None
    params: ThrustParams = field(default_factory=ThrustParams)
    extremes: dict[str, list[float]] = field(default_factory=dict)
    flights: list[str] = field(default_factory=list)
    n_samples: int = 0
    air_base: float | None = None

    def to_json(self) -> dict:
        """Plain JSON (no NaN: missing limits are null)."""
        return {"format": MODEL_FORMAT, "regressors": list(REGRESSORS),
                "coefficients": [float(c) for c in self.coefficients], "residual_std": float(self.residual_std),
                "drop_limit": self.drop_limit, "cut_limit": self.cut_limit, "energy_limit": self.energy_limit,
                "params": asdict(self.params),
                "extremes": {k: [float(v) for v in vs] for k, vs in self.extremes.items()},
                "flights": list(self.flights), "n_samples": int(self.n_samples), "air_base": self.air_base}

    @classmethod
    def from_json(cls, d: Mapping) -> ThrustModel:
        if d.get("format") != MODEL_FORMAT or list(d.get("regressors", [])) != list(REGRESSORS):
            raise ConfigError(f"not a thrust model of format {MODEL_FORMAT!r} with regressors {REGRESSORS}")

        def opt(k: str) -> float | None:
            return None if d.get(k) is None else float(d[k])

        return cls([float(c) for c in d["coefficients"]], float(d["residual_std"]), opt("drop_limit"),
                   opt("cut_limit"), opt("energy_limit"), ThrustParams.from_json(d.get("params", {})),
                   {k: [float(v) for v in vs] for k, vs in d.get("extremes", {}).items()},
                   [str(f) for f in d.get("flights", [])], int(d.get("n_samples", 0)), opt("air_base"))


@dataclass(frozen=True)
class HealthyPart:
    """A flight and where its healthy part ends (None: all of it; a fault flight: before its onset)."""

    name: str
    flight: Flight
    until_ns: int | None = None


def gumbel_limit(extremes: Sequence[float], probability: float) -> float:
    """Value a new flight's extreme exceeds with ``probability`` under a Gumbel (maximum) distribution fitted
    by moments to ``extremes``; never below the largest of them."""
    x = np.asarray(extremes, float)
    beta = float(np.std(x, ddof=1)) * math.sqrt(6.0) / math.pi if len(x) > 1 else 0.0
    mu = float(np.mean(x)) - _EULER_GAMMA * beta
    return max(mu - beta * math.log(-math.log(1.0 - probability)), float(np.max(x)))


def _lstsq(xs: Sequence[np.ndarray], ys: Sequence[np.ndarray]) -> np.ndarray:
    beta, *_ = np.linalg.lstsq(np.vstack(xs), np.concatenate(ys), rcond=None)
    return beta


def drop_series(ts: ThrustSeries, coefficients: Sequence[float], params: ThrustParams) -> tuple[np.ndarray, ...]:
    """Residual ``r`` [m/s^2], its short mean, and ``drop`` (short mean minus the baseline; NaN until the
    baseline covers ``min_baseline_s``)."""
    r = np.where(ts.ok, ts.ax - ts.x @ np.asarray(coefficients, float), np.nan)
    short, *_ = trailing_time_mean(ts.time_ns, r, int(params.residual_window_s * 1e9))
    base, covered, _ = trailing_time_mean(ts.time_ns, r, int(params.baseline_window_s * 1e9),
                                          int(params.baseline_gap_s * 1e9))
    drop = np.where(covered >= params.min_baseline_s * 1e9, short - base, np.nan)
    return r, short, drop


def fit_thrust_model(parts: Sequence[HealthyPart], params: ThrustParams | None = None) -> ThrustModel:
    """Fit the normal model on the healthy parts of flights (:func:`training_data` of each, then
    :func:`fit_from_data`; the limits of the module doc).

    Raises
    ------
    StageError
        With fewer than ``params.min_flights`` healthy parts holding usable samples.
    """
    params = params or ThrustParams()
    end = np.iinfo(np.int64).max
    data = [training_data(p.flight, end if p.until_ns is None else p.until_ns, params) for p in parts]
    model = fit_from_data(data, params)
    if model is None:
        raise StageError(f"the thrust model needs at least {params.min_flights} healthy flights with /imu, "
                         f"/controls and /air_data; got {sum(1 for d in data if d and d.get('x'))}")
    return replace(model, flights=[p.name for p, d in zip(parts, data, strict=True) if d and d.get("x")])


# -- monitor ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ThrustAlarm:
    """An engine alarm: ``time_ns`` when the data up to then show it; ``start_ns`` where its evidence begins;
    ``kind`` :data:`THRUST_DEFICIT` or :data:`THROTTLE_CUT`; ``target`` always ``engine``."""

    time_ns: int
    target: str
    kind: str
    detail: str
    start_ns: int
    value: float
    limit: float


@dataclass
class ThrustMonitor:
    """Review series and alarms of the thrust monitor on one flight.

    ``time_ns`` (the ``/imu`` times): ``residual``, ``drop`` [m/s^2], ``energy_rate`` [W/kg]; ``drop_limit``
    [m/s^2] the calm-air limit (None: not judged) and ``air_scale`` [1] its rough-air factor per sample (the
    drop is judged against their product); ``cut``: the throttle evidence at the ``/controls`` times;
    ``cut_status`` why the throttle-cut evidence is or is not used.
    """

    time_ns: np.ndarray
    residual: np.ndarray
    drop: np.ndarray
    drop_limit: float | None
    air_scale: np.ndarray
    energy_rate: np.ndarray
    cut: CutSeries
    cut_status: str
    alarms: list[ThrustAlarm] = field(default_factory=list)

    def first_alarm(self) -> ThrustAlarm | None:
        return min(self.alarms, key=lambda a: a.time_ns) if self.alarms else None


def _crossings(bad: np.ndarray, rearm: np.ndarray) -> list[int]:
    """Indices where ``bad`` starts, counting a new start only after ``rearm`` was seen since the last one."""
    out, armed = [], True
    for i in range(len(bad)):
        if armed and bad[i]:
            out.append(i)
            armed = False
        elif not armed and rearm[i]:
            armed = True
    return out


def deficit_limit(model: ThrustModel, params: ThrustParams) -> float | None:
    """The thrust-deficit limit [m/s^2]: the model's healthy-data limit, never closer to 0 than
    ``-params.min_drop`` (None when the model has no limit)."""
    return None if model.drop_limit is None else min(model.drop_limit, -params.min_drop)


def thrust_monitor(flight: Flight, model: ThrustModel, params: ThrustParams | None = None) -> ThrustMonitor:
    """Series and engine alarms of ``flight`` under ``model`` (every value at t from data up to t); ``params``
    default to the settings the model was fitted with."""
    p = params or model.params
    ts = thrust_series(flight, p)
    r, short, drop = drop_series(ts, model.coefficients, p)
    cs = cut_series(flight, p)
    alarms: list[ThrustAlarm] = []
    lim = deficit_limit(model, p)
    scale = thrust_air.air_scale(thrust_air.air_level(ts.time_ns, short, p), model.air_base, p)
    if lim is not None:
        lim_t = lim * scale
        with np.errstate(invalid="ignore"):
            bad, rearm = drop < lim_t, drop > 0.5 * lim_t
        for i in _crossings(bad, rearm):
            t = int(ts.time_ns[i])
            rough = f", widened x{scale[i]:.2f} for rough air" if scale[i] > 1.0 else ""
            alarms.append(ThrustAlarm(t, TARGET, THRUST_DEFICIT, (
                f"thrust residual {drop[i]:+.2f} m/s^2 against the flight's own level (limit {lim_t[i]:+.2f}"
                f"{rough}) at throttle {ts.throttle[i]:.2f}, airspeed {ts.airspeed[i]:.1f} m/s"),
                t - int(p.residual_window_s * 1e9), float(drop[i]), float(lim_t[i])))
    if not np.isfinite(cs.energy_change).any():
        status = "not used: no autopilot targets (/autopilot/targets) in the log"
    elif model.cut_limit is None or model.energy_limit is None:
        status = "not used: the model has no throttle-cut limits (fitted without autopilot targets)"
    else:
        status = "used"
        with np.errstate(invalid="ignore"):
            idle = cs.throttle <= p.idle_throttle
            bad = cs.complete & idle & (cs.depth > model.cut_limit) & (cs.energy_change >= model.energy_limit)
        for i in _crossings(bad, ~idle):
            t = int(cs.time_ns[i])
            alarms.append(ThrustAlarm(t, TARGET, THROTTLE_CUT, (
                f"throttle fell {cs.fall[i]:.2f} to idle within {p.cut_window_s:g} s (cut depth {cs.depth[i]:.2f}, "
                f"limit {model.cut_limit:.2f}) "
                f"while the autopilot's energy error changed {cs.energy_change[i]:+.0f} J/kg (a cut is explained "
                f"below {model.energy_limit:+.0f}); energy error {cs.energy_error[i]:+.0f} J/kg"),
                t - int(p.cut_window_s * 1e9), float(cs.depth[i]), float(model.cut_limit)))
    alarms.sort(key=lambda a: a.time_ns)
    return ThrustMonitor(ts.time_ns, r, drop, lim, scale, ts.energy_rate, cs, status, alarms)


# -- as a monitor of the detect stage ----------------------------------------------------------------------

#: The thrust-deficit inputs a reference keeps per healthy flight are sampled at this rate [Hz]: the drop
#: is a 2-s mean, so 5 Hz loses nothing of its minimum worth keeping, and a reference stays small.
STORE_HZ = 5.0
#: The short means the rough-air level is computed from are kept at this rate [Hz] (a 2-s mean: 1 Hz keeps
#: its scatter over the 30-s baseline window).
AIR_STORE_HZ = 1.0


def training_data(flight: Flight, until_ns: int, params: ThrustParams | None = None) -> dict:
    """One flight's contribution to the normal model from its healthy part (up to ``until_ns``).

    ``drop`` is linear in the coefficients (``drop = d_ax - D_x beta``, the trailing means of ``a_x`` and of
    each regressor minus their baselines), so the flight keeps ``d_ax`` and ``D_x`` (at :data:`STORE_HZ`) to
    be judged under any model fitted without it, the regressors and ``a_x`` themselves for the fit, the
    short means ``s`` of ``a_x`` and the regressors (at :data:`AIR_STORE_HZ`, for the rough-air level under any
    model) with their times ``s_t`` [s], and the extremes of the model-free throttle-cut
    statistics. {} without the channels the monitor needs.
    """
    params = params or ThrustParams()
    if not all(flight.has(t) for t in (names.IMU, names.CONTROLS, names.AIR_DATA)):
        return {}
    try:
        ts = thrust_series(flight, params)
    except (KeyError, StageError):
        return {}
    keep = ts.ok & (ts.time_ns <= until_ns)
    if keep.sum() < 10:
        return {}
    short = int(params.residual_window_s * 1e9)
    base_w, gap = int(params.baseline_window_s * 1e9), int(params.baseline_gap_s * 1e9)
    cols = np.column_stack([ts.ax, ts.x])
    d, sm = np.empty_like(cols), np.empty_like(cols)
    covered = None
    for j in range(cols.shape[1]):
        v = np.where(ts.ok, cols[:, j], np.nan)
        sm[:, j], *_ = trailing_time_mean(ts.time_ns, v, short)
        b, cov, _ = trailing_time_mean(ts.time_ns, v, base_w, gap)
        d[:, j] = sm[:, j] - b
        covered = cov
    defined = keep & (covered >= params.min_baseline_s * 1e9) & np.all(np.isfinite(d), axis=1)
    dt = max(float(np.median(np.diff(ts.time_ns))) * 1e-9, 1e-6) if len(ts.time_ns) > 1 else 1.0
    step = max(1, int(round(1.0 / (STORE_HZ * dt))))
    fit_idx = np.flatnonzero(keep)[::step]
    drop_idx = np.flatnonzero(defined)[::step]
    air_idx = np.flatnonzero(keep & np.all(np.isfinite(sm), axis=1))[::max(1, int(round(1.0 / (AIR_STORE_HZ * dt))))]

    cs = cut_series(flight, params)
    h = cs.complete & (cs.time_ns <= until_ns)
    out = {"x": np.round(ts.x[fit_idx], 6).tolist(), "ax": np.round(ts.ax[fit_idx], 6).tolist(),
           "d": np.round(d[drop_idx], 6).tolist(),
           "s": np.round(sm[air_idx], 6).tolist(),
           "s_t": np.round((ts.time_ns[air_idx] - ts.time_ns[0]) * 1e-9, 3).tolist(),
           "cut_depth_max": float(np.nanmax(cs.depth[h])) if h.any() else None,
           "energy_change_min": float(np.nanmin(cs.energy_change[h])) if np.isfinite(cs.energy_change[h]).any()
           else None}
    return out


def _air(d: Mapping, b: np.ndarray, params: ThrustParams) -> np.ndarray | None:
    """A flight's rough-air level at its ``s`` rows under coefficients ``b`` (None: stored without them)."""
    if not d.get("s"):
        return None
    sm = np.asarray(d["s"], float)
    t_s = np.round(np.asarray(d["s_t"], float) * 1e9).astype(np.int64)
    return thrust_air.air_level(t_s, sm[:, 0] - sm[:, 1:] @ b, params)


def fit_from_data(data: Sequence[Mapping], params: ThrustParams | None = None) -> ThrustModel | None:
    """The normal model from the flights' training data (:func:`training_data`), with the limits of the
    module doc (each flight's extreme under a model fitted without it) and the healthy flights' air level
    (:mod:`.thrust_air`); None with too few flights."""
    params = params or ThrustParams()
    data = [d for d in data if d and d.get("x")]
    if len(data) < params.min_flights:
        return None
    xs = [np.asarray(d["x"], float) for d in data]
    ys = [np.asarray(d["ax"], float) for d in data]
    beta = _lstsq(xs, ys)
    resid = np.concatenate(ys) - np.vstack(xs) @ beta
    drops, airs = [], []
    for i, d in enumerate(data):
        if not d.get("d"):
            continue
        b_i = _lstsq([x for j, x in enumerate(xs) if j != i], [y for j, y in enumerate(ys) if j != i])
        m = np.asarray(d["d"], float)
        drops.append(-float(np.min(m[:, 0] - m[:, 1:] @ b_i)))
        airs.append(_air(d, b_i, params))
    base = thrust_air.air_base(airs) if airs and all(a is not None for a in airs) else None
    falls = [float(d["cut_depth_max"]) for d in data if d.get("cut_depth_max") is not None]
    energy = [-float(d["energy_change_min"]) for d in data if d.get("energy_change_min") is not None]
    p_fa = params.false_alarm_probability

    def limit(ext: list[float], sign: float) -> float | None:
        return sign * gumbel_limit(ext, p_fa) if len(ext) >= params.min_flights else None

    return ThrustModel([float(b) for b in beta], float(np.std(resid)), limit(drops, -1.0), limit(falls, 1.0),
                       limit(energy, -1.0), params,
                       {"drop": [-v for v in drops], "cut_depth": falls, "energy_change": [-v for v in energy]},
                       [f"flight {i}" for i in range(len(data))], int(sum(len(y) for y in ys)), base)


REVIEW_HZ = 10.0
REVIEW_TOPIC = names.FDI_THRUST  # message type ThrustEvidence, registered by jobs/fdi_channels.py


def review_channel(mon: ThrustMonitor, model: ThrustModel) -> Channel:
    """``/fdi/thrust``: the evidence series at up to :data:`REVIEW_HZ` (schemas/msg/ThrustEvidence.msg)."""
    t = mon.time_ns
    step = max(1, int(round(1.0 / (REVIEW_HZ * max(float(np.median(np.diff(t))) * 1e-9, 1e-6))))) if len(t) > 1 else 1
    idx = np.arange(0, len(t), step)
    ts = t[idx]
    cut = mon.cut

    def held(v: np.ndarray) -> np.ndarray:
        return _hold(cut.time_ns, v, ts)

    def lim(x: float | None) -> np.ndarray:
        return np.full(len(ts), np.nan if x is None else float(x))

    return Channel(REVIEW_TOPIC, "ThrustEvidence", ts, {
        "throttle": held(cut.throttle), "residual": mon.residual[idx], "drop": mon.drop[idx],
        "drop_limit": lim(mon.drop_limit) * mon.air_scale[idx], "energy_rate": mon.energy_rate[idx],
        "cut_depth": held(cut.depth),
        "cut_limit": lim(model.cut_limit), "energy_change": held(cut.energy_change)})


def alarms(flight: Flight, model: ThrustModel, params: ThrustParams | None = None, channels: list | None = None):
    """The monitor's alarms as detect-stage alarms (``source = thrust_monitor``); none without the channels.
    ``params``: the detect stage's ``[thrust]`` settings (default: the model's); ``channels``: gets the
    review channel :func:`review_channel`."""
    from durumi_fdi.fdi.evidence import Alarm

    if not all(flight.has(t) for t in (names.IMU, names.CONTROLS, names.AIR_DATA)):
        return []
    mon = thrust_monitor(flight, model, params)
    if channels is not None:
        channels.append(review_channel(mon, model))
    return [Alarm(a.time_ns, a.target, "thrust_monitor", a.kind, a.detail, a.start_ns) for a in mon.alarms]


def _register() -> None:
    from durumi_fdi.fdi.refderive import register_monitor

    register_monitor("thrust")(fit_from_data)


_register()
