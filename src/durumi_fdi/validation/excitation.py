"""Excitation inputs for the JSBSim flights: Schroeder-phased orthogonal multisines and 3-2-1-1.

Kept separate from the project's own simulator on purpose: the validation flights should share as
little code as possible with what they validate. Inputs are perturbations [rad] about trim.
"""

from __future__ import annotations

import numpy as np

#: Default energy band of a multisine [Hz]: covers the paper's 0.02–1.0 Hz estimation grid where it matters.
BAND_HZ = (0.1, 1.5)


def multisine(t: np.ndarray, duration_s: float, n_inputs: int, peak: np.ndarray | list[float],
              band_hz: tuple[float, float] = BAND_HZ) -> np.ndarray:
    """Orthogonal multisines, one per input, on disjoint harmonics of 1/T inside ``band_hz``.

    Parameters
    ----------
    t
        Times from the window start [s]; samples outside ``[0, duration_s)`` are zero.
    duration_s
        Window length T [s]; the harmonics are k/T, so each signal is periodic over the window.
    n_inputs
        Number of simultaneous inputs; harmonic k goes to input ``k mod n_inputs`` (round robin),
        which keeps the inputs mutually orthogonal over T.
    peak
        Peak amplitude of each input [rad].
    band_hz
        Lowest and highest harmonic frequency [Hz].

    Returns
    -------
    ndarray, shape (n_inputs, len(t))
        Each signal has Schroeder phases (low peak factor) and is circularly shifted to start at an
        upward zero crossing, so it begins and ends at zero without a step.
    """
    t = np.asarray(t, dtype=float)
    peak = np.broadcast_to(np.asarray(peak, dtype=float), (n_inputs,))
    k_all = np.arange(max(1, int(np.ceil(band_hz[0] * duration_s))), int(np.floor(band_hz[1] * duration_s)) + 1)
    if len(k_all) < n_inputs:
        raise ValueError(f"a {duration_s} s window has fewer than {n_inputs} harmonics in {band_hz} Hz")
    fine = np.linspace(0.0, duration_s, 4096, endpoint=False)
    out = np.zeros((n_inputs, len(t)))
    inside = (t >= 0) & (t < duration_s)
    for i in range(n_inputs):
        k = k_all[i::n_inputs]
        phase = -np.pi * np.arange(1, len(k) + 1) * np.arange(len(k)) / len(k)
        w = 2 * np.pi * k / duration_s

        def signal(tt: np.ndarray, w: np.ndarray = w, phase: np.ndarray = phase) -> np.ndarray:
            return np.cos(np.outer(tt, w) + phase).sum(axis=1)

        x = signal(fine)
        up = np.flatnonzero((x[:-1] <= 0) & (x[1:] > 0))
        j = up[0] if len(up) else 0
        t0 = fine[j] - x[j] * (fine[j + 1] - fine[j]) / (x[j + 1] - x[j])  # interpolated crossing
        scale = peak[i] / np.max(np.abs(x))
        out[i, inside] = scale * signal(t[inside] + t0)
    return out


def input_3211(t: np.ndarray, pulse_s: float, peak: float) -> np.ndarray:
    """The 3-2-1-1 input: +peak for 3Δ, −peak for 2Δ, +peak for Δ, −peak for Δ, then zero [rad]."""
    t = np.asarray(t, dtype=float)
    edges = np.cumsum([0.0, 3, 2, 1, 1]) * pulse_s
    signs = np.array([1.0, -1.0, 1.0, -1.0])
    idx = np.searchsorted(edges, t, side="right") - 1
    out = np.zeros(len(t))
    ok = (idx >= 0) & (idx < 4)
    out[ok] = peak * signs[idx[ok]]
    return out
