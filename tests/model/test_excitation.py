"""Excitation inputs: multisine energy in the band, disjoint harmonics, pulse shapes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from durumi_fdi.model.excitation import Excitation, multisine_harmonics, schedule_signals, signals

DT = 0.02


def _window(sig: np.ndarray, t: np.ndarray, e: Excitation) -> np.ndarray:
    return sig[(t >= e.start_s) & (t < e.end_s)]


def test_multisine_puts_its_energy_in_the_intended_band_on_disjoint_harmonics():
    e = Excitation(("aileron", "rudder"), "multisine", 10.0, 25.0, (3.0, 2.0), (0.1, 1.5))
    t = np.arange(0, 50, DT)
    sig = signals(e, t)
    spectra = {}
    for s, amp in (("aileron", 3.0), ("rudder", 2.0)):
        w = _window(sig[s], t, e)
        assert np.max(np.abs(w)) == pytest.approx(math.radians(amp), rel=0.01)  # peak amplitude
        assert abs(w[0]) < 1e-3 * math.radians(amp)  # starts at a zero crossing ...
        assert abs(w[-1]) <= 1.01 * np.max(np.abs(np.diff(w)))  # ... and ends one step before the next
        power = np.abs(np.fft.rfft(w)) ** 2
        f = np.fft.rfftfreq(len(w), DT)
        assert power[(f >= 0.1) & (f <= 1.5)].sum() / power.sum() > 0.999
        spectra[s] = power > 1e-6 * power.max()
        assert np.all(sig[s][(t < e.start_s) | (t >= e.end_s)] == 0)
    assert not np.any(spectra["aileron"] & spectra["rudder"])  # no shared frequency
    assert abs(np.dot(_window(sig["aileron"], t, e), _window(sig["rudder"], t, e))) < 1e-9  # orthogonal
    h = multisine_harmonics(e)
    assert set(h["aileron"]).isdisjoint(h["rudder"]) and min(h["aileron"]) / 25 >= 0.1


def test_doublet_and_3211_have_their_textbook_shapes():
    t = np.arange(0, 20, 0.25)
    d = signals(Excitation(("elevator",), "doublet", 2.0, 6.0, (2.0,), pulse_s=1.0), t)["elevator"]
    a = math.radians(2.0)
    assert np.all(d[(t >= 2) & (t < 3)] == a) and np.all(d[(t >= 3) & (t < 4)] == -a) and np.all(d[t >= 4] == 0)
    s = signals(Excitation(("rudder",), "3211", 1.0, 10.0, (1.0,), pulse_s=0.5), t)["rudder"] / math.radians(1)
    units = [s[(t >= 1 + 0.5 * k) & (t < 1.5 + 0.5 * k)][0] for k in range(7)]
    assert units == [1, 1, 1, -1, -1, 1, -1]


def test_schedule_sums_windows_per_surface():
    t = np.arange(0, 60, DT)
    sched = (Excitation(("elevator",), start_s=5.0), Excitation(("aileron", "rudder"), start_s=32.0))
    s = schedule_signals(sched, t)
    assert set(s) == {"elevator", "aileron", "rudder"}
    assert np.all(s["elevator"][t >= 30] == 0) and np.all(s["aileron"][t < 32] == 0)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"surfaces": ("flap",)}, "surfaces"),
    ({"surfaces": ("elevator",), "input": "chirp"}, "input"),
    ({"surfaces": ("elevator", "rudder"), "amplitude_deg": (1.0, 2.0, 3.0)}, "amplitude"),
    ({"surfaces": ("elevator",), "input": "3211", "duration_s": 3.0, "pulse_s": 1.0}, "does not fit"),
])
def test_bad_windows_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Excitation(**kwargs)
