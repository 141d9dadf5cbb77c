"""Rough air for the thrust monitor: the air level is the trailing scatter of the residual's short mean,
causal (it ends the baseline gap before t), and the scale never tightens the limit."""

from __future__ import annotations

import math

import numpy as np

from durumi_fdi.fdi.monitor_params import ThrustParams
from durumi_fdi.fdi.thrust_air import air_base, air_level, air_scale

S = 1_000_000_000
P = ThrustParams()


def _series(std: float, seconds: float = 120.0, hz: float = 50.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(int(seconds * hz)) * int(S / hz)
    return t, np.random.default_rng(seed).normal(0.0, std, len(t))


def test_the_level_is_the_scatter_over_the_baseline_window_and_undefined_before_it_is_covered():
    t, x = _series(0.05)
    lv = air_level(t, x, P)
    early = t < (P.baseline_gap_s + P.min_baseline_s) * S
    assert np.isnan(lv[early]).all() and np.isfinite(lv[~early]).all()
    assert math.isclose(float(np.median(lv[~early])), 0.05, rel_tol=0.1)
    assert np.allclose(air_level(t, np.full(len(t), 0.3), P)[~early], 0.0, atol=1e-6)


def test_the_level_at_t_ignores_the_last_baseline_gap_so_a_loss_under_way_does_not_widen_its_own_limit():
    t, x = _series(0.02)
    step = x.copy()
    step[t >= 60 * S] -= 1.0  # a thrust loss at 60 s
    a, b = air_level(t, x, P), air_level(t, step, P)
    before = t < (60 + P.baseline_gap_s) * S
    assert np.array_equal(a[before], b[before], equal_nan=True)
    assert b[t == 70 * S][0] > 5 * a[t == 70 * S][0]


def test_the_scale_is_the_level_over_the_healthy_base_clipped_and_one_without_a_base():
    lv = np.array([np.nan, 0.005, 0.01, 0.02, 0.05, 1.0])
    assert np.allclose(air_scale(lv, 0.01, P), [1.0, 1.0, 1.0, 2.0, 3.0, 3.0])
    assert np.array_equal(air_scale(lv, None, P), np.ones(6))
    off = ThrustParams(air_scaling=False)
    assert np.array_equal(air_scale(lv, 0.01, off), np.ones(6))
    assert air_base([np.array([0.01, 0.02, np.nan]), np.array([0.04]), np.array([np.nan])]) == 0.0275
    assert air_base([np.array([np.nan])]) is None
