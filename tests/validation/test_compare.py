"""The comparison machinery: truth windows, matching, summaries, and the rotary-gust diagnostic."""

from __future__ import annotations

from pathlib import Path

import pytest

from durumi_fdi.estimate.types import EXCITATION, Window
from durumi_fdi.validation.compare import (
    CoefficientError,
    FlightComparison,
    _best_match,
    exact_moment_fit,
    summarize,
    truth_windows,
)
from durumi_fdi.validation.jsbsim_flight import JsbsimPlan


def test_truth_windows_join_simultaneous_surfaces(c172p_flight) -> None:
    ws = truth_windows(c172p_flight.truth)
    assert [(w.surface, w.start_ns, w.end_ns) for w in ws] == [
        ("elevator", 15_000_000_000, 40_000_000_000), ("aileron+rudder", 55_000_000_000, 80_000_000_000)]


def test_an_estimate_matches_the_truth_window_it_mostly_covers_on_a_common_surface() -> None:
    truth = [Window(0, 10, EXCITATION, "elevator"), Window(20, 30, EXCITATION, "aileron+rudder")]
    assert _best_match(Window(1, 9, EXCITATION, "elevator"), truth) == 0
    assert _best_match(Window(21, 30, EXCITATION, "rudder"), truth) == 1
    assert _best_match(Window(0, 10, EXCITATION, "rudder"), truth) is None
    assert _best_match(Window(8, 14, EXCITATION, "elevator"), truth) is None  # a third of the shorter
    assert _best_match(Window(2, 5, EXCITATION, "elevator"), truth) == 0  # a short window inside


def test_summary_measures_bias_scatter_and_coverage() -> None:
    errs = [CoefficientError("Cm_de", est, 0.015, -1.4, -1.0) for est in (-0.98, -1.0, -1.02, -1.1)]
    comp = FlightComparison(Path("f.csv"), "calm", 1, "truth", [], [], errs)
    (row,) = summarize([comp])
    assert row.n == 4 and row.median_estimate == pytest.approx(-1.01)
    assert row.median_rel_equivalent == pytest.approx(-0.01)
    assert row.median_rel_true == pytest.approx((-1.01 + 1.4) / 1.4)
    assert row.max_abs_rel_equivalent == pytest.approx(0.1)
    assert row.coverage_2sigma == pytest.approx(0.75)  # -1.1 is 6.7 sigma out


def test_rotary_gusts_explain_the_damping_bias_in_turbulence() -> None:
    d = exact_moment_fit(JsbsimPlan(turbulence="light"), 1)
    eq, air, gyro = d["equivalent"], d["air"], d["inertial"]
    for k in ("Cm_q", "Cm_de", "Cl_p", "Cl_da"):
        assert air[k] == pytest.approx(eq[k], rel=0.05), k  # air-relative rates: the truth comes back
    assert abs(gyro["Cm_q"]) < 0.9 * abs(eq["Cm_q"])  # gyro rates: damping visibly too small
    assert abs(gyro["Cl_p"]) < 0.95 * abs(eq["Cl_p"])
