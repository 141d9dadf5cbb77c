"""Stuck position (Fig. 4, last box): the stuck surfaces' angles from the latest trims and the trim table.

A trim measured at one flight condition is moved to the table's condition by the normal trim model
(``table normal trim + (measured trim - normal trim at the measured qbar)``), then inverted in the table
(:func:`durumi_fdi.fdi.trim_table.stuck_angle`: piecewise-linear, so angles between the table's rows
interpolate); a combined condition's rows use the other stuck surface's angle. Without a table for the
surface, the halves-balance rule of a split surface gives the angle. Angles are absolute (from neutral)
whatever the table's frame. The trim's uncertainty is the normal trim's scatter and the window mean's own
standard error together (a short or gusty window's mean is not known to the reference's scatter).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

from durumi_fdi.fdi import conditions
from durumi_fdi.fdi.params import DetectParams
from durumi_fdi.fdi.reference import Reference
from durumi_fdi.fdi.trim_monitor import TrimObservation, window_mean_se
from durumi_fdi.fdi.trim_table import StuckEstimate, mirror_stuck_angle, relative_angle, stuck_angle


def _one(s: str, trims: Mapping[str, TrimObservation], ref: Reference, params: DetectParams,
         others: dict[str, float]) -> StuckEstimate:
    obs = trims.get(s)
    if obs is None or s not in obs.trims:
        return StuckEstimate(math.nan, reason=f"no trim window measured the {s} trim")
    model = ref.trim.get(s)
    sigma = math.hypot(model.std, window_mean_se(obs, s, params.trim_correlation_s)) if model else math.nan
    lead = "" if obs.window.kind == "trim" else "; trim from the lead of an excitation window"
    table = ref.table(params.trim_table)
    if table is not None and table.has_trims(s):
        trim = obs.trims[s]
        normal_t = table.normal_trim(s)
        if model is not None and math.isfinite(normal_t):
            trim = normal_t + (obs.trims[s] - model.predict(obs))
        est = stuck_angle(table, s, trim, others, sigma, math.radians(params.max_extrapolation_deg))
        extra = lead
        if table.frame == "trim" and math.isfinite(est.angle):
            extra = f"; {math.degrees(relative_angle(table, s, est.angle)):+.1f} deg from the normal trim, the " \
                    f"table's frame{lead}"
        return replace(est, reason=est.reason + extra) if extra else est
    if model is None:
        return StuckEstimate(math.nan, reason=f"no trim table and no normal {s} trim in the reference")
    angle = mirror_stuck_angle(obs.trims[s], model.predict(obs))
    return StuckEstimate(angle, 2 * sigma, True, -1.0,
                         f"no trim table for the {s}: halves-balance rule (stuck + working)/2 = normal trim{lead}")


def stuck_positions(cls: str, trims: Mapping[str, TrimObservation], ref: Reference,
                    params: DetectParams) -> dict[str, StuckEstimate]:
    """Stuck angle of every stuck surface of fault class ``cls`` [rad] (module doc)."""
    surfaces = conditions.stuck_surfaces(cls)
    est = {s: _one(s, trims, ref, params, {}) for s in surfaces}
    for _ in range(2):  # combined rows: each surface's angle given the other's
        for s in surfaces:
            others = {o: e.angle for o, e in est.items() if o != s and math.isfinite(e.angle)}
            if others:
                est[s] = _one(s, trims, ref, params, others)
    return est
