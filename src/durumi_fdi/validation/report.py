"""Write ``docs/validation-jsbsim.md``: the estimator against JSBSim's c172p, with the numbers measured.

Regenerate with ``python -m durumi_fdi.validation.report`` (about a minute per 10 flights on one core;
``--seeds`` and ``--out`` change the number of flights and the output file). Every number in the
document comes from this run; the prose around the tables only names the effects the tables measure.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

from durumi_fdi.model.aircraft import load_aircraft
from durumi_fdi.resources import pipeline_dir
from durumi_fdi.validation.compare import (
    COEFFICIENTS,
    PAPER_COEFFICIENTS,
    FlightComparison,
    SummaryRow,
    compare_flight,
    edge_timing_sweep,
    exact_moment_fit,
    integration_step_check,
    run_validation,
    scenarios,
    summarize,
)
from durumi_fdi.validation.jsbsim_flight import (
    AIRCRAFT_FILE,
    Autopilot,
    JsbsimPlan,
    SensorNoise,
    _new_fdm,
    fly,
    write_flight,
)
from durumi_fdi.validation.jsbsim_truth import (
    TrueDerivatives,
    check_against_jsbsim,
    local_derivatives,
    snapshot,
    true_derivatives_from_fdm,
)
from durumi_fdi.validation.jsbsim_xml import aircraft_xml, load_aero_model

DEFAULT_OUT = Path(__file__).resolve().parents[3] / "docs" / "validation-jsbsim.md"
COMMAND = "python -m durumi_fdi.validation.report"
#: Display value of each coefficient in the c172p XML (the constant or the table slope at trim).
XML_VALUES = {"CL_alpha": "5.333 (CLwbh slope 0–0.09 rad)", "CL_de": "0.43", "CL_q": "3.9", "CL_alphadot": "1.7",
              "Cm_alpha": "−1.8", "Cm_q": "−12.4", "Cm_alphadot": "−7.27", "Cm_de": "−1.122 × q̄_ind/q̄",
              "CY_beta": "−0.3926 (CYb table)", "Cl_beta": "−0.0923 (Clb table)", "Cl_p": "−0.484",
              "Cl_r": "0.0798–0.1869 (α table)", "Cl_da": "0.229", "Cl_dr": "0.0147", "Cn_beta": "0.0587 (Cnb table)",
              "Cn_r": "−0.0937", "Cn_dr": "−0.043 × q̄_ind/q̄", "Cn_p": "−0.0278", "Cn_da": "−0.0053",
              "CY_dr": "0.187", "CY_p": "−0.075…−0.145 (α table)", "CY_r": "0.214…0.267 (α table)"}


def _pct(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{100 * x:+.1f} %"


def _apct(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{100 * x:.1f} %"


def truth_table(plan: JsbsimPlan) -> tuple[list[str], list[str], TrueDerivatives, float]:
    """Markdown rows of the true derivatives at the plan's trim point, rows of their drift with α, the
    derivatives, and the worst disagreement of our XML evaluation with JSBSim's own outputs there."""
    fdm = _new_fdm(plan, 1)
    fdm.run_ic()
    fdm["propulsion/fuel_freeze"] = 1
    fdm["simulation/do_simple_trim"] = 1
    model = load_aero_model(aircraft_xml(plan.model))
    td = true_derivatives_from_fdm(fdm, model)
    check = max(check_against_jsbsim(fdm, model).values())
    rows = ["| coefficient | c172p XML | JSBSim truth about the c.g. | equivalent without α̇ |",
            "|---|---|---|---|"]
    for name in (*COEFFICIENTS, "CL_q", "CL_alphadot", "Cm_alphadot", "Cn_p", "Cn_da", "CY_dr"):
        rows.append(f"| {name} | {XML_VALUES.get(name, '')} | {td.values[name]:.4f} | {td.equivalent[name]:.4f} |")
    alphas = [0.0, 0.0175, td.trim["alpha"], 0.05, 0.07]
    local = local_derivatives(model, snapshot(fdm, model), alphas)
    drift = ["| α [deg] | CL_alpha | Cm_alpha | Cm_de | Cm_q | Cl_p |", "|---|---|---|---|---|---|"]
    for a, d in zip(alphas, local, strict=True):
        e = d.equivalent
        mark = " (trim)" if a == td.trim["alpha"] else ""
        drift.append(f"| {math.degrees(a):.2f}{mark} | {e['CL_alpha']:.4f} | {e['Cm_alpha']:.4f} | {e['Cm_de']:.4f} | "
                     f"{e['Cm_q']:.3f} | {e['Cl_p']:.4f} |")
    return rows, drift, td, check


def results_table(rows: Sequence[SummaryRow], scenario: str, segmentation: str) -> list[str]:
    out = ["| coefficient | from window | n | equivalent | median estimate | median error vs equivalent | vs true "
           "| max abs error | scatter (1σ) | mean reported σ | within ±2σ |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.scenario != scenario or r.segmentation != segmentation:
            continue
        bold = "**" if r.coefficient in PAPER_COEFFICIENTS else ""
        out.append(f"| {bold}{r.coefficient}{bold} | {r.window} | {r.n} | {r.equivalent:.4f} | "
                   f"{r.median_estimate:.4f} | "
                   f"{_pct(r.median_rel_equivalent)} | {_pct(r.median_rel_true)} | {_apct(r.max_abs_rel_equivalent)} | "
                   f"{_apct(r.scatter_rel)} | {_apct(r.mean_rel_stderr)} | {100 * r.coverage_2sigma:.0f} % |")
    return out


def headline(rows: Sequence[SummaryRow], scenario_names: Sequence[str]) -> list[str]:
    """Paper coefficients x scenarios: median error against the equivalent (worst), full chain."""
    out = ["| scenario | " + " | ".join(PAPER_COEFFICIENTS) + " |", "|---|" + "---|" * len(PAPER_COEFFICIENTS)]
    for scen in scenario_names:
        cells = []
        for name in PAPER_COEFFICIENTS:
            rs = [r for r in rows if r.scenario == scen and r.segmentation == "segment" and r.coefficient == name]
            best = max(rs, key=lambda r: r.n, default=None)  # the window kind most estimates came from
            cells.append("—" if best is None else
                         f"{_pct(best.median_rel_equivalent)} ({_apct(best.max_abs_rel_equivalent)})")
        out.append(f"| {scen} | " + " | ".join(cells) + " |")
    return out


def segmentation_lines(comps: Sequence[FlightComparison]) -> list[str]:
    out = ["| scenario | flights | truth excitation windows | missed by the segmenter | extra OK windows |",
           "|---|---|---|---|---|"]
    by: dict[str, list[FlightComparison]] = {}
    for c in comps:
        if c.segmentation == "segment":
            by.setdefault(c.scenario, []).append(c)
    for scen, cs in by.items():
        n_truth = sum(len({(w["start_s"], w["end_s"]) for w in c.truth_windows}) for c in cs)
        missed = [m for c in cs for m in c.missed]
        examples = f" (e.g. {missed[0]})" if missed else ""
        out.append(f"| {scen} | {len(cs)} | {n_truth} | {len(missed)}{examples} | {sum(c.unmatched for c in cs)} |")
    return out


def findings(rows: Sequence[SummaryRow], limit: float = 0.05) -> list[str]:
    """Coefficients whose median error exceeds ``limit`` or whose ±2σ coverage is below 80 %, with their
    coverage either way (a bias the reported σ covers is honest, one it does not is not)."""
    out = []
    for r in rows:
        if r.segmentation != "truth":
            continue
        bad_bias = abs(r.median_rel_equivalent) > limit
        bad_cov = r.coverage_2sigma < 0.8
        if bad_bias or bad_cov:
            what = f"median error {_pct(r.median_rel_equivalent)}, " if bad_bias else ""
            cover = f"only {100 * r.coverage_2sigma:.0f} %" if bad_cov else f"{100 * r.coverage_2sigma:.0f} %"
            out.append(f"- *{r.scenario}*, {r.coefficient} ({r.window} window): {what}{cover} of windows within "
                       f"±2σ (scatter {_apct(r.scatter_rel)}, reported σ {_apct(r.mean_rel_stderr)})"
                       + ("" if bad_cov else ": the reported σ covers it"))
    return out or [f"- none: every coefficient within {100 * limit:.0f} % and ±2σ coverage ≥ 80 %"]


def _cover(rows: dict[str, SummaryRow], names: Sequence[str]) -> str:
    """'Cm_de +16 % with 100 % of windows within ±2σ, ...' for the rows present."""
    return ", ".join(f"{k} ({_pct(rows[k].median_rel_equivalent)}) has {100 * rows[k].coverage_2sigma:.0f} % of its "
                     f"windows within ±2σ (reported σ {_apct(rows[k].mean_rel_stderr)})" for k in names if k in rows)


def _best(sweep: list[tuple[float, dict, dict]]) -> tuple[float, dict, dict]:
    return min(sweep, key=lambda r: abs(r[1]["Cm_de"]))


def _dropped_rudder(plan: JsbsimPlan, seed: int, work: Path) -> dict[str, float]:
    """The aileron window of one yaw-damper flight estimated with a still rudder dropped from the model (the
    estimator's old rule): what the damper's moment does to the yaw damping."""
    from durumi_fdi.estimate.params import load_params

    csv, _ = write_flight(fly(plan, seed), work, f"damper_dropped_{seed}")
    old_rule = replace(load_params(profile="flight_test"), input_floor_rad=1.0, max_corr=1.0)
    comp = compare_flight(csv, segmentation="truth", aircraft=AIRCRAFT_FILE.get(plan.model), estimate_params=old_rule)
    return {e.name: e.estimate for e in comp.errors if e.window == "aileron"}


def build(seeds: Sequence[int], work: Path) -> str:
    t0 = time.perf_counter()
    plans = scenarios()
    comps = run_validation(work, seeds, plans)
    rows = summarize(comps)
    base = plans["calm"]
    truth_rows, drift_rows, td, check = truth_table(base)
    trim = td.trim
    shift = {k: td.equivalent[k] - td.values[k] for k in ("Cm_q", "Cm_alpha", "CL_alpha")}
    diag = exact_moment_fit(plans["light turbulence"], seeds[0])
    diag_calm = exact_moment_fit(base, seeds[0])
    diag_3211 = exact_moment_fit(plans["calm, 3-2-1-1"], seeds[0])
    fold_err = {name: max(abs(d["inertial"][k] / d["equivalent"][k] - 1) for k in d["equivalent"] if k != "CY_beta")
                for name, d in (("multisine", diag_calm), ("3211", diag_3211))}
    ap = Autopilot()
    b_m = load_aircraft(AIRCRAFT_FILE[base.model]).b
    rate_gain = ap.k_r * 2 * trim["airspeed"] / b_m  # rudder per unit of r-hat
    damper = {k: td.equivalent[f"{k[:2]}_dr"] * rate_gain for k in ("Cn_r", "Cl_r")}
    damper_scen = "calm, 3-2-1-1, yaw damper on"
    seen = {r.coefficient: r for r in rows if r.scenario == damper_scen
            and r.segmentation == "truth" and r.window == "aileron"}
    follow = [e.fit["follow_dr"] for c in comps if c.scenario == damper_scen and c.segmentation == "truth"
              for e in c.estimates if e.window.surface == "aileron" and "follow_dr" in e.fit]
    dropped = _dropped_rudder(plans[damper_scen], seeds[0], work)
    offsets = [0.0025 * k for k in range(8)]
    sweep = edge_timing_sweep(plans["calm, 3-2-1-1"], seeds[0], work, offsets)
    steps = integration_step_check(base, seeds[0], work, (200.0, 1000.0))
    turb = {r.coefficient: r for r in rows if r.scenario == "light turbulence" and r.segmentation == "truth"}
    calm = {r.coefficient: r for r in rows if r.scenario == "calm" and r.segmentation == "truth"}
    cy_eq = diag_calm["equivalent"]["CY_beta"]
    cy_fit = (diag_calm["inertial"]["CY_beta"] - cy_eq) / abs(cy_eq)
    wall = time.perf_counter() - t0
    import jsbsim

    noise = SensorNoise()
    lines = [
        "# Validation of the estimator on JSBSim flights (Cessna 172P)",
        "",
        f"Generated by `{COMMAND} --seeds {len(seeds)}` ({len(comps) // 2} flights, {wall:.0f} s). "
        "Do not edit by hand: change the code and regenerate.",
        "",
        "Our estimator must be right on data it did not generate. JSBSim is an independent flight-dynamics "
        f"engine (version {jsbsim.__version__}); its shipped `c172p` model has table-driven aerodynamics, "
        "propeller wash on the tail, α̇ terms, a moment reference point away from the c.g., an engine "
        "with torque, p-factor and gyroscopic moments — none of which our simulator or the estimator's "
        "model shares.",
        "",
        "## Summary",
        "",
        "Median error of the paper's four coefficients against the JSBSim truth (α̇ folded in, see below), "
        "worst flight in brackets, full ingest → segment → estimate chain, "
        f"{len(seeds)} flights per scenario (Cl_p from the aileron window where there are several):",
        "",
        *headline(rows, list(plans)),
        "",
        "## How the flights are made",
        "",
        "`durumi_fdi.validation.jsbsim_flight` trims the c172p with JSBSim's own trim "
        f"(`simulation/do_simple_trim`) at {base.airspeed_kt:.0f} kt true airspeed, {base.altitude_ft:.0f} ft "
        "(clear of ground effect), fuel frozen; a gentle autopilot (pitch attitude and altitude on the "
        "elevator, wings level on the ailerons, a yaw damper) holds it and opens the loop of the axis being "
        "excited. Excitation: Schroeder-phased orthogonal multisines (0.1–1.5 Hz, 25 s) on the elevator "
        "(15–40 s, 2° peak), then on aileron and rudder together (55–80 s, 4° peak each, disjoint harmonics); "
        "or 3-2-1-1 inputs. Sensor noise (white, seeded): airspeed "
        f"{noise.airspeed} m/s, α/β {math.degrees(noise.angle_of_attack):.2f}°, rates "
        f"{math.degrees(noise.rate):.2f}°/s, specific force {noise.accel} m/s², attitude "
        f"{math.degrees(noise.attitude):.2f}°; 50 Hz log. Turbulence: JSBSim's MIL-F-8785C Dryden model "
        "(`turb-type` 3), *light* = probability-of-exceedance index 2, which includes the rotary gust "
        "components p_g, q_g, r_g. The log is our CSV raw log "
        "(`pipeline/aircraft/c172p_jsbsim.toml` gives mass, inertia and geometry read from the XML), "
        "with a truth sidecar.",
        "",
        "Flights: `python -m durumi_fdi.validation.jsbsim_flight --out DIR --flights N --seed S "
        "[--turbulence light] [--input 3211]`.",
        "",
        "## The truth",
        "",
        "`durumi_fdi.validation.jsbsim_truth` evaluates the aero functions of the XML outside JSBSim "
        f"(every function, force and moment agrees with JSBSim's own outputs at trim to {check:.0e} of "
        "its scale), moves forces and moments from the aerodynamic "
        "reference point to the real c.g. as JSBSim does, normalises with the freestream q̄, and takes "
        "central differences at the trim point. Trim: "
        f"α = {math.degrees(trim['alpha']):.2f}°, V = {trim['airspeed']:.2f} m/s, q̄ = {trim['qbar']:.0f} Pa, "
        f"elevator {math.degrees(trim['elevator']):.2f}°, q̄_ind/q̄ = {trim['qbar_induced_ratio']:.3f} "
        "(propeller wash on the tail).",
        "",
        "The estimator's models have no α̇ regressor, so they identify the α̇ terms folded into q, α and "
        "δe through the short-period kinematics (*equivalent* column; for the c172p "
        f"Cm_α̇ = {td.values['Cm_alphadot']:.2f} moves Cm_q by {shift['Cm_q']:+.2f} and Cm_α by "
        f"{shift['Cm_alpha']:+.3f}, C_Lα̇ moves CL_α by {shift['CL_alpha']:+.3f}). "
        "The errors below are against the equivalent values; "
        "the error against the aircraft's own derivatives is shown beside them.",
        "",
        *truth_rows,
        "",
        f"Notes at this trim point: {'; '.join(td.notes) or 'none'}.",
        "",
        "The derivatives are local slopes: how far they drift over the α a manoeuvre sweeps (equivalent "
        "values, everything but α at trim; the drag table's curvature acts through the 0.55 m height of the "
        "aerodynamic reference point above the c.g.):",
        "",
        *drift_rows,
        "",
        "## Results",
        "",
        f"{len(seeds)} seeds per scenario. *truth windows* = estimated over the sidecar's excitation "
        "windows (isolates the estimator); *segmenter windows* = the full ingest → segment → estimate chain. "
        "Errors are relative to |equivalent|; *scatter* is the standard deviation of the estimates across "
        "flights, to be compared with the mean reported standard error. The paper's four coefficients are "
        "in bold.",
        "",
    ]
    for scen in plans:
        for seg, title in (("truth", "truth windows"), ("segment", "segmenter windows")):
            lines += [f"### {scen} — {title}", "", *results_table(rows, scen, seg), ""]
    lines += ["### Segmentation", "", *segmentation_lines(comps), ""]
    lines += [
        "## Where the estimator loses",
        "",
        "Coefficients off by more than 5 % (median, truth windows) or with under 80 % of the windows "
        "inside ±2σ:",
        "",
        *findings(rows),
        "",
        "### What the data hold, and the rotary gusts the gyros cannot see",
        "",
        "JSBSim's damping terms act on the rates relative to the air (`velocities/q-aero-rad_sec` = "
        "q − q_g), the gyros measure inertial rates. A least-squares fit of JSBSim's exact aerodynamic moment "
        "(no estimator, no sensor noise; one flight each) on the states shows what that costs:",
        "",
        "| regressor rates | Cm_alpha | Cm_q | Cm_de | Cl_p | Cl_da |",
        "|---|---|---|---|---|---|",
    ]
    for label, d in (("calm air, multisine (both rates equal)", diag_calm["inertial"]),
                     ("calm air, 3-2-1-1", diag_3211["inertial"]),
                     ("light turbulence, inertial (gyros)", diag["inertial"]),
                     ("light turbulence, relative to the air", diag["air"]),
                     ("truth (equivalent)", diag["equivalent"])):
        lines.append(f"| {label} | {d['Cm_alpha']:.3f} | {d['Cm_q']:.2f} | {d['Cm_de']:.3f} | {d['Cl_p']:.3f} | "
                     f"{d['Cl_da']:.3f} |")
    lines += [
        "",
        "The calm-air rows check the *equivalent* (α̇-folded) truth itself: a model without α̇ fitted to "
        f"JSBSim's exact moments lands within {100 * fold_err['multisine']:.1f} % of it over the multisine "
        f"windows and within {100 * fold_err['3211']:.1f} % over the 3-2-1-1 windows. In turbulence, with the "
        "air-relative rates the fit recovers the truth; with the inertial rates the damping and control "
        "derivatives shrink. The estimator, which can only use the gyros, inherits that bias, and it falls "
        "as the excitation grows (compare the 1.5× amplitude scenario); without a measurement of the gusts "
        "no equation-error fit removes it. What the estimator does is notice it: process noise biases the "
        "low and the high half of the frequency band differently, and when the two halves' estimates "
        "disagree beyond their standard errors, the band-consistency check widens the standard errors by "
        "√(χ²/k) (`estimate/equation.py`). In light turbulence "
        + _cover(turb, ("Cm_de", "Cm_q", "Cl_p")) + ". The roll equation's halves disagree less than "
        "the pitch equation's, so treat roll damping from a turbulent flight as biased towards zero by up to "
        "the amount above even where its σ looks small.",
        "",
        "### Stepped inputs: where an edge falls inside the sample interval",
        "",
        "The 3-2-1-1 biases of Cm_de and Cm_q are neither noise (the scatter across flights is small) nor "
        "the model (the exact-moment fit above gets close). They come from the input's timing. The "
        "finite Fourier transform treats the logged elevator as linear between samples, i.e. puts each edge "
        "in the middle of the 20 ms interval in which the log shows it; JSBSim moves the surface at one of "
        "its own 5 ms steps, and with this schedule the edges fall 5 ms after or 10 ms before that middle. "
        "Below the short period α, q and δe are nearly collinear and the estimates follow the input's timing "
        "at about 0.7 % of Cm_de per millisecond. Moving the same noise-free 3-2-1-1 later by fractions of "
        "the sample interval changes nothing but where its edges fall:",
        "",
        "| 3-2-1-1 moved by | Cm_de | Cm_q | Cm_alpha | reported σ of Cm_de |",
        "|---|---|---|---|---|",
        *[f"| {1000 * off:.1f} ms | {_pct(err['Cm_de'])} | {_pct(err['Cm_q'])} | {_pct(err['Cm_alpha'])} | "
          f"{_apct(se['Cm_de'])} |" for off, err, se in sweep],
        "",
        f"With the edges at the middle of their intervals ({1000 * _best(sweep)[0]:.1f} ms) the estimator is "
        f"right to {_apct(abs(_best(sweep)[1]['Cm_de']))} on Cm_de. The log does not say where inside its "
        "interval an edge was, so this cannot be corrected; it is an uncertainty, and the estimator reports "
        "it: the edges' timing (uniform over the sample interval, shared by the edges of one input) enters "
        "the covariance (`estimate/timing.py`). Across the sweep Cm_de scatters by "
        f"{_apct(statistics.pstdev(e['Cm_de'] for _, e, _ in sweep))} and the reported σ is "
        f"{_apct(statistics.mean(se['Cm_de'] for _, _, se in sweep))} (noise-free). All the seeds of the "
        "3-2-1-1 scenarios put their edges at the same places, so in the tables above this error is common "
        "to every flight: a bias across seeds, inside the reported σ. Smooth inputs (the multisines) have "
        "no edges and keep their σ.",
        "",
        "### Calm-air roll damping and side force",
        "",
        "Two calm-air figures the reported σ is tight around are not the estimator's: "
        f"Cl_p's {_pct(calm['Cl_p'].median_rel_equivalent) if 'Cl_p' in calm else '—'} is JSBSim's "
        "integration (its Euler steps make the state derivative respond to the state half a step late, "
        "which equation error reads as extra damping): the same noise-free flight gives "
        + ", ".join(f"Cl_p {_pct(err['Cl_p'])} at {hz:.0f} Hz" for hz, err in steps) + ". "
        f"CY_beta's {_pct(calm['CY_beta'].median_rel_equivalent) if 'CY_beta' in calm else '—'} is in the "
        "data: the exact side-force fit of JSBSim's own aerodynamic force over the same window gives "
        f"{_pct(cy_fit)} (the best linear "
        "slope over the manoeuvre's β is not the tables' slope at trim). A model error that every part of the "
        "band shares is invisible to the band-consistency check, so σ does not cover it.",
        "",
        "### A yaw damper left on",
        "",
        "In the *yaw damper on* scenario the damper (δr = δr_trim + "
        f"{ap.k_r} r) keeps moving the rudder during the aileron 3-2-1-1, below the estimator's excitation "
        "threshold. Dropping δr for that (what the estimator used to do) puts the rudder's moment, "
        f"proportional to r, on the yaw damping: expected shift Cn_dr · {ap.k_r} · 2V/b = {damper['Cn_r']:+.4f}"
        f" (Cl_r: {damper['Cl_r']:+.4f})"
        + (f"; with δr dropped, Cn_r comes out {dropped['Cn_r']:.4f} against {td.equivalent['Cn_r']:.4f} "
           f"(seed {seeds[0]})" if "Cn_r" in dropped else "")
        + ". The estimator now keeps a control input that moves as a regressor even when it is not "
        "excited. Here the rudder follows the yaw rate outright"
        + (f" (|r| = {statistics.median(follow):.4f} in band)" if follow else "")
        + ", so no fit can tell Cn_r from Cn_dr: the rudder's column carries both effects and Cn_r, Cn_dr, "
        "Cl_r, Cl_dr, CY_r, CY_dr are not reported from this window; the reason says why. The other "
        "derivatives stay: in the aileron window "
        + ", ".join(f"{k} {_pct(seen[k].median_rel_equivalent)} ({100 * seen[k].coverage_2sigma:.0f} % within "
                    f"±2σ)" for k in ("Cl_p", "Cl_da", "Cn_beta") if k in seen)
        + (". Cn_r: not reported." if "Cn_r" not in seen else f". Cn_r: {_pct(seen['Cn_r'].median_rel_equivalent)}.")
        + " Cl_beta's bias in the aileron 3-2-1-1 windows (both 3-2-1-1 scenarios) is not explained yet.",
        "",
        "### Other known limits",
        "",
        "- Thrust is not in the lift equation: T sin α enters the measured C_L and adds C_T = "
        f"{trim['thrust_coefficient']:.4f} to CL_alpha "
        f"({100 * trim['thrust_coefficient'] / td.equivalent['CL_alpha']:.1f} % of it).",
        "- Propeller moments (p-factor, torque, gyroscopic coupling) and the propeller-wash dependence of "
        "Cm_δe and Cn_δr on airspeed are in the flight but in neither the truth derivatives nor the model.",
        "- The tables are piecewise linear; the flights keep α inside the 0–0.09 rad segment of CLwbh "
        "(the 3-2-1-1 elevator input touches 0 rad, where the slope changes by 2 %).",
        "- The c172p's tiny Ixy, Iyz (pilot left of the centreline) are not in our models.",
        "",
        "## Regenerate",
        "",
        "```",
        f"{COMMAND}            # writes docs/validation-jsbsim.md",
        f"{COMMAND} --seeds 3  # quicker",
        "```",
        "",
        f"Aircraft file: `{(pipeline_dir() / 'aircraft' / 'c172p_jsbsim.toml').name}`; tests: "
        "`tests/validation/`.",
        "",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="flights per scenario (seeds 1..N)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="markdown file to write")
    ap.add_argument("--work", type=Path, default=None, help="folder for the flight logs (default: temporary)")
    args = ap.parse_args(argv)
    seeds = list(range(1, args.seeds + 1))
    if args.work is not None:
        text = build(seeds, args.work)
    else:
        with tempfile.TemporaryDirectory() as d:
            text = build(seeds, Path(d))
    from durumi_fdi.mcapio.atomic import atomic_write_text

    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out, text)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
