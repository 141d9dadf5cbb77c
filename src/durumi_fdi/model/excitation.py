"""Excitation inputs for parameter estimation: doublet, 3-2-1-1 and orthogonal multisines.

An :class:`Excitation` is one window of a flight's schedule: from ``start_s`` for ``duration_s``, on one
surface or several at once, added by the FCC to the commanded mean surfaces (elevator, aileron,
rudder; mixing in :mod:`durumi_fdi.model.aero`). Amplitudes in degrees in the plan, radians inside.

Multisine (Morelli, "Multiple input design for real-time parameter estimation in the frequency
domain", 2003): harmonics ``k / T`` of the window length ``T`` inside ``band_hz``, dealt round-robin to
the surfaces so that no two surfaces share a frequency (the inputs are orthogonal over the window),
Schroeder phases for a low peak factor, each signal shifted in time to start (and end) at a zero
crossing, and scaled to the requested peak amplitude. Default band 0.1-1.5 Hz with T = 25 s covers the
estimator's 0.02-1.0 Hz grid from 0.12 Hz up with energy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from durumi_fdi.model.aero import SURFACE_INPUTS

INPUTS = ("multisine", "doublet", "3211")


@dataclass(frozen=True)
class Excitation:
    """One excitation window.

    Parameters
    ----------
    surfaces
        Surfaces excited together (``elevator``, ``aileron``, ``rudder``).
    input
        ``multisine``, ``doublet`` or ``3211``.
    start_s, duration_s
        Window [s]; for pulse inputs it includes the free response after the pulses.
    amplitude_deg
        Peak amplitude per surface [deg] (one value for all, or one per surface).
    band_hz
        Multisine frequency band [Hz].
    pulse_s
        Doublet / 3-2-1-1 unit pulse width [s] (the 3-2-1-1 lasts 7 units).
    """

    surfaces: tuple[str, ...]
    input: str = "multisine"
    start_s: float = 0.0
    duration_s: float = 25.0
    amplitude_deg: tuple[float, ...] = (2.0,)
    band_hz: tuple[float, float] = (0.1, 1.5)
    pulse_s: float = 1.0

    def __post_init__(self) -> None:
        if not self.surfaces or any(s not in SURFACE_INPUTS for s in self.surfaces):
            raise ValueError(f"surfaces must be among {SURFACE_INPUTS}, got {self.surfaces}")
        if len(set(self.surfaces)) != len(self.surfaces):
            raise ValueError(f"a surface is listed twice: {self.surfaces}")
        if self.input not in INPUTS:
            raise ValueError(f"input must be one of {INPUTS}, got {self.input!r}")
        if len(self.amplitude_deg) not in (1, len(self.surfaces)):
            raise ValueError(f"give one amplitude or one per surface ({len(self.surfaces)}), got "
                             f"{len(self.amplitude_deg)}")
        if self.duration_s <= 0 or self.start_s < 0:
            raise ValueError(f"window must have start_s >= 0 and duration_s > 0, got {self.start_s}, "
                             f"{self.duration_s}")
        lo, hi = self.band_hz
        if self.input == "multisine" and not 0 < lo < hi:
            raise ValueError(f"band_hz must be 0 < low < high, got {self.band_hz}")
        if self.input != "multisine":
            units = 2 if self.input == "doublet" else 7
            if self.pulse_s <= 0 or units * self.pulse_s > self.duration_s:
                raise ValueError(f"{self.input} of pulse {self.pulse_s} s does not fit in {self.duration_s} s")

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    @property
    def surface_label(self) -> str:
        """``elevator`` or ``aileron+rudder``: the sidecar's ``surface`` of the window."""
        return "+".join(self.surfaces)

    def amplitude_rad(self, surface: str) -> float:
        amps = self.amplitude_deg if len(self.amplitude_deg) > 1 else self.amplitude_deg * len(self.surfaces)
        return math.radians(amps[self.surfaces.index(surface)])

    def to_json(self) -> dict:
        """The sidecar's ``windows`` entry."""
        return {"start_s": self.start_s, "end_s": self.end_s, "kind": "excitation",
                "surface": self.surface_label, "input": self.input,
                "amplitude_rad": {s: self.amplitude_rad(s) for s in self.surfaces},
                **({"band_hz": list(self.band_hz), "harmonics": {s: h.tolist() for s, h in
                                                               multisine_harmonics(self).items()}}
                   if self.input == "multisine" else {"pulse_s": self.pulse_s})}


def multisine_harmonics(exc: Excitation) -> dict[str, np.ndarray]:
    """Surface -> harmonic indices k (frequencies k / duration_s) it carries; disjoint across surfaces."""
    T = exc.duration_s
    lo, hi = exc.band_hz
    ks = np.arange(max(1, math.ceil(lo * T - 1e-9)), math.floor(hi * T + 1e-9) + 1)
    n = len(exc.surfaces)
    if len(ks) < n:
        raise ValueError(f"band {exc.band_hz} Hz holds {len(ks)} harmonics of 1/{T} s, fewer than "
                         f"{n} surfaces")
    return {s: ks[i::n] for i, s in enumerate(exc.surfaces)}


def _multisine(t: np.ndarray, T: float, ks: np.ndarray, amplitude: float) -> np.ndarray:
    """Schroeder-phased equal-power sum of cosines at ``ks / T``, zero at both ends, peak ``amplitude``."""
    m = len(ks)
    idx = np.arange(1, m + 1)
    phases = -np.pi * idx * (idx - 1) / m  # Schroeder (equal power per component)
    fine = np.linspace(0.0, T, max(20_000, int(200 * T)), endpoint=False)

    def raw(tt: np.ndarray) -> np.ndarray:
        return np.cos(2 * np.pi * np.outer(tt, ks) / T + phases).sum(axis=1)

    u = raw(fine)
    # shift the periodic signal to an upward zero crossing with the smallest slope-normalised jump
    cross = np.flatnonzero((u[:-1] < 0) & (u[1:] >= 0))
    shift = fine[cross[0]] - u[cross[0]] * (fine[1] - fine[0]) / (u[cross[0] + 1] - u[cross[0]]) if len(cross) \
        else 0.0
    peak = np.max(np.abs(u))
    return amplitude * raw(t + shift) / peak


def signals(exc: Excitation, t: np.ndarray) -> dict[str, np.ndarray]:
    """Excitation per surface [rad] at times ``t`` [s of flight]; zero outside the window."""
    t = np.asarray(t, dtype=float)
    tau = t - exc.start_s
    inside = (tau >= 0) & (tau < exc.duration_s)
    out = {}
    if exc.input == "multisine":
        for s, ks in multisine_harmonics(exc).items():
            sig = np.zeros_like(t)
            sig[inside] = _multisine(tau[inside], exc.duration_s, ks, exc.amplitude_rad(s))
            out[s] = sig
        return out
    pattern = [1, -1] if exc.input == "doublet" else [1, 1, 1, -1, -1, 1, -1]
    unit = np.floor(tau / exc.pulse_s).astype(int)
    for s in exc.surfaces:
        sig = np.zeros_like(t)
        on = inside & (unit >= 0) & (unit < len(pattern))
        sig[on] = np.array(pattern, dtype=float)[unit[on]] * exc.amplitude_rad(s)
        out[s] = sig
    return out


def schedule_signals(schedule: Sequence[Excitation], t: np.ndarray) -> dict[str, np.ndarray]:
    """Sum of every window's excitation per mean surface [rad] at times ``t``."""
    out = {s: np.zeros(len(t)) for s in SURFACE_INPUTS}
    for exc in schedule:
        for s, sig in signals(exc, t).items():
            out[s] += sig
    return out
