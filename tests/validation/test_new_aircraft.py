"""docs/new-aircraft.md: its commands run as written (small), its layout reads back, its labels reach the
reference and the evaluation, and the page shows the commands the figures came from."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from durumi_fdi import names
from durumi_fdi.jobs.ingest import ingest
from durumi_fdi.validation.newac_report import (
    REPO,
    TRUTHS,
    analyse,
    commands,
    criteria,
    inspect_commands,
    run_commands,
)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory) -> Path:
    """The page's J3Cub commands with two training flights per condition and one held-out flight each."""
    out = tmp_path_factory.mktemp("j3cub")
    run_commands(commands("J3Cub", train=2, heldout=1, healthy=1), out)
    return out


def test_one_log_reads_by_hand_as_the_page_shows(small_run) -> None:
    text = run_commands(inspect_commands("J3Cub"), small_run)
    assert (small_run / "normal_00.mcap").is_file() and "/controls" in text


def test_the_pages_commands_run_and_give_a_reference_and_an_evaluation(small_run) -> None:
    assert len(list((small_run / "est").glob("*.mcap"))) == 8
    assert len(list((small_run / "results").glob("*.mcap"))) == 4
    assert (small_run / "report" / "report.md").is_file()
    a = analyse(small_run, "J3Cub")
    notes = " ".join(a.reference_notes)
    assert "the labelled flights' measured trims" in notes and "no simulator model" in notes
    assert "no [derivatives] table" in notes  # every fallback said
    assert a.feedback_refused == 0 and a.excitation_windows == 24
    assert a.elevator_ok >= 10 and {r.condition for r in a.rows} == {"normal", "elevator_half_stuck",
                                                                      "elevator_loss", "aileron_stuck"}
    assert len(criteria(a)) == 4 + 3 * len(TRUTHS)  # detection, then error, coverage, baseline per truth
    assert all(math.isfinite(r.truth_time_u) for r in a.rows)
    by = a.evaluation["methods"]["detect"]["by_condition"]
    assert sum(v["flights"] for v in by.values()) == 4


def test_the_committed_column_map_is_the_one_the_campaign_writes(small_run) -> None:
    for model in ("j3cub",):
        written = (small_run / "flights" / f"jsbsim_{model}.toml").read_text()
        assert written == (REPO / "docs" / "examples" / f"jsbsim_{model}.toml").read_text()


def test_jsbsim_s_own_layout_reads_back_as_the_canonical_flight(small_run) -> None:
    csv = small_run / "flights" / "train" / "normal_00.csv"
    assert csv.read_text().split("\n", 1)[0].startswith("Time,/fdm/jsbsim/velocities/vt-fps,")
    flight = ingest(csv, aircraft=REPO / "pipeline" / "aircraft" / "j3cub_jsbsim.toml",
                    column_map=REPO / "docs" / "examples" / "jsbsim_j3cub.toml")
    assert not flight.has(names.TRUTH)
    imu, ctrl = flight.channel(names.IMU), flight.channel(names.CONTROLS)
    assert np.median(imu["az"][:200]) == pytest.approx(-9.78, abs=0.05)  # level flight, specific force up
    np.testing.assert_array_equal(ctrl["elevator_left"], ctrl["elevator_right"])
    np.testing.assert_allclose(ctrl["aileron_right"], -ctrl["aileron_left"])
    assert np.median(ctrl["elevator_left"][:200]) == pytest.approx(math.radians(-1.88), abs=math.radians(0.05))
    assert flight.has(names.POSITION)


def test_the_page_shows_the_commands_its_figures_came_from() -> None:
    page = (REPO / "docs" / "new-aircraft.md").read_text()
    for model in ("J3Cub", "c182"):
        assert commands(model).rstrip() in page
    assert inspect_commands("J3Cub").rstrip() in page
    assert "rtpid-style" in page and "{{" not in page


def test_a_labels_table_labels_results_that_carry_no_truth_and_a_missing_row_is_named(small_run, tmp_path) -> None:
    from durumi_fdi.errors import StageError
    from durumi_fdi.jobs.evaluate import evaluate_files
    from durumi_fdi.jobs.reference import reference_from_files

    results = sorted((small_run / "results").glob("*.mcap"))
    labels = small_run / "flights" / "heldout" / "labels.csv"
    ev = evaluate_files(results, reference=small_run / "ref.json", labels=labels)
    assert not ev["skipped"] and len(ev["flights"]) == 4
    partial = tmp_path / "labels.csv"
    partial.write_text("\n".join(labels.read_text().splitlines()[:-1]) + "\n")  # one flight left out
    with pytest.raises(StageError, match="does not list it"):
        reference_from_files(results, labels=partial)


def test_auto_takes_the_derivatives_over_the_flights_and_model_is_refused_without_a_model(small_run, tmp_path) -> None:
    from durumi_fdi.errors import ConfigError
    from durumi_fdi.jobs.reference import reference_from_files

    ac = tmp_path / "j3cub_with_derivatives.toml"
    ac.write_text((REPO / "pipeline" / "aircraft" / "j3cub_jsbsim.toml").read_text() + """
[derivatives]
source = "JSBSim J3Cub XML at 45 kt (a test)"
CL_0 = 0.16
CL_alpha = 7.6
CL_de = 0.33
Cm_0 = -0.005
Cm_alpha = -1.15
Cm_de = -1.6
""")
    est = sorted((small_run / "est").glob("*.mcap"))
    labels = small_run / "flights" / "train" / "labels.csv"
    ref = reference_from_files(est, aircraft=str(ac), labels=labels)
    assert ref.active_trim_table == "j3cub_jsbsim_derivatives_trim"
    assert "no simulator model" in ref.notes[0] and "a test" in ref.notes[0]
    assert ref.trim["elevator"].slope_source in ("model", "fit")
    flights = reference_from_files(est, aircraft=str(ac), labels=labels, trim_table="flights")
    assert flights.active_trim_table == "j3cub_jsbsim_flights_trim"
    with pytest.raises(ConfigError, match="needs an aircraft file with a simulator model"):
        reference_from_files(est, aircraft=str(ac), labels=labels, trim_table="model")
    none = reference_from_files(est, labels=labels, trim_table="none")
    assert none.active_trim_table is None and "halves-balance" in " ".join(none.notes)


@pytest.mark.slow
def test_the_page_regenerates_small(tmp_path) -> None:
    """The page's "quick look" command (the same commands again, one flight of each, ~40 s)."""
    from durumi_fdi.validation.newac_report import main

    page = tmp_path / "page.md"
    assert main(["--train", "2", "--heldout", "1", "--healthy", "1", "--no-c182", "--out", str(page)]) == 0
    text = page.read_text()
    assert "What the issue asked for, measured" in text
    assert "--seed 3001" in text and text.count("| held-out flights |") == 2  # the J3Cub's, and its recheck
