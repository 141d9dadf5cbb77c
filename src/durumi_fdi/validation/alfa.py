"""The pipeline on the nine real ALFA flights, scored against their ground truth (``docs/alfa-results.md``).

Regenerate with ``python -m durumi_fdi.validation.alfa --out docs/alfa-results.md [--json]`` (a few
seconds). For every flight of ``shared/data/alfa/processed``:

1. read it (:mod:`durumi_fdi.logs.alfa`) and add the autopilot's attitude setpoint
   (``nav_info-roll/-pitch/-yaw`` ``commanded``, which the reader does not ingest) as
   :data:`~durumi_fdi.fdi.effectiveness.ATTITUDE_SETPOINT`;
2. run the designed-excitation pipeline as it stands -- segment and estimate with the ``real`` profiles,
   the trim monitor on the trim windows -- and record what it finds before and after the onset;
3. compute the normal-only FDI's evidence (:mod:`durumi_fdi.fdi.freeze`,
   :mod:`durumi_fdi.fdi.effectiveness`);
4. build the normal reference **leaving the flight out**: the other eight flights' normal parts (the whole
   no-failure flights, the fault flights up to their onset) -- the flight judged never contributes to its
   reference, not even with its own pre-onset part;
5. decide (:func:`durumi_fdi.fdi.monitor.decide_monitor`) and score against ``/labels`` (the
   ``failure_status`` topics) and ``fault_onsets.csv``.

Everything ALFA-specific is here (file layout, the setpoint topics, the truth's actuator names); the
detection itself is the general FDI code path.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from durumi_fdi import names
from durumi_fdi.estimate.types import Window, WindowEstimate
from durumi_fdi.fdi.effectiveness import (
    ATTITUDE_SETPOINT,
    FEATURES,
    EffectivenessEstimate,
    sliding_effectiveness,
    window_estimates,
    window_values,
)
from durumi_fdi.fdi.freeze import PAIRS, CommandMonitor, command_monitor
from durumi_fdi.fdi.groundtruth import flight_truth
from durumi_fdi.fdi.monitor import (
    MonitorDecision,
    MonitorParams,
    confirmation_points,
    decide_monitor,
    load_monitor_params,
)
from durumi_fdi.fdi.normal_reference import NormalReference, build_normal_reference
from durumi_fdi.fdi.trim_monitor import check_trim, fit_trim_model, trim_observations
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.jobs.estimate import estimate_flight
from durumi_fdi.jobs.segment import aileron_signs, segment_flight
from durumi_fdi.logs._canonical import SourceReport
from durumi_fdi.logs.alfa import find_sequence, read_alfa, read_topic_csv
from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.resources import aircraft_file

COMMAND = "python -m durumi_fdi.validation.alfa"
REPO = Path(__file__).resolve().parents[3]
DEFAULT_DATA = REPO.parent / "shared" / "data" / "alfa"
DEFAULT_OUT = REPO / "docs" / "alfa-results.md"
AIRCRAFT = "carbon_z_t28"
_NS = 1_000_000_000
#: The normal part of a fault flight ends this long before its labelled onset: the onset is the first
#: failure_status message (2 Hz), and rc-out of 17-55-30_1 already shows the fault 0.14 s before it.
ONSET_GUARD_S = 1.0


# -- flights ---------------------------------------------------------------------------------------------

@dataclass
class AlfaFlight:
    """One ALFA sequence read, with its truth: condition label, fault surface and actuators, onset."""

    name: str
    flight: Flight
    condition: str
    surface: str
    actuators: tuple[str, ...]
    stuck_rad: float
    onset_ns: int | None
    onset_csv_s: float | None = None

    @property
    def start_ns(self) -> int:
        return self.flight.start_ns

    @property
    def end_ns(self) -> int:
        return self.flight.end_ns

    @property
    def is_fault(self) -> bool:
        return self.onset_ns is not None

    def rel_s(self, t_ns: int | None) -> float:
        return math.nan if t_ns is None else (t_ns - self.start_ns) / _NS

    @property
    def normal_until_ns(self) -> int:
        """End of the flight's normal part as a reference may use it: :data:`ONSET_GUARD_S` before the onset,
        or the end of a no-failure flight."""
        return self.onset_ns - int(ONSET_GUARD_S * _NS) if self.onset_ns is not None else self.end_ns + 1

    @property
    def onset_or_end_ns(self) -> int:
        """The labelled onset (what "before onset" is scored against), or after the end of a no-failure flight."""
        return self.onset_ns if self.onset_ns is not None else self.end_ns + 1


def attitude_setpoint_channel(folder: Path) -> Channel:
    """The autopilot's commanded roll, pitch and yaw (``nav_info-*.commanded``, deg) [rad] on roll's times."""
    seq = find_sequence(folder)
    report = SourceReport("alfa", seq.folder, "1")
    topics = {ax: read_topic_csv(seq.file(f"mavros-nav_info-{ax}"), ("field.commanded",), report)
              for ax in ("roll", "pitch", "yaw")}
    t = topics["roll"]["%time"]
    fields = {ax: np.radians(np.interp(t, d["%time"], d["field.commanded"])) for ax, d in topics.items()}
    fields["yaw"] = np.radians(np.interp(t, topics["yaw"]["%time"], np.unwrap(topics["yaw"]["field.commanded"],
                                                                                  period=360.0)))
    return Channel(ATTITUDE_SETPOINT, "Attitude", t.astype(np.int64), fields)


def rcout_onset_ns(af: AlfaFlight) -> int | None:
    """When the fault shows in the servo outputs: the first rc-out sample from which every faulted actuator
    holds its final (stuck) value to the end of the log and, for one half of a pair, differs from its twin (a
    healthy aileron that happens to pass through the stuck value does not show the fault)."""
    if af.onset_ns is None or not af.actuators:
        return None
    ctrl = af.flight.channel(names.CONTROLS)
    first = []
    for a in af.actuators:
        v = np.asarray(ctrl[a])
        differs = np.flatnonzero(np.abs(v - v[-1]) > 1e-9)
        i = int(differs[-1]) + 1 if differs.size else 0
        pair = PAIRS.get(af.surface, ())
        if len(af.actuators) == 1 and len(pair) == 2:
            left, right = (np.asarray(ctrl[x]) for x in pair)
            split = np.abs(left + right) > 1e-9 if af.surface == "aileron" else np.abs(left - right) > 1e-9
            later = np.flatnonzero(split[i:])
            i = i + int(later[0]) if later.size else len(v)
        if i >= len(v):
            return None
        first.append(int(ctrl.time_ns[i]))
    return max(first)


def _truth_actuators(condition: str, surface: str) -> tuple[str, ...]:
    if surface == "aileron":
        return ("aileron_left",) if condition.startswith("al") else ("aileron_right",)
    return PAIRS.get(surface, ())


def load_flight(folder: Path, onsets_csv: dict[str, float] | None = None) -> AlfaFlight:
    """Read one sequence folder, add the attitude setpoint, and take its truth from ``/labels``."""
    fl = read_alfa(folder)
    fl.add(attitude_setpoint_channel(folder))
    truth = flight_truth(fl)
    name = folder.name
    csv_onset = (onsets_csv or {}).get(name)
    if truth is None or not truth.label.is_fault:
        return AlfaFlight(name, fl, "normal", "none", (), math.nan, None, csv_onset)
    lab = truth.label
    surface = lab.fault_class
    return AlfaFlight(name, fl, lab.condition, surface, _truth_actuators(lab.condition, surface),
                      float(lab.stuck.get(surface, math.nan)), truth.onset_ns, csv_onset)


def read_onsets(data: Path) -> dict[str, float]:
    """``fault_onsets.csv``: sequence -> onset from the sequence's first sample [s] (fault flights only)."""
    p = data / "fault_onsets.csv"
    if not p.is_file():
        return {}
    with open(p, newline="") as f:
        return {r["sequence"]: float(r["onset_s"]) for r in csv.DictReader(f) if r.get("onset_s")}


def load_flights(data: Path = DEFAULT_DATA) -> list[AlfaFlight]:
    """Every sequence of ``data/processed``, in name order."""
    onsets = read_onsets(data)
    folders = sorted(p for p in (data / "processed").iterdir() if p.is_dir())
    return [load_flight(p, onsets) for p in folders]


# -- evidence ----------------------------------------------------------------------------------------------

@dataclass
class PipelineSummary:
    """What segment + estimate + the trim-window trim monitor find in one flight."""

    windows_pre: int = 0
    windows_post: int = 0
    windows_span: int = 0
    estimates_ok_pre: int = 0
    estimates_ok_post: int = 0
    trim_windows_post: int = 0
    trim_flags_pre: list[str] = field(default_factory=list)
    trim_flags_post: list[str] = field(default_factory=list)
    cm_de_pre: list[float] = field(default_factory=list)


@dataclass
class FlightEvidence:
    """The flight's windows and estimates from the pipeline, its sliding-window effectiveness, and its
    normal-part values for a reference (windows of every confirmation length)."""

    windows: list[Window]
    estimates: list[WindowEstimate]
    effectiveness: list[EffectivenessEstimate]
    normal_by_length: dict[float, dict[str, list[float]]]
    monitor: CommandMonitor


def weighted_features(params: MonitorParams) -> tuple[str, ...]:
    return tuple(f for f in FEATURES if params.decision.weights.get(f, 0.0) > 0)


def flight_evidence(af: AlfaFlight, aircraft: object, params: MonitorParams) -> FlightEvidence:
    windows = segment_flight(af.flight, aircraft=aircraft)
    estimates = estimate_flight(af.flight, windows, aircraft, None)
    effs = sliding_effectiveness(af.flight, params.effectiveness)
    by_len = window_values(af.flight, params.confirm.lengths, params.confirm.normal_step_s, af.normal_until_ns,
                           params.effectiveness, weighted_features(params))
    return FlightEvidence(windows, estimates, effs, by_len, command_monitor(af.flight, params.freeze))


def _normal_part(af: AlfaFlight, end_ns: int) -> bool:
    return end_ns <= af.normal_until_ns


def normal_reference(flights: Sequence[AlfaFlight], evidence: dict[str, FlightEvidence], params: MonitorParams,
                     leave_out: str) -> NormalReference:
    """The normal reference from every flight but ``leave_out``: their windows that end in the normal part."""
    feats: dict[str, list[float]] = {f: [] for f in FEATURES}
    by_len: dict[float, dict[str, list[float]]] = {L: {f: [] for f in weighted_features(params)}
                                                   for L in params.confirm.lengths}
    positions: dict[str, list[float]] = {a: [] for a in names.ACTUATORS}
    split: dict[str, float] = {s: 0.0 for s in PAIRS}
    used = []
    for af in flights:
        if af.name == leave_out:
            continue
        used.append(af.name)
        ev = evidence[af.name]
        for e in ev.effectiveness:
            if e.ok and _normal_part(af, e.end_ns):
                feats[e.feature].append(e.value)
        for L, vals in ev.normal_by_length.items():
            for f, v in vals.items():
                by_len[L][f] += v
        for a, ws in ev.monitor.windows.items():
            positions[a] += [w.mean for w in ws if _normal_part(af, w.end_ns)]
        for s, ser in ev.monitor.splits.items():
            pre = ser.time_ns <= af.normal_until_ns
            if pre.any():
                split[s] = max(split[s], float(np.max(np.abs(ser.split[pre]))))
    n = params.normal
    return build_normal_reference(feats, positions, split, by_length=by_len, groups=n.groups, smoothing=n.smoothing,
                                  pad=n.pad, quantile=n.quantile, min_count=n.min_count, flights=used)


def pipeline_summary(af: AlfaFlight, ev: FlightEvidence, flights: Sequence[AlfaFlight],
                     evidence: dict[str, FlightEvidence]) -> PipelineSummary:
    """Segment/estimate coverage and the trim-window trim monitor (normal trim model fitted leave-one-out)."""
    s = PipelineSummary()
    on = af.onset_or_end_ns
    for w in ev.windows:
        if w.end_ns <= on:
            s.windows_pre += 1
        elif w.start_ns >= on:
            s.windows_post += 1
        else:
            s.windows_span += 1
    for e in ev.estimates:
        if e.ok and e.window.end_ns <= on:
            s.estimates_ok_pre += 1
            if "Cm_de" in e.values and e.window.kind == "excitation":
                s.cm_de_pre.append(float(e.values["Cm_de"]))
        elif e.ok and e.window.start_ns >= on:
            s.estimates_ok_post += 1
    normal_trims: dict[str, list[tuple[float, float]]] = {k: [] for k in ("elevator", "aileron", "rudder")}
    for other in flights:
        if other.name == af.name:
            continue
        for obs in trim_observations(other.flight, evidence[other.name].windows):
            if obs.window.end_ns <= other.normal_until_ns:
                for k, v in obs.trims.items():
                    normal_trims[k].append((v, obs.alpha))
    models = {k: fit_trim_model([v for v, _ in vs], [a for _, a in vs])
              for k, vs in normal_trims.items() if len(vs) >= 2}
    limits = {k: math.radians(0.5) for k in models}
    for obs in trim_observations(af.flight, ev.windows):
        post = obs.window.start_ns >= on
        s.trim_windows_post += int(post)
        for c in check_trim(obs, models, limits, 4.0):
            if c.flagged:
                tag = f"{c.surface} {math.degrees(c.deviation):+.1f} deg at {af.rel_s(c.window.end_ns):.0f} s"
                (s.trim_flags_post if post else s.trim_flags_pre if obs.window.end_ns <= on else []).append(tag)
    return s


# -- scoring ----------------------------------------------------------------------------------------------

@dataclass
class SurfaceEffectiveness:
    """A surface's effectiveness after the alarm: the window of lowest ``S_N`` (or the confirming one)."""

    surface: str
    length_s: float
    s_normal: float
    features: dict[str, dict[str, float]]  # feature -> value, stderr, similarity, normal mean, normal std
    abnormal: bool


@dataclass
class FlightResult:
    """One flight's decision scored against its truth (times from the flight's first sample [s])."""

    name: str
    truth_condition: str
    truth_surface: str
    truth_actuators: tuple[str, ...]
    truth_stuck_deg: float
    onset_s: float
    onset_csv_s: float
    post_s: float
    decision: str
    surface: str
    actuators: tuple[str, ...]
    condition: str
    alarm_s: float
    delay_s: float
    stuck_deg: dict[str, float]
    stuck_position_similarity: dict[str, float]
    alarms: list[str]
    alarms_before_onset: list[str]
    rcout_onset_s: float
    confirmed: bool | None
    confirm_delay_s: float
    history_share: float
    history_windows: int
    after_alarm: dict[str, SurfaceEffectiveness]
    sliding_alarms: list[str]
    sliding_alarms_before_onset: list[str]
    sliding_min_post: dict[str, float]
    sliding_normal: dict[str, list[float]]
    position_check: list[str]
    evidence: str
    pipeline: PipelineSummary
    reference_flights: list[str]

    @property
    def is_fault(self) -> bool:
        return self.truth_surface != "none"

    @property
    def detected(self) -> bool:
        return self.decision == "fault" and math.isfinite(self.delay_s) and self.delay_s >= 0

    @property
    def isolated_ok(self) -> bool:
        return self.detected and self.surface == self.truth_surface and set(self.actuators) == set(self.truth_actuators)

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["detected"], d["isolated_ok"] = self.detected, self.isolated_ok
        return d


def _rel(af: AlfaFlight, t_ns: int) -> str:
    return f"{af.rel_s(t_ns):.1f} s"


def _after_alarm(dec: MonitorDecision, ref: NormalReference) -> dict[str, SurfaceEffectiveness]:
    """Per surface, the post-alarm window of lowest ``S_N`` (the confirming one if any)."""
    out = {}
    for s in PAIRS:
        pts = [p for p in dec.confirmation if p.surface == s]
        if not pts:
            continue
        pt = next((p for p in pts if p.abnormal), None) or min(pts, key=lambda p: p.s_normal)
        L = float(pt.length_s or 0.0)
        feats = {}
        for f, (v, se) in pt.values.items():
            nf = ref.by_length.get(L, {}).get(f)
            feats[f] = {"value": v, "stderr": se, "similarity": pt.similarities[f],
                        "normal_mean": nf.mean if nf else math.nan, "normal_std": nf.std if nf else math.nan,
                        "normal_n": nf.n if nf else 0}
        out[s] = SurfaceEffectiveness(s, L, pt.s_normal, feats, pt.abnormal)
    return out


def score(af: AlfaFlight, dec: MonitorDecision, pipe: PipelineSummary, ref: NormalReference,
          position: list[str]) -> FlightResult:
    on = af.onset_or_end_ns
    cmd = [a for a in dec.alarms if a.kind != "effectiveness"]
    eff = [a for a in dec.alarms if a.kind == "effectiveness"]
    sliding_min: dict[str, float] = {}
    sliding_normal: dict[str, list[float]] = {}
    for s in PAIRS:
        pre = [round(p.s_normal, 4) for p in dec.effectiveness if p.surface == s and p.end_ns <= af.normal_until_ns]
        if pre:
            sliding_normal[s] = pre
        if af.onset_ns is not None:
            post = [p.s_normal for p in dec.effectiveness if p.surface == s and p.start_ns >= af.onset_ns]
            if post:
                sliding_min[s] = min(post)
    delay = (dec.time_ns - af.onset_ns) / _NS if dec.time_ns is not None and af.onset_ns is not None else math.nan
    conf_delay = ((dec.confirmed_ns - af.onset_ns) / _NS if dec.confirmed_ns is not None and af.onset_ns is not None
                  else math.nan)
    return FlightResult(
        af.name, af.condition, af.surface, af.actuators, math.degrees(af.stuck_rad), af.rel_s(af.onset_ns),
        af.onset_csv_s if af.onset_csv_s is not None else math.nan,
        (af.end_ns - af.onset_ns) / _NS if af.onset_ns is not None else math.nan,
        dec.decision, dec.surface, dec.actuators, dec.condition, af.rel_s(dec.time_ns), delay,
        {a: math.degrees(v) for a, v in dec.stuck.items()}, dict(dec.stuck_position_similarity),
        [f"{a.kind} {a.surface} at {_rel(af, a.time_ns)}" for a in cmd],
        [f"{a.kind} {a.surface} at {_rel(af, a.time_ns)}" for a in cmd if a.time_ns < on],
        (rcout_onset_ns(af) - af.onset_ns) / _NS if rcout_onset_ns(af) is not None else math.nan,
        dec.confirmed_by_effectiveness, conf_delay, dec.history_share, dec.history_windows, _after_alarm(dec, ref),
        [f"{a.surface} at {_rel(af, a.time_ns)}" for a in eff],
        [f"{a.surface} at {_rel(af, a.time_ns)}" for a in eff if a.time_ns < on], sliding_min, sliding_normal,
        position,
        dec.evidence, pipe, ref.flights)


def position_check_alarms(af: AlfaFlight, cm: CommandMonitor, ref: NormalReference) -> list[str]:
    """What a position-only trim check would flag: window-mean commands with similarity 0 to the normal
    window means (outside the padded normal universe), frozen or not. Reported, not used to decide."""
    out = []
    for a, ws in cm.windows.items():
        hit = next((w for w in ws if ref.position_similarity(a, w.mean) == 0.0), None)
        if hit is not None:
            when = "before onset" if hit.end_ns < af.onset_or_end_ns else "after onset"
            out.append(f"{a} {math.degrees(hit.mean):+.1f} deg at {_rel(af, hit.end_ns)} ({when})")
    return out


@dataclass
class Validation:
    """All nine flights' results and the settings they were produced with."""

    results: list[FlightResult]
    params: MonitorParams
    data: str
    seconds: float
    normal_commands: dict[str, dict[str, float]] = field(default_factory=dict)
    normal_seconds: float = 0.0
    normal_s_by_length: dict[str, dict[float, list[float]]] = field(default_factory=dict)

    def normal_s(self, surface: str, length_s: float) -> list[float]:
        """``S_N`` of every flight's normal-part windows of that length, each judged against its own
        leave-one-out reference (how low a normal window goes)."""
        return self.normal_s_by_length.get(surface, {}).get(float(length_s), [])


def normal_command_stats(flights: Sequence[AlfaFlight], evidence: dict[str, FlightEvidence]) -> dict[str, dict]:
    """Over every flight's normal part: per actuator, the smallest command range [deg] and axis-rate standard
    deviation [deg/s] of any freeze window, and how many windows there were (the freeze thresholds' margin)."""
    out: dict[str, dict[str, float]] = {}
    for af in flights:
        for a, ws in evidence[af.name].monitor.windows.items():
            ws = [w for w in ws if _normal_part(af, w.end_ns)]
            if not ws:
                continue
            d = out.setdefault(a, {"min_range_deg": math.inf, "min_axis_rate_dps": math.inf, "windows": 0,
                                   "frozen": 0})
            d["min_range_deg"] = min(d["min_range_deg"], math.degrees(min(w.range for w in ws)))
            d["min_axis_rate_dps"] = min(d["min_axis_rate_dps"], math.degrees(min(w.axis_rate_std for w in ws)))
            d["windows"] += len(ws)
            d["frozen"] += sum(w.frozen for w in ws)
    return out


def run_validation(data: Path = DEFAULT_DATA, params: MonitorParams | None = None) -> Validation:
    """The whole evaluation (module doc)."""
    t0 = time.perf_counter()
    aircraft = load_aircraft(aircraft_file(AIRCRAFT))
    params = (params or load_monitor_params()).with_aileron_signs(aileron_signs(aircraft))
    flights = load_flights(data)
    evidence = {af.name: flight_evidence(af, aircraft, params) for af in flights}
    results, refs = [], {}
    for af in flights:
        ref = refs[af.name] = normal_reference(flights, evidence, params, leave_out=af.name)
        cm = command_monitor(af.flight, params.freeze, ref.split_max)
        dec = decide_monitor(af.flight, cm, evidence[af.name].effectiveness, ref, params)
        pipe = pipeline_summary(af, evidence[af.name], flights, evidence)
        results.append(score(af, dec, pipe, ref, position_check_alarms(af, cm, ref)))
    normal_s = sum((min(af.normal_until_ns, af.end_ns) - af.start_ns) / _NS for af in flights)
    used = {(r.surface, e.length_s) for r in results for e in r.after_alarm.values() if r.surface == e.surface}
    return Validation(results, params, str(data), time.perf_counter() - t0, normal_command_stats(flights, evidence),
                      normal_s, normal_confirmation_s(flights, refs, params, used))


def normal_confirmation_s(flights: Sequence[AlfaFlight], refs: dict[str, NormalReference], params: MonitorParams,
                          used: set[tuple[str, float]]) -> dict[str, dict[float, list[float]]]:
    """For each (surface, window length) a confirmation used: ``S_N`` of all flights' normal-part windows of
    that length, each flight against its own leave-one-out reference."""
    out: dict[str, dict[float, list[float]]] = {}
    for surface, L in sorted(used):
        feats = tuple(f for f in weighted_features(params) if FEATURES[f].surface == surface)
        vals = out.setdefault(surface, {}).setdefault(float(L), [])
        for af in flights:
            est = window_estimates(af.flight, L, params.confirm.normal_step_s, af.normal_until_ns,
                                   params.effectiveness, feats)
            vals += [round(p.s_normal, 4) for p in confirmation_points(est, refs[af.name], params.decision)
                     if p.surface == surface]
    return out


def summary_counts(v: Validation) -> dict[str, Any]:
    faults = [r for r in v.results if r.is_fault]
    normal = [r for r in v.results if not r.is_fault]
    return {
        "fault_flights": len(faults), "detected": sum(r.detected for r in faults),
        "isolated": sum(r.isolated_ok for r in faults),
        "false_alarm_flights": sum(r.decision == "fault" for r in normal),
        "pre_onset_alarm_flights": sum(bool(r.alarms_before_onset) for r in faults),
        "max_delay_s": max((r.delay_s for r in faults if r.detected), default=math.nan),
        "confirmed": sum(r.confirmed is True for r in faults),
        "not_confirmed": sum(r.confirmed is False for r in faults),
        "not_estimable": sum(r.confirmed is None for r in faults if r.detected),
        "sliding_false_alarm_flights": sum(bool(r.sliding_alarms_before_onset) for r in v.results),
        "sliding_detections": sum(any(a.startswith(r.truth_surface) for a in r.sliding_alarms) and
                                  not r.sliding_alarms_before_onset for r in faults),
        "position_false_alarm_flights": sum(any("before onset" in x for x in r.position_check) for r in v.results),
    }


def _finite(x: Any) -> Any:
    """NaN and infinities -> None, recursively (strict JSON)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite(v) for v in x]
    return x


def to_json(v: Validation) -> dict[str, Any]:
    return _finite({"data": v.data, "seconds": round(v.seconds, 2), "summary": summary_counts(v),
            "normal_commands": v.normal_commands, "normal_seconds": round(v.normal_seconds, 1),
            "normal_confirmation_s": {s: {str(k): x for k, x in d.items()} for s, d in v.normal_s_by_length.items()},
            "params": asdict(v.params), "flights": [r.to_json() for r in v.results]})


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the alfa/ folder (processed/, fault_onsets.csv)")
    ap.add_argument("--params", type=Path, default=None, help="monitor parameters (default pipeline/monitor.toml)")
    ap.add_argument("--out", type=Path, default=None, help="write the markdown report here")
    ap.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    args = ap.parse_args(argv)
    params = load_monitor_params(args.params) if args.params else None
    v = run_validation(args.data, params)
    from durumi_fdi.validation.alfa_report import document, results_table

    if args.out:
        from durumi_fdi.mcapio.atomic import atomic_write_text

        atomic_write_text(args.out, document(v))
        print(f"wrote {args.out} ({v.seconds:.1f} s)", file=sys.stderr)
    if args.json:
        json.dump(to_json(v), sys.stdout, indent=1, default=str, allow_nan=False)
        sys.stdout.write("\n")
    elif not args.out:
        print("\n".join(results_table(v)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
