"""The validation report regenerates from scratch (one seed per scenario)."""

from __future__ import annotations

import pytest

from durumi_fdi.validation.report import main


@pytest.mark.slow
def test_report_regenerates_with_every_section(tmp_path) -> None:
    out = tmp_path / "validation-jsbsim.md"
    assert main(["--seeds", "1", "--out", str(out)]) == 0
    text = out.read_text()
    for heading in ("## The truth", "### calm — segmenter windows", "### light turbulence — truth windows",
                    "## Where the estimator loses", "### A yaw damper left on", "## Regenerate"):
        assert heading in text
    assert "| **Cm_de** | elevator |" in text
