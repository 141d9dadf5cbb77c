"""Simulator speed as a multiple of real time, against two baselines measured in the same run.

Baselines:
- ``bare RK4``: the same fixed-step RK4 loop over the bare rigid-body equations (gravity, inertial
  coupling, quaternion and position kinematics; no aerodynamics, thrust, atmosphere, autopilot,
  actuators, turbulence or sensors), i.e. the floor of a pure-Python integrator at this step;
- ``solve_ivp``: scipy's RK45 (rtol 1e-6) over the full aircraft dynamics with the surfaces held at
  trim, the usual "just call scipy" alternative.

Usage: ``.venv/bin/python benchmarks/bench_simulator.py [--duration 100] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.model.dynamics import N_STATE, make_dynamics, state_from_air
from durumi_fdi.model.simulate import FlightPlan, simulate_flight, standard_schedule
from durumi_fdi.model.trim import effective_means, trim


def bare_rigid_body(mass: float, Ixx: float, Iyy: float, Izz: float, Ixz: float):
    """The rigid-body equations without any aerodynamics, same state layout and call signature."""
    gam = Ixx * Izz - Ixz * Ixz
    g = 9.80665

    def f(x, de, da, dr, thr, gu, gv, gw):  # noqa: ANN001, ANN202, ARG001 - same signature as the model
        u, v, w, p, q, r, e0, e1, e2, e3, _n, _e, _d = x
        c13, c23 = 2 * (e1 * e3 - e0 * e2), 2 * (e2 * e3 + e0 * e1)
        c33 = e0 * e0 - e1 * e1 - e2 * e2 + e3 * e3
        L = (Iyy - Izz) * q * r + Ixz * p * q
        N = (Ixx - Iyy) * p * q - Ixz * q * r
        return (g * c13 + r * v - q * w, g * c23 + p * w - r * u, g * c33 + q * u - p * v,
                (Izz * L + Ixz * N) / gam, ((Izz - Ixx) * p * r + Ixz * (r * r - p * p)) / Iyy,
                (Ixx * N + Ixz * L) / gam,
                0.5 * (-p * e1 - q * e2 - r * e3), 0.5 * (p * e0 + r * e2 - q * e3),
                0.5 * (q * e0 - r * e1 + p * e3), 0.5 * (r * e0 + q * e1 - p * e2), u, v, w)

    return f


def time_rk4(f, x0: list[float], n: int, h: float) -> float:
    """Wall time of ``n`` RK4 steps of ``f`` with inputs held (same loop as dynamics.rk4_step)."""
    from durumi_fdi.model.dynamics import rk4_step

    x = list(x0)
    t0 = time.perf_counter()
    for _ in range(n):
        x, _ = rk4_step(f, x, h, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=100.0, help="simulated flight length [s]")
    ap.add_argument("--repeat", type=int, default=3, help="best of N")
    args = ap.parse_args()
    ac = load_aircraft("durumi2")
    plan = FlightPlan(duration=args.duration, excitations=standard_schedule(), turbulence="light")
    best = math.inf
    for k in range(args.repeat):
        t0 = time.perf_counter()
        simulate_flight(plan, ac, seed=k)
        best = min(best, time.perf_counter() - t0)
    rt = args.duration / best
    print(f"simulator: {rt:.0f}x real time ({args.duration:.0f} s flight in {best:.3f} s: RK4 at "
          f"{plan.sim_rate_hz:.0f} Hz, autopilot+DAQ at 50 Hz, Dryden light, sensor noise)")

    n = int(round(args.duration * plan.sim_rate_hz))
    h = 1.0 / plan.sim_rate_hz
    tr = trim(ac)
    x0 = state_from_air(tr.airspeed, tr.alpha, 0.0, 0.0, tr.theta, 0.0, down=-150.0)
    bare = min(time_rk4(bare_rigid_body(ac.mass, ac.Ixx, ac.Iyy, ac.Izz, ac.Ixz), x0, n, h)
               for _ in range(args.repeat))
    print(f"baseline bare RK4 (rigid body only, same step): {args.duration / bare:.0f}x real time; "
          f"full simulator / bare = {best / bare:.2f}x the time")

    f = make_dynamics(ac, home_altitude=tr.altitude)
    u0 = effective_means(list(tr.actual.values()), tr.faults)
    x0t = state_from_air(tr.airspeed, tr.alpha, 0.0, 0.0, tr.theta, 0.0)

    def rhs(_t: float, x: np.ndarray) -> list[float]:
        return list(f(x, *u0, tr.throttle, 0.0, 0.0, 0.0)[:N_STATE])

    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, args.duration), x0t, rtol=1e-6, atol=1e-8, max_step=0.05)
    ivp = time.perf_counter() - t0
    print(f"baseline scipy solve_ivp RK45 (aircraft dynamics only, no control/sensors): "
          f"{args.duration / ivp:.0f}x real time ({sol.nfev} evaluations); full simulator / solve_ivp = "
          f"{best / ivp:.2f}x the time")


if __name__ == "__main__":
    main()
