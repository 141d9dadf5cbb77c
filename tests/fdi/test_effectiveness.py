"""Sliding-window control effectiveness (durumi_fdi.fdi.effectiveness) on constructed flights."""

from __future__ import annotations

import numpy as np
import pytest
from _monitor_flights import LDA, S, flight

from durumi_fdi.fdi.effectiveness import (
    EffectivenessParams,
    growing_effectiveness,
    sliding_effectiveness,
    window_values,
)


def _ok(estimates, feature):
    return [e for e in estimates if e.feature == feature and e.ok]


def test_open_loop_effectiveness_of_each_aileron_half_is_the_roll_control_derivative():
    """Healthy halves mirror each other (R = -L), so p_dot = LDA (L - R)/2 = LDA L: either half alone, signed,
    has the whole surface's effectiveness."""
    est = sliding_effectiveness(flight(), EffectivenessParams(window_s=16.0, step_s=4.0))
    for f in ("eff_aileron_left", "eff_aileron_right"):
        vals = _ok(est, f)
        assert len(vals) >= 4
        v = np.array([e.value for e in vals])
        se = np.array([e.stderr for e in vals])
        assert np.all(np.abs(v - LDA) < np.maximum(4 * se, 0.15 * LDA)), (f, v, se)


def test_the_working_half_loses_half_its_effectiveness_and_the_frozen_half_is_not_estimable():
    est = sliding_effectiveness(flight(freeze_right_at_s=10.0), EffectivenessParams(window_s=16.0, step_s=4.0))
    after = [e for e in est if e.start_ns >= 10 * S]
    left = [e.value for e in after if e.feature == "eff_aileron_left" and e.ok]
    assert left and np.median(left) == pytest.approx(LDA / 2, rel=0.2)
    right = [e for e in after if e.feature == "eff_aileron_right"]
    assert right and all(e.status == "insufficient_excitation" and np.isnan(e.value) for e in right)


def test_closed_loop_tracking_gain_needs_a_setpoint_and_recovers_it():
    est = sliding_effectiveness(flight(setpoint_gain=1.5), EffectivenessParams(window_s=16.0, step_s=4.0))
    k = [e.value for e in _ok(est, "track_roll")]
    assert k and np.median(k) == pytest.approx(1.5, rel=0.1)
    without = sliding_effectiveness(flight(), EffectivenessParams(window_s=16.0, step_s=4.0))
    assert all(e.status == "insufficient_data" for e in without if e.feature == "track_roll")


def test_growing_windows_and_normal_values_cover_what_the_log_has():
    fl = flight(duration_s=30.0)
    grow = growing_effectiveness(fl, 10 * S, (8.0, 16.0, 24.0), features=("eff_aileron_left",))
    assert [round((e.end_ns - e.start_ns) / S) for e in grow] == [8, 16]  # 24 s would run past the end
    vals = window_values(fl, (8.0,), 2.0, 20 * S, features=("eff_aileron_left",))
    assert 4 <= len(vals[8.0]["eff_aileron_left"]) <= 7  # windows ending by 20 s, every 2 s
