"""Inputs that feedback moves (a yaw damper left on): kept in the model, their confounded coefficients withheld."""

from __future__ import annotations

from dataclasses import replace

from linear_fixture import GEOMETRY, TRUE, V0, Excitation, simulate

from durumi_fdi.estimate.estimator import estimate_window
from durumi_fdi.estimate.params import EstimateParams
from durumi_fdi.estimate.signals import extract
from durumi_fdi.estimate.types import Window

P = EstimateParams(max_corr=0.995)
K_DAMPER = 0.1  # rad of rudder per rad/s of yaw rate


def _estimate(ff, params: EstimateParams, surface: str = "aileron"):
    t0 = ff.flight.start_ns
    w = Window(t0 + int(3e9), t0 + int(33e9), "excitation", surface)
    return estimate_window(extract(ff.flight, w.start_ns, w.end_ns, GEOMETRY.aileron_signs), w, GEOMETRY, params)


def test_yaw_damper_rudder_is_kept_and_its_confounded_derivatives_withheld():
    """Regression (JSBSim, yaw damper on during an aileron 3-2-1-1: Cn_r -0.232 against -0.094). The damper's
    rudder follows the yaw rate; dropped, its moment lands on Cn_r (shift Cn_dr k 2V/b); kept, Cn_r and Cn_dr
    cannot be told apart and are not reported, and the rest stays right."""
    ff = simulate(101, 36, [Excitation("aileron", 4, 25, 0.05)], yaw_damper=K_DAMPER, moment_noise=0.0)
    e = _estimate(ff, P)
    assert e.ok, e.reason
    assert "rudder follows yaw rate" in e.reason
    for c in ("Cn_r", "Cn_dr", "Cl_r", "Cl_dr"):
        assert c not in e.values
    for c in ("Cl_p", "Cl_da", "Cl_beta", "Cn_beta", "CY_beta"):
        assert abs(e.values[c] - TRUE[c]) < 3 * e.stderr[c], (c, e.values[c], e.stderr[c])
    # the old rule: an input below the RMS threshold is dropped; the yaw damping then carries the rudder
    old = _estimate(ff, replace(P, input_floor_rad=1.0, max_corr=1.0))
    shift = TRUE["Cn_dr"] * K_DAMPER * 2 * V0 / GEOMETRY.b
    assert abs(old.values["Cn_r"] - (TRUE["Cn_r"] + shift)) < 0.3 * abs(shift)
    assert abs(old.values["Cn_r"] - TRUE["Cn_r"]) > 5 * old.stderr["Cn_r"]


def test_weakly_moving_independent_input_is_kept_as_a_regressor():
    """A rudder moving a little on its own (not following a state) stays in the model without being excited."""
    exc = [Excitation("aileron", 4, 25, 0.05, harmonics=(0, 2)), Excitation("rudder", 4, 25, 0.003, harmonics=(1, 2))]
    ff = simulate(102, 36, exc, moment_noise=0.0)
    e = _estimate(ff, P, surface="aileron+rudder")
    assert e.ok, e.reason
    assert P.input_floor_rad < e.fit["rms_dr"] < P.min_input_rms_rad
    assert "rudder not excited but moving" in e.reason
    for c in ("Cn_r", "Cl_p", "Cl_da"):
        assert abs(e.values[c] - TRUE[c]) < 3 * e.stderr[c], (c, e.values[c], e.stderr[c])

