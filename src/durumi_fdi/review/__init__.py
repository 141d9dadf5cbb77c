"""Review a flight in Rerun: signals, windows, estimates, similarities and decisions on one timeline.

``log_flight(flight, rec)`` logs one flight to a recording stream; ``save_rrd(paths, out)`` writes the
recordings of several MCAP files to one ``.rrd``; ``spawn``, ``connect`` and ``serve`` stream them to a
viewer. See ``docs/review.md``.
"""

from durumi_fdi.review.blueprint import Content, default_blueprint
from durumi_fdi.review.paths import APP_ID, FLIGHT_TIME, LOG_TIME
from durumi_fdi.review.session import (
    FlightReview,
    connect,
    has_display,
    log_flight,
    new_recording,
    review_content,
    save_rrd,
    serve,
    spawn,
)

__all__ = [
    "APP_ID",
    "FLIGHT_TIME",
    "LOG_TIME",
    "Content",
    "FlightReview",
    "connect",
    "default_blueprint",
    "has_display",
    "log_flight",
    "new_recording",
    "review_content",
    "save_rrd",
    "serve",
    "spawn",
]
