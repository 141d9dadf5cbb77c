"""One JSBSim flight through ingest -> segment -> estimate lands on the JSBSim truth.

Tolerances come from docs/validation-jsbsim.md (calm air, segmenter windows, 10 seeds): the worst
errors against the equivalent derivatives were Cm_de 2.8 %, Cm_alpha 1.8 %, CL_alpha 2.0 %,
Cl_p 0.9 % (scatter 1.3 / 0.8 / 0.8 / 0.2 %, median bias -0.7 / -0.1 / +0.7 / +0.6 %). The bounds
below leave about 3-7 scatter-sigmas beyond the bias, so a pass is no accident and a real
regression (a few % of bias) fails.
"""

from __future__ import annotations

import pytest

from durumi_fdi.validation.compare import compare_flight
from durumi_fdi.validation.jsbsim_flight import write_flight

TOLERANCE = {"Cm_de": 0.05, "Cm_alpha": 0.04, "CL_alpha": 0.04, "Cl_p": 0.02}


@pytest.fixture(scope="module")
def comparison(c172p_flight, tmp_path_factory):
    csv, _ = write_flight(c172p_flight, tmp_path_factory.mktemp("jsbsim"), "e2e")
    return compare_flight(csv, segmentation="segment")


def test_the_segmenter_finds_both_excitation_windows(comparison) -> None:
    assert comparison.missed == [] and comparison.unmatched == 0


@pytest.mark.parametrize("name", sorted(TOLERANCE))
def test_the_paper_coefficients_land_on_the_jsbsim_truth(comparison, name) -> None:
    (err,) = [e for e in comparison.errors if e.name == name]
    assert abs(err.rel_equivalent) < TOLERANCE[name], err


def test_without_alphadot_the_estimator_finds_the_folded_pitch_derivatives(comparison) -> None:
    # Cm_alphadot = -7.3 moves Cm_q from -12.5 to -19.5 and Cm_alpha from -1.99 to -1.69: the estimates
    # must sit on the folded values, not on the aircraft's own.
    errs = {e.name: e for e in comparison.errors}
    for name in ("Cm_q", "Cm_alpha"):
        assert abs(errs[name].rel_equivalent) < 0.06
        assert abs(errs[name].rel_true) > 0.12
