"""The default Rerun blueprint for reviewing a flight, built from what was actually logged.

Left, on one linked time axis: air data, angles, rates, attitude, commanded (and true) surfaces,
throttle, and the lanes of windows and decisions. Right: tabs of estimates (one plot per coefficient
with its ±2σ band, per-window values and the true value when known), similarities (mixed and per
feature, with the trim monitor), the reference (coefficient scatter and membership functions) -- the
:data:`PRIMARY` features first, the others in "More ..." tabs -- and the flight's metadata; below them
the event log (decisions, trim flags, window edges, estimates, labels). Views whose entities were not
logged are left out.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import rerun as rr
import rerun.blueprint as rrb

from durumi_fdi import names
from durumi_fdi.review.fdi import MIXED, SIMILARITY, TRIM
from durumi_fdi.review.paths import (
    ESTIMATES,
    FLIGHT_TIME,
    LOG_TIME,
    MEMBERSHIP,
    METADATA,
    SCATTER,
    WINDOWS,
    field_entity,
    join,
)
from durumi_fdi.review.reference import FAULT_COLORS, NORMAL_COLOR

#: Features shown first: the paper's coefficients, each surface's effectiveness and the trims. The others
#: go to the "More ..." tabs, so the first tabs stay readable with twenty estimated coefficients.
PRIMARY = ("Cm_de", "Cm_alpha", "CL_alpha", "Cl_p", "Cn_dr", "Cl_da", "trim_elevator", "trim_rudder", "trim_aileron")
PRIMARY_MAX = 6
#: Every time axis starts on the whole flight (a linked or default axis follows the time cursor with a
#: fixed window while a recording plays or streams in).
WHOLE_FLIGHT = rrb.TimeAxis(link=rrb.components.LinkAxis.Independent,
                            view_range=rr.TimeRange(start=rr.TimeRangeBoundary.infinite(),
                                                    end=rr.TimeRangeBoundary.infinite()))
BAND = (120, 160, 255)
ESTIMATE = (30, 100, 255)
WINDOW_POINT = (255, 152, 0)
TRUE_VALUE = (76, 175, 80)


@dataclass
class Content:
    """What was logged (the union over all flights of a session), which decides the views."""

    entities: set[str] = field(default_factory=set)
    coefficients: list[str] = field(default_factory=list)
    similarity_coefficients: list[str] = field(default_factory=list)
    membership_features: list[str] = field(default_factory=list)
    truth_fields: dict[str, str] = field(default_factory=dict)
    trim_surfaces: list[str] = field(default_factory=list)

    def merge(self, other: Content) -> Content:
        def union(a: list[str], b: list[str]) -> list[str]:
            return a + [x for x in b if x not in a]

        return Content(self.entities | other.entities, union(self.coefficients, other.coefficients),
                       union(self.similarity_coefficients, other.similarity_coefficients),
                       union(self.membership_features, other.membership_features),
                       {**self.truth_fields, **other.truth_fields}, union(self.trim_surfaces, other.trim_surfaces))

    def has_prefix(self, prefix: str) -> bool:
        return any(e == prefix or e.startswith(prefix.rstrip("/") + "/") for e in self.entities)


def _signal_view(content: Content, name: str, entities: Sequence[tuple[str, str]],
                 legend: bool = True) -> rrb.View | None:
    """A time-series view of the ``(entity, legend name)`` pairs that were logged."""
    present = [(e, n) for e, n in entities if e in content.entities]
    if not present:
        return None
    return rrb.TimeSeriesView(name=name, contents=[e for e, _ in present], axis_x=WHOLE_FLIGHT,
                              plot_legend=rrb.PlotLegend(visible=legend),
                              overrides={e: rr.SeriesLines(names=n) for e, n in present})


def signal_views(content: Content) -> list[rrb.View]:
    """The flight's signals and window lanes, top to bottom."""
    air, imu, att, ctl, tru = names.AIR_DATA, names.IMU, names.ATTITUDE, names.CONTROLS, names.TRUTH
    surfaces = [(field_entity(ctl, a), f"{a} (commanded)") for a in names.ACTUATORS]
    surfaces += [(field_entity(tru, a), f"{a} (true)") for a in names.ACTUATORS]
    views = [
        _signal_view(content, "Airspeed [m/s]", [(field_entity(air, "airspeed"), "airspeed")]),
        _signal_view(content, "Angle of attack, sideslip [rad]",
                     [(field_entity(air, "alpha"), "alpha"), (field_entity(air, "beta"), "beta")]),
        _signal_view(content, "Body rates [rad/s]", [(field_entity(imu, k), k) for k in ("p", "q", "r")]),
        _signal_view(content, "Attitude [rad]", [(field_entity(att, k), k) for k in ("roll", "pitch", "yaw")]),
        _signal_view(content, "Surfaces [rad]", surfaces, legend=False),  # twelve names: hover shows them
        _signal_view(content, "Throttle [1]", [(field_entity(ctl, "throttle"), "throttle")]),
    ]
    lanes = [join(WINDOWS, k) for k in ("trim", "excitation")] + ["/review/fdi/state"]
    lanes = [lane for lane in lanes if lane in content.entities]
    if lanes:
        views.append(rrb.StateTimelineView(name="Windows and decisions", contents=lanes, time_view=WHOLE_FLIGHT))
    return [v for v in views if v is not None]


def estimate_view(content: Content, coef: str, legend: bool = False) -> rrb.View:
    """One coefficient: streaming estimate (blue), ±2σ band (light blue), per-window values (orange
    points), true value (green) when known. No legend by default: it would hide the start of the flight."""
    e = {w: join(ESTIMATES, coef, w) for w in ("estimate", "upper", "lower", "window")}
    overrides: dict[str, object] = {
        e["estimate"]: rr.SeriesLines(names="estimate", colors=ESTIMATE, widths=2.0),
        e["upper"]: rr.SeriesLines(names="+2σ", colors=BAND, widths=1.0),
        e["lower"]: rr.SeriesLines(names="−2σ", colors=BAND, widths=1.0),
        e["window"]: rr.SeriesPoints(names="window estimate", colors=WINDOW_POINT, markers="circle",
                                     marker_sizes=4.0),
    }
    contents = [p for p in e.values() if p in content.entities]
    if coef in content.truth_fields:
        t = field_entity(names.TRUTH, content.truth_fields[coef])
        if t in content.entities:
            contents.append(t)
            overrides[t] = rr.SeriesLines(names="true", colors=TRUE_VALUE, widths=1.5)
    return rrb.TimeSeriesView(name=coef, contents=contents, axis_x=WHOLE_FLIGHT,
                              plot_legend=rrb.PlotLegend(visible=legend),
                              overrides={k: v for k, v in overrides.items() if k in contents})


def _set_color(name: str, order: list[str]) -> tuple[int, int, int]:
    return NORMAL_COLOR if name == "normal" else FAULT_COLORS[order.index(name) % len(FAULT_COLORS)]


def split_primary(features: Sequence[str]) -> tuple[list[str], list[str]]:
    """(features of :data:`PRIMARY` in its order, or the first few when none is; the others in order)."""
    first = [f for f in PRIMARY if f in features] or list(features[:PRIMARY_MAX])
    return first, [f for f in features if f not in first]


def similarity_views(content: Content, coefficients: Sequence[str], mixed: bool = True) -> list[rrb.View]:
    """The Eq. 13 mixtures, then each coefficient's similarity to normal and to each fault set."""
    groups = [MIXED, *coefficients] if mixed else list(coefficients)
    series = {g: sorted(e for e in content.entities if e.startswith(join(SIMILARITY, g) + "/")) for g in groups}
    sets = sorted({e.rsplit("/", 1)[1] for es in series.values() for e in es} - {"normal"})
    views = []
    for g in groups:
        if not series[g]:
            continue
        overrides = {e: [rr.SeriesLines(names=e.rsplit("/", 1)[1], interpolation_mode="StepAfter",
                                        colors=_set_color(e.rsplit("/", 1)[1], sets)),
                         rr.SeriesPoints(names=e.rsplit("/", 1)[1], markers="circle", marker_sizes=3.0,
                                         colors=_set_color(e.rsplit("/", 1)[1], sets))] for e in series[g]}
        title = "Mixed similarity (Eq. 13)" if g == MIXED else f"{g} similarity"
        y = {} if g == MIXED else {"axis_y": rrb.ScalarAxis(range=(0.0, 1.05))}  # s in [0, 1]
        views.append(rrb.TimeSeriesView(name=title, contents=series[g], axis_x=WHOLE_FLIGHT, overrides=overrides,
                                        plot_legend=rrb.PlotLegend(visible=not views), **y))  # first view only
    return views


def trim_views(content: Content) -> list[rrb.View]:
    """Each surface's trim per window against the normal reference ± the error limit (Fig. 4, first box)."""
    views = []
    for s in content.trim_surfaces:
        e = {w: join(TRIM, s, w) for w in ("trim", "reference", "upper", "lower")}
        overrides = {e["trim"]: rr.SeriesPoints(names=f"{s} trim", colors=WINDOW_POINT, markers="diamond",
                                                marker_sizes=4.0),
                     e["reference"]: rr.SeriesLines(names="reference", colors=TRUE_VALUE,
                                                    interpolation_mode="StepAfter"),
                     e["upper"]: rr.SeriesLines(names="+limit", colors=BAND, interpolation_mode="StepAfter"),
                     e["lower"]: rr.SeriesLines(names="−limit", colors=BAND, interpolation_mode="StepAfter")}
        contents = [p for p in e.values() if p in content.entities]
        views.append(rrb.TimeSeriesView(name=f"{s} trim monitor [rad]", contents=contents, axis_x=WHOLE_FLIGHT,
                                        plot_legend=rrb.PlotLegend(visible=not views),
                                        overrides={k: v for k, v in overrides.items() if k in contents}))
    return views


def reference_views(content: Content, features: Sequence[str], scatter: bool = True) -> list[rrb.View]:
    """Membership functions (Fig. 5) and the coefficient scatter (Fig. 2)."""
    views: list[rrb.View] = [rrb.BarChartView(name=f"{f} membership", origin=join(MEMBERSHIP, f),
                                              plot_legend=rrb.PlotLegend(visible=i == 0))  # the sets' colours, once
                             for i, f in enumerate(features)]
    if scatter and content.has_prefix(SCATTER):
        # The scatter's box is [0, 1]^3 on screen (see review.reference): look at it from a corner.
        eye = rrb.EyeControls3D(position=(2.4, -1.6, 1.6), look_target=(0.5, 0.5, 0.5), eye_up=(0.0, 0.0, 1.0))
        views.insert(0, rrb.Spatial3DView(name="Coefficient scatter", origin=SCATTER, eye_controls=eye))
    return views


def event_log(content: Content) -> rrb.View | None:
    paths = [p for p in ("/review/fdi/decision", "/review/fdi/trim/events", join(WINDOWS, "events"),
                         join(ESTIMATES, "events")) if p in content.entities]
    labels = field_entity(names.LABELS, "condition")
    if labels in content.entities:
        paths.append(labels)
    if not paths:
        return None
    enc = rrb.encodings
    columns = rrb.TextLogColumns(
        timeline_columns=[enc.TimelineColumn(FLIGHT_TIME), enc.TimelineColumn(LOG_TIME, visible=False)],
        text_log_columns=[enc.TextLogColumn(enc.TextLogColumnKind.LogLevel),
                          enc.TextLogColumn(enc.TextLogColumnKind.Body),
                          enc.TextLogColumn(enc.TextLogColumnKind.EntityPath, visible=False)])
    return rrb.TextLogView(name="Events", contents=paths, columns=columns)


def _grid(name: str, views: Iterable[rrb.View]) -> rrb.Container | None:
    views = list(views)
    if not views:
        return None
    return rrb.Grid(*views, name=name, grid_columns=1 if len(views) == 1 else 2 if len(views) <= 8 else 3)


def default_blueprint(content: Content, active_tab: str | None = None) -> rrb.Blueprint:
    """The review layout for ``content`` (see the module docstring).

    ``active_tab`` names the tab shown first on the right (``Estimates``, ``Similarity``, ``Reference``,
    ``More estimates``, ``More similarity``, ``More membership``, ``Flight``); the first one by default.
    """
    coefs, more_coefs = split_primary(content.coefficients)
    sims, more_sims = split_primary(content.similarity_coefficients)
    feats, more_feats = split_primary(content.membership_features)
    tabs = [
        _grid("Estimates", (estimate_view(content, c) for c in coefs)),
        _grid("Similarity", [*similarity_views(content, sims), *trim_views(content)]),
        _grid("Reference", reference_views(content, feats)),
        _grid("More estimates", (estimate_view(content, c) for c in more_coefs)),
        _grid("More similarity", similarity_views(content, more_sims, mixed=False)),
        _grid("More membership", reference_views(content, more_feats, scatter=False)),
    ]
    if content.has_prefix(METADATA):
        tabs.append(rrb.TextDocumentView(name="Flight", origin=METADATA))
    tabs = [t for t in tabs if t is not None]
    tab_names = [t.name for t in tabs]
    active = tab_names.index(active_tab) if active_tab in tab_names else None
    right = [rrb.Tabs(*tabs, active_tab=active)] if tabs else []
    log = event_log(content)
    if log is not None:
        right.append(log)
    left = signal_views(content)
    columns: list[rrb.Container | rrb.View] = []
    if left:
        shares = [1.0] * len(left)
        if isinstance(left[-1], rrb.StateTimelineView):
            shares[-1] = 1.5  # three lanes: trim, excitation, decision
        columns.append(rrb.Vertical(*left, row_shares=shares, name="Signals"))
    if right:
        columns.append(rrb.Vertical(*right, row_shares=[3, 1][:len(right)], name="Results"))
    layout = rrb.Horizontal(*columns, column_shares=[3, 2][:len(columns)]) if columns else rrb.Vertical()
    return rrb.Blueprint(layout, rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(timeline=FLIGHT_TIME, state="collapsed", play_state="following"))
