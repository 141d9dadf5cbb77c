"""The 6-DOF equations: agree with the coefficient model, conserve what they must, convert frames right."""

from __future__ import annotations

import math

import numpy as np
import pytest

from durumi_fdi.model.aero import MIX, UNMIX, command_actuators, make_coefficients, surface_means
from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.model.atmosphere import density
from durumi_fdi.model.dynamics import euler_from_quaternion, make_dynamics, ned_velocity, rk4_step, state_from_air


@pytest.fixture(scope="module")
def ac():
    return load_aircraft("durumi2")


def test_forces_and_moments_are_the_coefficient_model_of_aero_py(ac):
    f = make_dynamics(ac, home_altitude=300.0)
    coeffs = make_coefficients(ac)
    rng = np.random.default_rng(0)
    for _ in range(20):
        V, al, be = rng.uniform(18, 28), rng.uniform(-0.05, 0.15), rng.uniform(-0.1, 0.1)
        p, q, r = rng.normal(0, 0.3, 3)
        de, da, dr, thr = *rng.normal(0, 0.1, 3), rng.uniform(0, 1)
        x = state_from_air(V, al, be, rng.normal(0, 0.3), rng.normal(0, 0.2), rng.uniform(-3, 3), p, q, r,
                           down=rng.uniform(-200, 0))
        out = f(x, de, da, dr, thr, 0.0, 0.0, 0.0)
        assert out[16:19] == pytest.approx((V, al, be), rel=1e-12)
        qs = 0.5 * float(density(300.0 - x[12])) * V * V * ac.S
        du, dw = out[0], out[2]
        u, w = x[0], x[2]
        alphadot = (u * dw - w * du) / (u * u + w * w)
        CL, CD, CY, Cl, Cm, Cn = coeffs(al, be, V, p, q, r, alphadot, de, da, dr)
        T = ac.thrust.max_thrust * thr * (1 - V / ac.thrust.pitch_speed)
        ca, sa = math.cos(al), math.sin(al)
        assert out[13] == pytest.approx((qs * (CL * sa - CD * ca) + T) / ac.mass, rel=1e-9, abs=1e-12)
        assert out[14] == pytest.approx(qs * CY / ac.mass, rel=1e-9, abs=1e-12)
        assert out[15] == pytest.approx(qs * (-CD * sa - CL * ca) / ac.mass, rel=1e-9)
        Iyy = ac.Iyy
        assert out[4] == pytest.approx((qs * ac.cbar * Cm + (ac.Izz - ac.Ixx) * p * r + ac.Ixz * (r * r - p * p))
                                       / Iyy, rel=1e-9, abs=1e-12)
        L = qs * ac.b * Cl + (ac.Iyy - ac.Izz) * q * r + ac.Ixz * p * q
        N = qs * ac.b * Cn + (ac.Ixx - ac.Iyy) * p * q - ac.Ixz * q * r
        # Ixx pdot - Ixz rdot = L, Izz rdot - Ixz pdot = N
        assert ac.Ixx * out[3] - ac.Ixz * out[5] == pytest.approx(L, rel=1e-9, abs=1e-9)
        assert ac.Izz * out[5] - ac.Ixz * out[3] == pytest.approx(N, rel=1e-9, abs=1e-9)


def test_rk4_keeps_the_quaternion_unit_and_kinematics_consistent(ac):
    f = make_dynamics(ac, home_altitude=300.0)
    x = state_from_air(22.0, 0.05, 0.02, 0.3, 0.1, 1.0, 0.2, -0.1, 0.3)
    for _ in range(300):
        x, k1 = rk4_step(f, x, 0.01, 0.0, 0.05, -0.02, 0.5, 0.3, -0.2, 0.1)
        assert abs(np.linalg.norm(x[6:10]) - 1.0) < 1e-12
    # NED velocity from the recorded-state helper equals the position rates of the model
    out = f(x, 0.0, 0.05, -0.02, 0.5, 0.0, 0.0, 0.0)
    assert np.allclose(np.ravel(ned_velocity(np.array([x]))), out[10:13], rtol=1e-12)


def test_euler_round_trip_and_mixing_conventions():
    for roll, pitch, yaw in ((0.3, -0.2, 2.5), (-1.0, 0.5, -3.0)):
        x = state_from_air(20.0, 0.0, 0.0, roll, pitch, yaw)
        r, p, y = euler_from_quaternion(np.array([x[6:10]]))
        assert (r[0], p[0], y[0]) == pytest.approx((roll, pitch, yaw), abs=1e-12)
    assert np.allclose(UNMIX @ MIX, np.eye(3))
    cmds = command_actuators(0.1, 0.2, -0.3)
    assert cmds == (0.1, 0.1, 0.2, -0.2, -0.3, -0.3) and surface_means(cmds) == pytest.approx((0.1, 0.2, -0.3))
