"""Membership functions: eight groups over a common universe, normalised to max 1."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from durumi_fdi.fdi.membership import MembershipFunction, build_memberships, membership_function, universe


def test_sets_share_one_universe_of_eight_groups():
    rng = np.random.default_rng(1)
    mfs = build_memberships({"normal": rng.normal(-1.0, 0.05, 200), "elevator": rng.normal(-0.5, 0.05, 100)})
    n, f = mfs["normal"], mfs["elevator"]
    assert n.groups == f.groups == 8
    np.testing.assert_array_equal(n.edges, f.edges)
    assert n.mu.max() == 1.0 and f.mu.max() == 1.0
    assert n.at(-1.0) > 0.5 and n.at(-0.5) == 0.0
    assert f.at(-0.5) > 0.5 and f.at(-1.0) == 0.0
    assert n.count == 200


def test_histogram_is_normalised_by_its_largest_group():
    edges = np.arange(9.0)
    mf = membership_function([0.5, 1.5, 1.5, 1.5, 1.6, 7.9], edges)
    np.testing.assert_allclose(mf.mu, [0.25, 1.0, 0, 0, 0, 0, 0, 0.25])


def test_outside_universe_is_zero_and_edges_are_inclusive():
    mf = membership_function([0.0, 8.0], np.arange(9.0))
    assert mf.at(0.0) == 1.0 and mf.at(8.0) == 1.0
    assert mf.at(-0.01) == 0.0 and mf.at(8.01) == 0.0


def test_linear_interpolation_between_centres():
    mf = MembershipFunction(np.arange(3.0), np.array([0.0, 1.0]), interpolation="linear")
    assert mf.at(0.5) == 0.0 and mf.at(1.5) == 1.0
    assert mf.at(1.0) == pytest.approx(0.5)
    assert mf.at(0.2) == 0.0  # flat in the outer half bin


def test_smoothing_spreads_membership_to_neighbours():
    edges = np.arange(9.0)
    plain = membership_function([3.5] * 10, edges)
    smooth = membership_function([3.5] * 10, edges, smoothing=1.0)
    assert plain.mu[2] == 0.0 and smooth.mu[2] > 0.3
    assert smooth.mu.max() == 1.0


def test_degenerate_range_still_has_bins():
    e = universe([2.0, 2.0, 2.0])
    assert e.size == 9 and e[0] < 2.0 < e[-1]


def test_padding_widens_the_universe():
    e = universe([0.0, 1.0], groups=8, pad=0.25)
    assert e[0] == pytest.approx(-0.25) and e[-1] == pytest.approx(1.25)


def test_bad_membership_functions_are_rejected():
    with pytest.raises(ValueError, match="edges"):
        MembershipFunction(np.arange(3.0), np.array([1.0]))
    with pytest.raises(ValueError, match="increasing"):
        MembershipFunction(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="interpolation"):
        MembershipFunction(np.arange(3.0), np.array([1.0, 0.0]), interpolation="cubic")


@given(st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=50), st.integers(1, 16))
def test_every_value_is_in_a_group_of_its_own_set(values, groups):
    mfs = build_memberships({"a": values}, groups=groups)
    mf = mfs["a"]
    assert mf.mu.max() == pytest.approx(1.0)
    assert all(mf.at(v) > 0 for v in values)
