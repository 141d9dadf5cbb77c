"""Review views of the pipeline's results: windows, estimates with ±2σ bands, similarities, decisions.

The raw result channels are logged field by field like any channel (:mod:`durumi_fdi.review.timelines`);
this module adds what a reviewer needs on top, read from those channels by field-name convention so
it keeps working as the result schemas grow:

* ``/segments``: one message per window with its start and end (``start_ns``/``end_ns``, or any field
  named ``start``/``end`` with its unit in the schema), ``kind`` and ``surface``; every other numeric field
  is a quality figure.
* ``/estimates`` (one message per window) and ``/estimates/stream`` (one per update): a coefficient is
  a numeric field with a ``<field>_se`` companion (its standard error) or a known coefficient name.
* ``/fdi/decision``: string fields (decision, surface, condition, evidence) and angles [rad].
* ``/fdi/similarity``: either one row per feature (a string ``feature`` field) or one wide row per
  window; see :mod:`durumi_fdi.review.fdi`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import rerun as rr

from durumi_fdi import names
from durumi_fdi.estimate.types import EXCITATION, TRIM, Window
from durumi_fdi.flight import Channel, Flight
from durumi_fdi.mcapio.msgdef import time_field_ns
from durumi_fdi.review.paths import ESTIMATES, WINDOWS, join
from durumi_fdi.review.timelines import as_float, is_text, send_scalars, send_text, time_columns

SE_SUFFIX = "_se"


def _coefficient_names() -> dict[str, str]:
    try:  # the estimator's full list extends names.COEFFICIENTS
        from durumi_fdi.estimate.models import COEFFICIENT_FIELDS as fields
    except ImportError:
        fields = names.COEFFICIENTS
    return {snake: display for display, snake in {**names.COEFFICIENTS, **fields}.items()}


_DISPLAY = _coefficient_names()
#: Window figures quoted in the window events when present (all others stay in the /segments series).
QUOTED_QUALITY = ("airspeed_mean", "airspeed_std", "altitude_rate", "excitation_rms")
_START = ("start_ns", "start", "start_time", "t_start")
_END = ("end_ns", "end", "end_time", "t_end")
WINDOW_KINDS = (TRIM, EXCITATION)


def display_name(field_name: str) -> str:
    """``cm_de`` -> ``Cm_de`` (a field that is not a known coefficient keeps its name)."""
    return _DISPLAY.get(field_name, field_name)


# -- windows ---------------------------------------------------------------------------------------------

def channel_windows(channel: Channel) -> list[Window]:
    """The windows of a ``/segments`` channel (message time = start when no start field exists)."""
    start = time_field_ns(channel, _START)
    end = time_field_ns(channel, _END)
    if start is None:
        start = channel.time_ns
    if end is None:
        return []
    kind = channel.fields.get("kind", np.full(len(channel), TRIM, dtype=object))
    surface = channel.fields.get("surface", np.full(len(channel), "none", dtype=object))
    skip = {*_START, *_END, "kind", "surface"}
    quality = {k: as_float(v) for k, v in channel.fields.items() if k not in skip and not is_text(v)}
    return [Window(int(start[i]), int(end[i]), str(kind[i]), str(surface[i]),
                   {k: float(v[i]) for k, v in quality.items()}) for i in range(len(channel))]


def _state_label(w: Window) -> str:
    return "trim" if w.kind == TRIM else f"{w.surface} {w.kind}" if w.surface not in ("", "none") else w.kind


def _describe(w: Window, number: int) -> str:
    what = f"{w.kind} window {number}" + (f" ({w.surface})" if w.surface not in ("", "none") else "")
    quoted = [k for k in QUOTED_QUALITY if k in w.quality] or list(w.quality)[:4]
    q = ", ".join(f"{k} {w.quality[k]:.4g}" for k in quoted if math.isfinite(w.quality[k]))
    return f"{what}: {w.duration_s:.1f} s" + (f"; {q}" if q else "")


def log_windows(rec: rr.RecordingStream, windows: list[Window], start_ns: int, end_ns: int) -> dict[str, int]:
    """Per window kind: a state lane, a 0/1 step series, and text events at the window edges."""
    sent: dict[str, int] = {}
    edges_t, edges_text = [], []
    for kind in WINDOW_KINDS:
        ws = sorted((w for w in windows if w.kind == kind), key=lambda w: w.start_ns)
        if not ws:
            continue
        # At equal times the end of one window is logged before the start of the next (the later row wins).
        events = sorted([(w.end_ns, 0, None) for w in ws] + [(w.start_ns, 1, _state_label(w)) for w in ws],
                        key=lambda e: (e[0], e[1]))
        t = np.array([e[0] for e in events], dtype=np.int64)
        states = [e[2] for e in events]
        lane = rr.StateChange.columns(state=[s for s in states if s is not None]).partition(
            lengths=[0 if s is None else 1 for s in states])
        rec.send_columns(join(WINDOWS, kind), indexes=time_columns(t, start_ns), columns=lane)
        step_t = np.concatenate([[min(start_ns, t[0])], t, [max(end_ns, t[-1])]])
        step_v = np.concatenate([[0.0], [0.0 if s is None else 1.0 for s in states], [0.0]])
        send_scalars(rec, join(WINDOWS, f"{kind}_active"), time_columns(step_t, start_ns), step_v)
        sent[join(WINDOWS, kind)] = len(t)
        sent[join(WINDOWS, f"{kind}_active")] = len(step_t)
        for i, w in enumerate(ws, 1):
            edges_t += [w.start_ns, w.end_ns]
            edges_text += [f"start of {_describe(w, i)}", f"end of {w.kind} window {i}"]
    if edges_t:
        order = np.argsort(np.array(edges_t), kind="stable")
        t = np.array(edges_t, dtype=np.int64)[order]
        send_text(rec, join(WINDOWS, "events"), time_columns(t, start_ns), [edges_text[i] for i in order],
                  ["INFO"] * len(t))
        sent[join(WINDOWS, "events")] = len(t)
    return sent


# -- estimates -------------------------------------------------------------------------------------------

def coefficient_fields(channel: Channel) -> dict[str, tuple[str, str | None]]:
    """Display name -> (value field, standard-error field or None) of an estimates channel.

    Coefficients never estimated in this flight (all NaN) are left out.
    """
    out: dict[str, tuple[str, str | None]] = {}
    for k, v in channel.fields.items():
        if k.endswith(SE_SUFFIX) or is_text(v) or not np.isfinite(as_float(v)).any():
            continue
        se = k + SE_SUFFIX
        if se in channel.fields or k in _DISPLAY:
            out[display_name(k)] = (k, se if se in channel.fields else None)
    return out


@dataclass
class EstimateViews:
    """What :func:`log_estimates` sent: entity -> rows, and the coefficients seen (display names)."""

    sent: dict[str, int] = field(default_factory=dict)
    coefficients: list[str] = field(default_factory=list)


def estimate_entity(coefficient: str, what: str) -> str:
    """``/review/estimates/<coefficient>/<what>`` (what: estimate, upper, lower, window)."""
    return join(ESTIMATES, coefficient, what)


def _stream_gaps(channel: Channel) -> np.ndarray:
    """Indices ``i`` where a new window's re-solves start (the line breaks between ``i - 1`` and ``i``)."""
    key = next((channel[k] for k in ("window_start_ns", "start_ns") if k in channel.fields), None)
    if key is None or len(channel) < 2:
        return np.array([], dtype=int)
    return np.flatnonzero(np.asarray(key)[1:] != np.asarray(key)[:-1]) + 1


def send_broken_series(rec: rr.RecordingStream, entity: str, time_ns: np.ndarray, values: np.ndarray,
                       breaks: np.ndarray, start_ns: int) -> int:
    """A scalar series with an empty row (a gap in the plot) half-way before each index in ``breaks``."""
    if breaks.size == 0:
        send_scalars(rec, entity, time_columns(time_ns, start_ns), values)
        return len(values)
    gap_t = (time_ns[breaks - 1] + time_ns[breaks]) // 2
    t = np.insert(time_ns, breaks, gap_t)
    lengths = np.insert(np.ones(len(time_ns), dtype=np.int32), breaks, 0)
    columns = rr.Scalars.columns(scalars=as_float(values)).partition(lengths=lengths)
    rec.send_columns(entity, indexes=time_columns(t, start_ns), columns=columns)
    return len(t)


def log_estimate_stream(rec: rr.RecordingStream, channel: Channel, start_ns: int) -> EstimateViews:
    """Each coefficient's streaming estimate and its ±2σ band (``upper``, ``lower``), broken between windows."""
    out = EstimateViews()
    if len(channel) == 0:
        return out
    breaks = _stream_gaps(channel)
    for coef, (vf, sf) in coefficient_fields(channel).items():
        v = as_float(channel[vf])
        series = [("estimate", v)]
        if sf is not None:
            two_sigma = 2.0 * as_float(channel[sf])
            series += [("upper", v + two_sigma), ("lower", v - two_sigma)]
        for what, values in series:
            entity = estimate_entity(coef, what)
            out.sent[entity] = send_broken_series(rec, entity, channel.time_ns, values, breaks, start_ns)
        out.coefficients.append(coef)
    return out


def log_window_estimates(rec: rr.RecordingStream, channel: Channel, start_ns: int) -> EstimateViews:
    """Each window's coefficient values as points at the window's end, and one text event per window."""
    out = EstimateViews()
    if len(channel) == 0:
        return out
    end = time_field_ns(channel, _END)
    t = channel.time_ns if end is None else end
    times = time_columns(t, start_ns)
    coefs = coefficient_fields(channel)
    for coef, (vf, _) in coefs.items():
        send_scalars(rec, estimate_entity(coef, "window"), times, channel[vf])
        out.sent[estimate_entity(coef, "window")] = len(channel)
        out.coefficients.append(coef)
    status = channel.fields.get("status")
    text, level = [], []
    for i in range(len(channel)):
        st = str(status[i]) if status is not None else "ok"
        parts = []
        for coef, (vf, sf) in coefs.items():
            v = float(channel[vf][i])
            if math.isfinite(v):
                se = float(channel[sf][i]) if sf else math.nan
                parts.append(f"{coef} {v:.4g}" + (f" ± {se:.2g}" if math.isfinite(se) else ""))
        text.append(f"estimate of window {i + 1} [{st}]: " + (", ".join(parts) or "no values"))
        level.append("INFO" if st == "ok" else "WARN")
    send_text(rec, join(ESTIMATES, "events"), times, text, level)
    out.sent[join(ESTIMATES, "events")] = len(channel)
    return out


def log_estimates(rec: rr.RecordingStream, flight: Flight) -> EstimateViews:
    """Streaming estimates with bands and per-window values, whichever of the two channels exist."""
    out = EstimateViews()
    start = flight.start_ns
    parts = []
    if flight.has(names.ESTIMATES_STREAM):
        parts.append(log_estimate_stream(rec, flight.channel(names.ESTIMATES_STREAM), start))
    if flight.has(names.ESTIMATES):
        parts.append(log_window_estimates(rec, flight.channel(names.ESTIMATES), start))
    for p in parts:
        out.sent.update(p.sent)
        out.coefficients += [c for c in p.coefficients if c not in out.coefficients]
    return out


def truth_fields(flight: Flight) -> Mapping[str, str]:
    """Coefficient display name -> ``/truth`` field holding its true value (simulated flights)."""
    if not flight.has(names.TRUTH):
        return {}
    return {display_name(k): k for k in flight.channel(names.TRUTH).fields if k in _DISPLAY}
