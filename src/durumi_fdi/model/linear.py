"""The linear model of Eqs. 1-6: dimensional derivatives, A (8x8) and B at a trim point.

State (Eq. 1) ``x = [alpha, u, q, theta, beta, p, r, phi]``: ``u`` is the airspeed perturbation [m/s]
(the paper's stability-axis forward speed, equal to it to first order), ``theta``/``phi`` body pitch and
roll, ``p, q, r`` body rates, all perturbations from trim. Inputs: the mean surfaces ``elevator``,
``aileron``, ``rudder`` (as the aerodynamics see them; :func:`commanded_input_matrix` refers them to
the commanded surfaces under faults) and ``throttle``.

The paper prints A1 with rows and columns in the order ``[u, alpha, q, theta]`` and with the terms of
a stability-axis derivation; here the rows are in the Eq. 1 order and the entries are the exact
first-order terms of :mod:`durumi_fdi.model.dynamics` about a level trim at angle of attack alpha0::

    A1 (alpha, u, q, theta rows; columns alpha, u, q, theta)
      alpha: Z_alpha/V0            Z_u/V0              1 + Z_q/V0            Z_theta/V0
      u:     X_alpha               X_u                 X_q                   -g cos(gamma0)
      q:     M_alpha + Ma. Z_a/V0  M_u + Ma. Z_u/V0    M_q + Ma.(1+Z_q/V0)   Ma. Z_theta/V0
      theta: 0                     0                   1                     0
    A2 (beta, p, r, phi)
      beta:  Y_beta/V0   Y_p/V0 + sin(alpha0)   Y_r/V0 - cos(alpha0)   g cos(theta0)/V0
      p:     L*_x + Ixz/Ixx N*_x (x = beta, p, r)                      0
      r:     N*_x + Ixz/Izz L*_x                                       0
      phi:   0           1                      tan(theta0)            0

with ``L*_x = L_x / (1 - Ixz^2/(Ixx Izz))``, ``L_x = dL/dx / Ixx``, ``N_x = dN/dx / Izz`` (A2 of the paper),
``Ma. = M_alphadot``. ``paper_form=True`` drops what the paper's A1/A2 do not carry: ``X_q``, ``Z_q``,
``Z_theta`` and the body-axis kinematic terms ``sin(alpha0)``, ``1 - cos(alpha0)``, ``tan(theta0)`` (all
zero for a stability-axis trim at alpha0 = 0), and writes ``-g cos(theta0)`` for ``-g cos(gamma0)`` as
printed. The paper's "M_q + M_alpha" in A1 is read as the usual ``M_q + M_alphadot``; its A2 first row
``[Y_v, Y_p, Y_r, g cos(theta0)]`` as the sideslip form above.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from durumi_fdi.model.aero import MIX, SURFACE_INPUTS, UNMIX, make_coefficients
from durumi_fdi.model.aircraft import Aircraft
from durumi_fdi.model.atmosphere import G0
from durumi_fdi.model.faults import Fault, effectiveness, surface_gains
from durumi_fdi.model.trim import Trim, effective_means

STATES = ("alpha", "u", "q", "theta", "beta", "p", "r", "phi")
INPUTS = (*SURFACE_INPUTS, "throttle")
LONGITUDINAL = STATES[:4]
LATERAL = STATES[4:]


@dataclass(frozen=True)
class LinearModel:
    """``xdot = A x + B u`` about ``trim`` (SI, rad), states :data:`STATES`, inputs :data:`INPUTS`."""

    A: np.ndarray
    B: np.ndarray
    dimensional: dict[str, float]
    trim: Trim
    paper_form: bool = False
    states: tuple[str, ...] = STATES
    inputs: tuple[str, ...] = INPUTS

    def block(self, rows: Sequence[str], cols: Sequence[str], matrix: str = "A") -> np.ndarray:
        """Sub-matrix of A or B by state/input names."""
        m = self.A if matrix == "A" else self.B
        names = self.states if matrix == "A" else self.inputs
        return m[np.ix_([self.states.index(r) for r in rows], [names.index(c) for c in cols])]


def dimensional_derivatives(aircraft: Aircraft, trim: Trim) -> dict[str, float]:
    """Dimensional stability and control derivatives at ``trim`` (per unit mass or inertia, SI).

    Forces: ``X_*`` along the velocity [m/s^2 per unit], ``Z_*`` normal to it in the symmetry plane
    (positive down), ``Y_*`` sideways; moments ``M_* = dM/d* / Iyy``, ``L_* = dL/d* / Ixx``,
    ``N_* = dN/d* / Izz``; primed ``Lstar_*``, ``Nstar_*`` divided by ``1 - Ixz^2/(Ixx Izz)``. Suffixes:
    ``u`` airspeed, ``alpha``, ``alphadot``, ``q``, ``theta``, ``beta``, ``p``, ``r``, ``de``, ``da``, ``dr``,
    ``dt`` (throttle).
    """
    ac, a, th = aircraft, aircraft.aero, aircraft.thrust
    assert a is not None and th is not None
    V, al, thr, rho = trim.airspeed, trim.alpha, trim.throttle, trim.density
    gamma0 = trim.theta - trim.alpha
    qs = 0.5 * rho * V * V * ac.S
    m = ac.mass
    de, da, dr = effective_means(list(trim.actual.values()), trim.faults)
    CL, CD, *_ = make_coefficients(ac)(al, trim.beta, V, 0.0, 0.0, 0.0, 0.0, de, da, dr)
    D0, L0 = qs * CD, qs * CL
    T0 = th.max_thrust * thr ** th.throttle_exponent * (1.0 - V / th.pitch_speed)
    T_V = -th.max_thrust * thr ** th.throttle_exponent / th.pitch_speed
    T_dt = th.max_thrust * th.throttle_exponent * thr ** (th.throttle_exponent - 1.0) * (1.0 - V / th.pitch_speed)
    cv, bv = ac.cbar / (2.0 * V), ac.b / (2.0 * V)
    g = G0
    d: dict[str, float] = {
        "X_u": (-2.0 * D0 / V + T_V * math.cos(al)) / m,
        "X_alpha": (-qs * 2.0 * a.k * CL * a.CL_alpha - T0 * math.sin(al)) / m + g * math.cos(gamma0),
        "X_q": -qs * 2.0 * a.k * CL * a.CL_q * cv / m,
        "X_theta": -g * math.cos(gamma0),
        "X_de": -qs * 2.0 * a.k * CL * a.CL_de / m,
        "X_dt": T_dt * math.cos(al) / m,
        "Z_u": (-2.0 * L0 / V - T_V * math.sin(al)) / m,
        "Z_alpha": (-qs * a.CL_alpha - T0 * math.cos(al)) / m + g * math.sin(gamma0),
        "Z_q": -qs * a.CL_q * cv / m,
        "Z_theta": -g * math.sin(gamma0),
        "Z_de": -qs * a.CL_de / m,
        "Z_dt": -T_dt * math.sin(al) / m,
        "M_u": 0.0,  # 2 M0 / (V Iyy) with M0 = 0 at trim; thrust acts through the c.g.
        "M_alpha": qs * ac.cbar * a.Cm_alpha / ac.Iyy,
        "M_alphadot": qs * ac.cbar * a.Cm_alphadot * cv / ac.Iyy,
        "M_q": qs * ac.cbar * a.Cm_q * cv / ac.Iyy,
        "M_de": qs * ac.cbar * a.Cm_de / ac.Iyy,
        "Y_beta": qs * a.CY_beta / m,
        "Y_p": qs * a.CY_p * bv / m,
        "Y_r": qs * a.CY_r * bv / m,
        "Y_da": 0.0,
        "Y_dr": qs * a.CY_dr / m,
    }
    qsb = qs * ac.b
    for mom, inertia, coef in (("L", ac.Ixx, "Cl"), ("N", ac.Izz, "Cn")):
        for x, scale in (("beta", 1.0), ("p", bv), ("r", bv), ("da", 1.0), ("dr", 1.0)):
            d[f"{mom}_{x}"] = qsb * getattr(a, f"{coef}_{x}") * scale / inertia
    den = 1.0 - ac.Ixz * ac.Ixz / (ac.Ixx * ac.Izz)
    for x in ("beta", "p", "r", "da", "dr"):
        d[f"Lstar_{x}"] = d[f"L_{x}"] / den
        d[f"Nstar_{x}"] = d[f"N_{x}"] / den
    return d


def linear_model(aircraft: Aircraft, trim: Trim, paper_form: bool = False) -> LinearModel:
    """A and B of Eqs. 3-4 at ``trim`` (see the module docstring for every entry)."""
    d = dimensional_derivatives(aircraft, trim)
    V, al, th0 = trim.airspeed, trim.alpha, trim.theta
    gamma0 = th0 - al
    g = G0
    A = np.zeros((8, 8))
    B = np.zeros((8, 4))
    i = {s: k for k, s in enumerate(STATES)}
    j = {s: k for k, s in enumerate(INPUTS)}
    Xq, Zq, Zth = (0.0, 0.0, 0.0) if paper_form else (d["X_q"], d["Z_q"], d["Z_theta"])
    Mad = d["M_alphadot"]
    A[i["alpha"], [i["alpha"], i["u"], i["q"], i["theta"]]] = [d["Z_alpha"] / V, d["Z_u"] / V, 1.0 + Zq / V,
                                                             Zth / V]
    A[i["u"], [i["alpha"], i["u"], i["q"], i["theta"]]] = [
        d["X_alpha"], d["X_u"], Xq, -g * math.cos(th0 if paper_form else gamma0)]
    A[i["q"], [i["alpha"], i["u"], i["q"], i["theta"]]] = [
        d["M_alpha"] + Mad * d["Z_alpha"] / V, d["M_u"] + Mad * d["Z_u"] / V, d["M_q"] + Mad * (1.0 + Zq / V),
        Mad * Zth / V]
    A[i["theta"], i["q"]] = 1.0
    sa, ca, tt = (0.0, 1.0, 0.0) if paper_form else (math.sin(al), math.cos(al), math.tan(th0))
    A[i["beta"], [i["beta"], i["p"], i["r"], i["phi"]]] = [d["Y_beta"] / V, d["Y_p"] / V + sa, d["Y_r"] / V - ca,
                                                          g * math.cos(th0) / V]
    rx, rz = aircraft.Ixz / aircraft.Ixx, aircraft.Ixz / aircraft.Izz
    for x in ("beta", "p", "r"):
        A[i["p"], i[x]] = d[f"Lstar_{x}"] + rx * d[f"Nstar_{x}"]
        A[i["r"], i[x]] = d[f"Nstar_{x}"] + rz * d[f"Lstar_{x}"]
    A[i["phi"], i["p"]] = 1.0
    A[i["phi"], i["r"]] = tt
    # Eq. 4 and its lateral / throttle analogues
    B[[i["alpha"], i["u"], i["q"]], j["elevator"]] = [d["Z_de"] / V, d["X_de"], d["M_de"] + Mad * d["Z_de"] / V]
    B[[i["alpha"], i["u"], i["q"]], j["throttle"]] = [d["Z_dt"] / V, d["X_dt"], Mad * d["Z_dt"] / V]
    for u in ("da", "dr"):
        col = j["aileron" if u == "da" else "rudder"]
        B[i["beta"], col] = d[f"Y_{u}"] / V
        B[i["p"], col] = d[f"Lstar_{u}"] + rx * d[f"Nstar_{u}"]
        B[i["r"], col] = d[f"Nstar_{u}"] + rz * d[f"Lstar_{u}"]
    return LinearModel(A, B, d, trim, paper_form)


def actuator_input_matrix(model: LinearModel, faults: Sequence[Fault] = ()) -> np.ndarray:
    """B for the six actual actuator positions (8x6, ``names.ACTUATORS`` order), with loss faults."""
    eff = np.diag(effectiveness(faults))
    return model.B[:, :3] @ UNMIX @ eff


def commanded_input_matrix(model: LinearModel, faults: Sequence[Fault] = ()) -> np.ndarray:
    """B referred to the COMMANDED mean surfaces and throttle under ``faults`` (8x4).

    A stuck half does not follow the command and a damaged one follows it with reduced effect, so each
    surface column is scaled by :func:`durumi_fdi.model.faults.surface_gains` (e.g. 1/2 for one stuck half).
    Equals ``B[:, :3] @ UNMIX @ diag(remaining) @ MIX`` for the surface columns.
    """
    gains = surface_gains(faults)
    out = model.B.copy()
    for k, s in enumerate(SURFACE_INPUTS):
        out[:, k] *= gains[s]
    assert np.allclose(UNMIX @ MIX, np.eye(3))
    return out
