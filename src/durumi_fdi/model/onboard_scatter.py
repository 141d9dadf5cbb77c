"""The floor of the onboard trim check's limit, from healthy flights and a false-alarm rate per flight hour.

The check runs continuously, so its false-alarm rate is one per flight hour, not per window. On a healthy
flight its deviation is ``b + w(t)``: ``b`` the flight's own offset from the reference (a sensor bias the hold
loops trim out: a beta-vane bias moves the rudder trim, building up over the first ~40 s as the loop's integral
winds up), ``w`` the trailing window mean's wander about it. With ``b`` normal (``sigma_b``) and ``w`` normal
(``sigma_w``, crossing its mean ``nu0`` times an hour upwards), Rice's formula gives ``|b + w|`` crossing ``L``
``2 nu0 (sigma_w / sigma_t) exp(-L^2 / 2 sigma_t^2)`` times an hour, ``sigma_t^2 = sigma_b^2 + sigma_w^2``
(every crossing counted: an upper bound, a flight alarms once); the floor is the ``L`` at which that is
``false_alarms_per_hour / 3`` for each surface (``pipeline/onboard.toml``).

``b``, ``sigma_w`` and ``nu0`` are measured where the offset has settled: each healthy flight's last stretch of
checks (after its last excitation and the settle time), flown with the loop, up to any alarm. ``sigma_b`` is the
larger of the flights' settled offsets' scatter and the reference's trim scatter (whose windows include the
early part of flights, before a bias is trimmed out: 0.21 deg for the rudder against 0.29 deg settled). Beside
the floor: how often the checks of the whole flights crossed 0.6, 0.8 and 1 times the floor in use, and the
model's rate, a check of the model where data reach.

    python -m durumi_fdi.model.onboard_scatter [--seed 556 --seed 557] [-n 200] [--condition normal] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from durumi_fdi.fdi.trim_monitor import TRIM_SURFACES

#: Consecutive checks further apart than this [s] belong to different stretches (an excitation between).
GAP_S = 0.05
#: The healthy development seeds the floor in pipeline/onboard.toml was measured on.
SEEDS = (556, 557)
#: Fractions of the floor at which the observed crossing rate is set beside the model's.
LEVELS = (0.6, 0.8, 1.0)


def _fly(args: tuple) -> dict[str, Any]:
    from durumi_fdi.jobs.detect import default_reference_path
    from durumi_fdi.model.aircraft import load_aircraft
    from durumi_fdi.model.onboard import OnboardConfig
    from durumi_fdi.model.simulate import simulate_flight

    plan, seed = args
    cfg = OnboardConfig(str(default_reference_path("durumi2")), trace=True)
    fl = simulate_flight(plan, load_aircraft("durumi2"), seed, cfg)
    ob = fl.truth["onboard_fdi"]
    return {"checks": ob["checks"], "alarms": sum(e["kind"] == "alarm" for e in ob["events"]),
            "floor_deg": ob["limit_floor_deg"]}


def stretches(checks: list[tuple[float, float]]) -> list[np.ndarray]:
    """A flight's checks of one surface split where they pause: arrays of (time [s], deviation [rad])."""
    a = np.asarray(checks, dtype=np.float64).reshape(-1, 2)
    cut = np.where(np.diff(a[:, 0]) > GAP_S)[0] + 1
    return [s for s in np.split(a, cut) if len(s) > 1]


def up_crossings(x: np.ndarray, level: float) -> int:
    return int(np.sum((x[1:] > level) & (x[:-1] <= level)))


def rice_rate(limit: float, sigma_b: float, sigma_w: float, nu0: float) -> float:
    """Crossings per hour of ``|b + w|`` over ``limit`` (module doc; angles in one unit)."""
    st = math.hypot(sigma_b, sigma_w)
    return 2.0 * nu0 * sigma_w / st * math.exp(-limit ** 2 / (2.0 * st ** 2))


def rice_floor(rate: float, sigma_b: float, sigma_w: float, nu0: float) -> float:
    """The ``limit`` at which :func:`rice_rate` is ``rate`` per hour (0 when even 0 is crossed less often)."""
    st = math.hypot(sigma_b, sigma_w)
    ratio = 2.0 * nu0 * sigma_w / (st * rate)
    return st * math.sqrt(2.0 * math.log(ratio)) if ratio > 1.0 else 0.0


@dataclass(frozen=True)
class Settled:
    """One surface's settled healthy checks: offsets' scatter ``sigma_b``, residual ``sigma_w`` [rad], its
    upward zero crossings ``nu0`` [1/h], over ``hours`` of last stretches of ``flights`` flights."""

    sigma_b: float
    sigma_w: float
    nu0: float
    hours: float
    flights: int


def settled(flights: list[dict[str, Any]], surface: str) -> Settled:
    """The last stretch of checks of ``surface`` of each flight (each ``{"checks": {surface: [(t, dev)]}}``)."""
    offsets, resid, zero, hours = [], [], 0, 0.0
    for f in flights:
        parts = stretches(f["checks"].get(surface, []))
        if not parts:
            continue
        last = parts[-1][:, 1]
        offsets.append(float(np.mean(last)))
        resid.append(last - offsets[-1])
        zero += up_crossings(resid[-1], 0.0)
        hours += (parts[-1][-1, 0] - parts[-1][0, 0]) / 3600.0
    if not offsets:
        raise ValueError(f"no healthy checks of the {surface}")
    return Settled(float(np.std(offsets)), float(np.std(np.concatenate(resid))), zero / max(hours, 1e-9), hours,
                   len(offsets))


def observed(flights: list[dict[str, Any]], surface: str, limit: float) -> tuple[float, float]:
    """Upward crossings of ``|deviation|`` over ``limit`` [rad] in all checks of the flights, and the hours."""
    n, hours = 0, 0.0
    for f in flights:
        for p in stretches(f["checks"].get(surface, [])):
            d = np.abs(p[:, 1])
            n += up_crossings(d, limit) + int(d[0] > limit)
            hours += (p[-1, 0] - p[0, 0]) / 3600.0
    return n, hours


def floors(flights: list[dict[str, Any]], sigma_ref: dict[str, float], base: dict[str, float],
           false_alarms_per_hour: float) -> dict[str, Any]:
    """Per surface: the floor [deg] for ``false_alarms_per_hour`` over the surfaces (at least ``base`` [rad]),
    what it rests on, and the observed and model crossing rates at ``LEVELS`` x the floor the flights used."""
    out = {}
    for s in TRIM_SURFACES:
        st = settled(flights, s)
        sigma_b = max(sigma_ref[s], st.sigma_b)
        floor = max(base.get(s, 0.0), rice_floor(false_alarms_per_hour / len(TRIM_SURFACES), sigma_b, st.sigma_w,
                                                 st.nu0))
        in_use = math.radians(flights[0]["floor_deg"][s])
        rows = {}
        for x in LEVELS:
            n, hours = observed(flights, s, x * in_use)
            rows[f"{x:g}"] = {"observed": round(n / max(hours, 1e-9), 4), "crossings": n,
                              "model": float(f"{rice_rate(x * in_use, sigma_b, st.sigma_w, st.nu0):.3g}")}
        out[s] = {"hours_settled": round(st.hours, 3), "hours_checked": round(hours, 3),
                  "sigma_ref_deg": round(math.degrees(sigma_ref[s]), 4),
                  "sigma_settled_deg": round(math.degrees(st.sigma_b), 4),
                  "sigma_w_deg": round(math.degrees(st.sigma_w), 4), "nu0_per_hour": round(st.nu0, 1),
                  "floor_deg": round(math.degrees(floor), 3), "floor_in_use_deg": round(math.degrees(in_use), 3),
                  "crossings_per_hour": rows}
    return out


def main(argv: list[str] | None = None) -> int:
    from durumi_fdi.fdi.params import load_params as load_detect_params
    from durumi_fdi.fdi.reference import load_reference
    from durumi_fdi.jobs.detect import default_reference_path
    from durumi_fdi.model.campaign import expand, load_campaign
    from durumi_fdi.model.onboard_params import load_onboard_params

    ap = argparse.ArgumentParser(prog="python -m durumi_fdi.model.onboard_scatter",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, action="append", help="campaign seed, repeatable (default 556 and 557)")
    ap.add_argument("-n", type=int, default=200, help="flights per seed")
    ap.add_argument("--condition", default="normal", help="a healthy condition of table1.toml")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    seeds = a.seed or list(SEEDS)
    tasks = [(plan, s) for seed in seeds for _fid, plan, s in expand(load_campaign("table1"), a.n, seed,
                                                                        [a.condition])]
    if any(p.faults for p, _s in tasks):
        ap.error(f"{a.condition} has faults: the floor is measured on healthy flights")
    with ProcessPoolExecutor(a.jobs) as pool:
        flights = list(pool.map(_fly, tasks))
    ref, p, dp = load_reference(str(default_reference_path("durumi2"))), load_onboard_params(), load_detect_params()
    out = {"seeds": seeds, "flights": len(flights), "condition": a.condition,
           "flights_with_alarm": sum(f["alarms"] > 0 for f in flights),
           "false_alarms_per_hour": p.false_alarms_per_hour,
           "surfaces": floors(flights, {s: ref.trim[s].std for s in TRIM_SURFACES},
                              {s: math.radians(v) for s, v in dp.trim_limit_deg.items()}, p.false_alarms_per_hour)}
    if a.json:
        print(json.dumps(out, indent=1))
        return 0
    names = ", ".join(map(str, seeds))
    print(f"{out['flights']} healthy flights ({a.condition}, seeds {names}), {out['flights_with_alarm']} with an "
          f"alarm; target {p.false_alarms_per_hour:g} false alarms per hour over the {len(TRIM_SURFACES)} surfaces")
    print("| surface | hours checked | reference scatter [deg] | settled offsets' scatter [deg] | sigma_w [deg] | "
          "nu0 [1/h] | floor from these [deg] | floor in use [deg] | "
          + " | ".join(f"crossings/h of {x:g} x floor in use, observed / model" for x in LEVELS) + " |")
    print("|---|---|---|---|---|---|---|---|" + "---|" * len(LEVELS))
    for s, r in out["surfaces"].items():
        print(f"| {s} | {r['hours_checked']:.2f} | {r['sigma_ref_deg']:.3f} | {r['sigma_settled_deg']:.3f} | "
              f"{r['sigma_w_deg']:.3f} | {r['nu0_per_hour']:.0f} | {r['floor_deg']:.3f} | "
              f"{r['floor_in_use_deg']:.3f} | "
              + " | ".join(f"{c['observed']:.3g} / {c['model']:.3g}" for c in r["crossings_per_hour"].values())
              + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
