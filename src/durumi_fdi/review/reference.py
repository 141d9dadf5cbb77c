"""Static plots of the reference library next to this flight's estimates (paper Figs. 2 and 5).

* ``/reference/membership/<feature>/<set>``: each set's membership function as a bar chart over the
  feature's universe (the paper's eight groups); ``/reference/membership/<feature>/this_flight`` marks
  this flight's window estimates as thin full-height bars.
* ``/reference/scatter/coefficients``: coefficient space of three features (``Cm_alpha``, ``CL_alpha``, ``Cm_de`` when
  the reference has them): each set as an ellipsoid of ±2σ around its mean, this flight's windows as
  labelled points. Positions are coefficient values; a scale on ``/reference/scatter`` makes the
  universes of the three axes equally long on screen.

The reference file is read with :func:`durumi_fdi.fdi.reference.load_reference`; when that module is
not installed the reference views are skipped (with a warning), never guessed.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from durumi_fdi import names
from durumi_fdi.flight import Flight
from durumi_fdi.review.paths import MEMBERSHIP, SCATTER, join
from durumi_fdi.review.results import coefficient_fields

THIS_FLIGHT = "this_flight"
SCATTER_AXES = ("Cm_alpha", "CL_alpha", "Cm_de")
#: The scatter's data lives under this child of ``/reference/scatter`` (the view's origin), whose
#: transform maps coefficient values to screen (a transform on the origin itself would not apply).
SPACE = join(SCATTER, "coefficients")
NORMAL_COLOR = (76, 175, 80)
FLIGHT_COLOR = (255, 214, 0)
FAULT_COLORS = ((239, 83, 80), (255, 152, 0), (171, 71, 188), (66, 165, 245), (141, 110, 99), (236, 64, 122))
TRANSPARENT = rr.components.FillMode.TransparentFillMajorWireframe
MARKER_WIDTH = 0.015  # of the universe: width of this flight's marker bars


def load(reference: Any) -> Any:
    """A :class:`~durumi_fdi.fdi.reference.Reference` from a path (or as given); None if unavailable."""
    if reference is None or not isinstance(reference, str | Path):
        return reference
    try:
        from durumi_fdi.fdi.reference import load_reference
    except ImportError as e:  # the FDI package is optional for review
        warnings.warn(f"reference views skipped: {e}", stacklevel=2)
        return None
    return load_reference(reference)


def set_color(name: str, index: int) -> tuple[int, int, int]:
    return NORMAL_COLOR if name == "normal" else FAULT_COLORS[index % len(FAULT_COLORS)]


def window_values(flight: Flight) -> dict[str, np.ndarray]:
    """Coefficient display name -> this flight's per-window values (from ``/estimates``)."""
    if not flight.has(names.ESTIMATES):
        return {}
    ch = flight.channel(names.ESTIMATES)
    return {coef: np.asarray(ch[vf], dtype=np.float64) for coef, (vf, _) in coefficient_fields(ch).items()}


@dataclass
class ReferenceViews:
    """What :func:`log_reference` sent: entity -> rows; features with membership plots; scatter axes."""

    sent: dict[str, int] = field(default_factory=dict)
    features: list[str] = field(default_factory=list)
    scatter_axes: tuple[str, ...] = ()


def shown_sets(ref: Any) -> list[str]:
    """Normal and the fault classes (the sets a decision chooses among)."""
    return list(ref.decision_sets())


def log_membership(rec: rr.RecordingStream, ref: Any, values: Mapping[str, np.ndarray]) -> ReferenceViews:
    """Membership functions of every feature (Fig. 5) and this flight's estimates on them."""
    out = ReferenceViews()
    sets = shown_sets(ref)
    for fname, feat in ref.features.items():
        edges = np.asarray(feat.edges, dtype=np.float64)
        for i, s in enumerate(sets):
            if s not in feat.membership:
                continue
            # A bar spans [abscissa, abscissa + width]: one bar per group of the universe.
            chart = rr.BarChart(np.asarray(feat.membership[s].mu, dtype=np.float64), abscissa=edges[:-1],
                                widths=np.diff(edges).astype(np.float32), color=set_color(s, i))
            rec.log(join(MEMBERSHIP, fname, s), chart, static=True)
            out.sent[join(MEMBERSHIP, fname, s)] = 1
        v = np.asarray(values.get(fname, []), dtype=np.float64)
        v = v[np.isfinite(v)]
        if v.size:
            w = MARKER_WIDTH * (edges[-1] - edges[0])
            rec.log(join(MEMBERSHIP, fname, THIS_FLIGHT),
                    rr.BarChart(np.ones(v.size), abscissa=v - w / 2, widths=np.full(v.size, w, dtype=np.float32),
                                color=FLIGHT_COLOR), static=True)
            out.sent[join(MEMBERSHIP, fname, THIS_FLIGHT)] = 1
        out.features.append(fname)
    return out


def scatter_axes(ref: Any) -> tuple[str, ...]:
    """Three coefficient features for the scatter: the paper's when present, else the first ones."""
    coefs = [f for f, feat in ref.features.items() if feat.kind == "coefficient"]
    axes = [a for a in SCATTER_AXES if a in coefs]
    axes += [c for c in coefs if c not in axes]
    return tuple(axes[:3])


def log_scatter(rec: rr.RecordingStream, ref: Any, values: Mapping[str, np.ndarray],
                labels: Sequence[str] | None = None) -> ReferenceViews:
    """Coefficient scatter (Fig. 2): reference sets as ±2σ ellipsoids, this flight's windows as points."""
    out = ReferenceViews()
    axes = scatter_axes(ref)
    if len(axes) < 2:
        return out
    feats = [ref.features[a] for a in axes]
    lo = np.array([f.edges[0] for f in feats] + [0.0] * (3 - len(axes)))
    span = np.array([f.edges[-1] - f.edges[0] for f in feats] + [1.0] * (3 - len(axes)))
    # p_screen = p / span - lo / span: each axis's universe maps onto [0, 1].
    rec.log(SCATTER, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(SPACE, rr.Transform3D(translation=(-lo / span).tolist(), scale=(1.0 / span).tolist()), static=True)
    out.sent[SCATTER] = out.sent[SPACE] = 1
    names3 = [*axes, *[""] * (3 - len(axes))]
    rec.log(join(SPACE, "axes"), rr.Arrows3D(origins=np.tile(lo, (3, 1)), vectors=np.diag(span),
                                               labels=names3, colors=[(200, 200, 200)] * 3), static=True)
    out.sent[join(SPACE, "axes")] = 1
    for i, s in enumerate(shown_sets(ref)):
        if not all(s in f.stats for f in feats):
            continue
        mean = np.array([f.stats[s].mean for f in feats] + [0.0] * (3 - len(axes)))
        half = np.array([max(2.0 * f.stats[s].std, 1e-3 * sp) for f, sp in zip(feats, span, strict=False)]
                        + [1e-3] * (3 - len(axes)))
        rec.log(join(SPACE, s), rr.Ellipsoids3D(centers=[mean], half_sizes=[half], colors=[set_color(s, i)],
                                                  labels=[f"{s} (±2σ)"], fill_mode=TRANSPARENT), static=True)
        out.sent[join(SPACE, s)] = 1
    cols = [np.asarray(values.get(a, []), dtype=np.float64) for a in axes]
    n = min((c.size for c in cols), default=0)
    if n:
        pts = np.zeros((n, 3))
        for k, c in enumerate(cols):
            pts[:, k] = c[:n]
        ok = np.all(np.isfinite(pts), axis=1)
        lab = [labels[i] if labels else f"window {i + 1}" for i in range(n)]
        if ok.any():
            rec.log(join(SPACE, THIS_FLIGHT),
                    rr.Points3D(pts[ok], labels=[lab[i] for i in np.flatnonzero(ok)], colors=FLIGHT_COLOR,
                                radii=rr.Radius.ui_points(5.0)), static=True)
            out.sent[join(SPACE, THIS_FLIGHT)] = int(ok.sum())
    out.scatter_axes = axes
    return out


def log_reference(rec: rr.RecordingStream, ref: Any, flight: Flight) -> ReferenceViews:
    """Membership functions and the scatter of ``ref`` with this flight's window estimates."""
    values = window_values(flight)
    mem = log_membership(rec, ref, values)
    sc = log_scatter(rec, ref, values)
    return ReferenceViews({**mem.sent, **sc.sent}, mem.features, sc.scatter_axes)
