"""Detect stage: fault detection and isolation over a flight's windows and estimates.

Reads ``/segments`` and ``/estimates`` (and ``/controls``, ``/air_data`` for the trims), runs
:func:`durumi_fdi.fdi.decide.detect_flight`, and adds ``/fdi/trim_monitor``, ``/fdi/similarity`` and
``/fdi/decision``. :func:`detect_file` is the file job; the ``detect`` stage function is what ``run``
chains in memory.
"""

from __future__ import annotations

import math
import time
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from durumi_fdi import names
from durumi_fdi.errors import StageError
from durumi_fdi.estimate.types import Window, WindowEstimate
from durumi_fdi.fdi.decide import Decision, FlightDecision, detect_flight
from durumi_fdi.fdi.params import DetectParams, load_params, params_from_dict
from durumi_fdi.fdi.reference import Reference, load_reference
from durumi_fdi.fdi.trim_monitor import TRIM_SURFACES, TrimObservation, trim_observations
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.jobs.stages import Context, StageSkipped, stage
from durumi_fdi.mcapio import write_flight
from durumi_fdi.mcapio.provenance import file_digest
from durumi_fdi.mcapio.read import read_flight
from durumi_fdi.resources import pipeline_dir

names.register_topic(names.FDI_TRIM, "TrimMonitor")
names.register_topic(names.FDI_SIMILARITY, "Similarity")
names.register_topic(names.FDI_DECISION, "Decision")

OUTPUT_TOPICS = (names.FDI_TRIM, names.FDI_SIMILARITY, names.FDI_DECISION)
STUCK_SURFACES = ("elevator", "rudder", "aileron")


# -- inputs ------------------------------------------------------------------------------------------

def flight_windows(flight: Flight) -> list[Window]:
    """The windows of ``/segments`` (written by the segment stage)."""
    from durumi_fdi.jobs.segment import windows_from_channel

    return windows_from_channel(flight.channel(names.SEGMENTS))


def flight_estimates(flight: Flight) -> list[WindowEstimate]:
    """The window estimates of ``/estimates`` (written by the estimate stage)."""
    from durumi_fdi.jobs.estimate import estimates_from_channel

    return estimates_from_channel(flight.channel(names.ESTIMATES))


def default_reference_path(aircraft: str | None) -> Path | None:
    """``pipeline/reference/<aircraft>_reference.json`` if it is shipped."""
    if not aircraft:
        return None
    p = pipeline_dir() / "reference" / f"{Path(aircraft).stem}_reference.json"
    return p if p.is_file() else None


# -- channels ------------------------------------------------------------------------------------------

def trim_channel(trims: list[TrimObservation], fd: FlightDecision) -> Channel:
    """``/fdi/trim_monitor``: one message per trim window (see ``schemas/msg/TrimMonitor.msg``)."""
    checks = {(c.window.start_ns, c.window.end_ns, c.surface): c for c in fd.trim_checks}
    cols: dict[str, list] = {k: [] for k in ("window_start_ns", "window_end_ns", "alpha", "airspeed")}
    for s in TRIM_SURFACES:
        for k in ("trim", "reference", "limit", "flagged"):
            cols[f"{s}_{k}"] = []
    for t in trims:
        w = t.window
        cols["window_start_ns"].append(w.start_ns)
        cols["window_end_ns"].append(w.end_ns)
        cols["alpha"].append(t.alpha)
        cols["airspeed"].append(t.airspeed)
        for s in TRIM_SURFACES:
            c = checks.get((w.start_ns, w.end_ns, s))
            cols[f"{s}_trim"].append(t.trims.get(s, math.nan))
            cols[f"{s}_reference"].append(c.reference if c else math.nan)
            cols[f"{s}_limit"].append(c.limit if c else math.nan)
            cols[f"{s}_flagged"].append(int(c.flagged) if c else 0)
    fields = {k: np.asarray(v, dtype=np.int64 if k.endswith("_ns") else np.uint8 if k.endswith("flagged")
                            else np.float64) for k, v in cols.items()}
    return Channel(names.FDI_TRIM, "TrimMonitor", np.array([t.window.end_ns for t in trims], dtype=np.int64), fields)


def trims_from_channel(ch: Channel) -> list[TrimObservation]:
    """Trim observations back from ``/fdi/trim_monitor`` (for evaluation and review)."""
    out = []
    for i in range(len(ch)):
        w = Window(int(ch["window_start_ns"][i]), int(ch["window_end_ns"][i]), "trim")
        trims = {s: float(ch[f"{s}_trim"][i]) for s in TRIM_SURFACES if math.isfinite(ch[f"{s}_trim"][i])}
        out.append(TrimObservation(w, trims, {}, float(ch["alpha"][i]), float(ch["airspeed"][i])))
    return out


def similarity_channel(fd: FlightDecision) -> Channel:
    """``/fdi/similarity``: one message per (window, coefficient, fault set)."""
    rows = fd.similarities
    str_fields = {"coefficient": [r.feature for r in rows], "fault_set": [r.fault_set for r in rows]}
    fields: dict[str, np.ndarray] = {
        "window_start_ns": np.array([r.window.start_ns for r in rows], dtype=np.int64),
        "window_end_ns": np.array([r.window.end_ns for r in rows], dtype=np.int64),
        **{k: np.array(v, dtype=object) for k, v in str_fields.items()},
    }
    for k in ("value", "stderr", "s_normal", "s_fault", "mixed_normal", "mixed_fault"):
        fields[k] = np.array([getattr(r, k) for r in rows], dtype=np.float64)
    return Channel(names.FDI_SIMILARITY, "Similarity", np.array([r.window.end_ns for r in rows], dtype=np.int64),
                   fields)


def decision_channel(fd: FlightDecision) -> Channel:
    """``/fdi/decision``: the decision after every window; the last message has ``final = 1``."""
    ds = fd.timeline
    f: dict[str, np.ndarray] = {}
    for k in ("decision", "fault_class", "surface", "condition", "fault_set", "evidence"):
        f[k] = np.array([getattr(d, k) for d in ds], dtype=object)
    f["features"] = np.array([",".join(d.features) for d in ds], dtype=object)
    for s in STUCK_SURFACES:
        f[f"stuck_{s}"] = np.array([d.stuck.get(s, math.nan) for d in ds], dtype=np.float64)
        f[f"stuck_{s}_sigma"] = np.array([d.stuck_sigma.get(s, math.nan) for d in ds], dtype=np.float64)
    for k in ("confidence", "isolation_confidence", "s_normal", "s_fault", "weight"):
        f[k] = np.array([getattr(d, k) for d in ds], dtype=np.float64)
    f["final"] = np.array([i == len(ds) - 1 for i in range(len(ds))], dtype=np.uint8)
    return Channel(names.FDI_DECISION, "Decision", np.array([d.time_ns for d in ds], dtype=np.int64), f)


def decisions_from_channel(ch: Channel) -> list[Decision]:
    """Decisions back from ``/fdi/decision`` (for evaluation and review)."""
    out = []
    for i in range(len(ch)):
        stuck = {s: float(ch[f"stuck_{s}"][i]) for s in STUCK_SURFACES if math.isfinite(ch[f"stuck_{s}"][i])}
        sig = {s: float(ch[f"stuck_{s}_sigma"][i]) for s in stuck}
        feats = tuple(x for x in str(ch["features"][i]).split(",") if x)
        out.append(Decision(int(ch.time_ns[i]), str(ch["decision"][i]), str(ch["fault_class"][i]),
                            str(ch["surface"][i]), str(ch["condition"][i]), stuck, sig,
                            float(ch["confidence"][i]), float(ch["isolation_confidence"][i]),
                            float(ch["s_normal"][i]), float(ch["s_fault"][i]), str(ch["fault_set"][i]),
                            float(ch["weight"][i]), feats, str(ch["evidence"][i])))
    return out


# -- the stage --------------------------------------------------------------------------------------

def detect(flight: Flight, reference: Reference, params: DetectParams | None = None) -> tuple[Flight, FlightDecision]:
    """Run detection on a flight that has ``/segments`` and ``/estimates``; return it with ``/fdi/*`` added."""
    params = params or load_params()
    for topic in (names.SEGMENTS, names.ESTIMATES, names.CONTROLS):
        if not flight.has(topic):
            raise StageError(f"detect needs {topic} (run the segment and estimate stages first)")
    windows = flight_windows(flight)
    estimates = flight_estimates(flight)
    trims = trim_observations(flight, windows, params.aileron_sign)
    fd = detect_flight(estimates, trims, reference, params)
    out = flight.without(OUTPUT_TOPICS)
    out.add(trim_channel(trims, fd))
    out.add(similarity_channel(fd))
    out.add(decision_channel(fd))
    return out, fd


@lru_cache(maxsize=4)
def _cached_reference(path: str, mtime_ns: int, size: int) -> Reference:
    return load_reference(path)


def _reference_for(ctx: Context) -> tuple[Reference, str]:
    if isinstance(ctx.reference, Reference):
        return ctx.reference, "<in memory>"
    path = Path(ctx.reference) if ctx.reference else default_reference_path(ctx.aircraft_name)
    if path is None:
        raise StageSkipped(f"no reference library for aircraft {ctx.aircraft_name or '?'} (pass --reference "
                           "REF.json; build one with `durumi-fdi reference build`)")
    if not path.is_file():
        return load_reference(path), str(path)  # the error names the file
    st = path.stat()  # a batch loads it once per worker; an edited file is re-read
    return _cached_reference(str(path), st.st_mtime_ns, st.st_size), str(path)


@stage("detect")
def detect_stage(flight: Flight, ctx: Context) -> Flight:
    """The ``detect`` stage for ``run``/``batch``: parameters from ``ctx.params['detect']``."""
    ref, _ = _reference_for(ctx)
    params = params_from_dict(ctx.params.get("detect", {}))
    out, _ = detect(flight, ref, params)
    return out


def summary(fd: FlightDecision) -> dict[str, Any]:
    """The flight decision as a small JSON-able dict."""
    d = fd.final
    return {"decision": d.decision, "fault_class": d.fault_class, "surface": d.surface, "condition": d.condition,
            "stuck_deg": {s: round(math.degrees(a), 3) for s, a in d.stuck.items() if math.isfinite(a)},
            "confidence": round(d.confidence, 4), "isolation_confidence": round(d.isolation_confidence, 4),
            "evidence": d.evidence, "trim_flags": sorted({c.surface for c in fd.trim_checks if c.flagged}),
            "decisions": len(fd.timeline)}


def detect_file(in_mcap: str | Path, out_mcap: str | Path, reference: str | Path,
                params: DetectParams | str | Path | None = None) -> dict[str, Any]:
    """Read ``in_mcap``, detect, write ``out_mcap`` atomically (inputs' channels + ``/fdi/*``); a summary."""
    started = time.perf_counter()
    p = params if isinstance(params, DetectParams) else load_params(params)
    ref = load_reference(reference)
    flight = read_flight(in_mcap)
    out, fd = detect(flight, ref, p)
    write_flight(out_mcap, out, stage="detect",
                 params={**p.to_dict(), "reference": str(reference), "reference_digest": file_digest(reference)},
                 inputs=[in_mcap, reference], started=started)
    return {"input": str(in_mcap), "output": str(out_mcap), **summary(fd)}


# -- reference library and evaluation from files ---------------------------------------------------------

def labelled_from_flight(flight: Flight, name: str, aileron_sign: float = 1.0):
    """Labelled estimates and trims of one flight (windows spanning a fault onset are left out)."""
    from durumi_fdi.fdi.groundtruth import flight_truth
    from durumi_fdi.fdi.reference import LabelledEstimate, LabelledTrim

    truth = flight_truth(flight, name)
    if truth is None:
        raise StageError("no ground truth (neither a truth metadata record nor /labels)", path=name)
    windows = flight_windows(flight)
    les = [LabelledEstimate(e, lab, name) for e in flight_estimates(flight)
           if (lab := truth.label_window(e.window)) is not None]
    lts = [LabelledTrim(t, lab, name) for t in trim_observations(flight, windows, aileron_sign)
           if (lab := truth.label_window(t.window)) is not None]
    return les, lts


def simulated_trim_table(aircraft: str | Path, angles_deg=(-10, -5, 0, 5, 10)):
    """The aircraft's own trim table from the simulator's trim solver (elevator, rudder, combos, aileron)."""
    from durumi_fdi.fdi.trim_table import TrimTable
    from durumi_fdi.model.aircraft import load_aircraft
    from durumi_fdi.model.trim import trim_table

    ac = load_aircraft(aircraft)
    a = np.radians(np.asarray(angles_deg, dtype=float))
    return TrimTable.from_json(trim_table(ac, a, a, a).to_json())


def reference_from_files(paths: list[str | Path], *, aircraft: str | None = None, trim_table: str = "auto",
                         groups: int = 8, trim_groups: int = 24, smoothing: float = 1.0, pad: float = 0.0,
                         min_count: int = 3, aileron_sign: float = 1.0, progress=None,
                         out: str | Path | None = None) -> Reference:
    """Build a reference library from labelled result MCAPs (after segment and estimate).

    ``trim_table``: ``simulated`` (the aircraft's own, from the simulator's trim solver; needs
    ``aircraft``), ``paper`` (DURUMI-II Table 2), ``none``, or ``auto`` (simulated if an aircraft is
    given, else the paper's). Both tables are carried when available; this names the active one.
    With ``out`` the reference is also written there (atomically).
    """
    from durumi_fdi.errors import ConfigError
    from durumi_fdi.fdi.reference import PAPER_TABLE, build_reference, paper_table2

    les, lts = [], []
    for p in paths:
        flight = read_flight(p, attachments=False)
        e, t = labelled_from_flight(flight, str(p), aileron_sign)
        les += e
        lts += t
        if progress is not None:
            progress(p)
    tables = {PAPER_TABLE: paper_table2()}
    active: str | None = None
    if aircraft:
        sim = simulated_trim_table(aircraft)
        tables[sim.name] = sim
    if trim_table == "auto":
        active = next((k for k in tables if k != PAPER_TABLE), PAPER_TABLE)
    elif trim_table == "simulated":
        if not aircraft:
            raise ConfigError("--trim-table simulated needs --aircraft")
        active = next(k for k in tables if k != PAPER_TABLE)
    elif trim_table == "paper":
        active = PAPER_TABLE
    elif trim_table != "none":
        raise ConfigError(f"trim table must be simulated, paper, none or auto, got {trim_table!r}")
    ref = build_reference(les, lts, aircraft=str(aircraft or ""), groups=groups, trim_groups=trim_groups,
                          smoothing=smoothing, pad=pad, min_count=min_count, trim_tables=tables,
                          active_trim_table=active, inputs=[str(p) for p in paths])
    if out is not None:
        ref.save(out)
    return ref


def record_from_flight(flight: Flight, name: str, reference: Reference, params: DetectParams):
    """An evaluation record of a detect result: truth, the similarity decisions of ``/fdi/decision`` and both
    baselines recomputed on the same features at the same decision times."""
    from durumi_fdi.fdi.evaluate import make_record
    from durumi_fdi.fdi.groundtruth import flight_truth

    truth = flight_truth(flight, name)
    if truth is None:
        raise StageError("no ground truth (neither a truth metadata record nor /labels)", path=name)
    decisions = decisions_from_channel(flight.channel(names.FDI_DECISION))
    trims = trims_from_channel(flight.channel(names.FDI_TRIM)) if flight.has(names.FDI_TRIM) else []
    return make_record(name, truth, decisions, flight_estimates(flight), trims, reference, params)
