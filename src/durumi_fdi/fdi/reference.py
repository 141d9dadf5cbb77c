"""The reference library: membership functions of normal and fault sets, normal trims, trim tables.

Built from labelled windows (:func:`build_reference`): every estimated coefficient's values are
gathered per set -- ``normal``, each fault class (``elevator``, ``rudder``, ``elevator+rudder``,
``elevator_loss``, ...: what isolation must tell apart) and each Table 3 condition (``ep5``, ...) --
and turned into membership functions over one universe per feature (:mod:`durumi_fdi.fdi.membership`).
Besides coefficients, the trim deviation of each surface from the normal trim model is a feature
(``trim_elevator``, ...): the trim monitor's evidence enters the mixed measure like a coefficient.

Stored as versioned JSON, checked against ``schemas/reference.schema.json`` on load; a bad file is a
:class:`~durumi_fdi.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import json
import math
import time
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np

from durumi_fdi import __version__
from durumi_fdi.errors import ConfigError
from durumi_fdi.estimate.types import WindowEstimate
from durumi_fdi.fdi.groundtruth import Label
from durumi_fdi.fdi.jsonschema_lite import ValidationError, validate
from durumi_fdi.fdi.membership import MembershipFunction, membership_function, universe
from durumi_fdi.fdi.trim_monitor import TRIM_SURFACES, TrimModel, TrimObservation, fit_trim_model
from durumi_fdi.fdi.trim_table import TrimTable, load_table_csv
from durumi_fdi.mcapio.atomic import atomic_write_text
from durumi_fdi.resources import pipeline_dir, schemas_dir

FORMAT = "durumi-fdi reference"
VERSION = 1
TRIM_PREFIX = "trim_"
PAPER_TABLE = "durumi2_paper_table2"


def paper_table2() -> TrimTable:
    """The paper's Table 2 (DURUMI-II flight tests) as shipped in ``pipeline/reference``."""
    return load_table_csv(pipeline_dir() / "reference" / f"{PAPER_TABLE}.csv")


@cache
def reference_schema() -> dict:
    return json.loads((schemas_dir() / "reference.schema.json").read_text())


@dataclass(frozen=True)
class LabelledEstimate:
    """A window estimate with its true label (and the flight it came from)."""

    estimate: WindowEstimate
    label: Label
    flight: str = ""


@dataclass(frozen=True)
class LabelledTrim:
    """A trim observation with its true label."""

    obs: TrimObservation
    label: Label
    flight: str = ""


@dataclass(frozen=True)
class SetInfo:
    """What one reference set holds."""

    kind: str  # normal | class | condition
    fault_class: str
    windows: int = 0
    flights: int = 0
    conditions: tuple[str, ...] = ()
    stuck: dict[str, float] = field(default_factory=dict)
    loss: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict:
        d = {"kind": self.kind, "fault_class": self.fault_class, "windows": self.windows, "flights": self.flights,
             "conditions": list(self.conditions)}
        if self.stuck:
            d["stuck"] = dict(self.stuck)
        if self.loss:
            d["loss"] = dict(self.loss)
        return d


@dataclass(frozen=True)
class SetStats:
    """Scatter of one set's values of one feature (for the baselines): count, mean, std, mean se²."""

    n: int
    mean: float
    std: float
    mean_se2: float = 0.0


@dataclass(frozen=True)
class Feature:
    """One feature's universe (bin edges) and each set's membership function and statistics."""

    name: str
    kind: str  # coefficient | trim
    edges: np.ndarray
    membership: dict[str, MembershipFunction]
    stats: dict[str, SetStats]

    def to_json(self) -> dict:
        return {"kind": self.kind, "edges": [float(x) for x in self.edges],
                "membership": {k: [float(x) for x in m.mu] for k, m in self.membership.items()},
                "counts": {k: int(m.count) for k, m in self.membership.items()},
                "stats": {k: {"n": s.n, "mean": s.mean, "std": s.std, "mean_se2": s.mean_se2}
                          for k, s in self.stats.items()}}


@dataclass
class Reference:
    """The reference library in memory (see module docstring)."""

    aircraft: str
    groups: int
    sets: dict[str, SetInfo]
    features: dict[str, Feature]
    trim: dict[str, TrimModel]
    trim_tables: dict[str, TrimTable]
    active_trim_table: str | None
    smoothing: float = 0.0
    pad: float = 0.0
    min_count: int = 3
    inputs: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    created_utc: str = ""
    package_version: str = __version__
    trim_groups: int = 24

    # -- queries -------------------------------------------------------------------------------------
    def decision_sets(self) -> list[str]:
        """``normal`` and the fault-class sets: the candidates a decision chooses among."""
        return ["normal", *sorted(k for k, s in self.sets.items() if s.kind == "class")]

    def fault_classes(self) -> list[str]:
        return [k for k in self.decision_sets() if k != "normal"]

    def condition_sets(self) -> dict[str, dict]:
        """Condition label -> ``{"fault_class", "stuck", "loss"}`` (for naming a decision)."""
        return {k: {"fault_class": s.fault_class, "stuck": s.stuck, "loss": s.loss}
                for k, s in self.sets.items() if s.kind == "condition"}

    def usable_features(self, sets: Sequence[str] | None = None) -> list[str]:
        """Features that have a membership function for every set in ``sets`` (default: decision sets)."""
        sets = list(sets or self.decision_sets())
        return [f for f, feat in self.features.items() if all(s in feat.membership for s in sets)]

    def table(self, name: str = "auto") -> TrimTable | None:
        """The trim table ``name``, or the active one for ``"auto"`` (None if there is none)."""
        key = self.active_trim_table if name == "auto" else name
        if key is None:
            return None
        if key not in self.trim_tables:
            raise ConfigError(f"no trim table {key!r} in the reference (have: {sorted(self.trim_tables)})")
        return self.trim_tables[key]

    # -- JSON ------------------------------------------------------------------------------------------
    def to_json(self) -> dict:
        return {
            "format": FORMAT, "version": VERSION, "aircraft": self.aircraft,
            "created_utc": self.created_utc or time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "package_version": self.package_version, "groups": self.groups, "trim_groups": self.trim_groups,
            "smoothing": self.smoothing,
            "pad": self.pad, "min_count": self.min_count, "inputs": list(self.inputs), "notes": list(self.notes),
            "sets": {k: s.to_json() for k, s in self.sets.items()},
            "features": {k: f.to_json() for k, f in self.features.items()},
            "trim": {k: m.to_json() for k, m in self.trim.items()},
            "trim_tables": {k: t.to_json() for k, t in self.trim_tables.items()},
            "active_trim_table": self.active_trim_table,
        }

    @classmethod
    def from_json(cls, doc: Mapping, path: str | Path | None = None) -> Reference:
        """Build from a JSON document, validating it (schema, then cross-references)."""
        try:
            validate(doc, reference_schema())
        except ValidationError as e:
            raise ConfigError(f"not a valid reference file: {e.problem}", path=path, place=e.where) from None
        sets = {k: SetInfo(v["kind"], v["fault_class"], v["windows"], v["flights"], tuple(v["conditions"]),
                           dict(v.get("stuck", {})), dict(v.get("loss", {}))) for k, v in doc["sets"].items()}
        groups, trim_groups = int(doc["groups"]), int(doc.get("trim_groups", doc["groups"]))
        features = {}
        for name, f in doc["features"].items():
            edges = np.asarray(f["edges"], dtype=np.float64)
            where = f"/features/{name}"
            n_groups = trim_groups if f["kind"] == "trim" else groups
            if edges.size != n_groups + 1 or np.any(np.diff(edges) <= 0):
                raise ConfigError(f"edges must be {n_groups + 1} increasing values", path=path, place=f"{where}/edges")
            mfs = {}
            for s, mu in f["membership"].items():
                if s not in sets:
                    raise ConfigError(f"membership of unknown set {s!r}", path=path, place=f"{where}/membership/{s}")
                if len(mu) != n_groups:
                    raise ConfigError(f"{len(mu)} memberships, expected {n_groups}", path=path,
                                      place=f"{where}/membership/{s}")
                mfs[s] = MembershipFunction(edges, np.asarray(mu, dtype=np.float64), int(f.get("counts", {}).get(s, 0)))
            stats = {s: SetStats(int(v["n"]), float(v["mean"]), float(v["std"]), float(v.get("mean_se2", 0.0)))
                     for s, v in f["stats"].items()}
            features[name] = Feature(name, f["kind"], edges, mfs, stats)
        tables = {}
        for k, t in doc["trim_tables"].items():
            try:
                tables[k] = TrimTable.from_json(t)
            except (ValueError, KeyError) as e:
                raise ConfigError(f"bad trim table: {e}", path=path, place=f"/trim_tables/{k}") from None
        active = doc["active_trim_table"]
        if active is not None and active not in tables:
            raise ConfigError(f"active_trim_table {active!r} is not one of {sorted(tables)}", path=path,
                              place="/active_trim_table")
        return cls(doc["aircraft"], groups, sets, features,
                   {k: TrimModel.from_json(v) for k, v in doc["trim"].items()}, tables, active,
                   float(doc.get("smoothing", 0.0)), float(doc.get("pad", 0.0)), int(doc.get("min_count", 1)),
                   list(doc.get("inputs", [])), list(doc.get("notes", [])), str(doc.get("created_utc", "")),
                   str(doc.get("package_version", "")), trim_groups)

    def save(self, path: str | Path) -> Path:
        """Write the reference as JSON, atomically."""
        path = Path(path)
        atomic_write_text(path, json.dumps(self.to_json(), indent=1, allow_nan=False) + "\n")
        return path


def load_reference(path: str | Path) -> Reference:
    """Read and validate a reference file; :class:`ConfigError` names the file and the key on problems."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"cannot read reference: {e.strerror}", path=p) from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"not JSON: not UTF-8 text (byte {e.start})", path=p) from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f"not JSON: {e.msg}", path=p, place=f"line {e.lineno}, column {e.colno}") from None
    return Reference.from_json(doc, p)


# -- building -------------------------------------------------------------------------------------------

def _set_names(label: Label) -> list[tuple[str, str]]:
    """(set name, kind) pairs a labelled item belongs to."""
    if not label.is_fault:
        return [("normal", "normal")]
    out = [(label.fault_class, "class")]
    if label.condition and label.condition not in (label.fault_class, "normal"):
        out.append((label.condition, "condition"))
    return out


def _stats(values: np.ndarray, se: np.ndarray) -> SetStats:
    std = float(np.std(values, ddof=1)) if values.size > 1 else 0.0
    se2 = se[np.isfinite(se)] ** 2
    return SetStats(int(values.size), float(np.mean(values)), std, float(np.mean(se2)) if se2.size else 0.0)


def _feature(name: str, kind: str, per_set: Mapping[str, tuple[list[float], list[float]]], groups: int,
             smoothing: float, pad: float, min_count: int) -> Feature | None:
    kept = {s: (np.asarray(v, float), np.asarray(e, float)) for s, (v, e) in per_set.items() if len(v) >= min_count}
    if "normal" not in kept or len(kept) < 2:
        return None
    edges = universe(np.concatenate([v for v, _ in kept.values()]), groups, pad)
    mfs = {s: membership_function(v, edges, smoothing) for s, (v, _) in kept.items()}
    return Feature(name, kind, edges, mfs, {s: _stats(v, e) for s, (v, e) in kept.items()})


def build_reference(estimates: Iterable[LabelledEstimate], trims: Iterable[LabelledTrim] = (), *,
                    aircraft: str = "", groups: int = 8, trim_groups: int = 24, smoothing: float = 1.0,
                    pad: float = 0.0, min_count: int = 3, coefficients: Sequence[str] | None = None,
                    trim_tables: Mapping[str, TrimTable] | None = None, active_trim_table: str | None = None,
                    inputs: Sequence[str] = ()) -> Reference:
    """Build the reference library from labelled estimates and trim observations.

    Parameters
    ----------
    estimates
        Window estimates with labels; only ``ok`` ones are used.
    trims
        Trim observations with labels; the normal ones fit the normal trim model of each surface, all of
        them give the trim-deviation features.
    groups, smoothing, pad
        Membership construction (see :mod:`durumi_fdi.fdi.membership`); ``groups`` for coefficients
        (the paper's 8). ``smoothing`` 1 group by default (the paper: 0): a fault class flown a dozen
        times has a ragged histogram whose empty groups would make a coefficient that does not change
        with the fault (Cl_p for a stuck elevator) look like evidence against it; on the simulated
        campaign this halved the undetermined verdicts of healthy flights.
    trim_groups
        Groups of the trim-deviation features (beyond the paper). Trims are measured far more precisely
        than coefficients (scatter ~0.1 deg against stuck angles 5 deg apart), and eight groups over the
        +-12 deg of deviations would be 3 deg wide and put a 0 deg stuck elevator's 2 deg deviation in the
        normal group; 24 groups are about 1 deg wide.
    min_count
        A set needs this many values of a feature to get a membership function for it.
    coefficients
        Restrict to these coefficients (default: all that were estimated).
    trim_tables, active_trim_table
        Trim tables to carry for stuck-angle lookup, and which one is used.
    """
    if groups < 1 or trim_groups < 1:
        raise ConfigError(f"groups must be >= 1, got {groups} and trim_groups {trim_groups}")
    notes: list[str] = []
    sets: dict[str, dict] = {}
    values: dict[str, dict[str, tuple[list[float], list[float]]]] = defaultdict(lambda: defaultdict(lambda: ([], [])))

    def enrol(label: Label, flight: str, count_window: bool) -> list[str]:
        names = []
        for name, kind in _set_names(label):
            info = sets.setdefault(name, {"kind": kind, "fault_class": label.fault_class, "windows": 0,
                                          "flights": set(), "conditions": set(), "stuck": label.stuck,
                                          "loss": label.loss})
            if info["fault_class"] != label.fault_class:
                raise ConfigError(f"condition {name!r} appears with fault classes {info['fault_class']!r} and "
                                  f"{label.fault_class!r} (flight {flight})")
            if count_window:
                info["windows"] += 1
            info["flights"].add(flight)
            info["conditions"].add(label.condition)
            names.append(name)
        return names

    used = 0
    for le in estimates:
        e = le.estimate
        if not e.ok:
            continue
        used += 1
        for name in enrol(le.label, le.flight, True):
            for coef, v in e.values.items():
                if coefficients is not None and coef not in coefficients:
                    continue
                if not math.isfinite(v):
                    continue
                vs, ses = values[coef][name]
                vs.append(float(v))
                ses.append(float(e.stderr.get(coef, math.nan)))
    if used == 0:
        raise ConfigError("no usable (status ok) labelled estimates to build a reference from")
    if "normal" not in sets:
        raise ConfigError("no normal (healthy) windows among the labelled estimates: the reference needs them")

    trims = list(trims)
    trim_models: dict[str, TrimModel] = {}
    for s in TRIM_SURFACES:
        normal = [(t.obs.trims[s], t.obs.alpha) for t in trims if not t.label.is_fault and s in t.obs.trims]
        if len(normal) >= 2:
            trim_models[s] = fit_trim_model([x for x, _ in normal], [a for _, a in normal])
    tables = dict(trim_tables or {})
    if "elevator" not in trim_models and active_trim_table and active_trim_table in tables:
        n = tables[active_trim_table].normal_trim("elevator")
        if math.isfinite(n):
            trim_models["elevator"] = TrimModel(n, math.radians(0.5), 0.0, 0.0, 0)
            notes.append(f"normal elevator trim from trim table {active_trim_table} (no normal trim windows); "
                         "its scatter is assumed 0.5 deg")
    for t in trims:
        names = enrol(t.label, t.flight, False)
        for s, m in trim_models.items():
            if s in t.obs.trims:
                dev = t.obs.trims[s] - m.predict(t.obs.alpha)
                for name in names:
                    vs, ses = values[TRIM_PREFIX + s][name]
                    vs.append(float(dev))
                    ses.append(math.nan)

    features = {}
    for name in sorted(values):
        is_trim = name.startswith(TRIM_PREFIX)
        feat = _feature(name, "trim" if is_trim else "coefficient", values[name], trim_groups if is_trim else groups,
                        smoothing, pad, min_count)
        if feat is None:
            notes.append(f"{name}: no membership functions (needs >= {min_count} normal values and one other set)")
        else:
            features[name] = feat
    set_infos = {k: SetInfo(v["kind"], v["fault_class"], v["windows"], len(v["flights"]),
                            tuple(sorted(v["conditions"])), dict(v["stuck"]) if v["kind"] == "condition" else {},
                            dict(v["loss"]) if v["kind"] == "condition" else {}) for k, v in sets.items()}
    if active_trim_table is not None and active_trim_table not in tables:
        raise ConfigError(f"active trim table {active_trim_table!r} not among {sorted(tables)}")
    return Reference(aircraft, groups, set_infos, features, trim_models, tables, active_trim_table, smoothing,
                     pad, min_count, list(inputs), notes, "", __version__, trim_groups)
