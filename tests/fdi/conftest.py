"""Constructed flights for the FDI tests: window estimates and trims drawn from a simple known model.

Model (radians, per rad): normal Cm_de -1.0, one elevator half stuck halves it, 30 % loss leaves 0.7;
Cn_dr -0.08, halved by one twin rudder stuck; Cm_alpha, CL_alpha, Cl_p unchanged by any fault. Trims:
normal elevator -2 deg, rudder 0; a stuck half at d makes the working half trim at 2*normal - d.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from durumi_fdi.estimate.types import Window, WindowEstimate
from durumi_fdi.fdi.groundtruth import Label
from durumi_fdi.fdi.reference import LabelledEstimate, LabelledTrim, build_reference
from durumi_fdi.fdi.trim_monitor import TrimObservation
from durumi_fdi.fdi.trim_table import TrimTable

S = 1_000_000_000
R = math.radians
NORMAL_ELEV = R(-2.0)

CONDITIONS = {  # label -> (class, stuck {surface: deg}, loss {surface: fraction})
    "normal": ("normal", {}, {}),
    "en10": ("elevator", {"elevator": -10}, {}), "en5": ("elevator", {"elevator": -5}, {}),
    "ep0": ("elevator", {"elevator": 0}, {}), "ep5": ("elevator", {"elevator": 5}, {}),
    "ep10": ("elevator", {"elevator": 10}, {}),
    "rl5": ("rudder", {"rudder": 5}, {}), "rr5": ("rudder", {"rudder": -5}, {}),
    "e0rl5": ("elevator+rudder", {"elevator": 0, "rudder": 5}, {}),
    "ep5rr5": ("elevator+rudder", {"elevator": 5, "rudder": -5}, {}),
    "el20": ("elevator_loss", {}, {"elevator": 0.2}),
    "el30": ("elevator_loss", {}, {"elevator": 0.3}),
}


def label(cond: str) -> Label:
    cls, stuck, loss = CONDITIONS[cond]
    return Label(cond, cls, {k: R(v) for k, v in stuck.items()}, dict(loss))


def true_values(cond: str) -> dict[str, float]:
    cls, stuck, loss = CONDITIONS[cond]
    cm_de = -1.0 * (0.5 if "elevator" in stuck else 1.0) * (1 - loss.get("elevator", 0.0))
    cn_dr = -0.08 * (0.5 if "rudder" in stuck else 1.0)
    return {"Cm_de": cm_de, "Cm_alpha": -0.6, "CL_alpha": 5.0, "Cl_p": -0.45, "Cn_dr": cn_dr, "Cl_da": 0.2}


SE = {"Cm_de": 0.03, "Cm_alpha": 0.04, "CL_alpha": 0.2, "Cl_p": 0.02, "Cn_dr": 0.003, "Cl_da": 0.008}
LONG = ("Cm_de", "Cm_alpha", "CL_alpha")
LAT = ("Cl_p", "Cn_dr", "Cl_da")


def true_trims(cond: str) -> dict[str, float]:
    _, stuck, loss = CONDITIONS[cond]
    e = NORMAL_ELEV / (1 - loss.get("elevator", 0.0))
    if "elevator" in stuck:
        e = 2 * NORMAL_ELEV - R(stuck["elevator"])
    r = -R(stuck["rudder"]) if "rudder" in stuck else 0.0
    return {"elevator": e, "rudder": r, "aileron": 0.0}


def flight(cond: str, rng: np.random.Generator, t0: float = 0.0, lateral: bool = True, longitudinal: bool = True,
           excited: bool = True, trim_window: bool = True) -> tuple[list[WindowEstimate], list[TrimObservation]]:
    """One constructed flight: a trim window, an elevator window, a lateral window (times from t0 [s]).

    Without ``trim_window`` the trims are only in the excitation estimates' ``trim`` (their lead second).
    """
    truth, trims = true_values(cond), true_trims(cond)
    tw = Window(int((t0 + 0) * S), int((t0 + 10) * S), "trim")
    obs = TrimObservation(tw, {k: v + rng.normal(0, R(0.05)) for k, v in trims.items()}, {}, R(4.0), 22.0)
    lead = {} if trim_window else {**obs.trims, "alpha": R(4.0)}
    ests = []
    for (a, b, surf, coefs, want) in ((12, 37, "elevator", LONG, longitudinal), (40, 65, "aileron+rudder", LAT, lateral)):
        if not want:
            continue
        w = Window(int((t0 + a) * S), int((t0 + b) * S), "excitation", surf)
        if excited:
            ests.append(WindowEstimate(w, "ok", {c: truth[c] + rng.normal(0, SE[c]) for c in coefs},
                                       {c: SE[c] for c in coefs}, trim=dict(lead)))
        else:
            ests.append(WindowEstimate(w, "insufficient_excitation", reason="input energy 2 % of needed",
                                       trim=dict(lead)))
    return ests, [obs] if trim_window else []


def mirror_table() -> TrimTable:
    rows = [(np.nan, np.nan)] + [(e, np.nan) for e in (-10, -5, 0, 5, 10)] + [
        (e, r) for e in (-10, -5, 0, 5, 10) for r in (-10, -5, 0, 5, 10)] + [(np.nan, r) for r in (-10, -5, 0, 5, 10)]
    es = np.array([R(e) for e, _ in rows])
    rs = np.array([R(r) for _, r in rows])
    trim_e = np.where(np.isnan(es), NORMAL_ELEV, 2 * NORMAL_ELEV - np.nan_to_num(es))
    trim_r = np.where(np.isnan(rs), 0.0, -np.nan_to_num(rs))
    return TrimTable("mirror", "constructed for tests", {"elevator": es, "rudder": rs},
                     {"elevator": trim_e, "rudder": trim_r})


def campaign(per_condition: int, seed: int, conds=None):
    rng = np.random.default_rng(seed)
    les, lts = [], []
    for cond in conds or CONDITIONS:
        for i in range(per_condition):
            ests, trims = flight(cond, rng)
            fid = f"{cond}_{i}"
            les += [LabelledEstimate(e, label(cond), fid) for e in ests]
            lts += [LabelledTrim(t, label(cond), fid) for t in trims]
    return les, lts


def reference(per_condition: int = 30, seed: int = 7, **kw):
    les, lts = campaign(per_condition, seed)
    return build_reference(les, lts, aircraft="test", trim_tables={"mirror": mirror_table()},
                           active_trim_table="mirror", **kw)


@pytest.fixture(scope="session")
def synth():
    return SimpleNamespace(label=label, flight=flight, campaign=campaign, reference=reference,
                           mirror_table=mirror_table, CONDITIONS=CONDITIONS, true_values=true_values,
                           true_trims=true_trims, S=S)


@pytest.fixture(scope="session")
def ref(synth):
    return synth.reference()
