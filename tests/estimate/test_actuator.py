"""Servo lag model of the commanded surfaces: exact step response, streaming = batch."""

from __future__ import annotations

import numpy as np
import pytest

from durumi_fdi.estimate.actuator import LagFilter


def test_step_response_is_the_exact_first_order_lag_of_a_held_command():
    dt, tau = 0.02, 0.04
    u = np.r_[np.zeros(5), np.ones(20)]
    y = LagFilter(tau, dt)(u)
    k = np.arange(20)
    # the step commanded at sample 5 starts acting after it: y(t_5) = 0, y(t_{5+k}) = 1 - exp(-k dt / tau)
    assert np.allclose(y[5:], 1 - np.exp(-k * dt / tau))
    assert np.allclose(y[:5], 0)


def test_hold_average_is_the_mean_of_the_start_and_one_step_in():
    dt, tau, h = 0.02, 0.04, 0.01
    u = np.r_[np.zeros(5), np.ones(20)]
    y0 = LagFilter(tau, dt)(u)
    yh = LagFilter(tau, dt, hold_step_s=h)(u)
    assert yh[5] == pytest.approx(0.5 * (1 - np.exp(-h / tau)))
    assert np.all(yh >= y0 - 1e-15)


def test_streaming_blocks_equal_one_batch():
    rng = np.random.default_rng(0)
    u = rng.normal(size=500)
    batch = LagFilter(0.05, 0.02, 0.01, initial=0.3)(u)
    f = LagFilter(0.05, 0.02, 0.01, initial=0.3)
    parts, i = [], 0
    for b in (1, 7, 100, 3, 389):
        parts.append(f(u[i:i + b]))
        i += b
    assert np.allclose(np.concatenate(parts), batch, rtol=0, atol=1e-14)


def test_zero_time_constant_passes_the_command_through():
    u = np.arange(10.0)
    assert np.array_equal(LagFilter(0.0, 0.02)(u), u)
