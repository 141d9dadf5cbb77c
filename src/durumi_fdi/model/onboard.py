"""The paper's Fig. 4 loop on board the simulated FCC (``durumi-fdi simulate ... --onboard-fdi``).

"The FCC periodically checks the measured trim value against the reference value in a steady-state level
flight. If the measured value is considerably different from the error limit, the FCC applies the control
input for the real-time parameter estimation" -- then isolates and reads the stuck position. Every FCC cycle
:class:`OnboardFdi` records what the DAQ logs (the measured states, its own commands) and runs:

1. **Trim check** (``pipeline/onboard.toml [trim_check]``): in level flight -- bank within ``max_bank_deg`` --
   every ``check_period_s`` over the trailing ``trim_window_s`` of its commands, with the library's
   :func:`~durumi_fdi.fdi.trim_monitor.check_trim` against the reference's normal trim model at the measured
   dynamic pressure and ``detect.toml``'s limits. The two axes are apart, as the autopilot opens them:
   longitudinal (elevator) and lateral (aileron, rudder); an axis is checked when it has not been excited (card
   or onboard) for ``settle_s``. A newly flagged surface is an **alarm**.
2. **Excitation** (``[excitation]``): ``start_delay_s`` after the alarm, a multisine on its axis (elevator;
   aileron + rudder), each amplitude cut so that the commands of the last trim window plus the amplitude stay
   ``limit_margin_deg`` inside every commanded half's end stop; the autopilot opens that axis as for the card
   (the schedule's excitation flags); card windows of that axis that would overlap it are dropped. The other
   axis is still checked, and its own alarm starts its own excitation at once.
3. **Real-time estimation**: the streaming estimator (:class:`~durumi_fdi.estimate.streaming.StreamingEstimator`)
   on the window from ``trim_lead_s`` before the input, re-solved every ``stream_interval_s``.
4. **Decision** after each alarm and every re-solve: :func:`~durumi_fdi.fdi.decide.detect_flight` on what the
   FCC has -- the alarms' trim observations, its latest trim of each axis, its own excitations' estimates (all
   after the first alarm, so no older evidence needs dropping) -- with ``detect.toml``'s parameters; the stuck
   angle from the trim table (:mod:`durumi_fdi.fdi.stuck`). After an excitation the checks of its axis resume
   and refine the stuck angle every ``trim_update_s`` from the stretch since the settle when it is steady (the
   segmenter's climb-rate and airspeed-scatter limits); an excitation without an isolated decision is repeated
   (``max_attempts``); a surface flagged later that the decision does not explain starts a new cycle.

What the FCC logs (:mod:`durumi_fdi.model.onboard_log`): per-sample state columns in the CSV log (``fcc_*``,
read by ingest into ``/fcc/fdi`` and ``/fcc/events``) and every event with its details in the truth
sidecar's ``onboard_fdi``. Nothing here draws random numbers: a flight stays bit-identical per seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from durumi_fdi.estimate.models import Geometry
from durumi_fdi.estimate.params import load_params as load_estimate_params
from durumi_fdi.estimate.streaming import StreamingEstimator
from durumi_fdi.estimate.types import EXCITATION, TRIM, Window, WindowEstimate
from durumi_fdi.fdi.decide import Decision, detect_flight
from durumi_fdi.fdi.params import DetectParams
from durumi_fdi.fdi.params import load_params as load_detect_params
from durumi_fdi.fdi.reference import Reference, load_reference
from durumi_fdi.fdi.trim_monitor import TrimObservation, check_trim, surface_commands
from durumi_fdi.model import onboard_log
from durumi_fdi.model.atmosphere import density_scalar
from durumi_fdi.model.excitation import Excitation, schedule_signals
from durumi_fdi.model.onboard_params import OnboardParams, load_onboard_params
from durumi_fdi.names import ACTUATORS
from durumi_fdi.segment.params import load_segment_params

#: The measured fields the FCC keeps (those the estimator reads, as ingest and ``extract`` give them).
FIELDS = ("airspeed", "alpha", "beta", "qbar", "density", "p", "q", "r", "ax", "ay", "az", "roll", "pitch",
          *ACTUATORS, "throttle")
AXIS_SURFACES = {"long": ("elevator",), "lat": ("aileron", "rudder")}
AXIS_OF = {s: a for a, surfaces in AXIS_SURFACES.items() for s in surfaces}
SURFACE_ACTUATORS = {"elevator": (0, 1), "aileron": (2, 3), "rudder": (4, 5)}


@dataclass(frozen=True)
class OnboardConfig:
    """What the onboard loop needs besides the flight: the reference library (path) and its parameters.
    ``trace``: keep every trim check's deviation in the truth sidecar (``onboard_fdi.checks``, for
    :mod:`durumi_fdi.model.onboard_scatter`; not written by ``simulate``)."""

    reference: str
    params: OnboardParams | None = None
    detect_params: DetectParams | None = None
    trace: bool = False

    def load(self) -> tuple[Reference, OnboardParams, DetectParams]:
        p = Path(self.reference)
        st = p.stat() if p.is_file() else None
        ref = _reference(str(p), st.st_mtime_ns if st else 0, st.st_size if st else 0)
        return ref, self.params or load_onboard_params(), self.detect_params or load_detect_params()


@lru_cache(maxsize=2)
def _reference(path: str, mtime_ns: int, size: int) -> Reference:
    return load_reference(path)


@dataclass
class Event:
    """One step of the loop: ``kind`` is ``alarm``, ``excitation_start``, ``excitation_end``, ``decision``,
    ``excitation_skipped`` or ``card_window_dropped``; ``time_ns`` when the FCC knew it."""

    time_ns: int
    kind: str
    target: str
    detail: str
    decision: Decision | None = None

    def to_json(self, t0_ns: int) -> dict[str, Any]:
        out: dict[str, Any] = {"time_s": round((self.time_ns - t0_ns) * 1e-9, 4), "kind": self.kind,
                               "target": self.target, "detail": self.detail}
        d = self.decision
        if d is not None:
            out.update(decision=d.decision, status=d.status, fault_class=d.fault_class, condition=d.condition,
                       stuck_deg={s: round(math.degrees(a), 3) for s, a in d.stuck.items() if math.isfinite(a)},
                       confidence=round(d.confidence, 4), evidence=d.evidence)
        return out


@dataclass
class _Run:
    """One onboard excitation being flown on one axis, with its streaming estimator."""

    axis: str
    exc: Excitation
    k1: int  # first sample after the input
    stream: StreamingEstimator
    fed: int  # next sample to push
    current: WindowEstimate | None = None  # the latest usable re-solve


class OnboardFdi:
    """The FCC's Fig. 4 loop, stepped once per FCC cycle by the simulator (module doc).

    The two axes are handled apart -- longitudinal (elevator) and lateral (aileron + rudder), as the autopilot
    opens them -- so a surface of one axis is still checked while the other is excited, and an alarm on the
    other axis starts its own excitation at once.
    """

    def __init__(self, cfg: OnboardConfig, aircraft: Any, plan: Any, t_daq: np.ndarray,
                 errors: dict[str, np.ndarray]):
        self.ref, self.p, self.dp = cfg.load()
        self.cfg = cfg
        self.ep = load_estimate_params(profile="simulated")
        self.geo = Geometry.from_aircraft(aircraft)
        self.t = t_daq
        self.t_ns = np.round(t_daq * 1e9).astype(np.int64)
        self.dt = float(t_daq[1] - t_daq[0]) if len(t_daq) > 1 else 0.02
        self.dt_ns = int(round(self.dt * 1e9))
        self.n = len(t_daq)
        self.errors = errors
        self.plan = plan
        self.windows: list[Excitation] = list(plan.excitations)  # what the FCC flies (card and its own)
        self.onboard: list[Excitation] = []
        self.dropped: list[Excitation] = []
        self.limits = [(aircraft.actuators[a].min_rad, aircraft.actuators[a].max_rad) for a in ACTUATORS]
        self.trim_limits = check_floors(self.p, self.dp)
        self.buf = {f: np.full(self.n, np.nan) for f in FIELDS}
        self.vd = np.full(self.n, np.nan)  # climb rate, down + [m/s]: steadiness of the stuck-angle reading
        seg = load_segment_params(profile="simulated")
        self.max_climb, self.max_airspeed_std = seg.max_climb_rate, seg.max_airspeed_std
        self.v_cmd = float(plan.airspeed if plan.airspeed is not None else (aircraft.cruise_airspeed or 22.0))
        self.state = onboard_log.empty_state(self.n)
        steps = self._steps
        self.n_win, self.every_check = steps(self.p.trim_window_s), max(1, steps(self.p.check_period_s))
        self.n_settle, self.n_delay = steps(self.p.settle_s), max(1, steps(self.p.start_delay_s))
        self.n_lead = max(1, steps(self.ep.trim_lead_s))
        self.n_trim_update = steps(self.p.trim_update_s)
        self.every_solve = max(1, steps(self.ep.stream_interval_s))
        self.events: list[Event] = []
        self.alarmed: dict[str, TrimObservation] = {}  # surface -> the observation that flagged it first
        self.latest: dict[str, TrimObservation] = {}  # axis -> its latest steady trim (decisions, stuck angles)
        self.runs: dict[str, _Run] = {}
        self.start_k: dict[str, int] = {}
        self.attempts = dict.fromkeys(AXIS_SURFACES, 0)
        self.retry: set[str] = set()  # axes whose excitation ended without an isolated decision
        self.estimates: list[WindowEstimate] = []
        self.decision: Decision | None = None  # the latest decision
        self.logged: Decision | None = None  # the latest decision event (what the state columns show)
        self.last_busy = dict.fromkeys(AXIS_SURFACES, -10 ** 9)
        self.last_trim_decision = -10 ** 9
        self.cur = {"alarm": 0, "excitation": 0}
        self.margin: dict[str, float] = {}
        self.trace: dict[str, list[tuple[float, float]]] | None = {} if cfg.trace else None

    def _steps(self, seconds: float) -> int:
        return int(round(seconds / self.dt))

    # -- the simulator's hooks ----------------------------------------------------------------------
    def attach(self, ex_e: list, ex_a: list, ex_r: list, long_l: list, lat_l: list) -> None:
        """The schedule the loop may change from the next cycle on (the simulator's per-sample lists)."""
        self.ex = {"elevator": ex_e, "aileron": ex_a, "rudder": ex_r}
        self.flags = {"long": long_l, "lat": lat_l}

    def step(self, k: int, x: Any, out: Any, roll: float, pitch: float, altitude: float, vd: float, cmds: tuple,
             throttle: float) -> None:
        """One FCC cycle: record the measurements (true + the DAQ's errors) and commands of sample ``k``,
        then run the loop."""
        e, b = self.errors, self.buf
        v = out[16] + e["airspeed"][k]
        rho = density_scalar(altitude - e["down"][k])
        b["airspeed"][k], b["density"][k], b["qbar"][k] = v, rho, 0.5 * rho * v * v
        b["alpha"][k], b["beta"][k] = out[17] + e["alpha"][k], out[18] + e["beta"][k]
        b["p"][k], b["q"][k], b["r"][k] = x[3] + e["p"][k], x[4] + e["q"][k], x[5] + e["r"][k]
        b["ax"][k], b["ay"][k], b["az"][k] = out[13] + e["ax"][k], out[14] + e["ay"][k], out[15] + e["az"][k]
        b["roll"][k], b["pitch"][k] = roll + e["roll"][k], pitch + e["pitch"][k]
        self.vd[k] = vd + e["vd"][k]
        for j, a in enumerate(ACTUATORS):
            b[a][k] = cmds[j]
        b["throttle"][k] = throttle
        for axis, flags in self.flags.items():
            if flags[k]:
                self.last_busy[axis] = k
        for run in list(self.runs.values()):
            self._stream(run, k)
        for axis, ks in list(self.start_k.items()):
            if k + 1 == ks:
                self._start(axis, ks)
        if k % self.every_check == 0 and k + 1 >= self.n_win:
            self._check(k)
        t = self.t[k]
        self.cur["excitation"] = sum(onboard_log.SURFACE_BITS[s] for w in self.onboard if w.start_s <= t < w.end_s
                                     for s in w.surfaces)
        onboard_log.record(self.state, k, self.cur, self.logged)

    def finish(self, columns: dict[str, np.ndarray], units: dict[str, str], truth: dict) -> None:
        """Add the state columns to the log and the events, windows and settings to the truth sidecar."""
        from durumi_fdi.model.simulate import trim_windows

        for name, (values, unit) in onboard_log.columns(self.state).items():
            columns[name], units[name] = values, unit
        flown = replace(self.plan, excitations=tuple(sorted(self.windows, key=lambda w: w.start_s)))
        wins = trim_windows(flown, tuple(self.plan.faults)) + [
            dict(w.to_json(), source="onboard" if w in self.onboard else "card") for w in flown.excitations]
        truth["windows"] = sorted(wins, key=lambda w: (w["start_s"], w["kind"]))
        truth["onboard_fdi"] = {
            "reference": str(self.cfg.reference), "reference_digest": self.ref.digest,
            "params": self.p.to_dict(), "events": [ev.to_json(int(self.t_ns[0])) for ev in self.events],
            "dropped_card_windows": [w.to_json() for w in self.dropped],
            "max_deviation_ratio": {s: round(v, 4) for s, v in self.margin.items()},
            "limit_floor_deg": {s: round(math.degrees(v), 4) for s, v in self.trim_limits.items()},
        }
        if self.trace is not None:
            truth["onboard_fdi"]["checks"] = self.trace

    # -- trim check -----------------------------------------------------------------------------------
    def _observation(self, k0: int, k1: int, surfaces: tuple[str, ...]) -> TrimObservation:
        b = self.buf
        cmds = surface_commands({a: b[a][k0:k1] for a in ACTUATORS}, self.dp.aileron_sign)
        win = Window(int(self.t_ns[k0]), int(self.t_ns[k1 - 1]) + self.dt_ns, TRIM, "none", {})
        return TrimObservation(win, {s: float(np.mean(cmds[s])) for s in surfaces},
                               {s: float(np.std(cmds[s])) for s in surfaces}, float(np.mean(b["alpha"][k0:k1])),
                               float(np.mean(b["airspeed"][k0:k1])), float(np.mean(b["qbar"][k0:k1])))

    def _free(self, k0: int) -> list[str]:
        """Axes that can be checked over samples from ``k0``: not excited, not about to be, settled."""
        return [a for a in AXIS_SURFACES if a not in self.runs and a not in self.start_k
                and k0 - self.last_busy[a] > self.n_settle]

    def _level(self, k0: int, k1: int) -> bool:
        return bool(np.max(np.abs(self.buf["roll"][k0:k1])) <= math.radians(self.p.max_bank_deg))

    def _steady(self, k0: int, k1: int) -> bool:
        """Steady level flight at the test airspeed: climb rate within the segmenter's trim-window limit,
        airspeed within its scatter limit of the airspeed hold's command (the hold has recovered)."""
        v = self.buf["airspeed"][k0:k1]
        return bool(abs(np.mean(self.vd[k0:k1])) <= self.max_climb and np.std(v) <= self.max_airspeed_std
                    and abs(np.mean(v) - self.v_cmd) <= self.max_airspeed_std)

    def _check(self, k: int) -> None:
        k0 = k + 1 - self.n_win
        free = self._free(k0)
        if not free or not self._level(k0, k + 1):
            return
        obs = self._observation(k0, k + 1, tuple(s for a in free for s in AXIS_SURFACES[a]))
        checks = check_trim(obs, self.ref.trim, self.trim_limits, self.dp.trim_k_sigma, self.dp.trim_correlation_s)
        if not self.alarmed:
            for c in checks:  # the healthy margin: how close the checks came to the limit before any alarm
                self.margin[c.surface] = max(self.margin.get(c.surface, 0.0), abs(c.deviation) / c.limit)
                if self.trace is not None:
                    self.trace.setdefault(c.surface, []).append((float(self.t[k]), c.deviation))
        explained = set(_surfaces(self.decision.fault_class)) if self.decision and \
            self.decision.status == "isolated" else set()
        new = [c for c in checks if c.flagged and c.surface not in self.alarmed]
        for c in new:
            self.alarmed[c.surface] = obs
            self.cur["alarm"] |= onboard_log.SURFACE_BITS[c.surface]
            self.events.append(Event(obs.window.end_ns, "alarm", c.surface,
                                     f"{c.surface} trim {math.degrees(c.trim):+.2f} deg vs reference "
                                     f"{math.degrees(c.reference):+.2f} deg exceeds the limit "
                                     f"{math.degrees(c.limit):.2f} deg ({self.p.trim_window_s:g}-s window)"))
        axes = {AXIS_OF[c.surface] for c in new if c.surface not in explained}
        if new:
            self.last_trim_decision = k
            self._decide(obs.window.end_ns)
        for a in axes:
            self.attempts[a] = 0
            self._schedule(a, k + self.n_delay)
        if (not new and self.estimates and not self.start_k and self.decision is not None
                and k - self.last_trim_decision >= self.n_trim_update):
            self.last_trim_decision = k
            # the stuck angle from the longest steady stretch up to trim_update_s: a settled, quieter trim
            kl = max([k + 1 - self.n_trim_update] + [self.last_busy[a] + self.n_settle + 1 for a in free])
            if self._level(kl, k + 1) and self._steady(kl, k + 1):
                long_obs = self._observation(kl, k + 1, tuple(obs.trims))
                for a in free:
                    self.latest[a] = long_obs
            self._decide(obs.window.end_ns)
            for a in sorted(self.retry & set(free)):
                self.retry.discard(a)
                if self.decision.status != "isolated" and self.attempts[a] < self.p.max_attempts:
                    self._schedule(a, k + self.n_delay)

    # -- excitation -----------------------------------------------------------------------------------
    def _schedule(self, axis: str, k_start: int) -> None:
        """Plan an excitation of ``axis`` from ``k_start``; drop the card windows of that axis it would overlap
        (they have not started: the axis was being checked)."""
        if k_start + self._steps(self.p.duration_s) > self.n:
            return
        self.start_k[axis] = k_start
        t0 = self.t[k_start]
        t1 = t0 + self.p.duration_s + self.p.settle_s
        for w in [w for w in self.windows if w not in self.onboard and set(w.surfaces) & set(AXIS_SURFACES[axis])
                  and w.start_s > self.t[k_start - 1] and w.start_s < t1 and w.end_s > t0 - self.p.settle_s]:
            self.windows.remove(w)
            self.dropped.append(w)
            self._rebuild(w)
            self.events.append(Event(int(self.t_ns[k_start - 1]), "card_window_dropped", w.surface_label,
                                     f"card window {w.start_s:g}-{w.end_s:g} s gives way to the onboard excitation"))

    def _start(self, axis: str, ks: int) -> None:
        del self.start_k[axis]
        # the room to the end stops from the extreme commands of the last trim window: the trim may still move
        k0 = max(0, ks - self.n_win)
        cmds = [self.buf[a][k0:ks] for a in ACTUATORS]
        surfaces, amps, notes = [], [], []
        for s in AXIS_SURFACES[axis]:
            room = min(min(hi - float(np.max(cmds[j])), float(np.min(cmds[j])) - lo)
                       for j in SURFACE_ACTUATORS[s] for lo, hi in [self.limits[j]])
            amp = min(self.p.amplitude_deg[s], math.degrees(room) - self.p.limit_margin_deg)
            if amp < self.p.min_amplitude_deg:
                notes.append(f"{s}: {math.degrees(room):.1f} deg to its end stop leaves {amp:.1f} deg")
                continue
            surfaces.append(s)
            amps.append(round(amp, 3))
        t_ns = int(self.t_ns[ks])
        if not surfaces:
            self.events.append(Event(t_ns, "excitation_skipped", "+".join(AXIS_SURFACES[axis]), "; ".join(notes)))
            return
        exc = Excitation(tuple(surfaces), self.p.input, float(self.t[ks]), self.p.duration_s, tuple(amps),
                         self.p.band_hz)
        self.windows.append(exc)
        self.onboard.append(exc)
        self._rebuild(exc)
        self.attempts[axis] += 1
        k1 = min(self.n, ks + self._steps(self.p.duration_s))
        kl = max(0, ks - self.n_lead)
        win = Window(int(self.t_ns[kl]), int(self.t_ns[k1 - 1]) + self.dt_ns, EXCITATION, exc.surface_label, {})
        self.runs[axis] = _Run(axis, exc, k1, StreamingEstimator(win, self.geo, self.ep, self.dt, int(self.t_ns[kl])),
                               kl)
        detail = ", ".join(f"{s} {a:g} deg" for s, a in zip(surfaces, amps, strict=True))
        self.events.append(Event(t_ns, "excitation_start", exc.surface_label,
                                 f"{self.p.input} {self.p.duration_s:g} s, {detail} (attempt {self.attempts[axis]})"
                                 + (f"; not excited: {'; '.join(notes)}" if notes else "")))

    def _rebuild(self, w: Excitation) -> None:
        """Recompute the schedule's signals and axis flags over ``w``'s span from the windows flown."""
        k0 = int(np.searchsorted(self.t, w.start_s - 1e-9))
        k1 = int(np.searchsorted(self.t, w.end_s - 1e-9))
        t = self.t[k0:k1]
        sig = schedule_signals(self.windows, t)
        on = {a: np.zeros(len(t), dtype=bool) for a in AXIS_SURFACES}
        for x in self.windows:
            inside = (t >= x.start_s) & (t < x.end_s)
            for a, surfaces in AXIS_SURFACES.items():
                if set(x.surfaces) & set(surfaces):
                    on[a] |= inside
        for s, lst in self.ex.items():
            lst[k0:k1] = sig[s].tolist()
        for a, flags in self.flags.items():
            flags[k0:k1] = on[a].tolist()

    # -- real-time estimation and decision --------------------------------------------------------------
    def _signals(self, k0: int, k1: int) -> dict[str, np.ndarray]:
        b = self.buf
        data = {f: b[f][k0:k1] for f in FIELDS}
        sl, sr = self.geo.aileron_signs
        data["de"] = 0.5 * (data["elevator_left"] + data["elevator_right"])
        data["da"] = 0.5 * (sl * data["aileron_left"] + sr * data["aileron_right"])
        data["dr"] = 0.5 * (data["rudder_left"] + data["rudder_right"])
        return data

    def _stream(self, run: _Run, k: int) -> None:
        last = k == run.k1 - 1
        if k + 1 - run.fed >= self.every_solve or last:
            for upd in run.stream.push(self._signals(run.fed, k + 1)):
                if upd.estimate.ok:
                    known = upd.time_ns + self.dt_ns
                    run.current = _own(upd.estimate, known)
                    self._decide(known)
            run.fed = k + 1
        if not last:
            return
        final = run.stream.finish().estimate
        del self.runs[run.axis]
        end_ns = final.window.end_ns
        self.events.append(Event(end_ns, "excitation_end", final.window.surface,
                                 f"estimate {final.status}" + (f" ({final.reason})" if final.reason else "")))
        if final.ok:
            self.estimates.append(_own(final, end_ns))
        self._decide(end_ns)
        self.last_trim_decision = -10 ** 9
        if self.decision is None or self.decision.status != "isolated":
            self.retry.add(run.axis)

    def _decide(self, t_ns: int) -> None:
        obs = {id(o): o for o in [*self.alarmed.values(), *self.latest.values()]}
        trims = sorted(obs.values(), key=lambda o: o.window.end_ns)
        ests = self.estimates + [r.current for r in self.runs.values() if r.current is not None]
        fd = detect_flight(sorted(ests, key=lambda e: e.window.end_ns), trims, self.ref, self.dp,
                           start_ns=int(self.t_ns[0]))
        d = replace(fd.final, time_ns=t_ns)
        if self.logged is None or onboard_log.decision_key(d) != onboard_log.decision_key(self.logged):
            self.events.append(Event(t_ns, "decision", d.surface, f"{d.decision}, {d.status}: {d.fault_class}, "
                                     f"condition {d.condition}", d))
            self.logged = d
        self.decision = d


def check_floors(p: OnboardParams, dp: DetectParams) -> dict[str, float]:
    """Per-surface floor of the onboard check's limit [rad]: ``detect.toml``'s floor raised to
    ``onboard.toml``'s (the level for its false-alarm rate per flight hour, :mod:`durumi_fdi.model.onboard_scatter`),
    so that the window's own small spread cannot shrink the limit below it."""
    out = {s: math.radians(v) for s, v in dp.trim_limit_deg.items()}
    for s, v in p.limit_floor_deg.items():
        out[s] = max(out.get(s, 0.0), math.radians(v))
    return out


def _own(e: WindowEstimate, known_ns: int) -> WindowEstimate:
    """An estimate as the decision takes it: known at ``known_ns``, without the lead second's trim (the FCC reads
    its trim from its own checks, the latest of which is newer)."""
    return replace(e, window=replace(e.window, end_ns=known_ns), trim={})


def _surfaces(fault_class: str) -> tuple[str, ...]:
    return tuple(p.removesuffix("_loss") for p in fault_class.split("+") if p and p not in ("normal",
                                                                                             "undetermined"))


def onboard_summary(truth: Mapping[str, Any]) -> dict[str, Any]:
    """Delays of one flight's onboard loop from its truth sidecar [s]: onset -> first alarm, onset -> first
    isolated decision (any class) and onset -> first isolated decision of the true class (None when none came
    after the onset); alarms before the onset; the last decision; the healthy margin of the trim checks."""
    from durumi_fdi.fdi import conditions

    ob = truth.get("onboard_fdi", {})
    events = ob.get("events", [])
    faults = truth.get("faults", [])
    onset = min((float(f.get("onset_s", 0.0)) for f in faults), default=None)
    true_class = conditions.join_class(f["actuator"].split("_")[0] + ("" if f["kind"] == "stuck" else "_loss")
                                       for f in faults)
    after = [e for e in events if onset is not None and e["time_s"] >= onset]
    alarms = [e for e in after if e["kind"] == "alarm"]
    isolated = [e for e in after if e["kind"] == "decision" and e.get("status") == "isolated"]
    right = [e for e in isolated if e["fault_class"] == true_class]
    decisions = [e for e in events if e["kind"] == "decision"]
    early = [e for e in events if e["kind"] == "alarm" and (onset is None or e["time_s"] < onset)]
    last = decisions[-1] if decisions else None

    def delay(es: list) -> float | None:
        return round(es[0]["time_s"] - onset, 3) if es and onset is not None else None

    return {
        "onset_s": onset, "true_class": true_class, "alarm_delay_s": delay(alarms),
        "isolated_delay_s": delay(isolated), "isolated_class": isolated[0]["fault_class"] if isolated else None,
        "decision_delay_s": delay(right), "early_alarms": len(early),
        "excitations": sum(e["kind"] == "excitation_start" for e in events),
        "final": {k: last[k] for k in ("status", "fault_class", "condition", "stuck_deg")} if last else None,
        "max_deviation_ratio": ob.get("max_deviation_ratio", {}),
    }
