"""The linear-in-derivatives aerodynamic model and the split-surface mixing conventions.

Surfaces are split in halves (paper Sec. 2.2: "the one-piece elevator is split into two", a second
rudder added). Each half carries half of the surface's effect, so the aerodynamic model sees the mean
deflections (sign conventions in :mod:`durumi_fdi.model.aircraft`):

``de = (elevator_left + elevator_right) / 2``, ``da = (aileron_left - aileron_right) / 2``,
``dr = (rudder_left + rudder_right) / 2``.

The FCC commands both halves alike (:data:`MIX`): ``elevator_* = de``, ``aileron_left = da``,
``aileron_right = -da``, ``rudder_* = dr``; so with healthy surfaces the commanded means equal the
actual ones, and a stuck half halves the effect of the commanded mean.

Coefficients (body-axis moments about the c.g.; lift and drag in stability axes)::

    CL = CL0 + CL_alpha a + CL_q qh + CL_de de                 qh = q cbar / (2V)
    CD = CD0 + k CL^2
    CY = CY_beta b + CY_p ph + CY_r rh + CY_dr dr              ph, rh = p b / (2V), r b / (2V)
    Cl = Cl_beta b + Cl_p ph + Cl_r rh + Cl_da da + Cl_dr dr
    Cm = Cm0 + Cm_alpha a + Cm_q qh + Cm_alphadot adh + Cm_de de    adh = alphadot cbar / (2V)
    Cn = Cn_beta b + Cn_p ph + Cn_r rh + Cn_da da + Cn_dr dr
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from durumi_fdi.model.aircraft import Aircraft
from durumi_fdi.names import ACTUATORS

#: Mean surfaces in the order used by the linear model's B and the autopilot.
SURFACE_INPUTS = ("elevator", "aileron", "rudder")

#: Commanded means (de, da, dr) -> the six actuator commands (rows in ``names.ACTUATORS`` order).
MIX = np.array([
    [1.0, 0.0, 0.0],  # elevator_left
    [1.0, 0.0, 0.0],  # elevator_right
    [0.0, 1.0, 0.0],  # aileron_left
    [0.0, -1.0, 0.0],  # aileron_right
    [0.0, 0.0, 1.0],  # rudder_left
    [0.0, 0.0, 1.0],  # rudder_right
])

#: Six actuator positions -> mean surfaces (de, da, dr); ``UNMIX @ MIX == I``.
UNMIX = np.array([
    [0.5, 0.5, 0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.5, -0.5, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.5, 0.5],
])

#: Actuator -> (index of its surface in SURFACE_INPUTS, sign of its share in the mean).
ACTUATOR_SURFACE = {a: (int(np.flatnonzero(UNMIX[:, i])[0]), float(np.sign(UNMIX[:, i].sum())))
                    for i, a in enumerate(ACTUATORS)}

#: The derivatives that multiply each mean surface (they scale with the surface's effectiveness).
CONTROL_DERIVATIVES = {
    "elevator": ("CL_de", "Cm_de"),
    "aileron": ("Cl_da", "Cn_da"),
    "rudder": ("CY_dr", "Cl_dr", "Cn_dr"),
}


def command_actuators(de: float, da: float, dr: float) -> tuple[float, ...]:
    """The six actuator commands [rad] for commanded mean surfaces (the FCC's mixing)."""
    return (de, de, da, -da, dr, dr)


def surface_means(actuators: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """Mean surfaces ``(de, da, dr)`` [rad] from six actuator values in ``names.ACTUATORS`` order.

    Works on floats or on arrays whose first axis is the actuator.
    """
    a = actuators
    return 0.5 * (a[0] + a[1]), 0.5 * (a[2] - a[3]), 0.5 * (a[4] + a[5])


Coefficients = Callable[..., tuple]


def make_coefficients(aircraft: Aircraft) -> Coefficients:
    """A function ``(alpha, beta, V, p, q, r, alphadot, de, da, dr) -> (CL, CD, CY, Cl, Cm, Cn)``.

    Angles [rad], rates [rad/s], V [m/s]. Pure arithmetic on the inputs, so it runs on floats (the
    simulator's inner loop) and on numpy arrays alike.
    """
    aircraft.require_simulation_model()
    a = aircraft.aero
    assert a is not None
    c2, b2 = aircraft.cbar / 2.0, aircraft.b / 2.0
    CL0, CLa, CLq, CLde = a.CL0, a.CL_alpha, a.CL_q, a.CL_de
    CD0, k = a.CD0, a.k
    CYb, CYp, CYr, CYdr = a.CY_beta, a.CY_p, a.CY_r, a.CY_dr
    Clb, Clp, Clr, Clda, Cldr = a.Cl_beta, a.Cl_p, a.Cl_r, a.Cl_da, a.Cl_dr
    Cm0, Cma, Cmq, Cmad, Cmde = a.Cm0, a.Cm_alpha, a.Cm_q, a.Cm_alphadot, a.Cm_de
    Cnb, Cnp, Cnr, Cnda, Cndr = a.Cn_beta, a.Cn_p, a.Cn_r, a.Cn_da, a.Cn_dr

    def coefficients(alpha: float, beta: float, V: float, p: float, q: float, r: float, alphadot: float,
                     de: float, da: float, dr: float) -> tuple[float, ...]:
        cv, bv = c2 / V, b2 / V
        qh, ph, rh = q * cv, p * bv, r * bv
        CL = CL0 + CLa * alpha + CLq * qh + CLde * de
        CD = CD0 + k * CL * CL
        CY = CYb * beta + CYp * ph + CYr * rh + CYdr * dr
        Cl = Clb * beta + Clp * ph + Clr * rh + Clda * da + Cldr * dr
        Cm = Cm0 + Cma * alpha + Cmq * qh + Cmad * alphadot * cv + Cmde * de
        Cn = Cnb * beta + Cnp * ph + Cnr * rh + Cnda * da + Cndr * dr
        return CL, CD, CY, Cl, Cm, Cn

    return coefficients
