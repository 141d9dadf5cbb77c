"""Normal-only reference: membership of the normal set, similarity to normal, Eq. 13 per surface."""

from __future__ import annotations

import math

import numpy as np
import pytest

from durumi_fdi.fdi.normal_reference import build_normal_reference, mixed_normal_similarity, normal_feature


def _normal(n: int = 400, seed: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).normal(10.0, 2.0, n)


def test_similarity_is_high_at_the_normal_mode_and_zero_far_outside():
    ref = build_normal_reference({"k": _normal()}, min_count=20)
    assert ref.similarity("k", 10.0, point="crisp") > 0.8
    assert ref.similarity("k", 40.0, point="crisp") == 0.0
    assert ref.similarity("k", -20.0, 0.5) == pytest.approx(0.0, abs=1e-9)
    # a poorly determined estimate is blurred towards the set's mean membership, a sharp one is not
    sharp, blurred = ref.similarity("k", 4.0, 0.1), ref.similarity("k", 4.0, 5.0)
    assert sharp < blurred


def test_the_universe_quantile_keeps_a_wild_window_from_stretching_the_groups():
    v = np.append(_normal(), 500.0)
    wide = normal_feature("k", v)
    core = normal_feature("k", v, quantile=0.005)
    assert wide.membership.universe[1] > 400 and core.membership.universe[1] < 30
    assert core.membership.at(500.0) == 0.0
    # the core's groups resolve the normal spread: a value 3 sigma low is clearly less similar than the mode
    assert core.membership.at(4.0) < 0.3 < core.membership.at(10.0)


def test_a_feature_with_too_few_normal_values_gets_no_membership_and_a_note():
    ref = build_normal_reference({"k": _normal(), "few": [1.0, 2.0]}, min_count=20)
    assert "few" not in ref.features and any("few" in n for n in ref.notes)
    assert math.isnan(ref.similarity("few", 1.0))


def test_windows_of_each_length_have_their_own_normal_set():
    ref = build_normal_reference({}, by_length={8.0: {"k": _normal(seed=1)}, 16.0: {"k": _normal(seed=2) + 20}})
    assert ref.similarity("k", 10.0, point="crisp", length_s=8.0) > 0.8
    assert ref.similarity("k", 10.0, point="crisp", length_s=16.0) == 0.0
    assert math.isnan(ref.similarity("k", 10.0, length_s=12.0))


def test_positions_and_splits_are_carried():
    ref = build_normal_reference({}, {"rudder_left": _normal() * 0.01}, {"aileron": 0.002})
    assert ref.position_similarity("rudder_left", 0.1) > 0.5
    assert ref.position_similarity("rudder_left", math.radians(25)) == 0.0
    assert ref.split_max == {"aileron": 0.002}


def test_eq13_mix_ignores_unweighted_and_missing_features():
    s, w = mixed_normal_similarity({"a": 0.2, "b": 0.8, "c": math.nan, "d": 0.0}, {"a": 1.0, "b": 3.0, "d": 0.0})
    assert s == pytest.approx((0.2 + 3 * 0.8) / 4) and w == 4.0
    assert math.isnan(mixed_normal_similarity({"d": 0.1}, {"d": 0.0})[0])
