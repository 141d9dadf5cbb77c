"""Segment stage: windows of a flight -> the ``/segments`` channel (``schemas/msg/Window.msg``).

Pure: :func:`segment_flight` (flight -> windows), :func:`windows_channel` / :func:`windows_from_channel`
(windows <-> channel). File job: :func:`segment_file`. Stage function for ``run``: ``segment``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from durumi_fdi import names
from durumi_fdi import segment as seg
from durumi_fdi.estimate.models import Geometry
from durumi_fdi.estimate.types import Window
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.jobs.stages import Context, stage
from durumi_fdi.mcapio import read_flight, write_flight
from durumi_fdi.mcapio.msgdef import load_msg

TYPE_NAME = "Window"
names.register_topic(names.SEGMENTS, TYPE_NAME)


def resolve_segment_params(params: seg.SegmentParams | Mapping[str, Any] | None, flight: Flight | None = None,
                           profile: str | None = None) -> seg.SegmentParams:
    """Parameters from a :class:`SegmentParams`, a parsed ``segment.toml`` document, or the default file."""
    if isinstance(params, seg.SegmentParams):
        return params
    if params is None:
        return seg.load_segment_params(profile=profile, flight=flight)
    return seg.params_from_doc(dict(params), profile, flight=flight)


def aileron_signs(aircraft: object | None) -> tuple[float, float]:
    """The aircraft's aileron signs (``da = (sL aileron_left + sR aileron_right) / 2``); project default."""
    if aircraft is None:
        return (1.0, -1.0)
    try:
        return Geometry.from_aircraft(aircraft).aileron_signs
    except AttributeError:
        return (1.0, -1.0)


def segment_flight(flight: Flight, params: seg.SegmentParams | Mapping[str, Any] | None = None,
                   aircraft: object | None = None, profile: str | None = None) -> list[Window]:
    """Trim and excitation windows of ``flight`` (see :mod:`durumi_fdi.segment`)."""
    p = resolve_segment_params(params, flight, profile)
    return seg.segment_flight(flight, p, aileron_signs(aircraft))


def windows_channel(windows: list[Window]) -> Channel:
    """The ``/segments`` channel: one message per window at its start time."""
    n = len(windows)
    msg = load_msg(TYPE_NAME)
    fields: dict[str, np.ndarray] = {}
    for f in msg.fields:
        name = f.name
        if name in ("start_ns", "end_ns"):
            fields[name] = np.array([getattr(w, name) for w in windows], dtype=np.int64)
        elif name in ("kind", "surface"):
            fields[name] = np.array([getattr(w, name) for w in windows], dtype=object)
        elif name == "duration":
            fields[name] = np.array([w.duration_s for w in windows], dtype=np.float64)
        elif name == "natural":
            fields[name] = np.array([int(w.quality.get("natural", 0.0)) for w in windows], dtype=np.uint8)
        else:
            fields[name] = np.array([w.quality.get(name, np.nan) for w in windows], dtype=np.float64)
    t = np.array([w.start_ns for w in windows], dtype=np.int64) if n else np.zeros(0, np.int64)
    return Channel(names.SEGMENTS, TYPE_NAME, t, fields)


def windows_from_channel(ch: Channel) -> list[Window]:
    """Windows back from a ``/segments`` channel."""
    out = []
    skip = {"start_ns", "end_ns", "kind", "surface", "duration", "natural"}
    for i in range(len(ch)):
        quality = {k: float(v[i]) for k, v in ch.fields.items() if k not in skip}
        if "natural" in ch.fields and int(ch.fields["natural"][i]):
            quality["natural"] = 1.0
        out.append(Window(int(ch.fields["start_ns"][i]), int(ch.fields["end_ns"][i]), str(ch.fields["kind"][i]),
                          str(ch.fields["surface"][i]), quality))
    return out


def flight_windows(flight: Flight) -> list[Window] | None:
    """The windows recorded in ``flight`` (``/segments``), or None when it has none."""
    return windows_from_channel(flight.channel(names.SEGMENTS)) if flight.has(names.SEGMENTS) else None


def segment_file(in_mcap: str | Path, out_mcap: str | Path,
                 params: seg.SegmentParams | Mapping[str, Any] | None = None, *, aircraft: object | None = None,
                 profile: str | None = None) -> list[Window]:
    """Read ``in_mcap``, find the windows, write ``out_mcap`` with ``/segments`` added (atomically)."""
    started = time.perf_counter()
    flight = read_flight(in_mcap)
    ac = aircraft if aircraft is not None else _aircraft_of(flight)
    p = resolve_segment_params(params, flight, profile)
    windows = seg.segment_flight(flight, p, aileron_signs(ac))
    out = flight.without([names.SEGMENTS])
    out.add(windows_channel(windows))
    write_flight(out_mcap, out, stage="segment", params=p.to_dict(), inputs=[Path(in_mcap)], started=started)
    return windows


def _aircraft_of(flight: Flight) -> object | None:
    name = flight.metadata.get(names.META_AIRCRAFT, {}).get("name")
    if not name:
        return None
    from durumi_fdi.errors import ConfigError
    from durumi_fdi.model.aircraft import load_aircraft

    try:
        return load_aircraft(name)
    except ConfigError:
        return None


@stage("segment")
def segment_stage(flight: Flight, ctx: Context) -> Flight:
    """Stage function for ``run``: add ``/segments``."""
    windows = segment_flight(flight, ctx.params.get("segment") or None, ctx.aircraft)
    out = flight.without([names.SEGMENTS])
    out.add(windows_channel(windows))
    return out
