"""Dryden gusts at the MIL-F-8785C intensities, and the DAQ's noise, biases and rates."""

from __future__ import annotations

import numpy as np
import pytest

from durumi_fdi.model.aircraft import SensorSpec
from durumi_fdi.model.sensors import draw_errors, gps_mask, measured_columns, wrap_pi
from durumi_fdi.model.turbulence import dryden_gusts, dryden_params


def test_light_turbulence_at_150_m_has_the_spec_intensities_and_scales():
    p = dryden_params(150.0, "light")
    h_ft = 150 / 0.3048
    assert p.sigma_w == pytest.approx(0.1 * 15 * 0.514444)
    assert p.sigma_u == pytest.approx(p.sigma_w / (0.177 + 0.000823 * h_ft) ** 0.4)
    assert p.L_w == pytest.approx(150.0)
    g = dryden_gusts(np.random.default_rng(5), 200_000, 0.01, 22.0, 150.0, "light")
    assert np.std(g, axis=0) == pytest.approx([p.sigma_u, p.sigma_v, p.sigma_w], rel=0.08)
    # the w gust decorrelates over ~L_w/V = 7 s, not per sample
    w = g[:, 2] - g[:, 2].mean()
    assert np.corrcoef(w[:-100], w[100:])[0, 1] > 0.8  # 1 s apart


def test_gusts_are_seeded_and_level_none_is_calm_without_shifting_the_stream():
    a = dryden_gusts(np.random.default_rng(1), 1000, 0.01, 22.0, 150.0)
    b = dryden_gusts(np.random.default_rng(1), 1000, 0.01, 22.0, 150.0)
    assert np.array_equal(a, b)
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    assert np.all(dryden_gusts(r1, 500, 0.01, 22.0, 150.0, "none") == 0)
    dryden_gusts(r2, 500, 0.01, 22.0, 150.0, "severe")
    assert r1.random() == r2.random()
    with pytest.raises(ValueError, match="turbulence level"):
        dryden_params(150.0, "stormy")


def test_sensor_errors_have_their_sigmas_and_a_constant_bias_per_flight():
    spec = SensorSpec(noise={"q": 0.01, "airspeed": 0.5}, bias={"airspeed": 1.0}, bias_sigma={"q": 0.02})
    e = draw_errors(spec, 50_000, np.random.default_rng(0))
    assert np.std(e["q"]) == pytest.approx(0.01, rel=0.03) and np.std(e["airspeed"]) == pytest.approx(0.5, rel=0.03)
    assert np.mean(e["airspeed"]) == pytest.approx(1.0, abs=0.01)
    assert np.all(e["alpha"] == 0)  # no sigma, no bias: exact
    other = draw_errors(spec, 50_000, np.random.default_rng(1))
    assert abs(np.mean(e["q"]) - np.mean(other["q"])) > 1e-4  # random bias differs per flight


def test_gps_columns_are_logged_at_their_own_rate_and_yaw_is_wrapped():
    n = 100
    mask = gps_mask(n, 50.0, 10.0)
    assert mask.sum() == 20 and mask[0] and mask[5] and not mask[1]
    true = {c: np.zeros(n) for c in ("airspeed", "alpha", "beta", "p", "q", "r", "ax", "ay", "az", "roll",
                                     "pitch", "yaw", "north", "east", "down", "vn", "ve", "vd")}
    true["yaw"] = np.full(n, 3.2)
    cols = measured_columns(true, {c: np.zeros(n) for c in true}, mask)
    assert np.isnan(cols["north"][1]) and cols["north"][5] == 0 and np.all(np.isfinite(cols["p"]))
    assert np.allclose(cols["yaw"], 3.2 - 2 * np.pi)
    assert wrap_pi(np.array([np.pi]))[0] == np.pi
    with pytest.raises(ValueError, match="must divide"):
        gps_mask(n, 50.0, 7.0)
