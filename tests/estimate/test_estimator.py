"""Window estimator on the linear-model fixture: recovery, faults, refusals, invariances."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from linear_fixture import GEOMETRY, TRUE, Excitation, simulate

from durumi_fdi import names
from durumi_fdi.estimate.estimator import WindowTransform, estimate_window, fit_models, reference
from durumi_fdi.estimate.params import EstimateParams
from durumi_fdi.estimate.signals import extract
from durumi_fdi.estimate.types import INSUFFICIENT_DATA, INSUFFICIENT_EXCITATION, OK, Window

P = EstimateParams(max_corr=0.995)


def _window(ff, start_s: float, end_s: float, kind: str = "excitation", surface: str = "elevator") -> Window:
    t0 = ff.flight.start_ns
    return Window(t0 + int(start_s * 1e9), t0 + int(end_s * 1e9), kind, surface)


def _estimate(ff, w: Window, params: EstimateParams = P):
    return estimate_window(extract(ff.flight, w.start_ns, w.end_ns, GEOMETRY.aileron_signs), w, GEOMETRY, params)


LONG = [Excitation("elevator", 4, 25, 0.035)]
LAT = [Excitation("aileron", 4, 25, 0.05, harmonics=(0, 2)), Excitation("rudder", 4, 25, 0.05, harmonics=(1, 2))]


@pytest.mark.parametrize("excitations,surface,coefs", [
    (LONG, "elevator", ("CL_alpha", "CL_de", "Cm_alpha", "Cm_q", "Cm_de")),
    (LAT, "aileron+rudder", ("CY_beta", "Cl_beta", "Cl_p", "Cl_r", "Cl_da", "Cn_beta", "Cn_r", "Cn_dr")),
])
def test_noise_free_flight_recovers_the_true_derivatives(excitations, surface, coefs):
    ff = simulate(1, 36, excitations, noise=0, gust=0, moment_noise=0)
    e = _estimate(ff, _window(ff, 3, 33, surface=surface))
    assert e.status == OK, e.reason
    for c in coefs:
        assert e.values[c] == pytest.approx(TRUE[c], rel=5e-3, abs=2e-4), c


def test_noisy_turbulent_flight_is_within_a_few_standard_errors():
    ff = simulate(2, 36, LONG)
    e = _estimate(ff, _window(ff, 3, 33))
    assert e.ok, e.reason
    for c in ("CL_alpha", "Cm_alpha", "Cm_q", "Cm_de"):
        assert abs(e.values[c] - TRUE[c]) < 4 * e.stderr[c], (c, e.values[c], e.stderr[c])
        # the fixture's coloured moment disturbance biases the pitch equation (process noise the regressors
        # respond to); the band-consistency check widens its standard errors for that: the precision
        # before the widening must still be useful
        widen = np.sqrt(e.fit["inflation_" + ("lift" if c.startswith("CL") else "pitch")])
        assert 0 < e.stderr[c] / widen < 0.2 * abs(TRUE[c])


def test_stuck_right_elevator_halves_cm_de_referred_to_the_commanded_elevator():
    ff = simulate(3, 36, LONG, stuck_right_elevator=np.radians(5.0))
    e = _estimate(ff, _window(ff, 3, 33))
    assert e.ok, e.reason
    half = TRUE["Cm_de"] / 2
    assert abs(e.values["Cm_de"] - half) < 4 * e.stderr[c := "Cm_de"], (e.values[c], e.stderr[c])
    # far from the healthy value even with the standard error widened for the fixture's process noise
    assert abs(e.values["Cm_de"] - TRUE["Cm_de"]) > 5 * e.stderr["Cm_de"]
    # the trim the estimator reports is the commanded one (both halves alike)
    assert e.trim["elevator_left"] == pytest.approx(e.trim["elevator_right"])


def test_steady_cruise_is_insufficient_excitation_with_a_reason_and_no_numbers():
    ff = simulate(4, 30, [])
    e = _estimate(ff, _window(ff, 2, 28, kind="trim", surface="none"))
    assert e.status == INSUFFICIENT_EXCITATION
    assert e.values == {} and e.stderr == {}
    assert "no excitation" in e.reason and "elevator" in e.reason and "aileron" in e.reason


def test_short_window_is_insufficient_data():
    ff = simulate(5, 36, LONG)
    e = _estimate(ff, _window(ff, 5, 10))
    assert e.status == INSUFFICIENT_DATA and "shorter" in e.reason and not e.values


def test_missing_beta_refuses_the_lateral_model_and_says_why():
    ff = simulate(6, 36, LAT)
    air = ff.flight.channel(names.AIR_DATA)
    air.fields["beta"] = np.full(len(air), np.nan)
    e = _estimate(ff, _window(ff, 3, 33, surface="aileron+rudder"))
    assert e.status == INSUFFICIENT_DATA and "beta" in e.reason


def test_permuting_the_frequency_grid_changes_nothing():
    ff = simulate(7, 36, LONG)
    w = _window(ff, 3, 33)
    sig = extract(ff.flight, w.start_ns, w.end_ns)
    ref = reference(sig, P)
    f = P.freqs_hz()
    perm = np.random.default_rng(0).permutation(len(f))
    fits = []
    for freqs in (f, f[perm]):
        tr = WindowTransform(freqs, sig.dt, ref, GEOMETRY, P)
        tr.update(sig.data)
        fits.append({k: v for mf in fit_models(tr, P, ("longitudinal",)) for k, v in mf.values()[0].items()})
    assert fits[0].keys() == fits[1].keys()
    for k in fits[0]:
        assert fits[0][k] == pytest.approx(fits[1][k], rel=1e-9)


def test_a_constant_sensor_bias_changes_nothing_thanks_to_the_bias_regressor():
    ff = simulate(8, 36, LONG)
    w = _window(ff, 3, 33)
    a = _estimate(ff, w)
    air = ff.flight.channel(names.AIR_DATA)
    air.fields["alpha"] = air.fields["alpha"] + np.radians(1.0)
    imu = ff.flight.channel(names.IMU)
    imu.fields["q"] = imu.fields["q"] + 0.01
    b = _estimate(ff, w)
    for k in ("Cm_alpha", "Cm_de", "Cm_q"):
        assert b.values[k] == pytest.approx(a.values[k], rel=0.02, abs=0.02 * a.stderr[k] + 1e-9), k


def test_first_sample_trim_without_bias_regressor_is_worse_than_the_robust_trim():
    """DESIGN.md: subtracting the first sample biases the estimates; the robust trim + bias regressor does
    not. Over a few flights, the error of the naive variant is larger."""
    naive = replace(P, bias_regressor=False, trim_lead_s=0.0)
    err_naive, err_robust = [], []
    for seed in range(6):
        ff = simulate(20 + seed, 36, LONG)
        w = _window(ff, 3, 33)
        for params, sink in ((P, err_robust), (naive, err_naive)):
            e = _estimate(ff, w, replace(params, max_rel_se=10, max_corr=1.0))
            sink.append(abs(e.values["CL_alpha"] - TRUE["CL_alpha"]))
    assert np.median(err_naive) > 3 * np.median(err_robust)


def test_dimensional_rows_follow_from_the_coefficients():
    ff = simulate(9, 36, LONG, noise=0, gust=0, moment_noise=0)
    e = _estimate(ff, _window(ff, 3, 33))
    qs = e.trim["qbar"] * GEOMETRY.s
    assert e.dimensional["M_de"] == pytest.approx(qs * GEOMETRY.cbar * e.values["Cm_de"] / GEOMETRY.iyy, rel=1e-9)
    assert e.dimensional["M_alpha"] == pytest.approx(-38.4, rel=0.01)  # the fixture's A[1, 0]


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), duration=st.floats(12.0, 40.0), gust=st.floats(0.0, 2.0))
def test_any_steady_cruise_window_is_refused_for_lack_of_excitation(seed, duration, gust):
    ff = simulate(seed, duration + 2, [], gust=gust)
    e = _estimate(ff, _window(ff, 1, duration + 1, kind="trim", surface="none"))
    assert e.status == INSUFFICIENT_EXCITATION and not e.values, e.reason
