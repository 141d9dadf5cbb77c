"""A and B of Eqs. 3-4 against a central-difference linearisation of the nonlinear simulator about trim."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.model.dynamics import N_STATE, make_dynamics, state_from_air
from durumi_fdi.model.faults import Fault
from durumi_fdi.model.linear import STATES, commanded_input_matrix, linear_model
from durumi_fdi.model.trim import effective_means, trim


@pytest.fixture(scope="module")
def aircraft():
    """durumi2 with the derivatives it keeps at 0 switched on, so their terms are checked too."""
    ac = load_aircraft("durumi2")
    return dataclasses.replace(ac, aero=dataclasses.replace(ac.aero, Cm_alphadot=-4.0, CY_p=-0.05, CY_r=0.2))


def _linear_state(x: np.ndarray) -> np.ndarray:
    """[alpha, V, q, theta, beta, p, r, phi] of a 13-element simulator state (no wind)."""
    u, v, w = x[:3]
    V = math.sqrt(u * u + v * v + w * w)
    e0, e1, e2, e3 = x[6:10] / np.linalg.norm(x[6:10])
    roll = math.atan2(2 * (e2 * e3 + e0 * e1), e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3)
    pitch = -math.asin(2 * (e1 * e3 - e0 * e2))
    return np.array([math.atan2(w, u), V, x[4], pitch, math.asin(v / V), x[3], x[5], roll])


def _d4(fun, z0: np.ndarray, k: int, h: float) -> np.ndarray:
    e = np.zeros_like(z0)
    e[k] = h
    return (-fun(z0 + 2 * e) + 8 * fun(z0 + e) - 8 * fun(z0 - e) + fun(z0 - 2 * e)) / (12 * h)


def numerical_linearisation(ac, tr, h: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """A, B by 4th-order central differences through the simulator's own state derivative.

    The linear states' rates are the simulator's 13-state derivative mapped by the (differenced) map
    from the 13 states to the 8 linear ones; nothing of linear.py is used.
    """
    f = make_dynamics(ac, home_altitude=tr.altitude)
    y0 = np.array([tr.alpha, tr.airspeed, 0.0, tr.theta, tr.beta, 0.0, 0.0, 0.0])
    u0 = np.array([*effective_means(list(tr.actual.values()), tr.faults), tr.throttle])

    def ydot(y: np.ndarray, u: np.ndarray) -> np.ndarray:
        x = np.array(state_from_air(y[1], y[0], y[4], y[7], y[3], 0.0, p=y[5], q=y[2], r=y[6]))
        xd = np.array(f(list(x), *u, 0.0, 0.0, 0.0)[:N_STATE])
        return _d4(lambda s: _linear_state(x + s[0] * xd), np.zeros(1), 0, h)

    assert np.max(np.abs(ydot(y0, u0))) < 1e-9  # trim is an equilibrium
    A = np.column_stack([_d4(lambda y: ydot(y, u0), y0, k, h) for k in range(8)])
    B = np.column_stack([_d4(lambda u: ydot(y0, u), u0, k, h) for k in range(4)])
    return A, B


@pytest.mark.parametrize("faults", [(), (Fault("elevator_right", "stuck", math.radians(8.0)),
                                         Fault("rudder_left", "stuck", math.radians(-5.0)))])
def test_A_and_B_match_the_numerical_linearisation_of_the_simulator(aircraft, faults):
    tr = trim(aircraft, 22.0, 300.0, faults)
    lm = linear_model(aircraft, tr)
    A, B = numerical_linearisation(aircraft, tr)
    # absolute tolerance relative to each row's scale: the finite differences are good to ~1e-7
    scale_a = 1.0 + np.abs(lm.A).max(axis=1, keepdims=True)
    scale_b = 1.0 + np.abs(lm.B).max(axis=1, keepdims=True)
    assert np.all(np.abs(A - lm.A) <= 1e-6 * scale_a), np.round(A - lm.A, 8)
    assert np.all(np.abs(B - lm.B) <= 1e-6 * scale_b), np.round(B - lm.B, 8)
    assert lm.states == STATES == ("alpha", "u", "q", "theta", "beta", "p", "r", "phi")


def test_paper_form_differs_only_in_the_terms_the_paper_neglects(aircraft):
    """Eq. 3 as printed drops X_q, Z_q, Z_theta and the body-axis kinematic terms of a trim at alpha0."""
    tr = trim(aircraft)
    full, paper = linear_model(aircraft, tr), linear_model(aircraft, tr, paper_form=True)
    d, V, a0, th0 = full.dimensional, tr.airspeed, tr.alpha, tr.theta
    i = {s: k for k, s in enumerate(STATES)}
    g = 9.80665
    expected = {  # (row, col): full - paper, by construction
        ("u", "q"): d["X_q"],
        ("alpha", "q"): d["Z_q"] / V,
        ("q", "q"): d["M_alphadot"] * d["Z_q"] / V,
        ("alpha", "theta"): d["Z_theta"] / V,  # -g sin(gamma0)/V0: zero in level flight
        ("q", "theta"): d["M_alphadot"] * d["Z_theta"] / V,
        ("u", "theta"): -g * math.cos(th0 - a0) + g * math.cos(th0),  # -g cos(gamma0) vs printed -g cos(theta0)
        ("beta", "p"): math.sin(a0),  # body-axis p couples into beta-dot at alpha0 != 0
        ("beta", "r"): 1.0 - math.cos(a0),
        ("phi", "r"): math.tan(th0),  # phi-dot = p + tan(theta0) r
    }
    diff = full.A - paper.A
    for (r, c), v in expected.items():
        assert diff[i[r], i[c]] == pytest.approx(v, abs=1e-12), (r, c)
        diff[i[r], i[c]] = 0.0
    assert np.all(diff == 0.0)
    assert np.array_equal(full.B, paper.B)
    assert abs(expected[("u", "q")]) > 1e-3 and abs(expected[("beta", "p")]) > 1e-2  # the terms are real


def test_structure_follows_eq3_and_eq4(aircraft):
    lm = linear_model(aircraft, trim(aircraft))
    assert np.all(lm.block(("alpha", "u", "q", "theta"), ("beta", "p", "r", "phi")) == 0)  # decoupled
    assert np.all(lm.block(("beta", "p", "r", "phi"), ("alpha", "u", "q", "theta")) == 0)
    assert np.all(lm.block(("beta", "p", "r", "phi"), ("elevator",), "B") == 0)  # Y, L, N of de = 0
    d = lm.dimensional
    assert lm.block(("q",), ("elevator",), "B")[0, 0] == pytest.approx(
        d["M_de"] + d["M_alphadot"] * d["Z_de"] / lm.trim.airspeed)
    den = 1 - aircraft.Ixz ** 2 / (aircraft.Ixx * aircraft.Izz)
    assert d["Lstar_p"] == pytest.approx(d["L_p"] / den)
    assert lm.block(("p",), ("p",))[0, 0] == pytest.approx(d["Lstar_p"] + aircraft.Ixz / aircraft.Ixx * d["Nstar_p"])


def test_commanded_input_matrix_halves_the_stuck_surfaces_column(aircraft):
    faults = (Fault("elevator_right", "stuck", 0.05), Fault("rudder_left", "loss", loss_fraction=0.4))
    lm = linear_model(aircraft, trim(aircraft, faults=faults))
    Bc = commanded_input_matrix(lm, faults)
    assert np.allclose(Bc[:, 0], 0.5 * lm.B[:, 0]) and np.allclose(Bc[:, 2], 0.8 * lm.B[:, 2])
    assert np.array_equal(Bc[:, [1, 3]], lm.B[:, [1, 3]])
