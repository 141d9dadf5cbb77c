"""Monte Carlo checks: estimates are unbiased and the reported standard errors match their scatter.

Fast version (default suite): the linear-model fixture, 30 flights. Slow version (``-m slow``): the
project's nonlinear simulator with its default turbulence and sensor noise, through segment + estimate,
against the brief's figures: median absolute relative error <= 5 % for Cm_de, Cm_alpha, CL_alpha and Cl_p,
and +-2 sigma intervals containing the truth in about 90-98 % of the windows.
"""

from __future__ import annotations

import numpy as np
import pytest
from linear_fixture import GEOMETRY, TRUE, Excitation, simulate

from durumi_fdi.estimate.estimator import estimate_window
from durumi_fdi.estimate.params import EstimateParams
from durumi_fdi.estimate.signals import extract
from durumi_fdi.estimate.types import Window

HEADLINE = ("Cm_de", "Cm_alpha", "CL_alpha", "Cl_p")


def _fixture_runs(n: int, lateral: bool) -> dict[str, np.ndarray]:
    p = EstimateParams(max_corr=0.995)
    if lateral:
        exc = [Excitation("aileron", 4, 25, 0.05, harmonics=(0, 2)), Excitation("rudder", 4, 25, 0.05, harmonics=(1, 2))]
        surface = "aileron+rudder"
    else:
        exc, surface = [Excitation("elevator", 4, 25, 0.035)], "elevator"
    rows: dict[str, list[tuple[float, float]]] = {}
    for seed in range(n):
        ff = simulate(500 + seed, 36, exc, moment_noise=0.0)
        w = Window(ff.flight.start_ns + int(3e9), ff.flight.start_ns + int(33e9), "excitation", surface)
        e = estimate_window(extract(ff.flight, w.start_ns, w.end_ns), w, GEOMETRY, p)
        assert e.ok, e.reason
        for k, v in e.values.items():
            rows.setdefault(k, []).append((v, e.stderr[k]))
    return {k: np.array(v) for k, v in rows.items()}


@pytest.mark.parametrize("lateral,coefs", [(False, ("CL_alpha", "Cm_alpha", "Cm_q", "Cm_de")),
                                           (True, ("Cl_p", "Cl_da", "Cn_r", "Cn_dr", "CY_beta"))])
def test_fixture_scatter_matches_reported_standard_errors(lateral, coefs):
    """25 flights resolve sd/se to about +-14 %: accept 0.7-1.3 per coefficient, and the pooled +-2 sigma
    coverage of the truth within 85-100 %."""
    runs = _fixture_runs(25, lateral)
    hits = []
    for c in coefs:
        v, s = runs[c][:, 0], runs[c][:, 1]
        ratio = np.std(v, ddof=1) / np.sqrt(np.mean(s * s))
        assert 0.7 < ratio < 1.3, (c, ratio)
        assert abs(np.mean(v) - TRUE[c]) < 3 * np.std(v, ddof=1) / np.sqrt(len(v)) + 0.01 * abs(TRUE[c]), c
        hits.extend(np.abs(v - TRUE[c]) <= 2 * s)
    assert 0.85 <= np.mean(hits) <= 1.0


@pytest.mark.slow
def test_simulator_campaign_recovers_the_derivatives_with_calibrated_errors():
    """40 simulated flights (~1 min): the figures of the brief on the nonlinear simulator."""
    from sim_campaign import run

    c = run(40, "normal", seed0=2000)
    for name in HEADLINE:
        s = c.summary(name)
        assert s["n"] >= 36, (name, s)
        assert s["mdape"] <= 0.05, (name, s)
        assert 0.85 <= s["coverage"] <= 1.0, (name, s)
        assert 0.7 <= s["z_sd"] <= 1.3, (name, s)  # scatter of (estimate - truth) / reported sigma


@pytest.mark.slow
def test_simulator_stuck_right_elevator_halves_cm_de():
    """Paper Fig. 2(a): with the right elevator stuck, Cm_de referred to the commanded elevator falls to the
    healthy half's share (the truth sidecar's effective derivative, Cm_de / 2)."""
    from sim_campaign import run

    c = run(15, "stuck5", seed0=3000)
    v, s, t = c.arrays("Cm_de")
    assert len(v) >= 12
    assert np.allclose(t, t[0]) and t[0] == pytest.approx(-0.55)
    assert np.median(np.abs(v - t) / np.abs(t)) <= 0.08
    assert np.all(v > -0.8)  # clearly apart from the healthy -1.1
