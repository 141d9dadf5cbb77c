"""Recursive Fourier transform: equals the direct DFT, streams in any blocks, exact derivative identity."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from durumi_fdi.estimate.fourier import (
    PAPER_FREQS_HZ,
    RecursiveFourier,
    direct_dft,
    finite_fourier,
    frequency_grid,
    leakage_kernel,
    trapezoid_weights,
)


def test_paper_grid_is_50_frequencies_from_0_02_to_1_hz():
    assert len(PAPER_FREQS_HZ) == 50
    assert PAPER_FREQS_HZ[0] == pytest.approx(0.02) and PAPER_FREQS_HZ[-1] == pytest.approx(1.0)
    assert np.allclose(np.diff(PAPER_FREQS_HZ), 0.02)
    assert np.allclose(frequency_grid(), PAPER_FREQS_HZ)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 900), s=st.integers(1, 4), dt=st.floats(0.005, 0.5), seed=st.integers(0, 2**31),
       rule=st.sampled_from(["trapezoid", "rectangle"]))
def test_recursive_transform_equals_the_direct_dft(n, s, dt, seed, rule):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, s))
    f = np.sort(rng.uniform(0.0, 0.5 / dt, size=7))
    t = np.arange(n) * dt
    w = trapezoid_weights(t) if rule == "trapezoid" else np.full(n, dt)
    ref = direct_dft(t, x, f, w)
    got = finite_fourier(x, dt, f, rule)
    assert np.allclose(got, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())


@settings(max_examples=40, deadline=None)
@given(blocks=st.lists(st.integers(1, 400), min_size=1, max_size=12), seed=st.integers(0, 2**31))
def test_streaming_in_any_blocks_equals_one_batch(blocks, seed):
    rng = np.random.default_rng(seed)
    n = sum(blocks)
    x = rng.normal(size=(n, 3))
    rf = RecursiveFourier(PAPER_FREQS_HZ, 0.02, 3)
    i = 0
    for b in blocks:
        rf.update(x[i:i + b])
        i += b
    batch = finite_fourier(x, 0.02, PAPER_FREQS_HZ)
    assert np.allclose(rf.transform(), batch, rtol=1e-11, atol=1e-12 * max(1.0, np.abs(batch).max()))
    assert rf.n_samples == n


def test_the_raw_sum_is_the_papers_recursion_literally():
    rng = np.random.default_rng(1)
    x = rng.normal(size=200)
    f = np.array([0.1, 0.37, 0.9])
    X = np.zeros(3, complex)
    for i, xi in enumerate(x):  # X_i = X_{i-1} + x_i exp(-j w t_i)
        X = X + xi * np.exp(-1j * 2 * np.pi * f * i * 0.02)
    rf = RecursiveFourier(f, 0.02, 1)
    for xi in x:
        rf.update(np.array([[xi]]))
    assert np.allclose(rf.raw_sum()[:, 0], X, rtol=1e-12)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_permuting_the_frequency_grid_permutes_the_transform(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(500, 2))
    perm = rng.permutation(len(PAPER_FREQS_HZ))
    a = finite_fourier(x, 0.02, PAPER_FREQS_HZ)
    b = finite_fourier(x, 0.02, PAPER_FREQS_HZ[perm])
    assert np.allclose(a[perm], b, rtol=1e-12, atol=1e-13)


def test_derivative_identity_with_the_boundary_term_is_exact_for_a_window_not_at_trim():
    dt = 0.02
    t = np.arange(1001) * dt
    x = np.sin(2 * np.pi * 0.33 * t + 0.4) + 0.5 * np.cos(2 * np.pi * 0.71 * t) + 0.2 * t
    xdot = (2 * np.pi * 0.33 * np.cos(2 * np.pi * 0.33 * t + 0.4) - 0.5 * 2 * np.pi * 0.71 * np.sin(2 * np.pi * 0.71 * t)
            + 0.2)
    rf = RecursiveFourier(PAPER_FREQS_HZ, dt, 1)
    rf.update(x[:, None])
    truth = finite_fourier(xdot, dt, PAPER_FREQS_HZ)
    with_boundary = rf.derivative()[:, 0]
    without = 1j * 2 * np.pi * PAPER_FREQS_HZ * rf.transform()[:, 0]
    err = np.abs(with_boundary - truth).max() / np.abs(truth).max()
    assert err < 1e-3
    assert np.abs(without - truth).max() / np.abs(truth).max() > 30 * err


def test_leakage_kernel_closed_form_matches_the_sum():
    n, dt = 777, 0.02
    t = np.arange(n) * dt
    w2 = trapezoid_weights(t) ** 2
    nu = np.array([0.0, 0.013, 0.02, 0.5, 1.7])
    direct = np.array([np.sum(w2 * np.exp(-2j * np.pi * v * t)) for v in nu])
    assert np.allclose(leakage_kernel(nu, n, dt), direct, rtol=1e-10, atol=1e-14)


def test_a_block_with_nan_is_refused():
    rf = RecursiveFourier([0.1], 0.02, 1)
    with pytest.raises(ValueError, match="NaN"):
        rf.update(np.array([[1.0], [np.nan]]))
