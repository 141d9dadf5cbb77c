"""The signals of one window on one uniform time grid, from the canonical channels of a flight.

Logs are multi-rate (ALFA: 10 Hz gyros, 3 Hz servos; the simulator: everything at 50 Hz). The estimator
needs every signal at the same instants with a constant interval, so each field is linearly interpolated
onto a grid at the IMU rate (or ``rate_hz``) spanning the IMU samples inside the window. Where the sources
already share the grid (simulated logs) the values are taken as they are. NaN samples are dropped before
interpolation; a field with no finite sample in the window is reported missing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from durumi_fdi import names
from durumi_fdi.flight import Channel, Flight

#: field -> topic, for the fields the estimator reads.
FIELDS: dict[str, str] = {
    "airspeed": names.AIR_DATA, "alpha": names.AIR_DATA, "beta": names.AIR_DATA, "qbar": names.AIR_DATA,
    "density": names.AIR_DATA,
    "p": names.IMU, "q": names.IMU, "r": names.IMU, "ax": names.IMU, "ay": names.IMU, "az": names.IMU,
    "roll": names.ATTITUDE, "pitch": names.ATTITUDE,
    **{a: names.CONTROLS for a in names.ACTUATORS},
    "throttle": names.CONTROLS,
}

#: Fields without which no model can run.
REQUIRED = ("airspeed", "alpha", "p", "q", "r", "az", "elevator_left", "elevator_right")

#: ISA sea-level density [kg/m^3], used when a log has neither qbar nor density.
RHO0 = 1.225


@dataclass
class WindowSignals:
    """Signals of one window on a uniform grid.

    Attributes
    ----------
    t0_ns
        Time of the first grid point [ns].
    dt
        Grid interval [s].
    data
        Field -> samples: the canonical fields of :data:`FIELDS` that exist, plus the commanded
        ``de`` (mean elevator), ``da`` (aileron per the aircraft's signs) and ``dr`` (mean rudder) [rad].
    missing
        Fields with no finite sample in the window.
    source_rates
        Topic -> median sample rate of the source channel [Hz].
    """

    t0_ns: int
    dt: float
    data: dict[str, np.ndarray]
    missing: tuple[str, ...] = ()
    source_rates: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(next(iter(self.data.values()))) if self.data else 0

    @property
    def duration_s(self) -> float:
        return max(len(self) - 1, 0) * self.dt

    def time_ns(self) -> np.ndarray:
        """Grid times [ns]."""
        return self.t0_ns + np.round(np.arange(len(self)) * self.dt * 1e9).astype(np.int64)


def extract(flight: Flight, start_ns: int, end_ns: int, aileron_signs: tuple[float, float] = (1.0, -1.0),
            rate_hz: float | None = None, max_rate_hz: float = 100.0) -> WindowSignals:
    """Resample the window ``start_ns <= t < end_ns`` of ``flight`` onto one uniform grid.

    The grid interval is that of the IMU (or ``1/rate_hz``), capped at ``max_rate_hz``. Topics that are absent
    make their fields missing; the caller decides what that means (see :data:`REQUIRED`).
    """
    rates: dict[str, float] = {}
    chans: dict[str, Channel] = {}
    for topic in set(FIELDS.values()):
        if flight.has(topic):
            ch = flight.channel(topic).slice_time(start_ns, end_ns)
            chans[topic] = ch
            rates[topic] = ch.rate_hz()
    imu = chans.get(names.IMU)
    if imu is None or len(imu) < 2:
        return WindowSignals(int(start_ns), 0.0, {}, tuple(FIELDS), rates)
    rate = rate_hz or min(rates[names.IMU], max_rate_hz)
    dt = 1.0 / rate
    t_imu = imu.time_ns
    span_s = (t_imu[-1] - t_imu[0]) * 1e-9
    n = int(np.floor(span_s / dt + 1e-6)) + 1
    grid_ns = t_imu[0] + np.round(np.arange(n) * dt * 1e9).astype(np.int64)
    data: dict[str, np.ndarray] = {}
    missing: list[str] = []
    for name, topic in FIELDS.items():
        ch = chans.get(topic)
        if ch is None or name not in ch.fields or len(ch) == 0:
            missing.append(name)
            continue
        v = _on_grid(ch.time_ns, np.asarray(ch.fields[name], dtype=np.float64), grid_ns)
        if v is None:
            missing.append(name)
        else:
            data[name] = v
    if "qbar" not in data and "airspeed" in data:
        rho = data.get("density", np.full(n, RHO0))
        data["qbar"] = 0.5 * rho * data["airspeed"] ** 2
        missing = [m for m in missing if m != "qbar"]
    if "elevator_left" in data and "elevator_right" in data:
        data["de"] = 0.5 * (data["elevator_left"] + data["elevator_right"])
    if "aileron_left" in data and "aileron_right" in data:
        sl, sr = aileron_signs
        data["da"] = 0.5 * (sl * data["aileron_left"] + sr * data["aileron_right"])
    if "rudder_left" in data and "rudder_right" in data:
        data["dr"] = 0.5 * (data["rudder_left"] + data["rudder_right"])
    return WindowSignals(int(grid_ns[0]), dt, data, tuple(missing), rates)


def _on_grid(t_ns: np.ndarray, v: np.ndarray, grid_ns: np.ndarray) -> np.ndarray | None:
    """``v`` at ``grid_ns``: as is when the times coincide, else linear interpolation of the finite samples
    (held constant beyond the ends)."""
    if len(t_ns) == len(grid_ns) and np.array_equal(t_ns, grid_ns) and np.all(np.isfinite(v)):
        return v.copy()
    ok = np.isfinite(v)
    if not np.any(ok):
        return None
    t = (t_ns[ok] - grid_ns[0]) * 1e-9
    return np.interp((grid_ns - grid_ns[0]) * 1e-9, t, v[ok])
