"""Read the aerodynamic model of a JSBSim aircraft from its XML and evaluate it outside JSBSim.

JSBSim writes each aerodynamic force and moment as a *function*: a tree of ``product``, ``sum``,
``table`` (1-D or 2-D, linear interpolation, clamped at the ends), ``property`` and ``value`` nodes.
This module compiles those trees into Python callables over a property environment (name -> value, in
JSBSim's own units: ft, lbs, slug, rad), so the true derivatives can be taken by perturbing one input
at a time (:mod:`durumi_fdi.validation.jsbsim_truth`). Evaluating the compiled model on a snapshot of a
running JSBSim and comparing with JSBSim's own ``aero/coefficient/*`` outputs checks the parser.

Only what an aero section of the shipped aircraft uses is supported; anything else raises a
:class:`~durumi_fdi.errors.ConfigError` naming the file and the element.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from durumi_fdi.errors import ConfigError, InputError

Env = Mapping[str, float]
Expr = Callable[[Env], float]

AXES_FORCE = ("DRAG", "SIDE", "LIFT")
AXES_MOMENT = ("ROLL", "PITCH", "YAW")

_LENGTH_FT = {"FT": 1.0, "IN": 1.0 / 12.0, "M": 1.0 / 0.3048}
_AREA_FT2 = {"FT2": 1.0, "M2": 1.0 / 0.09290304}


def jsbsim_root() -> Path:
    """The folder of the installed ``jsbsim`` package data (``aircraft/``, ``engine/``, ...)."""
    try:
        import jsbsim
    except ModuleNotFoundError:
        raise InputError("the jsbsim package is not installed (pip install 'durumi-fdi[jsbsim]')") from None
    return Path(jsbsim.get_default_root_dir())


def aircraft_xml(model: str = "c172p") -> Path:
    """Path of the shipped aircraft file ``aircraft/<model>/<model>.xml``."""
    path = jsbsim_root() / "aircraft" / model / f"{model}.xml"
    if not path.is_file():
        raise InputError(f"JSBSim ships no aircraft {model!r}", path=path)
    return path


@dataclass(frozen=True)
class Table:
    """A JSBSim table: ``rows`` breakpoints of ``row_var`` (and ``cols`` of ``col_var`` for 2-D)."""

    row_var: str
    rows: np.ndarray
    data: np.ndarray  # 1-D: (n,); 2-D: (n_rows, n_cols)
    col_var: str | None = None
    cols: np.ndarray | None = None

    def __call__(self, env: Env) -> float:
        x = env[self.row_var]
        if self.col_var is None:
            return float(np.interp(x, self.rows, self.data))
        y = env[self.col_var]
        along_rows = np.array([np.interp(x, self.rows, self.data[:, j]) for j in range(len(self.cols))])
        return float(np.interp(y, self.cols, along_rows))

    def breakpoints(self, var: str) -> np.ndarray:
        """Breakpoints of ``var`` in this table (empty if the table does not depend on it)."""
        if var == self.row_var:
            return self.rows
        if var == self.col_var and self.cols is not None:
            return self.cols
        return np.empty(0)


@dataclass
class AeroFunction:
    """One named JSBSim function: its callable, the properties it reads and the tables inside it."""

    name: str
    description: str
    expr: Expr
    inputs: set[str]
    tables: list[Table] = field(default_factory=list)


@dataclass
class AeroModel:
    """The aerodynamic model and reference geometry of one JSBSim aircraft.

    Attributes
    ----------
    path
        The aircraft XML.
    wing_area_ft2, span_ft, chord_ft
        Reference area S, span b and mean chord c̄ (``<metrics>``), JSBSim units.
    aerorp_in
        Aerodynamic reference point (x aft, y right, z up; structural frame, inches).
    functions
        Top-level ``aero/function/*`` helpers, in document order (later ones may use earlier ones).
    axes
        Axis name (``DRAG``, ``SIDE``, ``LIFT``, ``ROLL``, ``PITCH``, ``YAW``) -> its functions.
    """

    path: Path
    wing_area_ft2: float
    span_ft: float
    chord_ft: float
    aerorp_in: tuple[float, float, float]
    functions: list[AeroFunction]
    axes: dict[str, list[AeroFunction]]

    def all_functions(self) -> list[AeroFunction]:
        return [*self.functions, *(f for axis in self.axes.values() for f in axis)]

    def inputs(self) -> set[str]:
        """Properties the model reads that it does not compute itself."""
        produced = {f.name for f in self.all_functions()}
        return {p for f in self.all_functions() for p in f.inputs} - produced

    def constants(self) -> dict[str, float]:
        """The ``metrics/*`` properties JSBSim derives from ``<metrics>``."""
        return {"metrics/Sw-sqft": self.wing_area_ft2, "metrics/bw-ft": self.span_ft,
                "metrics/cbarw-ft": self.chord_ft}

    def evaluate(self, env: Env) -> dict[str, float]:
        """Every function value and the axis sums ``axis/DRAG`` ... ``axis/YAW`` (lbs, lbs·ft) at ``env``."""
        scope = dict(env)
        scope.update(self.constants())
        out: dict[str, float] = {}
        for f in self.functions:
            scope[f.name] = out[f.name] = f.expr(scope)
        for axis, funcs in self.axes.items():
            total = 0.0
            for f in funcs:
                out[f.name] = value = f.expr(scope)
                total += value
            out[f"axis/{axis}"] = total
        return out

    def breakpoints(self, var: str) -> np.ndarray:
        """Every table breakpoint of ``var`` in the model (to tell kinks near a trim point)."""
        pts = [t.breakpoints(var) for f in self.all_functions() for t in f.tables]
        return np.unique(np.concatenate(pts)) if pts else np.empty(0)


def load_aero_model(path: str | Path) -> AeroModel:
    """Parse ``<metrics>`` and ``<aerodynamics>`` of a JSBSim aircraft file."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise ConfigError(f"cannot read JSBSim aircraft XML: {e}", path=path) from None
    metrics = _need(root, "metrics", path)
    area = _measure(_need(metrics, "wingarea", path), _AREA_FT2, "FT2", path)
    span = _measure(_need(metrics, "wingspan", path), _LENGTH_FT, "FT", path)
    chord = _measure(_need(metrics, "chord", path), _LENGTH_FT, "FT", path)
    rp = next((loc for loc in metrics.findall("location") if loc.get("name") == "AERORP"), None)
    if rp is None:
        raise ConfigError("no <location name='AERORP'> in <metrics>", path=path, place="metrics")
    unit = rp.get("unit", "IN").upper()
    if unit not in _LENGTH_FT:
        raise ConfigError(f"unknown length unit {unit!r}", path=path, place="metrics/location AERORP")
    k = _LENGTH_FT[unit] * 12.0
    aerorp = tuple(float(_need(rp, c, path).text) * k for c in "xyz")
    aero = _need(root, "aerodynamics", path)
    functions = [_function(el, path) for el in aero.findall("function")]
    axes: dict[str, list[AeroFunction]] = {}
    for axis in aero.findall("axis"):
        name = axis.get("name", "").upper()
        if name not in AXES_FORCE + AXES_MOMENT:
            raise ConfigError(f"axis {name!r} is not a lift/drag/side or roll/pitch/yaw axis (other axis "
                              "systems are not supported)", path=path, place=f"aerodynamics/axis {name}")
        axes[name] = [_function(el, path) for el in axis.findall("function")]
    return AeroModel(path, area, span, chord, aerorp, functions, axes)  # type: ignore[arg-type]


def _need(el: ET.Element, tag: str, path: Path) -> ET.Element:
    child = el.find(tag)
    if child is None:
        raise ConfigError(f"missing <{tag}>", path=path, place=f"<{el.tag}>")
    return child


def _measure(el: ET.Element, table: dict[str, float], default: str, path: Path) -> float:
    unit = el.get("unit", default).upper()
    if unit not in table:
        raise ConfigError(f"unknown unit {unit!r}", path=path, place=f"<{el.tag}>")
    return float(el.text) * table[unit]


def _function(el: ET.Element, path: Path) -> AeroFunction:
    name = el.get("name", "")
    body = [c for c in el if c.tag != "description"]
    if len(body) != 1:
        raise ConfigError(f"function {name} has {len(body)} top-level operations, expected 1", path=path,
                          place=f"function {name}")
    tables: list[Table] = []
    expr, inputs = _compile(body[0], path, name, tables)
    return AeroFunction(name, (el.findtext("description") or "").strip(), expr, inputs, tables)


def _compile(el: ET.Element, path: Path, where: str, tables: list[Table]) -> tuple[Expr, set[str]]:
    tag = el.tag
    if tag in ("value", "v"):
        v = float(el.text)
        return (lambda env: v), set()
    if tag in ("property", "p"):
        name = el.text.strip()
        sign = -1.0 if name.startswith("-") else 1.0
        name = name.lstrip("-")
        return (lambda env: sign * env[name]), {name}
    if tag == "table":
        table = _table(el, path, where)
        tables.append(table)
        return table, {table.row_var} | ({table.col_var} if table.col_var else set())
    parts = [_compile(c, path, where, tables) for c in el if c.tag != "description"]
    exprs = [p[0] for p in parts]
    inputs = set().union(*(p[1] for p in parts)) if parts else set()
    if tag == "product":
        return (lambda env: math.prod(e(env) for e in exprs)), inputs
    if tag == "sum":
        return (lambda env: sum(e(env) for e in exprs)), inputs
    if tag == "difference" and len(exprs) == 2:
        return (lambda env: exprs[0](env) - exprs[1](env)), inputs
    if tag == "quotient" and len(exprs) == 2:
        return (lambda env: exprs[0](env) / exprs[1](env)), inputs
    if tag == "abs" and len(exprs) == 1:
        return (lambda env: abs(exprs[0](env))), inputs
    raise ConfigError(f"unsupported JSBSim function element <{tag}>", path=path, place=f"function {where}")


def _table(el: ET.Element, path: Path, where: str) -> Table:
    ivars = el.findall("independentVar")
    text = el.findtext("tableData")
    if not ivars or text is None or len(ivars) > 2:
        raise ConfigError("a table needs 1 or 2 <independentVar> and <tableData>", path=path,
                          place=f"function {where}")
    rows_txt = [ln.split() for ln in text.strip().splitlines() if ln.strip()]
    try:
        if len(ivars) == 1:
            arr = np.array([[float(v) for v in r] for r in rows_txt])
            if arr.ndim != 2 or arr.shape[1] != 2:
                raise ValueError("1-D table rows must be 'breakpoint value'")
            return Table(ivars[0].text.strip(), arr[:, 0], arr[:, 1])
        by_lookup = {v.get("lookup", "row"): v.text.strip() for v in ivars}
        cols = np.array([float(v) for v in rows_txt[0]])
        body = np.array([[float(v) for v in r] for r in rows_txt[1:]])
        if body.shape[1] != len(cols) + 1:
            raise ValueError(f"2-D table rows need {len(cols) + 1} numbers")
        return Table(by_lookup["row"], body[:, 0], body[:, 1:], by_lookup["column"], cols)
    except (ValueError, KeyError) as e:
        raise ConfigError(f"bad table: {e}", path=path, place=f"function {where}") from None
