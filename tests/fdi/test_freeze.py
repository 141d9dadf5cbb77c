"""Command monitor: frozen commands under a moving axis, split surfaces (durumi_fdi.fdi.freeze)."""

from __future__ import annotations

import math

import numpy as np
from _monitor_flights import S, flight

from durumi_fdi.fdi.freeze import FreezeParams, command_monitor, split_part


def test_a_command_that_stops_moving_while_its_axis_moves_is_frozen_one_window_later():
    cm = command_monitor(flight(freeze_right_at_s=20.0))
    first = cm.first_frozen("aileron_right")
    assert first is not None
    assert 20.0 + 4.0 - 0.15 <= first.end_ns / S <= 20.0 + 4.0 + 0.15  # the window is all frozen samples
    assert first.mean == 0.0
    assert all(w.end_ns / S >= 24.0 - 0.15 for w in cm.frozen("aileron_right"))
    assert cm.first_frozen("aileron_left") is None  # the twin keeps moving


def test_healthy_commands_are_never_frozen():
    cm = command_monitor(flight())
    assert not any(cm.frozen(a) for a in cm.windows)


def test_a_constant_command_under_a_still_axis_is_a_quiet_autopilot_not_a_freeze():
    cm = command_monitor(flight(still=True))
    assert cm.windows["aileron_left"] and all(w.range == 0.0 for w in cm.windows["aileron_left"])
    assert not any(cm.frozen(a) for a in cm.windows)


def test_too_few_samples_in_a_window_are_not_called_frozen():
    cm = command_monitor(flight(freeze_right_at_s=20.0, ctrl_hz=1.0))  # 4 samples per 4-s window
    assert cm.first_frozen("aileron_right") is None
    cm = command_monitor(flight(freeze_right_at_s=20.0, ctrl_hz=1.0), FreezeParams(min_samples=4))
    assert cm.first_frozen("aileron_right") is not None


def test_split_ailerons_are_flagged_when_the_halves_part_and_never_while_they_mirror():
    healthy = command_monitor(flight())
    assert not healthy.splits["aileron"].flagged.any()
    assert np.allclose(healthy.splits["aileron"].split, 0.0)
    cm = command_monitor(flight(freeze_right_at_s=20.0))
    t_split = cm.first_split_ns("aileron")
    assert t_split is not None and t_split / S >= 20.0
    # a pair with a normal offset: the limit rises by it, so the same flight flags later or not at all
    offset = command_monitor(flight(freeze_right_at_s=20.0), normal_split={"aileron": math.radians(1.0)})
    later = offset.first_split_ns("aileron")
    assert later is None or later > t_split


def test_split_part_is_the_never_commanded_component():
    left, right = np.array([0.1, 0.2]), np.array([-0.1, 0.0])
    assert np.allclose(split_part("aileron", left, right), [0.0, 0.1])  # (L + R)/2 with signs (1, -1)
    assert np.allclose(split_part("elevator", left, right), [0.1, 0.1])  # (L - R)/2
