"""Stepped inputs: the edges' timing inside their sample interval is an uncertainty the standard errors carry."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from linear_fixture import GEOMETRY, TRUE, Excitation, simulate

from durumi_fdi.estimate.estimator import estimate_window
from durumi_fdi.estimate.params import EstimateParams
from durumi_fdi.estimate.signals import extract
from durumi_fdi.estimate.timing import step_jumps, timing_modes
from durumi_fdi.estimate.types import Window

P = EstimateParams(max_corr=0.995, consistency_alpha=0.0)  # the timing term alone


def _estimate(ff, params: EstimateParams, start_s: float = 4.0, end_s: float = 24.0, surface: str = "elevator"):
    t0 = ff.flight.start_ns
    w = Window(t0 + int(start_s * 1e9), t0 + int(end_s * 1e9), "excitation", surface)
    return estimate_window(extract(ff.flight, w.start_ns, w.end_ns, GEOMETRY.aileron_signs), w, GEOMETRY, params)


def test_step_part_is_zero_for_a_smooth_input_and_whole_for_an_isolated_step():
    t = np.arange(500) * 0.02
    smooth = 0.05 * np.sin(2 * np.pi * 0.7 * t) + 0.01 * t
    assert np.max(np.abs(step_jumps(smooth))) < 1e-3 * 0.05  # third-order remainder where the slope peaks
    u = np.zeros(100)
    u[40:] = 0.1
    u[70:] = -0.05
    j = step_jumps(u)
    assert j[39] == pytest.approx(0.1) and j[69] == pytest.approx(-0.15)
    assert np.count_nonzero(j) == 2


def test_timing_mode_is_the_transform_error_of_displacing_every_edge_alike():
    """Shifting a staircase's edges by d changes its transform by d * mode / sigma (to first order)."""
    dt, d = 0.02, 0.002
    f = np.linspace(0.1, 1.0, 10)
    t = np.arange(1000) * dt
    edges, sizes = np.array([3.01, 4.21, 5.01, 5.41]), np.array([0.05, -0.1, 0.1, -0.1])

    def transform(shift: float) -> np.ndarray:  # exact transform of the piecewise-constant input
        return np.array([np.sum(sizes * np.exp(-2j * np.pi * fk * (edges + shift))) / (2j * np.pi * fk) for fk in f])

    u = np.array([np.sum(sizes[ti >= edges]) for ti in t])  # sampled: each edge inside its interval
    mode = timing_modes(step_jumps(u), dt, f, sigma_s=1.0)[:, 0]
    change = transform(d) - transform(0.0)
    # the mode puts each edge at its interval's middle: right to O(dt) in phase
    assert np.allclose(change, -d * mode, rtol=0.1, atol=1e-4 * np.abs(change).max())


def test_multisine_standard_errors_do_not_change_with_the_timing_term():
    ff = simulate(11, 30, [Excitation("elevator", 4, 20, 0.035)])
    with_t = _estimate(ff, P)
    without = _estimate(ff, replace(P, timing_fraction=0.0))
    assert with_t.ok and without.ok
    for c in ("Cm_de", "Cm_q", "Cm_alpha"):
        assert with_t.stderr[c] == pytest.approx(without.stderr[c], rel=1e-4)


def test_3211_timing_error_is_covered_by_the_standard_error():
    """Regression (JSBSim 3-2-1-1: Cm_de -5.6 %, 20 % of windows within 2 sigma): the same 3-2-1-1 logged with its
    edges at four places inside the sample interval scatters Cm_de and Cm_q by several per cent; with the
    timing term every error is within 2.5 sigma and the standard error matches that scatter, without it the
    standard error is several times too small."""
    errs, se, se0 = [], [], []
    for off in (0.0, 0.005, 0.01, 0.015):
        ff = simulate(7, 30, [Excitation("elevator", 4.0 + off, 20.0, 0.05, kind="3211")], noise=0.3, gust=0,
                      moment_noise=0)
        e = _estimate(ff, P)
        e0 = _estimate(ff, replace(P, timing_fraction=0.0))
        assert e.ok, e.reason
        errs.append([e.values[c] - TRUE[c] for c in ("Cm_de", "Cm_q")])
        se.append([e.stderr[c] for c in ("Cm_de", "Cm_q")])
        se0.append([e0.stderr[c] for c in ("Cm_de", "Cm_q")])
    errs, se, se0 = np.array(errs), np.array(se), np.array(se0)
    assert np.all(np.abs(errs) < 2.5 * se)
    assert np.any(np.abs(errs) > 3 * se0)  # the bias the timing term accounts for is real
    scatter = errs.std(axis=0)
    assert np.all((0.6 * scatter < se.mean(axis=0)) & (se.mean(axis=0) < 1.6 * scatter))
