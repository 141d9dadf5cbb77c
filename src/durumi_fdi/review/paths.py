"""Entity paths and timeline names of a review recording, in one place.

Layout (static and timed data never share an entity, so neither hides the other):

* ``/<topic>/<field>``: every channel of the flight as written by the pipeline; a numeric field is a
  scalar series, a string field a text log (e.g. ``/air_data/alpha``, ``/fdi/decision/surface``).
* ``/review/...``: timed views built for review from the result channels (windows, estimates with
  their ±2σ bands, similarities, decisions).
* ``/reference/...``: static plots of the reference library (membership functions, scatter).
* ``/metadata/<record>``: static text documents of the MCAP metadata records.
"""

from __future__ import annotations

import rerun as rr

APP_ID = "durumi-fdi"

#: Duration since the first sample of the flight (``Flight.start_ns``).
FLIGHT_TIME = "flight_time"
#: The log's own time stamps (MCAP ``log_time``), as a timestamp timeline.
LOG_TIME = "log_time"

REVIEW = "/review"
WINDOWS = "/review/windows"
ESTIMATES = "/review/estimates"
FDI = "/review/fdi"
EVENTS = "/review/events"
REFERENCE = "/reference"
MEMBERSHIP = "/reference/membership"
SCATTER = "/reference/scatter"
METADATA = "/metadata"


def part(name: str) -> str:
    """One entity-path part, escaped (set names such as ``elevator+rudder`` contain reserved characters)."""
    return rr.escape_entity_path_part(str(name))


def topic_entity(topic: str) -> str:
    """The entity of a topic: ``/fdi/decision`` -> ``/fdi/decision`` (each part escaped)."""
    return "/" + "/".join(part(p) for p in topic.strip("/").split("/") if p)


def field_entity(topic: str, field: str) -> str:
    """``/air_data`` + ``alpha`` -> ``/air_data/alpha``."""
    return f"{topic_entity(topic)}/{part(field)}"


def join(*parts: str) -> str:
    """Join a base path and further (escaped) parts: ``join(ESTIMATES, "Cm_de", "value")``."""
    base, *rest = parts
    return "/".join([base.rstrip("/"), *(part(p) for p in rest)])
