"""Nonlinear rigid-body 6-DOF equations of motion: flat earth, body axes, attitude quaternion.

State vector (13 floats, :data:`STATE`)::

    u, v, w      [m/s]   inertial velocity in body axes (x forward, y right, z down)
    p, q, r      [rad/s] body rates
    q0..q3       [1]     attitude quaternion, body relative to NED (scalar first)
    north, east, down [m] position in a local NED frame whose origin is on the ground at "home"

Inputs: effective mean surfaces ``de, da, dr`` [rad] (actual positions times effectiveness, mixed by
:func:`durumi_fdi.model.aero.surface_means`), throttle [0..1], and the gust velocity in body axes
[m/s]. The mean wind (NED, [m/s]) and the home altitude are constants of the flight, bound when the
function is made. Air-relative velocity = inertial - wind; aerodynamics see the air-relative one.

The inner loop runs on Python floats (a 13-element numpy array per call would cost more in overhead
than the arithmetic); the array helpers at the end convert recorded states in bulk.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from durumi_fdi.model.aircraft import Aircraft
from durumi_fdi.model.atmosphere import G0, LAPSE, P0, R_AIR, T0

STATE = ("u", "v", "w", "p", "q", "r", "q0", "q1", "q2", "q3", "north", "east", "down")
N_STATE = len(STATE)
#: Extra outputs of :func:`make_dynamics`'s function after the 13 derivatives.
OUTPUTS = ("ax", "ay", "az", "airspeed", "alpha", "beta", "qbar", "density")

Dynamics = Callable[..., tuple]


def make_dynamics(aircraft: Aircraft, home_altitude: float = 0.0,
                  wind_ned: Sequence[float] = (0.0, 0.0, 0.0)) -> Dynamics:
    """The equations of motion of ``aircraft`` as one fast function.

    Returns ``f(x, de, da, dr, throttle, gu, gv, gw) -> tuple`` of the 13 state derivatives followed by
    :data:`OUTPUTS`: specific force in body axes (what an accelerometer at the c.g. measures) [m/s^2],
    true airspeed [m/s], angle of attack and sideslip [rad], dynamic pressure [Pa], density [kg/m^3].

    Notes
    -----
    ``Cm_alphadot`` uses alphadot from the inertial accelerations (the gust's own rate of change is
    not included; the aircraft file keeps Cm_alphadot = 0 by default anyway).
    """
    aircraft.require_simulation_model()
    thrust, a = aircraft.thrust, aircraft.aero
    assert thrust is not None and a is not None
    m, S, b, c = aircraft.mass, aircraft.S, aircraft.b, aircraft.cbar
    Ixx, Iyy, Izz, Ixz = aircraft.Ixx, aircraft.Iyy, aircraft.Izz, aircraft.Ixz
    gamma = Ixx * Izz - Ixz * Ixz
    Tmax, Vp, texp = thrust.max_thrust, thrust.pitch_speed, thrust.throttle_exponent
    wn, we, wd = (float(v) for v in wind_ned)
    h0 = float(home_altitude)
    g = G0
    sqrt, atan2, asin = math.sqrt, math.atan2, math.asin
    rho_exp = G0 / (LAPSE * R_AIR) - 1.0
    rho_sl = P0 / (R_AIR * T0)
    c2, b2 = c / 2.0, b / 2.0
    # the coefficient model of durumi_fdi.model.aero.make_coefficients, inlined (the hot path); a test
    # checks the two agree
    CL0, CLa, CLq, CLde, CD0, k = a.CL0, a.CL_alpha, a.CL_q, a.CL_de, a.CD0, a.k
    CYb, CYp, CYr, CYdr = a.CY_beta, a.CY_p, a.CY_r, a.CY_dr
    Clb, Clp, Clr, Clda, Cldr = a.Cl_beta, a.Cl_p, a.Cl_r, a.Cl_da, a.Cl_dr
    Cm0, Cma, Cmq, Cmad, Cmde = a.Cm0, a.Cm_alpha, a.Cm_q, a.Cm_alphadot, a.Cm_de
    Cnb, Cnp, Cnr, Cnda, Cndr = a.Cn_beta, a.Cn_p, a.Cn_r, a.Cn_da, a.Cn_dr

    def f(x: Sequence[float], de: float, da: float, dr: float, throttle: float,
          gu: float, gv: float, gw: float) -> tuple:
        u, v, w, p, q, r, e0, e1, e2, e3, _n, _e, d = x
        # direction cosines, body from NED
        c11 = e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3
        c12 = 2.0 * (e1 * e2 + e0 * e3)
        c13 = 2.0 * (e1 * e3 - e0 * e2)
        c21 = 2.0 * (e1 * e2 - e0 * e3)
        c22 = e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3
        c23 = 2.0 * (e2 * e3 + e0 * e1)
        c31 = 2.0 * (e1 * e3 + e0 * e2)
        c32 = 2.0 * (e2 * e3 - e0 * e1)
        c33 = e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3
        ua = u - (c11 * wn + c12 * we + c13 * wd) - gu
        va = v - (c21 * wn + c22 * we + c23 * wd) - gv
        wa = w - (c31 * wn + c32 * we + c33 * wd) - gw
        uw2 = ua * ua + wa * wa
        V = sqrt(uw2 + va * va)
        alpha = atan2(wa, ua)
        beta = asin(va / V)
        h = h0 - d
        t_k = T0 - LAPSE * (h if h > -500.0 else -500.0)
        rho = rho_sl * (t_k / T0) ** rho_exp
        qbar = 0.5 * rho * V * V
        qs = qbar * S
        T = Tmax * (throttle ** texp if texp != 1.0 else throttle) * (1.0 - V / Vp)
        cv, bv = c2 / V, b2 / V
        qh, ph, rh = q * cv, p * bv, r * bv
        # forces do not depend on alphadot: evaluate them first, then alphadot, then the moments
        CL = CL0 + CLa * alpha + CLq * qh + CLde * de
        CD = CD0 + k * CL * CL
        CY = CYb * beta + CYp * ph + CYr * rh + CYdr * dr
        uw = sqrt(uw2)
        ca, sa = ua / uw, wa / uw
        fx = (qs * (CL * sa - CD * ca) + T) / m
        fy = qs * CY / m
        fz = qs * (-CD * sa - CL * ca) / m
        du = fx + g * c13 + r * v - q * w
        dv = fy + g * c23 + p * w - r * u
        dw = fz + g * c33 + q * u - p * v
        alphadot = (ua * dw - wa * du) / uw2
        Cl = Clb * beta + Clp * ph + Clr * rh + Clda * da + Cldr * dr
        Cm = Cm0 + Cma * alpha + Cmq * qh + Cmad * alphadot * cv + Cmde * de
        Cn = Cnb * beta + Cnp * ph + Cnr * rh + Cnda * da + Cndr * dr
        L = qs * b * Cl + (Iyy - Izz) * q * r + Ixz * p * q
        N = qs * b * Cn + (Ixx - Iyy) * p * q - Ixz * q * r
        dp = (Izz * L + Ixz * N) / gamma
        dr_ = (Ixx * N + Ixz * L) / gamma
        dq = (qs * c * Cm + (Izz - Ixx) * p * r + Ixz * (r * r - p * p)) / Iyy
        de0 = 0.5 * (-p * e1 - q * e2 - r * e3)
        de1 = 0.5 * (p * e0 + r * e2 - q * e3)
        de2 = 0.5 * (q * e0 - r * e1 + p * e3)
        de3 = 0.5 * (r * e0 + q * e1 - p * e2)
        dn = c11 * u + c21 * v + c31 * w
        dd_e = c12 * u + c22 * v + c32 * w
        dd = c13 * u + c23 * v + c33 * w
        return (du, dv, dw, dp, dq, dr_, de0, de1, de2, de3, dn, dd_e, dd,
                fx, fy, fz, V, alpha, beta, qbar, rho)

    return f


def rk4_step(f: Dynamics, x: list[float], h: float, de: float, da: float, dr: float, throttle: float,
             gu: float, gv: float, gw: float) -> tuple[list[float], tuple]:
    """One classical Runge-Kutta step of ``h`` seconds with inputs held; renormalises the quaternion.

    Returns the new state and the full output tuple of ``f`` at the start of the step.
    """
    k1 = f(x, de, da, dr, throttle, gu, gv, gw)
    h2 = 0.5 * h
    x2 = [x[i] + h2 * k1[i] for i in range(N_STATE)]
    k2 = f(x2, de, da, dr, throttle, gu, gv, gw)
    x3 = [x[i] + h2 * k2[i] for i in range(N_STATE)]
    k3 = f(x3, de, da, dr, throttle, gu, gv, gw)
    x4 = [x[i] + h * k3[i] for i in range(N_STATE)]
    k4 = f(x4, de, da, dr, throttle, gu, gv, gw)
    h6 = h / 6.0
    xn = [x[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in range(N_STATE)]
    norm = 1.0 / math.sqrt(xn[6] * xn[6] + xn[7] * xn[7] + xn[8] * xn[8] + xn[9] * xn[9])
    xn[6] *= norm
    xn[7] *= norm
    xn[8] *= norm
    xn[9] *= norm
    return xn, k1


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (scalar first) of the 3-2-1 Euler angles [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def euler_from_quaternion(qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """3-2-1 Euler angles (roll, pitch, yaw) [rad] of quaternions ``qs`` (..., 4); yaw in (-pi, pi]."""
    e0, e1, e2, e3 = (np.asarray(qs, dtype=float)[..., i] for i in range(4))
    roll = np.arctan2(2.0 * (e2 * e3 + e0 * e1), e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3)
    pitch = -np.arcsin(np.clip(2.0 * (e1 * e3 - e0 * e2), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (e1 * e2 + e0 * e3), e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3)
    return roll, pitch, yaw


def ned_velocity(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """NED velocity (vn, ve, vd) [m/s] of recorded states ``x`` (n, 13)."""
    u, v, w = x[:, 0], x[:, 1], x[:, 2]
    e0, e1, e2, e3 = x[:, 6], x[:, 7], x[:, 8], x[:, 9]
    vn = (e0 * e0 + e1 * e1 - e2 * e2 - e3 * e3) * u + 2 * (e1 * e2 - e0 * e3) * v + 2 * (e1 * e3 + e0 * e2) * w
    ve = 2 * (e1 * e2 + e0 * e3) * u + (e0 * e0 - e1 * e1 + e2 * e2 - e3 * e3) * v + 2 * (e2 * e3 - e0 * e1) * w
    vd = 2 * (e1 * e3 - e0 * e2) * u + 2 * (e2 * e3 + e0 * e1) * v + (e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3) * w
    return vn, ve, vd


def state_from_air(airspeed: float, alpha: float, beta: float, roll: float, pitch: float, yaw: float,
                   p: float = 0.0, q: float = 0.0, r: float = 0.0, north: float = 0.0, east: float = 0.0,
                   down: float = 0.0) -> list[float]:
    """A 13-element state from air-relative speed and angles (no wind) and attitude."""
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    return [airspeed * ca * cb, airspeed * sb, airspeed * sa * cb, p, q, r,
            *quaternion_from_euler(roll, pitch, yaw), north, east, down]
