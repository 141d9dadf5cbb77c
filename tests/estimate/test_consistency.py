"""Band-consistency check: model error that the residual hides widens the standard errors, a right model not."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from linear_fixture import GEOMETRY, TRUE, Excitation, simulate

from durumi_fdi.estimate.estimator import estimate_window
from durumi_fdi.estimate.params import EstimateParams
from durumi_fdi.estimate.signals import extract
from durumi_fdi.estimate.types import Window

P = EstimateParams(max_corr=0.995)
LONG = [Excitation("elevator", 4, 25, 0.035)]
PITCH = ("Cm_alpha", "Cm_q", "Cm_de")


def _runs(moment_noise: float, params: EstimateParams, n: int = 12) -> tuple[dict[str, float], float]:
    """Fraction of windows whose 2-sigma interval holds the truth, and of windows the check widened."""
    hits: dict[str, list[bool]] = {}
    widened = []
    for seed in range(n):
        ff = simulate(300 + seed, 36, LONG, moment_noise=moment_noise)
        t0 = ff.flight.start_ns
        w = Window(t0 + int(3e9), t0 + int(33e9), "excitation", "elevator")
        e = estimate_window(extract(ff.flight, w.start_ns, w.end_ns), w, GEOMETRY, params)
        assert e.ok, e.reason
        for c in PITCH:
            hits.setdefault(c, []).append(abs(e.values[c] - TRUE[c]) <= 2 * e.stderr[c])
        widened.append(e.fit["inflation_pitch"] > 1)
    return {c: float(np.mean(v)) for c, v in hits.items()}, float(np.mean(widened))


def test_process_noise_bias_is_covered_once_the_band_halves_disagree():
    """Regression (JSBSim light turbulence: Cm_de +17 % with 0 % of windows within 2 sigma): a coloured moment
    disturbance the states respond to biases equation error; the halves of the band disagree, and the widened
    standard errors cover the truth where the residual-based ones did not."""
    plain, _ = _runs(1.0, replace(P, consistency_alpha=0.0))
    checked, widened = _runs(1.0, P)
    assert min(plain[c] for c in ("Cm_q", "Cm_de")) < 0.7
    assert all(checked[c] >= 0.9 for c in PITCH)
    assert widened > 0.8


def test_right_model_is_widened_only_at_the_test_level():
    _, widened = _runs(0.0, P)
    assert widened <= 0.4  # consistency_alpha = 0.2: about one window in five by chance
