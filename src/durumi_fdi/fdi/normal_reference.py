"""A reference built from normal flights only, for aircraft without fault data or an aero model.

The paper's reference holds a normal and a fault membership function per coefficient; an aircraft flown
only in normal conditions (or whose few fault flights must not judge themselves) has only the normal one.
Then the evidence is the similarity to normal alone: a value the normal set does not contain has low
similarity, and low similarity to normal is the fault evidence (no fault set is claimed).

Per feature, the normal membership function is the paper's construction
(:func:`durumi_fdi.fdi.membership.membership_function`): ``groups`` bins over the normal values' range
widened by ``pad`` on each side, histogram smoothed by ``smoothing`` bins, normalised to max 1. A value is
compared with it by the point similarity of :mod:`durumi_fdi.fdi.similarity` (crisp, or the estimate as a
fuzzy number of its standard error), and several features by Eq. 13.

The reference also carries what the command monitor needs from normal flights: the window-mean
command of each actuator (to say where a frozen command sits relative to the normal trims) and the largest
split of each pair (a pair with a mechanical offset).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from durumi_fdi.fdi.membership import MembershipFunction, membership_function, universe
from durumi_fdi.fdi.similarity import fuzzy_point_similarity, mixed, point_similarity


@dataclass(frozen=True)
class NormalFeature:
    """Normal membership function of one feature and the scatter of its normal values."""

    name: str
    membership: MembershipFunction
    n: int
    mean: float
    std: float
    lo: float
    hi: float


@dataclass
class NormalReference:
    """Normal-only reference (see module doc)."""

    features: dict[str, NormalFeature] = field(default_factory=dict)
    by_length: dict[float, dict[str, NormalFeature]] = field(default_factory=dict)
    positions: dict[str, NormalFeature] = field(default_factory=dict)
    split_max: dict[str, float] = field(default_factory=dict)
    flights: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def similarity(self, feature: str, value: float, stderr: float = math.nan, point: str = "gaussian",
                   spread_k: float = 1.0, length_s: float | None = None) -> float:
        """``s(F_N, p)`` of a value of ``feature`` (estimated over a window of ``length_s``, whose normal set
        is then the one of that length); NaN if the reference has no normal set for it."""
        table = self.features if length_s is None else self.by_length.get(float(length_s), {})
        feat = table.get(feature)
        if feat is None or not math.isfinite(value):
            return math.nan
        if point == "crisp" or not (math.isfinite(stderr) and stderr > 0):
            return point_similarity(feat.membership.at(value))
        return fuzzy_point_similarity(feat.membership, value, stderr, point, spread_k)

    def position_similarity(self, actuator: str, value: float) -> float:
        """Similarity of a command value [rad] to the actuator's normal window-mean commands (crisp)."""
        feat = self.positions.get(actuator)
        return point_similarity(feat.membership.at(value)) if feat is not None and math.isfinite(value) else math.nan


def normal_feature(name: str, values: Sequence[float], groups: int = 8, smoothing: float = 1.0,
                   pad: float = 0.25, quantile: float = 0.0) -> NormalFeature:
    """The normal membership function of one feature from its normal values (see module doc).

    ``quantile`` > 0 spans the universe over the ``quantile .. 1 - quantile`` range of the values instead of
    min..max (then padded), so that a few wild windows do not stretch the groups of all the others; the
    values beyond it belong to no group.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        raise ValueError(f"{name}: no finite normal values")
    core = v
    if quantile > 0:
        lo, hi = np.quantile(v, [quantile, 1.0 - quantile])
        core = v[(v >= lo) & (v <= hi)]
    edges = universe(core, groups, pad)
    mf = membership_function(v, edges, smoothing)
    return NormalFeature(name, mf, int(v.size), float(np.mean(v)), float(np.std(v, ddof=1)) if v.size > 1 else 0.0,
                         float(v.min()), float(v.max()))


def build_normal_reference(features: Mapping[str, Sequence[float]], positions: Mapping[str, Sequence[float]] = (),
                           split_max: Mapping[str, float] | None = None, *,
                           by_length: Mapping[float, Mapping[str, Sequence[float]]] | None = None, groups: int = 8,
                           smoothing: float = 1.0, pad: float = 0.25, quantile: float = 0.0, min_count: int = 20,
                           flights: Sequence[str] = ()) -> NormalReference:
    """A :class:`NormalReference` from normal values.

    Parameters
    ----------
    features
        Feature name -> its values over normal windows (e.g. ``track_pitch`` estimates).
    positions
        Actuator -> window-mean commands over normal windows [rad].
    split_max
        Surface -> largest ``|split|`` in normal flights [rad].
    by_length
        Window length [s] -> feature -> values over normal windows of that length (an estimate's scatter
        depends on its window's length, so a growing window is judged against normal windows as long).
    groups, smoothing, pad, quantile
        Membership construction (module doc, :func:`normal_feature`).
    min_count
        A feature needs this many normal values to get a membership function (fewer is noted and skipped).
    flights
        Names of the flights the normal values came from (provenance).
    """
    ref = NormalReference(flights=list(flights), split_max=dict(split_max or {}))
    tables = [(ref.features, features, ""), (ref.positions, dict(positions), "")]
    for length, vals_l in (by_length or {}).items():
        tables.append((ref.by_length.setdefault(float(length), {}), vals_l, f" ({length:g} s windows)"))
    for target, source, tag in tables:
        for name, vals in source.items():
            v = np.asarray(vals, dtype=np.float64)
            v = v[np.isfinite(v)]
            if v.size < min_count:
                ref.notes.append(f"{name}{tag}: {v.size} normal values (< {min_count}); no membership function")
                continue
            target[name] = normal_feature(name, v, groups, smoothing, pad, quantile)
    return ref


def mixed_normal_similarity(similarities: Mapping[str, float], weights: Mapping[str, float]) -> tuple[float, float]:
    """Eq. 13 over the features present: ``(sum_k w_k s_k / sum_k w_k, sum_k w_k)``; NaN with no weight."""
    used = {k: s for k, s in similarities.items() if math.isfinite(s) and weights.get(k, 0.0) > 0}
    w = float(sum(weights[k] for k in used))
    if w <= 0:
        return math.nan, 0.0
    return mixed(used, weights) / w, w
