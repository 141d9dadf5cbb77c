"""Membership functions (Fig. 5) and the coefficient scatter (Fig. 2) from a real reference file."""

from __future__ import annotations

import numpy as np
import pytest
from review_fixture import entity_table, log_to_rrd, read_rrd, small_reference, with_schemas

from durumi_fdi import names
from durumi_fdi.errors import ConfigError
from durumi_fdi.fdi.reference import load_reference
from durumi_fdi.mcapio import write_flight
from durumi_fdi.review import save_rrd
from durumi_fdi.review.reference import SPACE, scatter_axes


@pytest.fixture(scope="module")
def ref_file(tmp_path_factory):
    return small_reference().save(tmp_path_factory.mktemp("ref") / "ref.json")


def test_membership_functions_are_bar_charts_over_each_universe(tmp_path, flight, ref_file):
    ref = load_reference(ref_file)
    review = log_to_rrd(flight, tmp_path / "f.rrd", reference=ref_file)
    ents = read_rrd(tmp_path / "f.rrd")
    assert review.content.membership_features == list(ref.features)
    for fname, feat in ref.features.items():
        for s in ("normal", "elevator", "rudder"):
            tab = entity_table(ents[f"/reference/membership/{fname}/{s}"])
            assert "flight_time" not in tab  # static
            (values,), (abscissa,), (widths,) = tab["BarChart:values"], tab["BarChart:abscissa"], tab["BarChart:widths"]
            np.testing.assert_allclose(values["buffer"], feat.membership[s].mu)
            np.testing.assert_allclose(abscissa["buffer"], feat.edges[:-1])  # a bar spans [abscissa, + width]
            np.testing.assert_allclose(widths, np.diff(feat.edges), rtol=1e-6)


def test_this_flights_window_estimates_are_marked_on_the_membership_functions(tmp_path, flight, ref_file):
    log_to_rrd(flight, tmp_path / "f.rrd", reference=ref_file)
    tab = entity_table(read_rrd(tmp_path / "f.rrd")["/reference/membership/Cm_de/this_flight"])
    est = flight.channel(names.ESTIMATES)["cm_de"]
    finite = est[np.isfinite(est)]
    centres = np.asarray(tab["BarChart:abscissa"][0]["buffer"]) + np.asarray(tab["BarChart:widths"][0]) / 2
    np.testing.assert_allclose(centres, finite, rtol=0, atol=1e-6)


def test_scatter_has_each_set_at_its_mean_and_the_flights_windows(tmp_path, flight, ref_file):
    ref = load_reference(ref_file)
    log_to_rrd(flight, tmp_path / "f.rrd", reference=ref_file)
    ents = read_rrd(tmp_path / "f.rrd")
    axes = scatter_axes(ref)
    assert axes == ("Cm_alpha", "CL_alpha", "Cm_de")
    normal = entity_table(ents[f"{SPACE}/normal"])
    np.testing.assert_allclose(normal["Ellipsoids3D:centers"][0], [ref.features[a].stats["normal"].mean for a in axes])
    (pts,) = entity_table(ents[f"{SPACE}/this_flight"])["Points3D:positions"]
    est = flight.channel(names.ESTIMATES)
    want = np.column_stack([est["cm_alpha"], est["cl_alpha"], est["cm_de"]])[:3]  # window 4 has no values
    np.testing.assert_allclose(np.array(pts).reshape(-1, 3), want, rtol=0, atol=1e-6)


def test_a_bad_reference_file_is_one_clear_error_before_anything_is_written(tmp_path, flight):
    mcap = write_flight(tmp_path / "f.mcap", with_schemas(flight), stage="test")
    bad = tmp_path / "ref.json"
    bad.write_text('{"format": "durumi-fdi reference", "version": 1}')
    with pytest.raises(ConfigError, match="ref.json"):
        save_rrd([mcap], tmp_path / "out.rrd", reference=bad)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.mcap", "ref.json"]
