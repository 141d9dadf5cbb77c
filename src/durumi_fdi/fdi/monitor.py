"""Normal-only fault detection and isolation: command monitor first, control effectiveness beside it.

For an aircraft with normal flights but no fault data and no aero model (the ALFA Carbon Z T-28), the
paper's Fig. 4 becomes:

1. **Command monitor** (:mod:`.freeze`, the trim monitor for any flight): a surface whose command froze
   while its axis kept moving, or a split surface whose halves parted. Either raises an alarm on that
   surface at the end of the window that shows it; the frozen half(s) are the isolated actuators and the
   frozen value is the stuck position (through the log's servo calibration), described by its similarity
   to the normal window-mean commands.
2. **Estimation after the flag** (Fig. 4): the isolated surface's effectiveness features
   (:mod:`.effectiveness`) over a window growing from where the evidence begins, each length judged against
   the normal membership functions of windows as long (:mod:`.normal_reference`), mixed per surface by
   Eq. 13 (``S_N``). ``S_N < s_min`` confirms the alarm; the same ``S_N`` for the other surfaces says how
   specific it is, and the flight's own earlier windows how unusual it is for this flight.
3. **Effectiveness alone**: the sliding windows' ``S_N`` below ``s_min`` for ``persist`` windows in a row is
   an effectiveness alarm on that surface. With ``policy = "command_monitor"`` (default) it is only reported;
   with ``"either"`` it also decides.

The flight's decision is its first deciding alarm; isolation is that alarm's surface. Parameters live in
``pipeline/monitor.toml`` with their reasons.
"""

from __future__ import annotations

import math
import tomllib
from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from durumi_fdi.errors import ConfigError
from durumi_fdi.fdi import conditions
from durumi_fdi.fdi.effectiveness import (
    FEATURES,
    EffectivenessEstimate,
    EffectivenessParams,
    growing_effectiveness,
    window_estimates,
)
from durumi_fdi.fdi.freeze import PAIRS, CommandMonitor, FreezeParams
from durumi_fdi.fdi.normal_reference import NormalReference, mixed_normal_similarity
from durumi_fdi.flight import Flight
from durumi_fdi.resources import pipeline_dir

POLICIES = ("command_monitor", "either")


def _default_weights() -> dict[str, float]:
    return {f: 1.0 for f in FEATURES}


@dataclass(frozen=True)
class DecisionParams:
    """Similarity and decision settings (``[similarity]``, ``[weights]``, ``[decision]`` of monitor.toml)."""

    point: str = "gaussian"
    spread_k: float = 1.0
    weights: dict[str, float] = field(default_factory=_default_weights)
    s_min: float = 0.1
    persist: int = 3
    policy: str = "command_monitor"


@dataclass(frozen=True)
class NormalParams:
    """Normal membership construction (``[normal]`` of monitor.toml)."""

    groups: int = 8
    smoothing: float = 1.0
    pad: float = 0.25
    min_count: int = 20
    quantile: float = 0.005


@dataclass(frozen=True)
class ConfirmParams:
    """The estimation that follows a command-monitor alarm (``[confirm]`` of monitor.toml)."""

    min_s: float = 8.0
    max_s: float = 32.0
    step_s: float = 2.0
    normal_step_s: float = 2.0

    @property
    def lengths(self) -> tuple[float, ...]:
        n = int(math.floor((self.max_s - self.min_s) / self.step_s + 1e-9)) + 1 if self.step_s > 0 else 1
        return tuple(round(self.min_s + i * self.step_s, 6) for i in range(max(n, 1)))


@dataclass(frozen=True)
class MonitorParams:
    """All settings of the normal-only FDI (see ``pipeline/monitor.toml``)."""

    freeze: FreezeParams = field(default_factory=FreezeParams)
    effectiveness: EffectivenessParams = field(default_factory=EffectivenessParams)
    normal: NormalParams = field(default_factory=NormalParams)
    confirm: ConfirmParams = field(default_factory=ConfirmParams)
    decision: DecisionParams = field(default_factory=DecisionParams)

    def with_aileron_signs(self, signs: tuple[float, float]) -> MonitorParams:
        return replace(self, freeze=replace(self.freeze, aileron_signs=signs),
                       effectiveness=replace(self.effectiveness, aileron_signs=signs))


_SECTIONS = {"freeze": FreezeParams, "effectiveness": EffectivenessParams, "normal": NormalParams,
             "confirm": ConfirmParams}


def _coerce(cls: type, body: Mapping[str, Any], path: Path | str, section: str) -> Any:
    kinds = {f.name: f for f in fields(cls)}
    base = cls()
    kw: dict[str, Any] = {}
    for key, value in body.items():
        if key not in kinds:
            raise ConfigError(f"unknown key (known: {sorted(kinds)})", path=path, place=f"{section}.{key}")
        default = getattr(base, key)
        ok = (isinstance(value, bool) if isinstance(default, bool)
              else isinstance(value, int) and not isinstance(value, bool) if isinstance(default, int)
              else isinstance(value, int | float) and not isinstance(value, bool) if isinstance(default, float)
              else isinstance(value, str) if isinstance(default, str)
              else isinstance(value, list) and len(value) == len(default) if isinstance(default, tuple)
              else isinstance(value, dict))
        if not ok:
            raise ConfigError(f"expected {type(default).__name__}, got {value!r}", path=path, place=f"{section}.{key}")
        if isinstance(default, float) and (not math.isfinite(value) or value < 0):
            raise ConfigError(f"must be a finite number >= 0, got {value!r}", path=path, place=f"{section}.{key}")
        kw[key] = tuple(float(x) for x in value) if isinstance(default, tuple) else value
    return replace(base, **kw)


def load_monitor_params(path: str | Path | None = None) -> MonitorParams:
    """Read ``pipeline/monitor.toml`` (or ``path``); an unknown section or key is a :class:`ConfigError`."""
    p = Path(path) if path is not None else pipeline_dir() / "monitor.toml"
    try:
        doc = tomllib.loads(p.read_text())
    except OSError as e:
        raise ConfigError(f"cannot read monitor parameters: {e.strerror}", path=p) from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"not valid TOML: {e}", path=p) from None
    parts: dict[str, Any] = {}
    dec: dict[str, Any] = {}
    for section, body in doc.items():
        if not isinstance(body, dict):
            raise ConfigError("expected a table", path=p, place=section)
        if section in _SECTIONS:
            parts[section] = _coerce(_SECTIONS[section], body, p, section)
        elif section == "weights":
            unknown = sorted(set(body) - set(FEATURES))
            if unknown:
                raise ConfigError(f"unknown feature(s) {unknown} (known: {sorted(FEATURES)})", path=p, place="weights")
            bad = [k for k, v in body.items() if not isinstance(v, int | float) or isinstance(v, bool) or v < 0]
            if bad:
                raise ConfigError("weights must be numbers >= 0", path=p, place=f"weights.{bad[0]}")
            dec["weights"] = {**_default_weights(), **{k: float(v) for k, v in body.items()}}
        elif section in ("similarity", "decision"):
            d = _coerce(DecisionParams, body, p, section)
            dec.update({k: getattr(d, k) for k in body})
        else:
            known = sorted([*_SECTIONS, "weights", "similarity", "decision"])
            raise ConfigError(f"unknown section [{section}] (known: {known})", path=p)
    decision = replace(DecisionParams(), **dec)
    if decision.point not in ("crisp", "gaussian", "triangular"):
        raise ConfigError(f"similarity.point must be crisp, gaussian or triangular, got {decision.point!r}", path=p)
    if decision.policy not in POLICIES:
        raise ConfigError(f"decision.policy must be one of {POLICIES}, got {decision.policy!r}", path=p)
    return MonitorParams(**parts, decision=decision)


# -- decisions ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Alarm:
    """One surface's first alarm of one kind: ``frozen`` or ``split`` (command monitor), ``effectiveness``
    (sliding windows alone). ``start_ns``: where the evidence begins (the frozen window's start, the first
    split sample)."""

    time_ns: int
    surface: str
    kind: str
    actuators: tuple[str, ...] = ()
    detail: str = ""
    start_ns: int = 0


@dataclass(frozen=True)
class EffectivenessPoint:
    """Eq. 13 similarity to normal of one surface over one window (``length_s``: the window's length when
    judged against normal windows of that length; None for the sliding windows)."""

    start_ns: int
    end_ns: int
    surface: str
    s_normal: float
    weight: float
    similarities: dict[str, float]
    abnormal: bool
    length_s: float | None = None
    values: dict[str, tuple[float, float]] = field(default_factory=dict)


@dataclass
class MonitorDecision:
    """The flight's decision and everything behind it (angles [rad], times [ns]).

    ``confirmed_by_effectiveness``: True if the isolated surface's effectiveness, estimated after the alarm,
    fell below ``s_min``; False if it was estimated and did not; None if it could not be estimated.
    ``confirmation``: those post-alarm estimates (the growing window), for every surface (specificity).
    ``history_share``: of this flight's own windows of the same length that ended before the evidence began,
    the share whose ``S_N`` was as low as the isolated surface's after the alarm (``history_windows`` of them):
    how unusual the post-alarm effectiveness is for this flight, next to how unusual it is for the reference.
    """

    decision: str  # fault | normal
    surface: str = "none"
    actuators: tuple[str, ...] = ()
    condition: str = conditions.NORMAL
    time_ns: int | None = None
    stuck: dict[str, float] = field(default_factory=dict)
    stuck_position_similarity: dict[str, float] = field(default_factory=dict)
    confirmed_by_effectiveness: bool | None = None
    confirmed_ns: int | None = None
    alarms: list[Alarm] = field(default_factory=list)
    effectiveness: list[EffectivenessPoint] = field(default_factory=list)
    confirmation: list[EffectivenessPoint] = field(default_factory=list)
    history_share: float = math.nan
    history_windows: int = 0
    evidence: str = ""

    def first_alarm(self, kind: str | None = None, surface: str | None = None) -> Alarm | None:
        hits = [a for a in self.alarms
                if (kind is None or a.kind == kind) and (surface is None or a.surface == surface)]
        return min(hits, key=lambda a: a.time_ns) if hits else None


def _points(estimates: Iterable[EffectivenessEstimate], ref: NormalReference, params: DecisionParams,
            by_length: bool) -> list[EffectivenessPoint]:
    """Per window and surface, Eq. 13 of the ok features' similarities to normal (``abnormal`` left False)."""
    by_window: dict[tuple[int, int], dict[str, dict[str, tuple[float, float, float]]]] = defaultdict(
        lambda: defaultdict(dict))
    for e in estimates:
        if not e.ok or params.weights.get(e.feature, 0.0) <= 0:
            continue
        length = round((e.end_ns - e.start_ns) / 1e9, 6) if by_length else None
        s = ref.similarity(e.feature, e.value, e.stderr, params.point, params.spread_k, length)
        if math.isfinite(s):
            by_window[(e.start_ns, e.end_ns)][e.surface][e.feature] = (s, e.value, e.stderr)
    out = []
    for (start, end) in sorted(by_window):
        for surface in PAIRS:
            feats = by_window[(start, end)].get(surface, {})
            sims = {f: v[0] for f, v in feats.items()}
            s, w = mixed_normal_similarity(sims, params.weights)
            if math.isfinite(s):
                out.append(EffectivenessPoint(start, end, surface, s, w, sims, False,
                                              round((end - start) / 1e9, 6) if by_length else None,
                                              {f: (v[1], v[2]) for f, v in feats.items()}))
    return out


def effectiveness_timeline(estimates: Iterable[EffectivenessEstimate], ref: NormalReference,
                           params: DecisionParams) -> list[EffectivenessPoint]:
    """Sliding windows: ``abnormal`` once a surface's ``S_N`` has stayed below ``s_min`` for ``persist``
    windows in a row (a window where nothing is estimable neither breaks nor extends the run)."""
    out = []
    run: dict[str, int] = defaultdict(int)
    for pt in _points(estimates, ref, params, by_length=False):
        run[pt.surface] = run[pt.surface] + 1 if pt.s_normal < params.s_min else 0
        out.append(replace(pt, abnormal=run[pt.surface] >= max(1, params.persist)))
    return out


def confirmation_points(estimates: Iterable[EffectivenessEstimate], ref: NormalReference,
                        params: DecisionParams) -> list[EffectivenessPoint]:
    """Growing post-alarm windows, each against normal windows of its own length: ``abnormal`` when
    ``S_N < s_min`` (one window is already the whole post-alarm record, so no persistence)."""
    return [replace(pt, abnormal=pt.s_normal < params.s_min) for pt in _points(estimates, ref, params, True)]


def command_alarms(cm: CommandMonitor) -> list[Alarm]:
    """First frozen and first split alarm of every surface."""
    alarms = []
    for surface, pair in PAIRS.items():
        firsts = {a: cm.first_frozen(a) for a in pair}
        firsts = {a: w for a, w in firsts.items() if w is not None}
        if firsts:
            t = min(w.end_ns for w in firsts.values())
            alarms.append(Alarm(t, surface, "frozen", tuple(a for a in pair if a in firsts), ", ".join(
                f"{a} frozen at {math.degrees(w.mean):+.1f} deg" for a, w in firsts.items()),
                min(w.start_ns for w in firsts.values())))
        t_split = cm.first_split_ns(surface)
        if t_split is not None:
            ser = cm.splits[surface]
            i = int(np.argmax(ser.flagged))
            while i > 0 and ser.over[i - 1]:  # back to the first sample of that run beyond the limit
                i -= 1
            alarms.append(Alarm(t_split, surface, "split", (), f"{surface} halves split beyond "
                                f"{math.degrees(ser.limit):.2f} deg", int(ser.time_ns[i])))
    return sorted(alarms, key=lambda a: (a.time_ns, a.surface, a.kind))


def _label(surface: str, acts: tuple[str, ...], stuck: Mapping[str, float]) -> str:
    if not stuck:
        return conditions.compose_label(surface, {})
    if surface == "aileron":
        return "".join(conditions.compose_label(surface, {surface: stuck[a]}, {surface: a}) for a in acts)
    return conditions.compose_label(surface, {surface: next(iter(stuck.values()))})


def decide_monitor(flight: Flight, cm: CommandMonitor, estimates: Iterable[EffectivenessEstimate],
                   ref: NormalReference, params: MonitorParams | None = None) -> MonitorDecision:
    """Detect, isolate, locate and confirm a frozen surface in one flight (see module doc).

    ``estimates`` are the flight's sliding-window effectiveness estimates
    (:func:`~durumi_fdi.fdi.effectiveness.sliding_effectiveness`); the post-alarm ones are computed here.
    """
    params = params or MonitorParams()
    dp = params.decision
    timeline = effectiveness_timeline(estimates, ref, dp)
    alarms = command_alarms(cm)
    eff_first: dict[str, EffectivenessPoint] = {}
    for pt in timeline:
        if pt.abnormal and pt.surface not in eff_first:
            eff_first[pt.surface] = pt
    for s, pt in eff_first.items():
        alarms.append(Alarm(pt.end_ns, s, "effectiveness", (), f"S_N({s}) = {pt.s_normal:.2f} < {dp.s_min:g} for "
                            f"{dp.persist} windows ({', '.join(f'{k} {v:.2f}' for k, v in pt.similarities.items())})",
                            pt.start_ns))
    alarms.sort(key=lambda a: (a.time_ns, a.surface, a.kind))
    deciding = [a for a in alarms if a.kind != "effectiveness" or dp.policy == "either"]
    if not deciding:
        lines = ["no frozen command, no split surface"]
        if eff_first:
            lines.append("effectiveness alarms (not deciding under policy command_monitor): "
                         + "; ".join(a.detail for a in alarms if a.kind == "effectiveness"))
        return MonitorDecision("normal", alarms=alarms, effectiveness=timeline, evidence="; ".join(lines))
    first = deciding[0]
    surface = first.surface
    # the isolated actuators: the halves of that surface that froze (a split alone leaves the half open)
    frozen = next((a for a in alarms if a.kind == "frozen" and a.surface == surface), None)
    acts = frozen.actuators if frozen is not None else ()
    stuck = {a: cm.first_frozen(a).mean for a in acts}
    pos = {a: ref.position_similarity(a, v) for a, v in stuck.items()}
    # Fig. 4: the flag calls for an estimation; here over a window growing from where the evidence starts
    start = min((a.start_ns for a in alarms if a.surface == surface and a.kind != "effectiveness"),
                default=first.start_ns)
    post = growing_effectiveness(flight, start, params.confirm.lengths, params.effectiveness)
    conf = confirmation_points(post, ref, dp)
    mine = [pt for pt in conf if pt.surface == surface]
    hit = next((pt for pt in mine if pt.abnormal), None)
    confirmed = None if not mine else hit is not None
    lines = [f"{a.kind} {a.surface} at {a.time_ns}: {a.detail}" for a in alarms]
    for a, v in stuck.items():
        lines.append(f"{a} stuck at {math.degrees(v):+.2f} deg (similarity to normal trims "
                     f"{pos[a]:.2f})" if math.isfinite(pos[a]) else f"{a} stuck at {math.degrees(v):+.2f} deg")
    share, n_hist = math.nan, 0
    if confirmed is None:
        lines.append(f"effectiveness of the {surface} after the alarm: not estimable (no weighted feature "
                     "identifiable: its command does not move, or nothing of it is weighted)")
    else:
        pt = hit or min(mine, key=lambda p: p.s_normal)
        feats = tuple(f for f in FEATURES if FEATURES[f].surface == surface and dp.weights.get(f, 0.0) > 0)
        hist = window_estimates(flight, float(pt.length_s or 0.0), params.confirm.normal_step_s, start,
                                params.effectiveness, feats)
        past = [p.s_normal for p in confirmation_points(hist, ref, dp) if p.surface == surface]
        n_hist = len(past)
        share = float(np.mean(np.asarray(past) <= pt.s_normal)) if past else math.nan
        detail = ", ".join(f"{k} {v[0]:+.3g} ± {v[1]:.2g}: {pt.similarities[k]:.2f}" for k, v in pt.values.items())
        lines.append(f"effectiveness of the {surface} after the alarm over {pt.length_s:g} s: S_N = {pt.s_normal:.2f} "
                     f"({detail})" + (" -> confirms" if hit else f" -> does not fall below {dp.s_min:g}")
                     + (f"; as low in {share:.0%} of the flight's {n_hist} earlier windows" if n_hist else ""))
    return MonitorDecision("fault", surface, acts, _label(surface, acts, stuck), first.time_ns, stuck, pos,
                           confirmed, hit.end_ns if hit else None, alarms, timeline, conf, share, n_hist,
                           "; ".join(lines))
