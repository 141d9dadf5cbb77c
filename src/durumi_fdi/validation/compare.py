"""Run ingest → segment → estimate on JSBSim flights and measure the errors against the JSBSim truth.

Two segmentations: ``segment`` (the pipeline's own segmenter, the real chain) and ``truth`` (the
sidecar's excitation windows, which isolates the estimator from the segmenter). Each estimated
window is matched to the truth excitation window it overlaps most (at least half of the shorter of the
two: a segmenter may cut a 3-2-1-1 window short of its free response) and every
coefficient is compared with the JSBSim aircraft's derivatives (``true``) and with their α̇-folded
equivalents (``equivalent``, what a model without α̇ regressors should find; see
:mod:`~durumi_fdi.validation.jsbsim_truth`).

:func:`exact_moment_fit` tells what the data can give without the estimator: it regresses JSBSim's
own aerodynamic moments (exact, about the CG) on the states once with the gyro (inertial) rates and
once with the rates relative to the air, which JSBSim's damping terms actually use.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from durumi_fdi.errors import StageError
from durumi_fdi.estimate.types import EXCITATION, Window, WindowEstimate
from durumi_fdi.logs import read_log
from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.validation.jsbsim_flight import (
    AIRCRAFT_FILE,
    Autopilot,
    JsbsimPlan,
    fly,
    single_3211_excitations,
    write_flight,
)

#: Coefficients reported, the paper's four first.
COEFFICIENTS = ("Cm_de", "Cm_alpha", "CL_alpha", "Cl_p", "Cm_q", "CL_de", "Cl_beta", "Cl_r", "Cl_da", "Cl_dr",
                "Cn_beta", "Cn_r", "Cn_dr", "CY_beta")
PAPER_COEFFICIENTS = ("Cm_de", "Cm_alpha", "CL_alpha", "Cl_p")


def scenarios() -> dict[str, JsbsimPlan]:
    """The validation scenarios: calm air, light turbulence, larger multisines in turbulence, 3-2-1-1
    inputs (one surface at a time) with the lateral loops opened together or the yaw damper left on."""
    calm = JsbsimPlan()
    big = tuple(replace(e, peak_deg=tuple(1.5 * p for p in e.peaks_deg())) for e in calm.excitations)
    singles = single_3211_excitations()
    return {
        "calm": calm,
        "light turbulence": JsbsimPlan(turbulence="light"),
        "light turbulence, 1.5x amplitude": JsbsimPlan(turbulence="light", excitations=big),
        "calm, 3-2-1-1": JsbsimPlan(excitations=singles),
        "calm, 3-2-1-1, yaw damper on": JsbsimPlan(excitations=singles,
                                                   autopilot=Autopilot(lateral_together=False)),
    }


@dataclass(frozen=True)
class CoefficientError:
    """One estimated coefficient of one window against the JSBSim truth (relative errors signed, 1 = 100 %)."""

    name: str
    estimate: float
    stderr: float
    true: float
    equivalent: float
    window: str = ""  # surfaces of the truth window estimated over (e.g. "aileron+rudder")

    @property
    def rel_true(self) -> float:
        return (self.estimate - self.true) / abs(self.true)

    @property
    def rel_equivalent(self) -> float:
        return (self.estimate - self.equivalent) / abs(self.equivalent)

    @property
    def z(self) -> float:
        """Error against the equivalent in reported standard errors."""
        return (self.estimate - self.equivalent) / self.stderr if self.stderr > 0 else float("inf")


@dataclass
class FlightComparison:
    """The comparison of one flight: its windows, what was estimated, and the errors."""

    log: Path
    scenario: str
    seed: int
    segmentation: str
    truth_windows: list[dict]
    estimates: list[WindowEstimate]
    errors: list[CoefficientError] = field(default_factory=list)
    missed: list[str] = field(default_factory=list)  # truth windows no OK estimate matched
    unmatched: int = 0  # OK estimated windows overlapping no truth excitation window


def truth_windows(truth: dict) -> list[Window]:
    """The sidecar's excitation windows as :class:`Window`, simultaneous surfaces joined (``aileron+rudder``)."""
    spans: dict[tuple[float, float], list[str]] = {}
    for w in truth["windows"]:
        if w["kind"] == EXCITATION:
            spans.setdefault((w["start_s"], w["end_s"]), []).append(w["surface"])
    return [Window(round(a * 1e9), round(b * 1e9), EXCITATION, "+".join(s)) for (a, b), s in sorted(spans.items())]


def compare_flight(csv: str | Path, *, segmentation: str = "segment", scenario: str = "", aircraft: str | None = None,
                   segment_params: dict | None = None, estimate_params: dict | None = None) -> FlightComparison:
    """Ingest ``csv`` (with its truth sidecar), segment (or take the truth windows), estimate, compare.

    ``segment_params`` / ``estimate_params``: parsed TOML documents or parameter objects; None = the
    pipeline's defaults (``pipeline/segment.toml``, ``pipeline/estimate.toml``).
    """
    from durumi_fdi.jobs.estimate import estimate_flight
    from durumi_fdi.jobs.segment import segment_flight

    csv = Path(csv)
    sidecar = csv.with_name(csv.stem + ".truth.json")
    truth = json.loads(sidecar.read_text())
    flight = read_log(csv)
    ac = load_aircraft(aircraft or truth["aircraft"])
    truth_w = truth_windows(truth)
    if segmentation == "truth":
        windows = truth_w
    elif segmentation == "segment":
        windows = segment_flight(flight, segment_params, aircraft=ac)
    else:
        raise StageError(f"segmentation must be 'segment' or 'truth', not {segmentation!r}")
    estimates = estimate_flight(flight, windows, ac, estimate_params)
    comp = FlightComparison(csv, scenario, int(truth["seed"]), segmentation,
                            [w for w in truth["windows"] if w["kind"] == EXCITATION], estimates)
    matched: set[int] = set()
    for est in estimates:
        if not est.ok or est.window.kind != EXCITATION:
            continue
        j = _best_match(est.window, truth_w)
        if j is None:
            comp.unmatched += 1
            continue
        matched.add(j)
        for name in COEFFICIENTS:
            if name in est.values and name in truth["true_derivatives"]:
                comp.errors.append(CoefficientError(name, est.values[name], est.stderr.get(name, float("nan")),
                                                    truth["true_derivatives"][name],
                                                    truth["equivalent_derivatives"][name], truth_w[j].surface))
    comp.missed = [f"{w.surface} {w.start_ns * 1e-9:.0f}-{w.end_ns * 1e-9:.0f} s"
                   for j, w in enumerate(truth_w) if j not in matched]
    return comp


def _best_match(w: Window, candidates: Sequence[Window]) -> int | None:
    """The candidate sharing a surface with ``w`` whose overlap covers at least half of the shorter one."""
    best, best_overlap = None, 0.0
    for j, c in enumerate(candidates):
        shorter = min(w.end_ns - w.start_ns, c.end_ns - c.start_ns)
        overlap = (min(w.end_ns, c.end_ns) - max(w.start_ns, c.start_ns)) / shorter
        surfaces_meet = bool(set(w.surface.split("+")) & set(c.surface.split("+")))
        if surfaces_meet and overlap >= 0.5 and overlap > best_overlap:
            best, best_overlap = j, overlap
    return best


def run_validation(out_dir: str | Path, seeds: Iterable[int], plans: dict[str, JsbsimPlan] | None = None,
                   segmentations: Sequence[str] = ("segment", "truth")) -> list[FlightComparison]:
    """Fly every scenario with every seed into ``out_dir`` and compare each flight under each segmentation."""
    plans = plans if plans is not None else scenarios()
    out = Path(out_dir)
    comps = []
    for k, (name, plan) in enumerate(plans.items()):
        for seed in seeds:
            stem = f"jsbsim_{plan.model}_s{k}_{seed}"
            csv, _ = write_flight(fly(plan, seed), out, stem)
            comps.extend(compare_flight(csv, segmentation=seg, scenario=name,
                                        aircraft=AIRCRAFT_FILE.get(plan.model)) for seg in segmentations)
    return comps


@dataclass(frozen=True)
class SummaryRow:
    """Errors of one coefficient over the windows of one scenario and segmentation (relative, 1 = 100 %)."""

    scenario: str
    segmentation: str
    coefficient: str
    window: str  # surfaces of the truth windows the estimates come from
    n: int
    true: float
    equivalent: float
    median_estimate: float
    median_rel_true: float
    median_rel_equivalent: float
    max_abs_rel_equivalent: float
    scatter_rel: float  # standard deviation of the estimates / |equivalent|
    mean_rel_stderr: float  # mean reported standard error / |equivalent|
    coverage_2sigma: float  # fraction of windows with |estimate - equivalent| <= 2 stderr


def summarize(comps: Sequence[FlightComparison]) -> list[SummaryRow]:
    """One :class:`SummaryRow` per (scenario, segmentation, coefficient, kind of truth window) present."""
    groups: dict[tuple[str, str, str, str], list[CoefficientError]] = {}
    for c in comps:
        for e in c.errors:
            groups.setdefault((c.scenario, c.segmentation, e.name, e.window), []).append(e)
    rows = []
    for (scen, seg, name, window), errs in groups.items():
        est = np.array([e.estimate for e in errs])
        eq = errs[0].equivalent
        rel_eq = np.array([e.rel_equivalent for e in errs])
        rows.append(SummaryRow(
            scen, seg, name, window, len(errs), float(np.median([e.true for e in errs])),
            float(np.median([e.equivalent for e in errs])),
            float(np.median(est)), float(np.median([e.rel_true for e in errs])), float(np.median(rel_eq)),
            float(np.max(np.abs(rel_eq))), float(np.std(est) / abs(eq)) if len(est) > 1 else float("nan"),
            float(np.mean([e.stderr for e in errs]) / abs(eq)),
            float(np.mean([abs(e.z) <= 2 for e in errs])),
        ))
    order = {n: i for i, n in enumerate(COEFFICIENTS)}
    return sorted(rows, key=lambda r: (r.scenario, r.segmentation, order.get(r.coefficient, 99), r.window))


DIAGNOSTIC_PROPERTIES = (
    "moments/m-aero-lbsft", "moments/l-aero-lbsft", "aero/qbar-psf", "velocities/vt-fps", "aero/alpha-rad",
    "aero/beta-rad", "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
    "velocities/p-aero-rad_sec", "velocities/q-aero-rad_sec", "velocities/r-aero-rad_sec",
    "fcs/elevator-pos-rad", "fcs/left-aileron-pos-rad", "fcs/rudder-pos-rad", "forces/fby-aero-lbs",
)


def exact_moment_fit(plan: JsbsimPlan, seed: int) -> dict[str, dict[str, float]]:
    """Least squares of JSBSim's exact aero moments on the states, with inertial vs air-relative rates.

    Pitch: Cm on (1, α, q̂, δe) over the first window exciting the elevator; roll: Cl (and side force: CY)
    on (1, β, p̂, r̂, δa[, δr]) over the first window exciting the aileron (δr left out when it does not move).
    Returns ``{"inertial": {...}, "air": {...}, "equivalent": {...}}`` of Cm_alpha, Cm_q, Cm_de, Cl_p, Cl_da,
    CY_beta.
    Noise-free and estimator-free: it tells what the data can give a model without α̇. In calm air the
    two rate sets are equal; in turbulence their difference is the rotary gust the gyros cannot see.
    """
    elev = next((e for e in plan.excitations if "elevator" in e.surfaces), None)
    ail = next((e for e in plan.excitations if "aileron" in e.surfaces), None)
    if elev is None or ail is None:
        raise StageError("the fit needs a window exciting the elevator and one exciting the aileron")
    f = fly(plan, seed, DIAGNOSTIC_PROPERTIES)
    x, t = f.extra, f.time_s
    geo = load_aircraft(AIRCRAFT_FILE.get(plan.model, plan.model))
    s_ft2, b_ft, c_ft = geo.S / 0.3048**2, geo.b / 0.3048, geo.cbar / 0.3048
    qs, v = x["aero/qbar-psf"] * s_ft2, x["velocities/vt-fps"]
    mp = (t >= elev.start_s) & (t < elev.start_s + elev.duration_s)
    ml = (t >= ail.start_s) & (t < ail.start_s + ail.duration_s)
    cm = x["moments/m-aero-lbsft"][mp] / (qs[mp] * c_ft)
    cl = x["moments/l-aero-lbsft"][ml] / (qs[ml] * b_ft)
    cy = x["forces/fby-aero-lbs"][ml] / qs[ml]
    out: dict[str, dict[str, float]] = {}
    for kind, suffix in (("inertial", "-rad_sec"), ("air", "-aero-rad_sec")):
        reg = np.column_stack([np.ones(mp.sum()), x["aero/alpha-rad"][mp],
                               x[f"velocities/q{suffix}"][mp] * c_ft / (2 * v[mp]), x["fcs/elevator-pos-rad"][mp]])
        th_m = np.linalg.lstsq(reg, cm, rcond=None)[0]
        cols = [np.ones(ml.sum()), x["aero/beta-rad"][ml], x[f"velocities/p{suffix}"][ml] * b_ft / (2 * v[ml]),
                x[f"velocities/r{suffix}"][ml] * b_ft / (2 * v[ml]), x["fcs/left-aileron-pos-rad"][ml]]
        if np.std(x["fcs/rudder-pos-rad"][ml]) > 1e-4:
            cols.append(x["fcs/rudder-pos-rad"][ml])
        th_l = np.linalg.lstsq(np.column_stack(cols), cl, rcond=None)[0]
        th_y = np.linalg.lstsq(np.column_stack(cols), cy, rcond=None)[0]
        out[kind] = {"Cm_alpha": th_m[1], "Cm_q": th_m[2], "Cm_de": th_m[3], "Cl_p": th_l[2], "Cl_da": th_l[4],
                     "CY_beta": th_y[1]}
    out["equivalent"] = {k: f.truth["equivalent_derivatives"][k] for k in out["air"]}
    return {k: {n: float(val) for n, val in d.items()} for k, d in out.items()}


def _noise_free(plan: JsbsimPlan) -> JsbsimPlan:
    from durumi_fdi.validation.jsbsim_flight import SensorNoise

    return replace(plan, noise=SensorNoise(0, 0, 0, 0, 0, 0, 0))


def _truth_window_errors(plan: JsbsimPlan, seed: int, work: Path, stem: str, surface: str,
                         names: Sequence[str]) -> tuple[dict[str, float], dict[str, float]]:
    """Relative errors and relative reported standard errors of ``names`` over the truth window of ``surface``."""
    csv, _ = write_flight(fly(plan, seed), work, stem)
    comp = compare_flight(csv, segmentation="truth", aircraft=AIRCRAFT_FILE.get(plan.model))
    errs = {e.name: e for e in comp.errors if e.window == surface and e.name in names}
    return ({k: e.rel_equivalent for k, e in errs.items()},
            {k: e.stderr / abs(e.equivalent) for k, e in errs.items()})


def edge_timing_sweep(plan: JsbsimPlan, seed: int, work: str | Path, offsets_s: Sequence[float],
                      names: Sequence[str] = ("Cm_de", "Cm_q", "Cm_alpha")) -> list[tuple[float, dict, dict]]:
    """Noise-free flights of ``plan``'s first elevator 3-2-1-1 moved later by each offset (a fraction of the
    50 Hz log's sample interval): where its edges fall inside the sample interval, nothing else, changes.
    Returns ``(offset, relative errors, relative reported standard errors)`` per offset (truth window)."""
    elev = next(e for e in plan.excitations if "elevator" in e.surfaces and e.input == "3211")
    out = []
    for k, off in enumerate(offsets_s):
        moved = _noise_free(replace(plan, excitations=(replace(elev, start_s=elev.start_s + off),)))
        err, se = _truth_window_errors(moved, seed, Path(work), f"edge_sweep_{k}", "elevator", names)
        out.append((float(off), err, se))
    return out


def integration_step_check(plan: JsbsimPlan, seed: int, work: str | Path, sim_rates_hz: Sequence[float],
                           surface: str = "aileron+rudder",
                           names: Sequence[str] = ("Cl_p", "CY_beta")) -> list[tuple[float, dict]]:
    """Noise-free flights of ``plan`` at JSBSim integration rates ``sim_rates_hz``: relative errors of ``names``
    over the truth window of ``surface``. JSBSim's Euler steps make the state derivative respond to the
    state half a step late; what shrinks with the step is that, what stays is the estimator's or the model's."""
    out = []
    for hz in sim_rates_hz:
        err, _ = _truth_window_errors(_noise_free(replace(plan, sim_hz=float(hz))), seed, Path(work),
                                      f"sim_rate_{int(hz)}", surface, names)
        out.append((float(hz), err))
    return out
