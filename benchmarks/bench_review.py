"""Time to log a 1-hour 100 Hz flight and its results to an ``.rrd`` file, against bare ``send_columns``.

Flight: the canonical channels and ``/truth`` at ``--rate`` Hz (38 numeric fields), ``--minutes`` long,
with the pipeline's results: a trim and an excitation window every 30 s (``/segments``), one estimate
per window (``/estimates``), streaming estimates at 10 Hz during excitation (``/estimates/stream``),
similarities per (window, coefficient, fault set), trim checks and a decision per window (``/fdi/*``).

Baseline, measured in the same run: the very ``send_columns`` calls that ``log_flight`` made (captured
on a first pass), replayed from bare numpy arrays to a new file sink: for every scalar series the two
time columns and the values are built from numpy and sent; text and state columns are sent as
captured. The difference is what ``log_flight`` costs on top of Rerun itself: walking the channels,
deriving windows, bands, similarities, decisions and the blueprint. Both runs include flushing the
file to disk.

Run: ``.venv/bin/python benchmarks/bench_review.py [--minutes 60] [--rate 100] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from durumi_fdi import names
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio.msgdef import load_msg
from durumi_fdi.review import log_flight, new_recording

S = 1_000_000_000
T0 = 1_700_000_000 * S
COEFS = {"cm_de": -0.5, "cm_alpha": -0.6, "cl_alpha": 5.0, "croll_p": -0.45, "cn_dr": -0.08, "croll_da": 0.2}


def make_flight(minutes: float, rate: float) -> Flight:
    rng = np.random.default_rng(0)
    n = int(minutes * 60 * rate)
    t = T0 + np.arange(n, dtype=np.int64) * int(S / rate)
    f = Flight()
    for topic in (*names.CANONICAL_TOPICS, names.TRUTH):
        msg = load_msg(names.TOPIC_TYPES[topic])
        f.add(Channel(topic, msg.name, t, {fd.name: np.round(rng.normal(scale=0.05, size=n), 4)
                                           if fd.type == "float64" else np.zeros(n, dtype=np.uint8)
                                           for fd in msg.fields}))
    period = 30 * S
    starts = T0 + np.arange(0, int(minutes * 60 * S) - period, period, dtype=np.int64)
    trim_end, exc_end = starts + 10 * S, starts + 28 * S
    k = len(starts)
    ws = np.concatenate([np.column_stack([starts, trim_end]), np.column_stack([trim_end, exc_end])])
    order = np.argsort(ws[:, 0])
    ws = ws[order]
    kinds = np.array(["trim"] * k + ["excitation"] * k, dtype=object)[order]
    surfaces = np.array(["none"] * k + ["elevator"] * k, dtype=object)[order]
    f.add(Channel(names.SEGMENTS, "Window", ws[:, 0], {"start_ns": ws[:, 0], "end_ns": ws[:, 1], "kind": kinds,
                                                       "surface": surfaces, "airspeed_std": rng.uniform(0, 1, 2 * k)}))
    est = {"start_ns": starts + 10 * S, "end_ns": exc_end, "status": np.array(["ok"] * k, dtype=object)}
    for c, v in COEFS.items():
        est[c] = v + rng.normal(0, 0.02, k)
        est[c + "_se"] = np.full(k, 0.02)
    f.add(Channel(names.ESTIMATES, "WindowEstimate", exc_end, est))
    ts = np.concatenate([np.arange(a, b, S // 10, dtype=np.int64) for a, b in zip(trim_end, exc_end, strict=True)])
    stream = {}
    for c, v in COEFS.items():
        stream[c] = v + rng.normal(0, 0.05, len(ts))
        stream[c + "_se"] = rng.uniform(0.01, 0.1, len(ts))
    f.add(Channel(names.ESTIMATES_STREAM, "EstimateUpdate", ts, stream))
    rows = [(i, c, s) for i in range(k) for c in ("Cm_de", "Cm_alpha", "CL_alpha") for s in ("elevator", "rudder")]
    idx = np.array([r[0] for r in rows])
    f.add(Channel(names.FDI_SIMILARITY, "Similarity", exc_end[idx], {
        "window_start_ns": starts[idx] + 10 * S, "window_end_ns": exc_end[idx],
        "coefficient": np.array([r[1] for r in rows], dtype=object), "value": rng.normal(size=len(rows)),
        "stderr": np.full(len(rows), 0.02), "fault_set": np.array([r[2] for r in rows], dtype=object),
        "s_normal": rng.uniform(size=len(rows)), "s_fault": rng.uniform(size=len(rows)),
        "mixed_normal": rng.uniform(0, 3, len(rows)), "mixed_fault": rng.uniform(0, 3, len(rows))}))
    trim = {"window_start_ns": starts, "window_end_ns": trim_end, "alpha": np.full(k, 0.07),
            "airspeed": np.full(k, 22.0)}
    for s in names.SURFACES:
        trim |= {f"{s}_trim": rng.normal(0, 0.02, k), f"{s}_reference": np.zeros(k), f"{s}_limit": np.full(k, 0.03),
                 f"{s}_flagged": rng.integers(0, 2, k).astype(np.uint8)}
    f.add(Channel(names.FDI_TRIM, "TrimMonitor", trim_end, trim))
    dec = {"decision": np.array(["fault"] * k, dtype=object), "surface": np.array(["elevator"] * k, dtype=object),
           "condition": np.array(["ep5"] * k, dtype=object), "stuck_elevator": np.full(k, 0.087),
           "stuck_elevator_sigma": np.full(k, 0.005), "confidence": rng.uniform(size=k),
           "evidence": np.array(["Cm_de nearer elevator"] * k, dtype=object), "final": np.zeros(k, dtype=np.uint8)}
    f.add(Channel(names.FDI_DECISION, "Decision", exc_end, dec))
    f.metadata["source"] = {"format": "benchmark"}
    return f


class Capture:
    """A recording stream stand-in for the first pass: forwards everything, keeps each send_columns call."""

    def __init__(self, rec: rr.RecordingStream):
        self.rec = rec
        self.calls: list[tuple[str, list[tuple[str, str, np.ndarray]], object, np.ndarray | None]] = []

    def send_columns(self, entity, indexes, columns):
        cols = list(columns)
        idx = [(i.timeline_name(), str(i.as_arrow_array().type), i.as_arrow_array().cast(pa.int64()).to_numpy())
               for i in indexes]
        scalars = None
        if len(cols) == 1 and str(cols[0].component_descriptor()).startswith("Scalars:"):
            scalars = cols[0].as_arrow_array().flatten().to_numpy()
        self.calls.append((entity, idx, cols, scalars))
        self.rec.send_columns(entity, indexes=indexes, columns=cols)

    def __getattr__(self, name):
        return getattr(self.rec, name)


def run_ours(flight: Flight, path: Path, capture: bool = False) -> tuple[float, Capture | None]:
    t0 = time.perf_counter()
    rec = new_recording("bench")
    rec.save(path)
    target = Capture(rec) if capture else rec
    log_flight(flight, target, name="bench")
    rec.flush()
    rec.disconnect()
    return time.perf_counter() - t0, target if capture else None


def run_bare(calls, path: Path) -> float:
    t0 = time.perf_counter()
    rec = rr.RecordingStream("bench-bare")
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    rec.save(path)
    for entity, idx, cols, scalars in calls:
        indexes = [rr.TimeColumn(name, duration=t.astype("timedelta64[ns]")) if "duration" in typ
                   else rr.TimeColumn(name, timestamp=t.astype("datetime64[ns]")) for name, typ, t in idx]
        columns = rr.Scalars.columns(scalars=scalars) if scalars is not None else cols
        rec.send_columns(entity, indexes=indexes, columns=columns)
    rec.flush()
    rec.disconnect()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    flight = make_flight(a.minutes, a.rate)
    samples = sum(len(c) * len(c.fields) for c in flight.channels.values())
    with tempfile.TemporaryDirectory() as d:
        _, cap = run_ours(flight, Path(d) / "warm.rrd", capture=True)
        calls = cap.calls
        ours, bare = [], []
        for i in range(a.repeat):
            ours.append(run_ours(flight, Path(d) / f"ours{i}.rrd")[0])
            bare.append(run_bare(calls, Path(d) / f"bare{i}.rrd"))
        size = (Path(d) / "ours0.rrd").stat().st_size
    o, b = min(ours), min(bare)
    print(f"flight: {a.minutes:g} min at {a.rate:g} Hz, {len(flight.channels)} channels, {samples / 1e6:.1f} M field "
          f"samples, {len(calls)} send_columns calls, .rrd {size / 1e6:.0f} MB")
    print(f"log_flight -> .rrd          {o:7.2f} s  (best of {a.repeat}: {', '.join(f'{x:.2f}' for x in ours)})")
    print(f"bare send_columns -> .rrd   {b:7.2f} s  (best of {a.repeat}: {', '.join(f'{x:.2f}' for x in bare)})")
    print(f"ratio log_flight / bare send_columns: {o / b:.2f}x (aim <= 1.5x)")


if __name__ == "__main__":
    main()
