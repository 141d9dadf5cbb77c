"""The onboard check's limit floor from a false-alarm rate per flight hour (model.onboard_scatter)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from durumi_fdi.model.onboard_scatter import floors, observed, rice_floor, rice_rate, settled, stretches

DT = 0.02  # the FCC cycle [s]
SURFACES = ("elevator", "aileron", "rudder")


def healthy_flights(n=300, sigma_b=0.004, sigma_w=0.002, seconds=120.0, seed=1):
    """Synthetic checks: per-flight offset b ~ N(0, sigma_b) plus a 2-s running mean of white noise scaled to
    sigma_w, checked every cycle, with a pause (an excitation) in the middle [rad]."""
    rng = np.random.default_rng(seed)
    k = int(2.0 / DT)
    t = np.arange(0.0, seconds, DT)
    keep = (t < 40.0) | (t >= 70.0)
    out = []
    for _ in range(n):
        w = np.convolve(rng.standard_normal(len(t) + k - 1), np.ones(k) / k, mode="valid")
        dev = rng.normal(0.0, sigma_b) + sigma_w * w / np.std(w)
        out.append({"checks": {s: list(zip(t[keep], dev[keep], strict=True)) for s in SURFACES},
                    "alarms": 0, "floor_deg": dict.fromkeys(SURFACES, 1.0)})
    return out


@pytest.fixture(scope="module")
def flights():
    return healthy_flights()


def test_a_pause_between_checks_splits_the_stretches():
    parts = stretches([(0.0, 0.1), (0.02, 0.2), (0.04, 0.1), (5.0, 0.3), (5.02, 0.1)])
    assert [len(p) for p in parts] == [3, 2]


def test_the_floor_is_where_rices_formula_puts_the_rate_and_rises_as_the_rate_falls():
    lo, hi = rice_floor(0.02, 0.004, 0.002, 1000.0), rice_floor(0.002, 0.004, 0.002, 1000.0)
    assert rice_rate(lo, 0.004, 0.002, 1000.0) == pytest.approx(0.02)
    assert hi > lo > 0.0 and rice_floor(1e9, 0.004, 0.002, 1000.0) == 0.0


def test_the_settled_stretch_gives_back_the_offsets_and_wander_it_was_made_of(flights):
    st = settled(flights, "rudder")
    assert st.flights == len(flights) and st.sigma_b == pytest.approx(0.004, rel=0.15)
    assert st.sigma_w == pytest.approx(0.002, rel=0.25) and st.hours == pytest.approx(len(flights) * 50 / 3600, 0.01)


def test_the_model_matches_the_crossings_where_the_data_reach(flights):
    st = settled(flights, "rudder")
    level = 2.0 * math.hypot(0.004, 0.002)
    n, hours = observed(flights, "rudder", level)
    assert n > 50 and rice_rate(level, st.sigma_b, st.sigma_w, st.nu0) == pytest.approx(n / hours, rel=0.4)


def test_floors_take_the_larger_scatter_and_never_go_below_detect_tomls_floor(flights):
    out = floors(flights, {"elevator": 0.004, "aileron": 0.004, "rudder": 0.008}, {"elevator": math.radians(5.0)},
                 0.02)
    assert out["elevator"]["floor_deg"] == pytest.approx(5.0)
    assert out["rudder"]["floor_deg"] > out["aileron"]["floor_deg"]  # the reference's scatter is the larger
    assert set(out["rudder"]["crossings_per_hour"]) == {"0.6", "0.8", "1"}
