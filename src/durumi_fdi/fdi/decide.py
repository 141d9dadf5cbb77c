"""Fault detection and isolation of one flight, following the paper's Fig. 4.

1. Trim monitor: each trimmed level-flight window's surface trims against the normal trim model; a
   deviation beyond the error limit is flagged (and, as in Fig. 4, calls for fresh estimates: with
   ``reset_on_trim_flag`` the estimates older than a newly flagged trim are dropped).
2. Similarity: each coefficient estimate (and each surface's trim deviation) against the membership
   functions of the normal set and of every fault class; Eq. 13 mixes them with the weights ``omega``.
3. Decision: the FCC keeps the latest value of every feature; after each window it compares the mixed
   similarity to normal ``S_N`` with the best fault class ``S_F``: fault if ``S_F > S_N + margin*W``,
   normal if ``S_N > S_F + margin*W`` (``W`` = sum of the weights used), otherwise undetermined. A
   flight with no usable estimate is "undetermined: insufficient excitation" whatever its trims say.
   Isolation is the best fault class; classes within the margin of it that differ only in surfaces whose
   coefficients were not estimated leave those surfaces undetermined (said in the evidence).
4. Stuck position: the stuck surfaces' angles from the trim table (:mod:`durumi_fdi.fdi.trim_table`),
   the combined rows using the other stuck surface's angle; the condition label is the nearest reference
   condition.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from durumi_fdi.estimate.types import Window, WindowEstimate
from durumi_fdi.fdi import conditions
from durumi_fdi.fdi.params import DetectParams
from durumi_fdi.fdi.reference import TRIM_PREFIX, Reference
from durumi_fdi.fdi.similarity import fuzzy_point_similarity, point_similarity, similarity
from durumi_fdi.fdi.trim_monitor import TRIM_SURFACES, TrimCheck, TrimObservation, check_trim
from durumi_fdi.fdi.trim_table import StuckEstimate, mirror_stuck_angle, stuck_angle

#: Coefficients whose change points at one surface (used to explain what is missing for isolation).
SURFACE_FEATURES = {
    "elevator": ("Cm_de", "CL_de", "trim_elevator"),
    "rudder": ("Cn_dr", "CY_dr", "Cl_dr", "trim_rudder"),
    "aileron": ("Cl_da", "Cn_da", "Cl_p", "trim_aileron"),
}


@dataclass(frozen=True)
class FeatureValue:
    """Latest value of one feature: a coefficient estimate or a surface's trim deviation [rad]."""

    name: str
    value: float
    stderr: float
    window: Window

    @property
    def time_ns(self) -> int:
        return self.window.end_ns


class Evidence:
    """What the FCC knows at a time: each coefficient pooled over the windows since it last changed, and
    each surface's latest trim deviation.

    Pooling: inverse-variance mean of the estimates (a contaminated window with a large standard error
    barely moves it). A new estimate further than ``change_sigma`` combined standard errors from the
    pool starts a new pool (the coefficient changed: e.g. a fault in flight); so does a newly flagged
    trim deviation for every estimate older than it (Fig. 4). ``pooling = "latest"`` keeps only the
    latest estimate of each coefficient.
    """

    def __init__(self, pooling: str = "pooled", change_sigma: float = 4.0):
        self.pooling = pooling
        self.change_sigma = change_sigma
        self._pools: dict[str, list[tuple[float, float, Window]]] = {}
        self.trims: dict[str, FeatureValue] = {}

    def add_estimate(self, e: WindowEstimate) -> list[str]:
        """Add an ok estimate; returns notes on coefficients whose pool restarted."""
        notes = []
        for f, v in e.values.items():
            if not math.isfinite(v):
                continue
            se = float(e.stderr.get(f, math.nan))
            pool = self._pools.get(f)
            if pool and self.pooling == "pooled" and math.isfinite(se) and se > 0:
                cur = self._pooled(f, pool)
                if math.isfinite(cur.stderr) and abs(v - cur.value) > self.change_sigma * math.hypot(se, cur.stderr):
                    notes.append(f"{f} changed from {cur.value:+.4g} to {v:+.4g} (> {self.change_sigma:g} sigma)")
                    pool = None
            if pool and self.pooling == "pooled" and math.isfinite(se) and se > 0:
                pool.append((float(v), se, e.window))
            else:
                self._pools[f] = [(float(v), se, e.window)]
        return notes

    def add_trim(self, name: str, deviation: float, stderr: float, window: Window) -> None:
        self.trims[name] = FeatureValue(name, deviation, stderr, window)

    def drop_before(self, t_ns: int) -> None:
        """Forget coefficient estimates of windows that ended at or before ``t_ns``."""
        for f in list(self._pools):
            kept = [x for x in self._pools[f] if x[2].end_ns > t_ns]
            if kept:
                self._pools[f] = kept
            else:
                del self._pools[f]

    @staticmethod
    def _pooled(name: str, pool: list[tuple[float, float, Window]]) -> FeatureValue:
        if len(pool) == 1:
            v, se, w = pool[0]
            return FeatureValue(name, v, se, w)
        w8 = np.array([1.0 / se ** 2 for _, se, _ in pool])
        vals = np.array([v for v, _, _ in pool])
        return FeatureValue(name, float(np.sum(w8 * vals) / w8.sum()), float(1.0 / math.sqrt(w8.sum())), pool[-1][2])

    def values(self) -> dict[str, FeatureValue]:
        """Feature name -> current value (pooled coefficients, latest trim deviations)."""
        out = {f: self._pooled(f, pool) for f, pool in self._pools.items()}
        out.update(self.trims)
        return out


@dataclass(frozen=True)
class SimilarityRow:
    """Similarity of one window's feature value to one set, plus that window's own Eq. 13 mixtures."""

    window: Window
    feature: str
    value: float
    stderr: float
    fault_set: str
    s_normal: float
    s_fault: float
    mixed_normal: float
    mixed_fault: float


@dataclass(frozen=True)
class Comparison:
    """Eq. 13 mixtures for every fault class against normal, and the resulting detection.

    For each fault class ``c``: ``mixed_fault[c] = sum_k w_ck s_k(p, F_c)``, ``mixed_normal[c] = sum_k w_ck
    s_k(F_N, p)`` and ``weight[c] = sum_k w_ck`` (the weights are the same for every class unless
    per-class weights are given); ``score(c) = (mixed_fault[c] - mixed_normal[c]) / weight[c]`` in [-1, 1].
    """

    mixed_normal: dict[str, float]
    mixed_fault: dict[str, float]
    weight: dict[str, float]
    best_fault: str
    decision: str  # normal | fault | undetermined

    def score(self, cls: str) -> float:
        w = self.weight.get(cls, 0.0)
        return (self.mixed_fault[cls] - self.mixed_normal[cls]) / w if w > 0 else 0.0

    def ranked(self) -> list[tuple[float, str]]:
        """Fault classes by decreasing score."""
        return sorted(((self.score(c), c) for c in self.mixed_fault), key=lambda x: (-x[0], x[1]))

    @property
    def s_normal(self) -> float:
        return self.mixed_normal.get(self.best_fault, math.nan)

    @property
    def s_fault(self) -> float:
        return self.mixed_fault.get(self.best_fault, math.nan)

    @property
    def total_weight(self) -> float:
        return self.weight.get(self.best_fault, 0.0)


@dataclass(frozen=True)
class Decision:
    """The FDI state after one window (the last one of a flight is the flight's decision).

    ``stuck`` / ``stuck_sigma``: surface -> stuck angle and its standard error [rad] (NaN if unknown).
    ``confidence``: detection margin ``|S_F - S_N| / W`` in [0, 1]; ``isolation_confidence``: margin of the
    best fault class over the next one, same units.
    """

    time_ns: int
    decision: str
    fault_class: str
    surface: str
    condition: str
    stuck: dict[str, float] = field(default_factory=dict)
    stuck_sigma: dict[str, float] = field(default_factory=dict)
    confidence: float = 0.0
    isolation_confidence: float = 0.0
    s_normal: float = math.nan
    s_fault: float = math.nan
    fault_set: str = ""
    weight: float = 0.0
    features: tuple[str, ...] = ()
    evidence: str = ""


@dataclass
class FlightDecision:
    """Everything detect found in one flight."""

    final: Decision
    timeline: list[Decision]
    trim_checks: list[TrimCheck]
    similarities: list[SimilarityRow]


# -- similarity of one feature value --------------------------------------------------------------------

def feature_similarities(ref: Reference, feature: str, value: float, stderr: float, params: DetectParams,
                         sets: Sequence[str]) -> dict[str, float]:
    """``s(F_set, p)`` of one value for each set (crisp point or fuzzy number, see similarity module)."""
    feat = ref.features[feature]
    out = {}
    for s in sets:
        mf = feat.membership[s].with_interpolation(params.interpolation)
        if params.point == "crisp" or not (math.isfinite(stderr) and stderr > 0):
            out[s] = point_similarity(mf.at(value))
        else:
            out[s] = fuzzy_point_similarity(mf, value, stderr, params.point, params.spread_k)
    return out


def compare(per_feature: Mapping[str, Mapping[str, float]], weights: Mapping[str, float] | None = None,
            margin: float = 0.0, class_weights: Mapping[str, Mapping[str, float]] | None = None) -> Comparison:
    """Mix per-feature similarities by Eq. 13 and decide normal / fault / undetermined.

    Parameters
    ----------
    per_feature
        ``per_feature[feature][set]`` = ``s(F_set, p)``; the set named ``normal`` is the normal set, every
        other set a fault set.
    weights
        ``omega`` per feature (default 1).
    margin
        Fault if the best class's score exceeds ``margin``, normal if it is below ``-margin``, else
        undetermined (score = weighted mean similarity difference, see :class:`Comparison`).
    class_weights
        Optional extra factor per (fault class, feature), multiplying ``omega``.
    """
    weights = weights or {}
    classes = sorted({s for sims in per_feature.values() for s in sims} - {"normal"})
    mn, mf, ws = {}, {}, {}
    for c in classes:
        w = {f: float(weights.get(f, 1.0)) * float((class_weights or {}).get(c, {}).get(f, 1.0))
             for f in per_feature}
        mn[c] = float(sum(w[f] * per_feature[f].get("normal", 0.0) for f in per_feature))
        mf[c] = float(sum(w[f] * per_feature[f].get(c, 0.0) for f in per_feature))
        ws[c] = float(sum(w.values()))
    cmp = Comparison(mn, mf, ws, "", "undetermined")
    if not classes:
        return cmp
    score, best = cmp.ranked()[0]
    decision = "fault" if score > margin else "normal" if score < -margin else "undetermined"
    return Comparison(mn, mf, ws, best, decision)


def separability_weights(ref: Reference, features: Sequence[str], classes: Sequence[str]) -> dict[str, float]:
    """Per-feature factor ``max_c (1 - s(F_N, F_c))`` over the fault classes ``c``.

    ``s(F_N, F_c)`` is the paper's similarity of the normal and a fault membership function (Theorem
    3.1); one minus it is how far the feature can tell that fault from normal. A feature whose sets
    coincide for every class gets (nearly) no weight. One factor per feature keeps Eq. 13 a single
    mixture with the same weights for every set, so the classes' mixtures stay comparable.
    """
    out: dict[str, float] = {}
    for f in features:
        m = ref.features[f].membership
        out[f] = max((1.0 - similarity(m["normal"].mu, m[c].mu) for c in classes if c in m), default=0.0)
    return out


# -- stuck angles ------------------------------------------------------------------------------------

def stuck_positions(cls: str, trims: Mapping[str, TrimObservation], ref: Reference,
                    params: DetectParams) -> dict[str, StuckEstimate]:
    """Stuck angle of every stuck surface of ``cls`` from the latest trims and the trim table."""
    surfaces = conditions.stuck_surfaces(cls)
    table = ref.table(params.trim_table)
    est: dict[str, StuckEstimate] = {}
    max_x = math.radians(params.max_extrapolation_deg)

    def one(s: str, others: dict[str, float]) -> StuckEstimate:
        obs = trims.get(s)
        if obs is None or s not in obs.trims:
            return StuckEstimate(math.nan, reason=f"no trim window measured the {s} trim")
        model = ref.trim.get(s)
        sigma = model.std if model else math.nan
        trim = obs.trims[s]
        lead = "" if obs.window.kind == "trim" else "; trim from the lead of an excitation window"
        if table is not None and table.has_trims(s):
            normal_t = table.normal_trim(s)
            if model is not None and math.isfinite(normal_t):  # shift to the table's flight condition
                trim = normal_t + (obs.trims[s] - model.predict(obs.alpha))
            est = stuck_angle(table, s, trim, others, sigma, max_x)
            return replace(est, reason=est.reason + lead) if lead else est
        if model is None:
            return StuckEstimate(math.nan, reason=f"no trim table and no normal {s} trim in the reference")
        angle = mirror_stuck_angle(trim, model.predict(obs.alpha))
        return StuckEstimate(angle, 2 * sigma, True, -1.0,
                             f"no trim table for the {s}: halves-balance rule (stuck + working)/2 = normal trim{lead}")

    for s in surfaces:
        est[s] = one(s, {})
    for _ in range(2):  # combined rows: each surface's angle given the other's
        for s in surfaces:
            others = {o: e.angle for o, e in est.items() if o != s and math.isfinite(e.angle)}
            if others:
                est[s] = one(s, others)
    return est


# -- the flight ---------------------------------------------------------------------------------------

def _stderr_for(ref: Reference, feature: str, fv: FeatureValue) -> float:
    if feature.startswith(TRIM_PREFIX):
        m = ref.trim.get(feature.removeprefix(TRIM_PREFIX))
        return m.std if m else math.nan
    return fv.stderr


def _fmt(feature: str, v: float) -> str:
    return f"{math.degrees(v):+.2f} deg" if feature.startswith(TRIM_PREFIX) else f"{v:+.4g}"


def _decide(state: Mapping[str, FeatureValue], trims: Mapping[str, TrimObservation], ref: Reference,
            params: DetectParams, now_ns: int, notes: Sequence[str]) -> Decision:
    sets = ref.decision_sets()
    usable = set(ref.usable_features(sets))
    feats = [f for f in state if f in usable and params.weights.get(f, 0.0) > 0]
    coefs = [f for f in feats if not f.startswith(TRIM_PREFIX)]
    extra = "; ".join(notes)
    if len(coefs) < max(1, params.min_coefficients):
        why = "undetermined: insufficient excitation (no usable coefficient estimate" + (
            f"; {extra})" if extra else ")")
        return Decision(now_ns, "undetermined", conditions.UNDETERMINED, conditions.UNDETERMINED,
                        conditions.UNDETERMINED, evidence=why, features=tuple(feats))
    per = {f: feature_similarities(ref, f, state[f].value, _stderr_for(ref, f, state[f]), params, sets)
           for f in feats}
    cmp = compare(per, params.weights, params.margin, _class_weights(ref, feats, params))
    W = cmp.total_weight
    lines = [f"{f} {_fmt(f, state[f].value)}: s(normal)={per[f]['normal']:.2f}, "
             f"s({cmp.best_fault})={per[f].get(cmp.best_fault, 0.0):.2f}" for f in feats]
    lines.append(f"mixed (Eq. 13, W={W:.3g}): normal {cmp.s_normal:.2f}, {cmp.best_fault} {cmp.s_fault:.2f}")
    ranked = cmp.ranked()
    best_score = ranked[0][0] if ranked else 0.0
    base = dict(time_ns=now_ns, s_normal=cmp.s_normal, s_fault=cmp.s_fault, fault_set=cmp.best_fault,
                weight=W, features=tuple(feats), confidence=min(1.0, abs(best_score)))
    if cmp.decision == "normal":
        return Decision(decision="normal", fault_class=conditions.NORMAL, surface="none",
                        condition=conditions.NORMAL, evidence="; ".join([*lines, *notes]), **base)
    if cmp.decision == "undetermined":
        lines.insert(0, "undetermined: normal and fault sets equally similar"
                     if cmp.s_normal > 0 or cmp.s_fault > 0 else
                     "undetermined: the estimates fit neither the normal nor any fault set of the reference")
        return Decision(decision="undetermined", fault_class=conditions.UNDETERMINED,
                        surface=conditions.UNDETERMINED, condition=conditions.UNDETERMINED,
                        evidence="; ".join([*lines, *notes]), **base)
    # isolation
    tied = [c for sc, c in ranked if sc >= best_score - params.margin]
    second = ranked[1][0] if len(ranked) > 1 else 0.0
    iso_conf = best_score - second
    cls = cmp.best_fault
    partial = False
    if len(tied) > 1 and len({conditions.surface_label(c) for c in tied}) > 1:
        common = conditions.common_surfaces(tied)
        unsure = sorted({s for c in tied for s in conditions.class_surfaces(c)} - set(common))
        missing = sorted({f for s in unsure for f in SURFACE_FEATURES.get(s, ())
                          if f in usable and f not in feats and params.weights.get(f, 0.0) > 0})
        why = f" (not estimated: {', '.join(missing)})" if missing else ""
        lines.insert(0, f"isolation between {', '.join(tied)} within the margin; {'+'.join(unsure)} undetermined{why}")
        cls = max((c for c in tied if set(conditions.class_surfaces(c)) == set(common)), key=cmp.score, default="")
        if not cls:
            return Decision(decision="fault", fault_class=conditions.UNDETERMINED,
                            surface="+".join(common) or conditions.UNDETERMINED, condition=conditions.UNDETERMINED,
                            isolation_confidence=0.0, evidence="; ".join([*lines, *notes]), **base)
        partial, iso_conf = True, 0.0
    stuck = stuck_positions(cls, trims, ref, params)
    angles = {s: e.angle for s, e in stuck.items()}
    for s, e in stuck.items():
        lines.append(f"{s} stuck {math.degrees(e.angle):+.1f} deg" + (
            f" ± {math.degrees(e.sigma):.1f}" if math.isfinite(e.sigma) else "") + f" ({e.reason})"
            if math.isfinite(e.angle) else f"{s} stuck angle undetermined: {e.reason}")
    loss: dict[str, float] = {}
    for p in cls.split("+"):
        if p.endswith("_loss"):
            s = p.removesuffix("_loss")
            key = {"elevator": "Cm_de", "rudder": "Cn_dr", "aileron": "Cl_da"}[s]
            ns = ref.features[key].stats.get("normal") if key in ref.features else None
            if key in state and ns is not None and ns.mean != 0:
                loss[s] = 1.0 - state[key].value / ns.mean
                lines.append(f"{s} effectiveness about {100 * (1 - loss[s]):.0f} % of normal ({key})")
    tol = math.radians(params.condition_tolerance_deg)
    label = conditions.label_for(cls, angles, ref.condition_sets(), tol, loss)
    if conditions.stuck_surfaces(cls) and not all(math.isfinite(a) for a in angles.values()):
        label = conditions.nearest_condition(cls, angles, ref.condition_sets(), tol) or conditions.UNDETERMINED
    surface = conditions.surface_label(cls)
    if partial:  # the certain surfaces and their angles, but no class or condition claimed
        cls, label = conditions.UNDETERMINED, conditions.UNDETERMINED
    return Decision(decision="fault", fault_class=cls, surface=surface, condition=label, stuck=angles,
                    stuck_sigma={s: e.sigma for s, e in stuck.items()}, isolation_confidence=max(0.0, iso_conf),
                    evidence="; ".join([*lines, *notes]), **base)


def _window_rows(e: WindowEstimate, ref: Reference, params: DetectParams) -> list[SimilarityRow]:
    sets = ref.decision_sets()
    usable = set(ref.usable_features(sets))
    feats = [f for f in e.values if f in usable and math.isfinite(e.values[f])]
    if not feats:
        return []
    per = {f: feature_similarities(ref, f, e.values[f], e.stderr.get(f, math.nan), params, sets) for f in feats}
    cmp = compare(per, params.weights, params.margin, _class_weights(ref, feats, params))
    return [SimilarityRow(e.window, f, e.values[f], e.stderr.get(f, math.nan), s, per[f]["normal"], per[f][s],
                          cmp.mixed_normal[s], cmp.mixed_fault[s]) for f in feats for s in sets if s != "normal"]


def _class_weights(ref: Reference, feats: Sequence[str], params: DetectParams) -> dict | None:
    if params.weighting == "separability":
        sep = separability_weights(ref, feats, ref.fault_classes())
        return {c: sep for c in ref.fault_classes()}
    return None


def detect_flight(estimates: Iterable[WindowEstimate], trims: Iterable[TrimObservation], reference: Reference,
                  params: DetectParams | None = None) -> FlightDecision:
    """Detect, isolate and locate a stuck surface in one flight (see module docstring).

    Parameters
    ----------
    estimates
        Window estimates of the flight (any status; only ``ok`` ones carry evidence).
    trims
        Trim observations of the flight's trimmed level-flight windows.
    reference
        The reference library.
    params
        Detect parameters (default :class:`DetectParams`).
    """
    params = params or DetectParams()
    events: list[tuple[int, int, object]] = [(e.window.end_ns, 1, e) for e in estimates]
    events += [(t.window.end_ns, 0, t) for t in trims]
    events.sort(key=lambda x: (x[0], x[1]))
    limits = {s: math.radians(v) for s, v in params.trim_limit_deg.items()}
    evidence = Evidence(params.pooling, params.change_sigma)
    # Trims for the stuck-angle lookup: the latest per surface, from a trim window or from the lead second
    # of an excitation window, whichever came last (a fault in flight: only trims after it are valid, and
    # a log need not have a trim window after the onset).
    latest_trim: dict[str, TrimObservation] = {}
    flagged_before: dict[str, bool] = {}
    checks: list[TrimCheck] = []
    rows: list[SimilarityRow] = []
    timeline: list[Decision] = []
    notes: list[str] = []
    for t_ns, _, item in events:
        if isinstance(item, TrimObservation):
            cs = check_trim(item, reference.trim, limits, params.trim_k_sigma)
            checks.extend(cs)
            for c in cs:
                evidence.add_trim(TRIM_PREFIX + c.surface, c.deviation, reference.trim[c.surface].std, item.window)
                newly = c.flagged and not flagged_before.get(c.surface, False)
                flagged_before[c.surface] = c.flagged
                if newly:
                    notes.append(f"trim monitor: {c.surface} trim {math.degrees(c.trim):+.2f} deg vs reference "
                                 f"{math.degrees(c.reference):+.2f} deg exceeds the limit "
                                 f"{math.degrees(c.limit):.2f} deg")
                    if params.reset_on_trim_flag:
                        evidence.drop_before(item.window.start_ns)
            for s in item.trims:
                latest_trim[s] = item
        else:
            e: WindowEstimate = item  # type: ignore[assignment]
            if e.window.kind != "trim" and e.trim:
                obs = TrimObservation(e.window, {k: float(e.trim[k]) for k in TRIM_SURFACES if k in e.trim}, {},
                                      float(e.trim.get("alpha", math.nan)), float(e.trim.get("airspeed", math.nan)))
                for k in obs.trims:
                    latest_trim[k] = obs
            if not e.ok and e.window.kind == "trim":
                continue  # a trim window is not meant to excite anything
            if not e.ok:
                why = f", {e.reason}" if e.reason else ""
                notes.append(f"window {e.window.start_ns * 1e-9:.1f}-{e.window.end_ns * 1e-9:.1f} s "
                             f"({e.window.surface}): {e.status.replace('_', ' ')}{why}")
            else:
                notes.extend(evidence.add_estimate(e))
                rows.extend(_window_rows(e, reference, params))
        timeline.append(_decide(evidence.values(), latest_trim, reference, params, t_ns, notes[-4:]))
    if not timeline:
        final = Decision(0, "undetermined", conditions.UNDETERMINED, conditions.UNDETERMINED,
                         conditions.UNDETERMINED, evidence="undetermined: insufficient excitation "
                         "(no trim or excitation windows in the flight)")
        timeline = [final]
    return FlightDecision(timeline[-1], timeline, checks, rows)


def first_fault_time(timeline: Sequence[Decision], after_ns: int) -> int | None:
    """Time of the first fault decision at or after ``after_ns`` (for the detection delay)."""
    times = [d.time_ns for d in timeline if d.decision == "fault" and d.time_ns >= after_ns]
    return min(times) if times else None


def latest_features(estimates: Iterable[WindowEstimate], trims: Iterable[TrimObservation], reference: Reference,
                    params: DetectParams, until_ns: int | None = None) -> dict[str, FeatureValue]:
    """The evidence (pooled coefficients, latest trim deviations) up to ``until_ns``, as detect builds it;
    what the baselines are given, so every method sees the same features."""
    events: list[tuple[int, int, object]] = [(e.window.end_ns, 1, e) for e in estimates if e.ok]
    events += [(t.window.end_ns, 0, t) for t in trims]
    events.sort(key=lambda x: (x[0], x[1]))
    limits = {s: math.radians(v) for s, v in params.trim_limit_deg.items()}
    evidence = Evidence(params.pooling, params.change_sigma)
    flagged_before: dict[str, bool] = {}
    for t_ns, _, item in events:
        if until_ns is not None and t_ns > until_ns:
            break
        if isinstance(item, TrimObservation):
            for c in check_trim(item, reference.trim, limits, params.trim_k_sigma):
                evidence.add_trim(TRIM_PREFIX + c.surface, c.deviation, reference.trim[c.surface].std, item.window)
                if c.flagged and not flagged_before.get(c.surface, False) and params.reset_on_trim_flag:
                    evidence.drop_before(item.window.start_ns)
                flagged_before[c.surface] = c.flagged
        else:
            evidence.add_estimate(item)  # type: ignore[arg-type]
    return evidence.values()
