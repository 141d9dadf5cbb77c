"""Flights made with numpy for the review tests, and a reader of ``.rrd`` files through ``rerun.chunk``.

(Helpers imported by the tests as ``review_fixture``; the fixtures are in ``conftest.py``.)

The flight is multi-rate on purpose (IMU 100 Hz, air data 50 Hz, attitude 100 Hz, controls 50 Hz,
position 10 Hz), starts at a non-zero log time, and carries result channels shaped like the
pipeline's: windows, per-window and streaming estimates, similarities and decisions.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
from rerun.chunk import RrdReader

from durumi_fdi import names
from durumi_fdi.errors import SchemaError
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio.msgdef import load_msg

S = 1_000_000_000
T0 = 1_700_000_000 * S  # log time of the first sample [ns]


def times(rate_hz: float, duration_s: float, offset_s: float = 0.0) -> np.ndarray:
    n = int(round(duration_s * rate_hz))
    return T0 + np.round((offset_s + np.arange(n) / rate_hz) * S).astype(np.int64)


def canonical_flight(duration_s: float = 60.0, seed: int = 0) -> Flight:
    """Canonical channels at their own rates, plus /truth and /labels."""
    rng = np.random.default_rng(seed)
    f = Flight()

    def sig(t: np.ndarray, scale: float, freq: float) -> np.ndarray:
        s = (t - T0) * 1e-9
        return scale * np.sin(2 * np.pi * freq * s) + rng.normal(0, 0.01 * scale, len(t))

    t100, t50, t10 = times(100, duration_s), times(50, duration_s, 0.004), times(10, duration_s, 0.05)
    f.add(Channel(names.IMU, "Imu", t100, {k: sig(t100, 0.2, 0.3 + i / 10) for i, k in enumerate(("p", "q", "r"))}
                  | {"ax": sig(t100, 1, 0.1), "ay": sig(t100, 0.5, 0.1), "az": -9.81 + sig(t100, 0.5, 0.2)}))
    f.add(Channel(names.AIR_DATA, "AirData", t50, {"airspeed": 22 + sig(t50, 1, 0.05), "alpha": 0.07 + sig(t50, 0.02, 0.4),
                                                    "beta": sig(t50, 0.01, 0.3), "qbar": 290 + sig(t50, 5, 0.05),
                                                    "density": np.full(len(t50), 1.2)}))
    f.add(Channel(names.ATTITUDE, "Attitude", t100, {"roll": sig(t100, 0.1, 0.1), "pitch": sig(t100, 0.05, 0.2),
                                                      "yaw": sig(t100, 1.0, 0.01)}))
    ctl = {a: -0.03 + sig(t50, 0.05, 0.5) for a in names.ACTUATORS} | {"throttle": 0.6 + sig(t50, 0.05, 0.02)}
    f.add(Channel(names.CONTROLS, "Controls", t50, ctl))
    f.add(Channel(names.POSITION, "Position", t10, {k: sig(t10, 100, 0.01) for k in ("north", "east", "down", "vn", "ve", "vd")}))
    truth = {a: ctl[a].copy() for a in names.ACTUATORS}
    truth["elevator_right"][:] = 0.087
    truth |= {"cl_alpha": np.full(len(t50), 5.0), "cm_alpha": np.full(len(t50), -0.6),
              "cm_de": np.full(len(t50), -0.5), "croll_p": np.full(len(t50), -0.45),
              "fault_active": np.ones(len(t50), dtype=np.uint8)}
    f.add(Channel(names.TRUTH, "Truth", t50, truth))
    f.add(Channel(names.LABELS, "Label", t50[:1], {"condition": np.array(["ep5"], dtype=object),
                                                     "surface": np.array(["elevator"], dtype=object),
                                                     "stuck_angle": np.array([0.087]),
                                                     "fault_active": np.array([1], dtype=np.uint8)}))
    f.metadata["source"] = {"format": "test", "completeness": "complete"}
    f.metadata["provenance/ingest"] = {"stage": "ingest", "params": '{"format": "test"}'}
    return f


#: Windows of :func:`result_flight`: (start s, end s, kind, surface).
WINDOWS = [(2.0, 12.0, "trim", "none"), (12.0, 32.0, "excitation", "elevator"), (34.0, 44.0, "trim", "none"),
           (44.0, 58.0, "excitation", "aileron")]
COEFS = {"cm_de": -0.5, "cm_alpha": -0.6, "cl_alpha": 5.0, "croll_p": -0.45}


def filled(type_name: str, n: int, **fields) -> dict[str, np.ndarray]:
    """All fields of a schema for ``n`` messages: NaN, 0 or "" unless given (so the channel fits an MCAP)."""
    out = {}
    for f in load_msg(type_name).fields:
        if f.name in fields:
            out[f.name] = np.asarray(fields.pop(f.name))
        elif f.type == "string":
            out[f.name] = np.full(n, "", dtype=object)
        elif f.type.startswith("float"):
            out[f.name] = np.full(n, np.nan)
        else:
            out[f.name] = np.zeros(n, dtype=np.dtype({"uint8": "u1", "int64": "i8", "uint32": "u4"}[f.type]))
    assert not fields, f"{type_name} has no fields {sorted(fields)}"
    return out


def result_flight(duration_s: float = 60.0, seed: int = 0) -> Flight:
    """:func:`canonical_flight` with the pipeline's result channels, every field of their schemas filled."""
    f = canonical_flight(duration_s, seed)
    rng = np.random.default_rng(seed + 1)
    ws = np.array([(T0 + int(a * S), T0 + int(b * S)) for a, b, _, _ in WINDOWS], dtype=np.int64)
    nw = len(WINDOWS)
    f.add(Channel(names.SEGMENTS, "Window", ws[:, 0], filled(
        "Window", nw, start_ns=ws[:, 0], end_ns=ws[:, 1], kind=np.array([w[2] for w in WINDOWS], dtype=object),
        surface=np.array([w[3] for w in WINDOWS], dtype=object), duration=(ws[:, 1] - ws[:, 0]) / S,
        airspeed_std=rng.uniform(0.1, 0.5, nw), airspeed_mean=np.full(nw, 22.0))))
    t_est = ws[:, 1]
    est = {"start_ns": ws[:, 0], "end_ns": ws[:, 1], "kind": np.array([w[2] for w in WINDOWS], dtype=object),
           "surface": np.array([w[3] for w in WINDOWS], dtype=object),
           "status": np.array(["ok", "ok", "ok", "insufficient_excitation"], dtype=object)}
    for k, v in COEFS.items():
        est[k] = v + rng.normal(0, 0.02, nw)
        est[k][-1] = np.nan
        est[k + "_se"] = np.full(nw, 0.02)
    f.add(Channel(names.ESTIMATES, "Estimate", t_est, filled("Estimate", nw, **est)))
    # Streaming re-solves at 2 Hz inside the two excitation windows (12-32 s and 44-58 s).
    t_stream = np.concatenate([times(2, 20, 12.5), times(2, 14, 44.5)])
    win = np.where(t_stream < ws[2, 0], ws[1, 0], ws[3, 0])
    stream = {"window_start_ns": win, "window_end_ns": np.where(t_stream < ws[2, 0], ws[1, 1], ws[3, 1])}
    for k, v in COEFS.items():
        stream[k] = v + rng.normal(0, 0.05, len(t_stream)) / np.sqrt(1 + np.arange(len(t_stream)))
        stream[k + "_se"] = 0.1 / np.sqrt(1 + np.arange(len(t_stream)))
    f.add(Channel(names.ESTIMATES_STREAM, "EstimateStream", t_stream, filled("EstimateStream", len(t_stream), **stream)))
    rows = [(i, c, fs) for i in range(len(t_est)) for c in ("Cm_de", "Cm_alpha", "CL_alpha")
            for fs in ("elevator", "rudder")]
    idx = np.array([r[0] for r in rows])
    mixed_n, mixed_e, mixed_r = rng.uniform(0, 3, (3, len(t_est)))
    f.add(Channel(names.FDI_SIMILARITY, "Similarity", t_est[idx], filled("Similarity", len(rows), **{
        "window_start_ns": ws[idx, 0], "window_end_ns": ws[idx, 1],
        "coefficient": np.array([r[1] for r in rows], dtype=object), "value": rng.normal(0, 1, len(rows)),
        "stderr": np.full(len(rows), 0.02), "fault_set": np.array([r[2] for r in rows], dtype=object),
        "s_normal": np.repeat(rng.uniform(0, 1, len(rows) // 2), 2), "s_fault": rng.uniform(0, 1, len(rows)),
        "mixed_normal": mixed_n[idx],
        "mixed_fault": np.where(np.array([r[2] for r in rows]) == "elevator", mixed_e[idx], mixed_r[idx])})))
    n = len(t_est)
    nan = np.full(n, np.nan)
    f.add(Channel(names.FDI_DECISION, "Decision", t_est, filled("Decision", n, **{
        "decision": np.array(["undetermined", "fault", "fault", "fault"], dtype=object),
        "fault_class": np.array(["undetermined", "elevator", "elevator", "elevator"], dtype=object),
        "surface": np.array(["undetermined", "elevator", "elevator", "elevator"], dtype=object),
        "condition": np.array(["undetermined", "ep5", "ep5", "ep5"], dtype=object),
        "stuck_elevator": np.array([np.nan, 0.0873, 0.0880, 0.0870]), "stuck_elevator_sigma": np.full(n, 0.005),
        "stuck_rudder": nan, "stuck_rudder_sigma": nan, "stuck_aileron": nan, "stuck_aileron_sigma": nan,
        "confidence": np.array([0.0, 0.4, 0.5, 0.5]), "isolation_confidence": np.full(n, 0.3),
        "s_normal": mixed_n, "s_fault": mixed_e, "fault_set": np.array(["elevator"] * n, dtype=object),
        "weight": np.full(n, 3.0), "features": np.array(["Cm_de,Cm_alpha,CL_alpha"] * n, dtype=object),
        "evidence": np.array(["no estimate yet", "Cm_de -0.52 nearer elevator", "trim +5.0 deg", "same"], dtype=object),
        "final": np.array([0, 0, 0, 1], dtype=np.uint8)})))
    tw = ws[[0, 2]]
    trim = {"window_start_ns": tw[:, 0], "window_end_ns": tw[:, 1], "alpha": np.array([0.07, 0.071]),
            "airspeed": np.array([22.0, 22.1])}
    for s, (v, r) in {"elevator": ([-0.035, 0.03], -0.035), "aileron": ([0.0, 0.001], 0.0),
                      "rudder": ([np.nan, np.nan], np.nan)}.items():
        trim |= {f"{s}_trim": np.array(v), f"{s}_reference": np.full(2, r), f"{s}_limit": np.full(2, 0.017),
                 f"{s}_flagged": (np.abs(np.array(v) - r) > 0.017).astype(np.uint8)}
    f.add(Channel(names.FDI_TRIM, "TrimMonitor", tw[:, 1], filled("TrimMonitor", 2, **trim)))
    return f


def with_schemas(flight: Flight) -> Flight:
    """Only the channels whose fields are exactly their schema's (what an MCAP can hold)."""
    out = Flight(metadata=dict(flight.metadata))
    for ch in flight.channels.values():
        try:
            msg = load_msg(ch.type_name)
        except SchemaError:
            continue
        if set(ch.fields) == set(msg.field_names()):
            out.add(ch)
    return out


def read_rrd(path: Path, recording_id: str | None = None) -> dict[str, list[pa.RecordBatch]]:
    """Entity path -> record batches of its chunks, for one recording of an ``.rrd`` file."""
    reader = RrdReader(path)
    stores = reader.recordings()
    store = next(s for s in stores if recording_id is None or s.recording_id == recording_id)
    out: dict[str, list[pa.RecordBatch]] = defaultdict(list)
    for chunk in reader.stream(store=store):
        out[chunk.entity_path].append(chunk.to_record_batch())
    return dict(out)


def entity_table(batches: list[pa.RecordBatch]) -> dict[str, list]:
    """An entity's chunks as one table sorted by ``flight_time``: timelines as int64 ns, data as Python lists.

    A scalar or text component comes back as its single value per row; an empty row as None.
    """
    cols: dict[str, list] = defaultdict(list)
    for b in batches:
        for name in b.column_names:
            if name == "rerun.controls.RowId":
                continue
            arr = b.column(name)
            if pa.types.is_duration(arr.type) or pa.types.is_timestamp(arr.type):
                cols[name] += arr.cast(pa.int64()).to_pylist()
            else:
                cols[name] += [v[0] if isinstance(v, list) and len(v) == 1 else (None if v == [] else v)
                               for v in arr.to_pylist()]
    if "flight_time" in cols:
        order = np.argsort(np.array(cols["flight_time"]), kind="stable")
        cols = {k: [v[i] for i in order] for k, v in cols.items()}
    return dict(cols)


def small_reference(seed: int = 3):
    """A reference library built by the FDI package from labelled constructed estimates."""
    from durumi_fdi.estimate.types import Window, WindowEstimate
    from durumi_fdi.fdi.groundtruth import Label
    from durumi_fdi.fdi.reference import LabelledEstimate, build_reference

    rng = np.random.default_rng(seed)
    sets = {"normal": (Label("normal", "normal"), {"Cm_de": -1.0, "Cm_alpha": -0.6, "CL_alpha": 5.0}),
            "ep5": (Label("ep5", "elevator", {"elevator": 0.087}), {"Cm_de": -0.5, "Cm_alpha": -0.55, "CL_alpha": 5.1}),
            "rl5": (Label("rl5", "rudder", {"rudder": 0.087}), {"Cm_de": -0.95, "Cm_alpha": -0.62, "CL_alpha": 4.9})}
    les = []
    for name, (lab, means) in sets.items():
        for i in range(20):
            w = Window(i * S, (i + 20) * S, "excitation", "elevator")
            vals = {k: v + rng.normal(0, 0.05 * abs(v)) for k, v in means.items()}
            les.append(LabelledEstimate(WindowEstimate(w, "ok", vals, {k: 0.03 for k in vals}), lab, f"{name}{i}"))
    return build_reference(les, aircraft="test", min_count=3)


def log_to_rrd(flight: Flight, path: Path, reference=None, name: str = "test"):
    """``log_flight`` into a new recording saved at ``path`` (headless); returns the FlightReview."""
    from durumi_fdi.review import log_flight, new_recording

    rec = new_recording(name)
    rec.save(path)
    review = log_flight(flight, rec, reference, name=name)
    rec.flush()
    rec.disconnect()
    return review
