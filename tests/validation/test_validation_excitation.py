"""The validation flights' own excitation signals: band, orthogonality, no steps, 3-2-1-1 shape."""

from __future__ import annotations

import numpy as np
import pytest

from durumi_fdi.validation.excitation import input_3211, multisine

T = 25.0
DT = 1 / 200


def _spectrum(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    f = np.fft.rfftfreq(len(x), DT)
    return f, np.abs(np.fft.rfft(x)) ** 2


def test_multisine_puts_its_energy_in_the_band_and_hits_the_peak() -> None:
    t = np.arange(0, T, DT)
    x = multisine(t, T, 1, [0.05], (0.1, 1.5))[0]
    f, pw = _spectrum(x)
    inside = (f >= 0.1 - 1e-9) & (f <= 1.5 + 1e-9)
    assert pw[inside].sum() / pw.sum() > 0.999
    assert np.max(np.abs(x)) == pytest.approx(0.05, rel=1e-3)


def test_simultaneous_multisines_are_orthogonal_over_the_window() -> None:
    t = np.arange(0, T, DT)
    a, b = multisine(t, T, 2, [0.07, 0.07])
    assert abs(np.dot(a, b)) / np.sqrt(np.dot(a, a) * np.dot(b, b)) < 1e-6


def test_multisine_starts_and_ends_at_zero_and_is_zero_outside() -> None:
    t = np.arange(-2, T + 2, DT)
    x = multisine(t, T, 1, [0.05])[0]
    assert np.all(x[(t < 0) | (t >= T)] == 0)
    inside = np.flatnonzero((t >= 0) & (t < T))
    assert abs(x[inside[0]]) < 0.002 and abs(x[inside[-1]]) < 0.005  # at most one step of slope


def test_3211_has_the_pulse_sequence() -> None:
    t = np.arange(0, 5, 0.01) + 0.005
    x = input_3211(t, 0.5, 1.0)
    expected = np.where(t < 1.5, 1, np.where(t < 2.5, -1, np.where(t < 3.0, 1, np.where(t < 3.5, -1, 0))))
    np.testing.assert_array_equal(x, expected)
