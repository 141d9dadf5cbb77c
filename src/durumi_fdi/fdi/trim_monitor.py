"""Trim monitor (Fig. 4, first box): in steady level flight, compare each surface's trim with the reference.

The trim of a surface is its mean *commanded* deflection over a trimmed level-flight window (the FCC
commands both halves of a split surface alike, so this is where the working half sits). Its reference
is a linear model in the trim angle of attack fitted to normal flights, ``trim = mean + slope * (alpha -
alpha_ref)``, because the normal trim moves with airspeed (through alpha); with too little alpha spread
in the normal flights the slope is 0 and the model is the mean. The error limit is
``max(limit_floor, k_sigma * std)`` where ``std`` is the normal flights' scatter about the model.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from durumi_fdi import names
from durumi_fdi.estimate.types import Window
from durumi_fdi.flight import Flight

TRIM_SURFACES = ("elevator", "aileron", "rudder")


@dataclass(frozen=True)
class TrimObservation:
    """Trim over one trimmed level-flight window.

    Parameters
    ----------
    window
        The trim window.
    trims
        Surface -> mean commanded deflection [rad] (``elevator``, ``aileron``, ``rudder``).
    spread
        Surface -> standard deviation of the command over the window [rad].
    alpha, airspeed
        Mean angle of attack [rad] and airspeed [m/s] over the window (NaN if not logged).
    """

    window: Window
    trims: dict[str, float]
    spread: dict[str, float] = field(default_factory=dict)
    alpha: float = math.nan
    airspeed: float = math.nan


def surface_commands(fields: Mapping[str, np.ndarray], aileron_sign: float = 1.0) -> dict[str, np.ndarray]:
    """Per-surface commands from per-actuator ones: elevator and rudder the mean of the halves,
    aileron ``aileron_sign * (left - right) / 2`` (the antisymmetric part)."""
    out = {}
    if "elevator_left" in fields and "elevator_right" in fields:
        out["elevator"] = 0.5 * (fields["elevator_left"] + fields["elevator_right"])
    if "rudder_left" in fields and "rudder_right" in fields:
        out["rudder"] = 0.5 * (fields["rudder_left"] + fields["rudder_right"])
    if "aileron_left" in fields and "aileron_right" in fields:
        out["aileron"] = aileron_sign * 0.5 * (fields["aileron_left"] - fields["aileron_right"])
    return out


def trim_observations(flight: Flight, windows: Iterable[Window], aileron_sign: float = 1.0,
                      min_samples: int = 5) -> list[TrimObservation]:
    """Trim observations of a flight over its trim windows, from ``/controls`` and ``/air_data``."""
    ctrl = flight.channel(names.CONTROLS)
    air = flight.channels.get(names.AIR_DATA)
    out = []
    for w in windows:
        if w.kind != "trim":
            continue
        c = ctrl.slice_time(w.start_ns, w.end_ns)
        if len(c) < min_samples:
            continue
        cmds = surface_commands(c.fields, aileron_sign)
        trims = {s: float(np.mean(v)) for s, v in cmds.items()}
        spread = {s: float(np.std(v)) for s, v in cmds.items()}
        alpha = airspeed = math.nan
        if air is not None:
            a = air.slice_time(w.start_ns, w.end_ns)
            if len(a):
                alpha = float(np.mean(a["alpha"])) if "alpha" in a.fields else math.nan
                airspeed = float(np.mean(a["airspeed"])) if "airspeed" in a.fields else math.nan
        out.append(TrimObservation(w, trims, spread, alpha, airspeed))
    return out


def trim_observations_from_estimates(estimates: Iterable) -> list[TrimObservation]:
    """Trim observations carried by trim-window estimates (``WindowEstimate.trim``), for pure use."""
    out = []
    for e in estimates:
        if e.window.kind != "trim" or not e.trim:
            continue
        trims = {s: float(e.trim[s]) for s in TRIM_SURFACES if s in e.trim}
        out.append(TrimObservation(e.window, trims, {}, float(e.trim.get("alpha", math.nan)),
                                   float(e.trim.get("airspeed", math.nan))))
    return out


@dataclass(frozen=True)
class TrimModel:
    """Normal trim of one surface: ``mean + slope * (alpha - alpha_ref)`` [rad], scatter ``std`` [rad]."""

    mean: float
    std: float
    slope: float = 0.0
    alpha_ref: float = 0.0
    n: int = 0

    def predict(self, alpha: float) -> float:
        if self.slope == 0.0 or not math.isfinite(alpha):
            return self.mean
        return self.mean + self.slope * (alpha - self.alpha_ref)

    def to_json(self) -> dict:
        return {"mean": self.mean, "std": self.std, "slope": self.slope, "alpha_ref": self.alpha_ref,
                "n": self.n}

    @classmethod
    def from_json(cls, d: Mapping) -> TrimModel:
        return cls(float(d["mean"]), float(d["std"]), float(d.get("slope", 0.0)),
                   float(d.get("alpha_ref", 0.0)), int(d.get("n", 0)))


def fit_trim_model(trims: Sequence[float], alphas: Sequence[float] | None = None,
                   min_alpha_spread: float = math.radians(0.5), std_floor: float = math.radians(0.05)) -> TrimModel:
    """Fit the normal trim model of one surface to normal-flight trims [rad].

    A slope in alpha is fitted only if at least 4 windows have alpha and alpha spans
    ``min_alpha_spread`` (std); ``std`` never goes below ``std_floor`` (a handful of identical
    simulated windows must not make the limit zero).
    """
    t = np.asarray(trims, dtype=np.float64)
    a = np.asarray(alphas if alphas is not None else np.full(t.size, np.nan), dtype=np.float64)
    ok = np.isfinite(t)
    t, a = t[ok], a[ok]
    if t.size == 0:
        raise ValueError("no finite trims to fit")
    fa = np.isfinite(a)
    if fa.sum() >= 4 and np.std(a[fa]) >= min_alpha_spread:
        a_ref = float(np.mean(a[fa]))
        slope, intercept = np.polyfit(a[fa] - a_ref, t[fa], 1)
        resid = t[fa] - (intercept + slope * (a[fa] - a_ref))
        dof = max(fa.sum() - 2, 1)
        std = float(np.sqrt(np.sum(resid ** 2) / dof))
        return TrimModel(float(intercept), max(std, std_floor), float(slope), a_ref, int(t.size))
    std = float(np.std(t, ddof=1)) if t.size > 1 else 0.0
    return TrimModel(float(np.mean(t)), max(std, std_floor), 0.0, 0.0, int(t.size))


@dataclass(frozen=True)
class TrimCheck:
    """One surface of one trim window checked against the reference (angles [rad])."""

    window: Window
    surface: str
    trim: float
    reference: float
    deviation: float
    limit: float
    flagged: bool


def check_trim(obs: TrimObservation, models: Mapping[str, TrimModel], limit_floor: Mapping[str, float],
               k_sigma: float = 4.0) -> list[TrimCheck]:
    """Compare every surface of ``obs`` that has a reference model; flag ``|deviation| > limit``."""
    out = []
    for s in TRIM_SURFACES:
        if s not in obs.trims or s not in models:
            continue
        m = models[s]
        ref = m.predict(obs.alpha)
        dev = obs.trims[s] - ref
        limit = max(float(limit_floor.get(s, 0.0)), k_sigma * m.std)
        out.append(TrimCheck(obs.window, s, obs.trims[s], ref, dev, limit, bool(abs(dev) > limit)))
    return out
