"""A processed flight as the pipeline writes it: real ingest of a CSV log with a truth sidecar, plus result
channels (/segments, /estimates, /fdi/similarity, /fdi/decision) in test-local message types, so these
tests do not depend on the result schemas of stages still being written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

from durumi_fdi.flight import Channel, Flight
from durumi_fdi.jobs.ingest import ingest
from durumi_fdi.logs.csvlog import channel_fields, write_csv_log
from durumi_fdi.mcapio import cdr
from durumi_fdi.mcapio.msgdef import MessageDef, load_msg, parse_msg

S = 1_000_000_000
WINDOWS = [(5, 15, "trim", "none"), (15, 25, "excitation", "elevator"), (32, 42, "excitation", "elevator"),
           (45, 55, "trim", "none")]
ONSET_S = 30.0
DEFS = {
    "TestWindow": "int64 start_ns  # [ns]\nint64 end_ns  # [ns]\nstring kind\nstring surface\n"
                  "float64 quality  # [1]\n",
    "TestEstimate": "int64 start_ns  # [ns]\nint64 end_ns  # [ns]\nstring status\nfloat64 cm_de  # [1/rad]\n"
                    "float64 cm_de_se  # [1/rad]\nfloat64 cl_alpha  # [1/rad]\nfloat64 cl_alpha_se  # [1/rad]\n",
    "TestSimilarity": "int64 window_start_ns  # [ns]\nint64 window_end_ns  # [ns]\nstring coefficient\n"
                      "float64 value\nfloat64 stderr\nstring fault_set\nfloat64 s_normal\nfloat64 s_fault\n"
                      "float64 mixed_normal\nfloat64 mixed_fault\n",
    "TestDecision": "string decision\nstring surface\nstring condition\nfloat64 stuck_elevator  # [rad]\n"
                    "float64 confidence\nuint8 final\n",
}


def _msg(type_name: str) -> MessageDef:
    return parse_msg(type_name, DEFS[type_name]) if type_name in DEFS else load_msg(type_name)


def write_mcap(path: Path, flight: Flight) -> Path:
    """Write ``flight`` as a chunked, indexed ROS 2 MCAP using the test-local types where named."""
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="durumi-fdi tests")
        for ch in flight.channels.values():
            msg = _msg(ch.type_name)
            cid = w.register_channel(ch.topic, "cdr", w.register_schema(msg.ros_name, "ros2msg", msg.text.encode()))
            for t, data in zip(ch.time_ns.tolist(), cdr.encode(msg, ch.fields, len(ch)), strict=True):
                w.add_message(cid, log_time=t, data=data, publish_time=t)
        for name, rec in flight.metadata.items():
            w.add_metadata(name, rec)
        w.finish()
    return path


def results(seed: int, flight_decision: bool = False) -> dict[str, Channel]:
    """Result channels for :data:`WINDOWS` with values drawn from ``seed``; with ``flight_decision`` one
    decision per flight, stamped after the last window, instead of one per window."""
    rng = np.random.default_rng(seed)
    starts = np.array([a * S for a, *_ in WINDOWS], dtype=np.int64)
    ends = np.array([b * S for _, b, *_ in WINDOWS], dtype=np.int64)
    n = len(WINDOWS)
    out = {"/segments": Channel("/segments", "TestWindow", starts, {
        "start_ns": starts, "end_ns": ends, "kind": np.array([w[2] for w in WINDOWS], dtype=object),
        "surface": np.array([w[3] for w in WINDOWS], dtype=object), "quality": rng.uniform(size=n)})}
    out["/estimates"] = Channel("/estimates", "TestEstimate", starts, {
        "start_ns": starts, "end_ns": ends, "status": np.array(["ok"] * n, dtype=object),
        "cm_de": rng.normal(-1.2, 0.1, n), "cm_de_se": rng.uniform(0.01, 0.05, n),
        "cl_alpha": rng.normal(5.0, 0.2, n), "cl_alpha_se": rng.uniform(0.05, 0.1, n)})
    rows = [(i, c, fs) for i, w in enumerate(WINDOWS) if w[2] == "excitation"
            for c in ("Cm_de", "CL_alpha") for fs in ("elevator", "rudder")]
    mixed_n = {i: rng.uniform() for i, *_ in rows}
    mixed_f = {(i, fs): rng.uniform() for i, _, fs in rows}
    value = {(i, c): rng.normal() for i, c, _ in rows}
    out["/fdi/similarity"] = Channel("/fdi/similarity", "TestSimilarity", np.array([ends[i] for i, *_ in rows]), {
        "window_start_ns": np.array([starts[i] for i, *_ in rows]), "window_end_ns": np.array([ends[i] for i, *_ in rows]),
        "coefficient": np.array([c for _, c, _ in rows], dtype=object),
        "value": np.array([value[i, c] for i, c, _ in rows]), "stderr": np.array([0.1 * abs(value[i, c]) for i, c, _ in rows]),
        "fault_set": np.array([fs for *_, fs in rows], dtype=object),
        "s_normal": np.array([value[i, c] + 10 for i, c, _ in rows]),
        "s_fault": rng.uniform(size=len(rows)),
        "mixed_normal": np.array([mixed_n[i] for i, *_ in rows]),
        "mixed_fault": np.array([mixed_f[i, fs] for i, _, fs in rows])})
    dec = ["normal", "normal", "fault", "fault"]
    out["/fdi/decision"] = Channel("/fdi/decision", "TestDecision", ends, {
        "decision": np.array(dec, dtype=object),
        "surface": np.array(["none", "none", "elevator", "elevator"], dtype=object),
        "condition": np.array(["normal", "normal", "en5", "en5"], dtype=object),
        "stuck_elevator": np.array([np.nan, np.nan, -0.09, -0.087]), "confidence": rng.uniform(size=n),
        "final": np.array([0, 0, 0, 1], dtype=np.uint8)})
    if flight_decision:
        last = out["/fdi/decision"]
        out["/fdi/decision"] = Channel(last.topic, last.type_name, np.array([58 * S]),
                                       {k: v[-1:] for k, v in last.fields.items()})
    return out


def make_processed(folder: Path, name: str, seed: int = 0, fmt: str | None = None,
                   with_results: bool = True, flight_decision: bool = False) -> Path:
    """CSV log + truth sidecar -> real ingest -> + result channels -> ``folder/<name>.mcap``."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = 6000
    rng = np.random.default_rng(seed)
    cols = {f: rng.normal(scale=0.01, size=rows) for fs in channel_fields().values() for f in fs
            if f not in ("qbar", "density")}
    cols["airspeed"] += 20.0
    log = write_csv_log(folder / f"{name}.csv", np.arange(rows) * 0.01, cols)
    (folder / f"{name}.truth.json").write_text(json.dumps({
        "format": "durumi-fdi truth 1", "condition": "en5", "aircraft": "durumi2", "seed": seed,
        "faults": [{"actuator": "elevator_right", "kind": "stuck", "angle_rad": -0.0873, "onset_s": ONSET_S}],
        "true_derivatives": {"CL_alpha": 5.1, "Cm_alpha": -0.9, "Cm_de": -1.3, "Cl_p": -0.45},
        "effective_derivatives": {"Cm_de": -0.65}}))
    flight = ingest(log)
    if fmt is not None:
        flight.metadata["source"]["format"] = fmt
    if with_results:
        flight.channels.update(results(seed, flight_decision))
    flight.metadata["provenance/run"] = {"stage": "run", "version": "test", "params": json.dumps({"graph": ["segment"]}),
                                         "inputs_digest": "x", "created_utc": "2026-01-01T00:00:00Z"}
    return write_mcap(folder / f"{name}.mcap", flight)


@pytest.fixture
def processed():
    return make_processed
