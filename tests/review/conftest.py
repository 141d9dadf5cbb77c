"""Fixtures of the review tests (the flights themselves are built in ``review_fixture``)."""

from __future__ import annotations

import pytest
from review_fixture import result_flight

from durumi_fdi.flight import Flight


@pytest.fixture
def flight() -> Flight:
    return result_flight()
