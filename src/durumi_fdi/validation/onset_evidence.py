"""How much evidence of a stuck surface the closed attitude loop holds in the seconds after its onset.

The response monitor (:mod:`durumi_fdi.fdi.response`) accumulates, per axis, the log-likelihood ratio of "the
loop answers with ``g1`` of its normal gain" (a half aileron: 0.5; a stuck elevator: 0) against "normally".
This tool measures that statistic where it decides the delay: for every fault flight, the sum of the axis's
per-sample ratio from the labelled onset over a horizon ``T``; for the healthy data (the no-failure flights
and every flight before its onset), the largest sum over any stretch of the same length ``T``. Where a fault
flight's sum at ``T`` is below that healthy maximum, no threshold on the windowed sum can alarm within ``T``
of the onset without alarming on the healthy data too: the delay bound behind ``docs/alfa-results.md``'s
aileron figures. Each flight is judged under the reference derived without its recording, as the detect stage
does, with the monitor's clip of the per-sample ratio and its suspensions (designed excitation, idle throttle;
in pitch only nose-down demands count).

``python -m durumi_fdi.validation.onset_evidence RESULTS/*.mcap --aircraft carbon_z_t28`` (the MCAPs of
``batch``: they hold ``/segments``, whose designed excitation the monitor leaves out).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from durumi_fdi.fdi.groundtruth import flight_truth
from durumi_fdi.fdi.reference import Reference, load_reference
from durumi_fdi.fdi.response.features import excluded, gates
from durumi_fdi.fdi.response.loop import gain_llr
from durumi_fdi.fdi.response.monitor import designed_excitation
from durumi_fdi.fdi.response.signals import loop_signals
from durumi_fdi.jobs.detect import default_reference_path, flight_group, flight_key
from durumi_fdi.mcapio.read import read_flight

#: The surface a fault flight's axis is judged for (the rudder has its own sideslip evidence).
AXIS = {"aileron": "roll", "elevator": "pitch"}
HORIZONS_S = (2.0, 5.0, 10.0, 15.0)


@dataclass(frozen=True)
class FlightEvidence:
    """One flight: ``name``; ``axis`` of its fault (None: healthy); ``after`` the sums from the onset per
    horizon; ``healthy_max`` per axis and horizon, the largest windowed sum on its healthy part."""

    name: str
    axis: str | None
    after: dict[float, float]
    healthy_max: dict[str, dict[float, float]]


def _window_max(x: np.ndarray, n: int) -> float:
    c = np.cumsum(np.r_[0.0, x])
    return float(np.max(c[n:] - c[:-n])) if len(x) > n else -math.inf


def flight_evidence(path: str | Path, reference: Reference,
                    horizons: Sequence[float] = HORIZONS_S) -> FlightEvidence:
    """The evidence of one ``batch`` output MCAP under its leave-one-recording-out derivation of ``reference``."""
    fl = read_flight(path)
    truth = flight_truth(fl, str(path))
    ref = reference.for_flight(flight_key(fl), flight_group(fl))
    model = ref.models["response"]
    p = model.params
    sig = loop_signals(fl, p.grid_hz)
    off = excluded(sig, designed_excitation(fl)) | gates(sig, model.throttle_max, model.airspeed_low, p)[0]
    onset = truth.onset_ns if truth is not None and truth.label.is_fault else None
    healthy = ~off & (sig.time_ns < onset if onset is not None else np.ones(len(sig), bool))
    axis = next((a for s, a in AXIS.items() if truth is not None and s in truth.label.fault_class), None)
    after, hmax = {}, {}
    for ax in AXIS.values():
        llr, demand = gain_llr(sig, model.loops[ax], p.roll_g1 if ax == "roll" else p.pitch_g1, p.llr_clip)
        llr = np.where(off | ((demand > 0) if ax == "pitch" else False), 0.0, llr)  # pitch: nose-down demands
        hmax[ax] = {T: _window_max(llr[healthy], int(round(T * p.grid_hz))) for T in horizons}
        if ax == axis and onset is not None:
            t = (sig.time_ns - onset) / 1e9
            after = {T: float(np.sum(llr[(t >= 0) & (t < T)])) for T in horizons}
    return FlightEvidence(Path(path).stem, axis, after, hmax)


def table(items: Sequence[FlightEvidence], horizons: Sequence[float] = HORIZONS_S) -> str:
    """Markdown: each fault flight's sums beside the healthy maximum of its axis over all flights."""
    head = " | ".join(f"{T:g} s" for T in horizons)
    rows = [f"| flight (axis) | sum of the gain-loss log-likelihood ratio from the onset: {head} |",
            "|---|" + "---|" * len(horizons)]
    for ax in sorted({e.axis for e in items if e.axis}):
        worst = {T: max(e.healthy_max[ax][T] for e in items) for T in horizons}
        rows.append(f"| healthy data, largest over any stretch ({ax}) | "
                    + " | ".join(f"{worst[T]:.1f}" for T in horizons) + " |")
        for e in items:
            if e.axis == ax:
                rows.append(f"| {e.name} ({ax}) | " + " | ".join(
                    f"**{e.after[T]:.1f}**" if e.after[T] > worst[T] else f"{e.after[T]:.1f}" for T in horizons)
                    + " |")
    return "\n".join(rows)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m durumi_fdi.validation.onset_evidence", description=__doc__.split(
        "\n\n")[0], epilog="example: python -m durumi_fdi.validation.onset_evidence out/alfa/full/*.mcap "
        "--aircraft carbon_z_t28")
    ap.add_argument("mcaps", nargs="+", type=Path, help="batch output MCAPs (all flights: healthy ones too)")
    ap.add_argument("--aircraft", default="carbon_z_t28", help="aircraft whose shipped reference to use")
    ap.add_argument("--reference", type=Path, default=None, help="reference library (default: the aircraft's)")
    a = ap.parse_args(argv)
    ref = load_reference(a.reference or default_reference_path(a.aircraft))
    print(table([flight_evidence(p, ref) for p in sorted(a.mcaps)]))
    print("\n(bold: above the healthy maximum, i.e. a windowed-sum threshold could alarm by then)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
