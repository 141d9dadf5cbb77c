"""Channels of a flight as Rerun time series: one ``send_columns`` call per field, no per-sample logging.

Every channel keeps its own sample times (multi-rate logs are not resampled) on two timelines:
``flight_time`` (duration since the flight's first sample) and ``log_time`` (the log's own time
stamps). A numeric field becomes a scalar series at ``/<topic>/<field>``, a string field a text log
there; this works for any channel, known or not.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import rerun as rr

from durumi_fdi.flight import Channel, Flight
from durumi_fdi.review.paths import FLIGHT_TIME, LOG_TIME, field_entity


class EntityProbe:
    """A stand-in recording stream that notes the entities a logging pass would write, building no data.

    A viewer lays a recording out by the first blueprint it meets, so the blueprint must precede the
    data; the session learns what will be logged by running the same logging code against a probe.
    """

    def __init__(self) -> None:
        self.entities: dict[str, int] = {}

    def send_columns(self, entity: str, indexes: object, columns: object) -> None:
        self.entities.setdefault(entity, 0)

    def log(self, entity: str, *args: object, **kwargs: object) -> None:
        self.entities.setdefault(entity, 1)

    def send_blueprint(self, *args: object, **kwargs: object) -> None:
        pass

    def get_recording_id(self) -> str:
        return "probe"


def time_columns(time_ns: np.ndarray, start_ns: int) -> list[rr.TimeColumn]:
    """``flight_time`` (duration from ``start_ns``) and ``log_time`` (timestamp) columns of ``time_ns`` [ns]."""
    t = np.asarray(time_ns, dtype=np.int64)
    return [rr.TimeColumn(FLIGHT_TIME, duration=(t - np.int64(start_ns)).astype("timedelta64[ns]")),
            rr.TimeColumn(LOG_TIME, timestamp=t.astype("datetime64[ns]"))]


def is_text(values: np.ndarray) -> bool:
    """True for string fields (object or unicode arrays)."""
    return np.asarray(values).dtype.kind in "OUS"


def as_float(values: np.ndarray) -> np.ndarray:
    """A numeric field as float64 (integers, flags and booleans included)."""
    return np.asarray(values).astype(np.float64, copy=False)


def send_scalars(rec: rr.RecordingStream, entity: str, times: Sequence[rr.TimeColumn], values: np.ndarray) -> None:
    """One scalar series in one ``send_columns`` call."""
    if isinstance(rec, EntityProbe):
        rec.entities[entity] = len(values)
        return
    rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=as_float(values)))


def send_text(rec: rr.RecordingStream, entity: str, times: Sequence[rr.TimeColumn], text: Iterable[str],
              level: Iterable[str] | None = None) -> None:
    """Text events in one ``send_columns`` call (``level``: ``INFO``, ``WARN``, ... per event)."""
    if isinstance(rec, EntityProbe):
        rec.send_columns(entity, times, None)
        return
    text = [str(s) for s in text]
    if level is None:
        columns = rr.TextLog.columns(text=text)
    else:
        columns = rr.TextLog.columns(text=text, level=[str(s) for s in level])
    rec.send_columns(entity, indexes=times, columns=columns)


def log_channel(rec: rr.RecordingStream, channel: Channel, start_ns: int) -> dict[str, int]:
    """Log every field of ``channel``; returns entity path -> rows sent."""
    if len(channel) == 0:
        return {}
    times = time_columns(channel.time_ns, start_ns)
    sent: dict[str, int] = {}
    for name, values in channel.fields.items():
        entity = field_entity(channel.topic, name)
        if is_text(values):
            send_text(rec, entity, times, values)
        else:
            send_scalars(rec, entity, times, values)
        sent[entity] = len(channel)
    return sent


def log_channels(rec: rr.RecordingStream, flight: Flight) -> dict[str, int]:
    """Log all channels of ``flight`` on the flight's timelines; returns entity path -> rows sent."""
    start = flight.start_ns
    sent: dict[str, int] = {}
    for channel in flight.channels.values():
        sent.update(log_channel(rec, channel, start))
    return sent
