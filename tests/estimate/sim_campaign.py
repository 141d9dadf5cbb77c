"""Fly the project's simulator and run segment + estimate on the result, collecting estimates vs truth.

Used by the slow Monte Carlo test and, as a script, to print the figures quoted in the report:

    .venv/bin/python tests/estimate/sim_campaign.py --flights 40 [--condition normal|stuck5|loss30]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field, replace

import numpy as np

from durumi_fdi import names
from durumi_fdi.estimate.models import Geometry
from durumi_fdi.estimate.params import EstimateParams, load_params
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.jobs.estimate import estimate_flight
from durumi_fdi.jobs.segment import segment_flight

CONDITIONS = ("normal", "stuck5", "stuckm5", "loss30")


def flight_of(sim) -> Flight:
    """A canonical Flight from a SimulatedFlight (what ingest of its CSV gives, without the file)."""
    tn = np.round(sim.time_s * 1e9).astype(np.int64)
    c = sim.columns
    rho = sim.true["density"]
    f = Flight()
    f.add(Channel(names.AIR_DATA, "AirData", tn, {"airspeed": c["airspeed"], "alpha": c["alpha"], "beta": c["beta"],
                                                  "qbar": 0.5 * rho * c["airspeed"] ** 2, "density": rho}))
    f.add(Channel(names.IMU, "Imu", tn, {k: c[k] for k in ("p", "q", "r", "ax", "ay", "az")}))
    f.add(Channel(names.ATTITUDE, "Attitude", tn, {k: c[k] for k in ("roll", "pitch", "yaw")}))
    f.add(Channel(names.POSITION, "Position", tn, {k: c[k] for k in ("north", "east", "down", "vn", "ve", "vd")}))
    f.add(Channel(names.CONTROLS, "Controls", tn, {**{k: c[k] for k in names.ACTUATORS}, "throttle": c["throttle"]}))
    f.metadata[names.META_SOURCE] = {"format": "csv", "header.source": "durumi-fdi simulator"}
    return f


def faults_for(condition: str) -> tuple:
    from durumi_fdi.model.faults import Fault

    if condition == "normal":
        return ()
    if condition == "stuck5":
        return (Fault("elevator_right", "stuck", angle_rad=float(np.radians(5.0))),)
    if condition == "stuckm5":
        return (Fault("elevator_right", "stuck", angle_rad=float(np.radians(-5.0))),)
    if condition == "loss30":
        return (Fault("elevator_left", "loss", loss_fraction=0.3), Fault("elevator_right", "loss", loss_fraction=0.3))
    raise ValueError(condition)


@dataclass
class Campaign:
    """Estimates of every window, by coefficient: (value, stderr, truth) rows; and the windows' fate."""

    rows: dict[str, list[tuple[float, float, float]]] = field(default_factory=dict)
    windows: list[tuple[str, str, str]] = field(default_factory=list)  # (kind, surface, status)

    def arrays(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r = np.array(self.rows.get(name, []), dtype=float).reshape(-1, 3)
        return r[:, 0], r[:, 1], r[:, 2]

    def summary(self, name: str) -> dict[str, float]:
        v, s, t = self.arrays(name)
        if not len(v):
            return {"n": 0}
        rel = np.abs(v - t) / np.abs(t)
        return {"n": len(v), "true": float(t[0]), "median": float(np.median(v)),
                "mdape": float(np.median(rel)), "bias": float(np.mean(v - t) / abs(t[0])),
                "sd": float(np.std(v, ddof=1)) if len(v) > 1 else float("nan"),
                "rms_se": float(np.sqrt(np.mean(s * s))),
                "z_sd": float(np.std((v - t) / s, ddof=1)) if len(v) > 1 else float("nan"),
                "coverage": float(np.mean(np.abs(v - t) <= 2 * s))}


def run(n_flights: int, condition: str = "normal", seed0: int = 1000, params: EstimateParams | None = None,
        turbulence: str = "light") -> Campaign:
    """Simulate ``n_flights`` default test cards (trim, elevator multisine, aileron+rudder multisine)."""
    from durumi_fdi.model.aircraft import load_aircraft
    from durumi_fdi.model.simulate import FlightPlan, simulate_flight

    ac = load_aircraft("durumi2")
    geo = Geometry.from_aircraft(ac)
    params = params or load_params(profile="simulated")
    out = Campaign()
    for i in range(n_flights):
        sim = simulate_flight(FlightPlan(condition=condition, faults=faults_for(condition), turbulence=turbulence),
                              ac, seed=seed0 + i)
        fl = flight_of(sim)
        eff = sim.truth["effective_derivatives"]
        windows = segment_flight(fl, None, ac)
        for e in estimate_flight(fl, windows, geo, params):
            out.windows.append((e.window.kind, e.window.surface, e.status))
            if not e.ok or e.window.kind != "excitation":
                continue
            for k, v in e.values.items():
                if k in eff and eff[k] != 0:
                    out.rows.setdefault(k, []).append((v, e.stderr[k], float(eff[k])))
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--flights", type=int, default=20)
    ap.add_argument("--condition", default="normal", choices=CONDITIONS)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--turbulence", default="light")
    ap.add_argument("--covariance", default="coloured", choices=("coloured", "plain"),
                    help="plain = the paper's s2 [Re(X*X)]^-1, for comparison")
    a = ap.parse_args(argv)
    params = replace(load_params(profile="simulated"), covariance=a.covariance)
    c = run(a.flights, a.condition, a.seed, params=params, turbulence=a.turbulence)
    kinds: dict[str, int] = {}
    for kind, _, status in c.windows:
        kinds[f"{kind}/{status}"] = kinds.get(f"{kind}/{status}", 0) + 1
    print(f"{a.flights} flights, condition {a.condition}, turbulence {a.turbulence}, covariance {a.covariance}: "
          f"windows {kinds}")
    print(f"{'coef':9s} {'n':>3s} {'true':>8s} {'median':>8s} {'MdAPE%':>7s} {'bias%':>7s} {'sd':>8s} "
          f"{'rms se':>8s} {'sd/se':>6s} {'sd(z)':>6s} {'cover2s':>7s}")
    for k in sorted(c.rows):
        s = c.summary(k)
        print(f"{k:9s} {s['n']:3d} {s['true']:8.4f} {s['median']:8.4f} {100 * s['mdape']:7.1f} {100 * s['bias']:+7.1f} "
              f"{s['sd']:8.4f} {s['rms_se']:8.4f} {s['sd'] / s['rms_se']:6.2f} {s['z_sd']:6.2f} {s['coverage']:7.2f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
