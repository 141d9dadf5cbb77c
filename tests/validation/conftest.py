"""Fixtures of the JSBSim validation tests: one trimmed, excited c172p flight flown once per session."""

from __future__ import annotations

import pytest

pytest.importorskip("jsbsim")

from durumi_fdi.validation.jsbsim_flight import JsbsimFlight, JsbsimPlan, fly  # noqa: E402


@pytest.fixture(scope="session")
def c172p_flight() -> JsbsimFlight:
    """The default 100 s plan (elevator multisine 15-40 s, aileron+rudder 55-80 s), seed 11 (~1 s)."""
    return fly(JsbsimPlan(), seed=11)
