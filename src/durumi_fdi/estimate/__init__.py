"""Frequency-domain equation-error estimation of stability and control derivatives (paper Sec. 2.1).

Library API (the jobs and the CLI are thin layers over it)::

    from durumi_fdi.estimate import Geometry, load_params, extract, estimate_window, stream_window
    geo = Geometry.from_aircraft(load_aircraft("durumi2"))
    params = load_params(profile="flight_test")          # pipeline/estimate.toml
    sig = extract(flight, window.start_ns, window.end_ns, geo.aileron_signs)
    est = estimate_window(sig, window, geo, params)       # -> WindowEstimate (values, stderr, fit, trim, ...)
    res = stream_window(sig, window, geo, params)         # the FCC's streaming form; res.estimate == batch

Whole flights: :func:`durumi_fdi.jobs.estimate.estimate_flight` (windows from
:func:`durumi_fdi.jobs.segment.segment_flight`).
"""

from durumi_fdi.estimate.estimator import WindowTransform, estimate_window, fit_models, models_for
from durumi_fdi.estimate.fourier import PAPER_FREQS_HZ, RecursiveFourier, finite_fourier
from durumi_fdi.estimate.models import COEFFICIENT_FIELDS, Geometry
from durumi_fdi.estimate.params import EstimateParams, auto_profile, load_params
from durumi_fdi.estimate.signals import WindowSignals, extract
from durumi_fdi.estimate.streaming import StreamingEstimator, StreamResult, stream_window
from durumi_fdi.estimate.types import Window, WindowEstimate

__all__ = [
    "COEFFICIENT_FIELDS", "PAPER_FREQS_HZ", "EstimateParams", "Geometry", "RecursiveFourier", "StreamResult",
    "StreamingEstimator", "Window", "WindowEstimate", "WindowSignals", "WindowTransform", "auto_profile",
    "estimate_window", "extract", "finite_fourier", "fit_models", "load_params", "models_for", "stream_window",
]
