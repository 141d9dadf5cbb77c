"""Write ``docs/new-aircraft.md``: the new-aircraft path run on JSBSim's J3Cub (and the c182 check), with the
figures those very commands produce.

``python -m durumi_fdi.validation.newac_report`` runs the page's shell commands (:data:`COMMANDS`, for the
J3Cub and again for the c182) in a work folder, then measures on their outputs: detection on the held-out
flights (:func:`durumi_fdi.jobs.evaluate.evaluate_files`, as ``durumi-fdi evaluate`` prints it), excitation
windows refused for feedback, and every elevator window's Cm_alpha, Cm_q, Cm_de against the truth of the
same window (:mod:`.jsbsim_window`) beside an rtpid-style baseline on the same windows
(:mod:`.rtpid_baseline`). About 4 minutes on one core (``--train/--heldout/--healthy`` shrink it).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[3]
DEFAULT_OUT = REPO / "docs" / "new-aircraft.md"
COMMAND = "python -m durumi_fdi.validation.newac_report"
PITCH = ("Cm_alpha", "Cm_q", "Cm_de")
#: The truths of a window (:func:`~durumi_fdi.validation.jsbsim_window.pitch_truth`): short and long names.
TRUTHS = {"time": "time", "band": "band", "time_u": "time +u"}
TRUTHS_LONG = {"time": "time-domain", "band": "same-band", "time_u": "time-domain with the airspeed term"}
CONDITION_NAMES = {"normal": "healthy", "elevator_half_stuck": "right elevator half stuck",
                   "elevator_loss": "elevator 30 % loss", "aileron_stuck": "left aileron stuck"}

#: The page's commands, run from the repository root; {model}, {key} (file names), {n...} (flight counts).
COMMANDS = """\
OUT=out/{key}
python -m durumi_fdi.validation.jsbsim_campaign --model {model} --out $OUT/flights \\
    --train {train} --heldout {heldout} --healthy {healthy}
durumi-fdi batch $OUT/flights/train --column-map docs/examples/jsbsim_{key}.toml \\
    --aircraft pipeline/aircraft/{key}_jsbsim.toml --stages segment,estimate -o $OUT/est
durumi-fdi reference build $OUT/est --labels $OUT/flights/train/labels.csv -o $OUT/ref.json
durumi-fdi batch $OUT/flights/heldout --column-map docs/examples/jsbsim_{key}.toml \\
    --aircraft pipeline/aircraft/{key}_jsbsim.toml --reference $OUT/ref.json -o $OUT/results
durumi-fdi evaluate $OUT/results --labels $OUT/flights/heldout/labels.csv --report $OUT/report
"""


#: The same reference on new held-out flights (another sensor-noise seed), after :data:`COMMANDS`.
RECHECK = """\
OUT=out/{key}
python -m durumi_fdi.validation.jsbsim_campaign --model {model} --out $OUT/recheck/flights \\
    --train 0 --heldout {heldout} --healthy {healthy} --seed {seed}
durumi-fdi batch $OUT/recheck/flights/heldout --column-map docs/examples/jsbsim_{key}.toml \\
    --aircraft pipeline/aircraft/{key}_jsbsim.toml --reference $OUT/ref.json -o $OUT/recheck/results
durumi-fdi evaluate $OUT/recheck/results --labels $OUT/recheck/flights/heldout/labels.csv
"""
#: Its first seed: never flown before the rule it checks (``min_drop`` of the thrust monitor) was set.
RECHECK_SEED = 3001


#: Reading one log of the campaign by hand (after :data:`COMMANDS`).
INSPECT = """\
OUT=out/{key}
durumi-fdi ingest $OUT/flights/train/normal_00.csv --column-map docs/examples/jsbsim_{key}.toml \\
    --aircraft pipeline/aircraft/{key}_jsbsim.toml -o $OUT/normal_00.mcap
durumi-fdi inspect $OUT/normal_00.mcap
"""


def inspect_commands(model: str) -> str:
    return INSPECT.format(key=model.lower())


def commands(model: str, train: int = 10, heldout: int = 5, healthy: int = 10) -> str:
    return COMMANDS.format(model=model, key=model.lower(), train=train, heldout=heldout, healthy=healthy)


def recheck_commands(model: str, heldout: int = 5, healthy: int = 10) -> str:
    return RECHECK.format(model=model, key=model.lower(), heldout=heldout, healthy=healthy, seed=RECHECK_SEED)


def recheck(out: Path, model: str, heldout: int = 5, healthy: int = 10) -> list[str]:
    """Run :data:`RECHECK` in ``out`` (the page's ``$OUT``, after :data:`COMMANDS`); its detection table."""
    from durumi_fdi.jobs.evaluate import evaluate_files

    run_commands(recheck_commands(model, heldout, healthy), out)
    ev = evaluate_files(sorted((out / "recheck" / "results").glob("*.mcap")), reference=out / "ref.json",
                        labels=out / "recheck" / "flights" / "heldout" / "labels.csv")
    return detection_lines(Analysis(model, ev))


def run_commands(script: str, out_dir: Path, cwd: Path = REPO) -> str:
    """Run the page's commands with ``OUT`` set to ``out_dir`` (bash, the running interpreter's scripts first on
    PATH); returns their combined output, raises ``RuntimeError`` with it when one fails."""
    lines = [f"OUT={out_dir}" if ln.startswith("OUT=") else ln for ln in script.splitlines()]
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    res = subprocess.run(["bash", "-e", "-c", "\n".join(lines)], cwd=cwd, env=env, capture_output=True, text=True)
    if res.returncode:
        raise RuntimeError(f"the page's commands failed ({res.returncode}):\n{res.stdout}\n{res.stderr}")
    return res.stdout + res.stderr


@dataclass
class WindowRow:
    """One elevator window: ours (value, se), the rtpid-style baseline, and the three truths."""

    condition: str
    coefficient: str
    ours: float
    se: float
    baseline: float
    truth_time: float
    truth_band: float
    truth_time_u: float
    speed: bool = False  # our fit of the window has the airspeed term


@dataclass
class Analysis:
    """Everything the page reports about one aircraft's campaign."""

    model: str
    evaluation: dict
    excitation_windows: int = 0
    feedback_refused: int = 0
    elevator_windows: int = 0
    elevator_ok: int = 0
    rows: list[WindowRow] = field(default_factory=list)
    reference_notes: list[str] = field(default_factory=list)
    not_ok: list[str] = field(default_factory=list)
    speed_term: list[str] = field(default_factory=list)
    speed_windows: int = 0
    csv_sample: str = ""
    noise_free: list[str] = field(default_factory=list)


def analyse(out: Path, model: str) -> Analysis:
    """Measure the campaign in ``out`` (the page's ``$OUT``) of JSBSim ``model``."""
    from durumi_fdi.estimate.models import Geometry
    from durumi_fdi.estimate.signals import extract
    from durumi_fdi.fdi.reference import load_reference
    from durumi_fdi.jobs.detect import flight_estimates
    from durumi_fdi.jobs.evaluate import evaluate_files
    from durumi_fdi.mcapio.read import read_flight
    from durumi_fdi.model.aircraft import load_aircraft
    from durumi_fdi.validation.jsbsim_window import pitch_truth
    from durumi_fdi.validation.rtpid_baseline import estimate_pitch

    key = model.lower()
    ev = evaluate_files(sorted((out / "results").glob("*.mcap")), reference=out / "ref.json",
                        labels=out / "flights" / "heldout" / "labels.csv")
    a = Analysis(model, ev, reference_notes=list(load_reference(out / "ref.json").notes))
    geo = Geometry.from_aircraft(load_aircraft(f"{key}_jsbsim"))
    for split, folder in (("train", "est"), ("heldout", "results")):
        for p in sorted((out / folder).glob("*.mcap")):
            flight = read_flight(p, attachments=False)
            cond = p.stem.rsplit("_", 1)[0]
            arrays = dict(np.load(out / "flights" / "truth" / split / f"{p.stem}.npz"))
            for e in flight_estimates(flight):
                if e.window.kind != "excitation":
                    continue
                a.excitation_windows += 1
                a.feedback_refused += int(not e.ok and "feedback" in e.reason)
                if "elevator" not in e.window.surface:
                    continue
                a.elevator_windows += 1
                if not e.ok:
                    a.not_ok.append(f"{split}/{p.stem}: {e.reason}")
                    continue
                a.elevator_ok += 1
                truth = pitch_truth(arrays, e.window.start_ns * 1e-9, e.window.end_ns * 1e-9)
                sig = extract(flight, e.window.start_ns, e.window.end_ns, geo.aileron_signs)
                base = estimate_pitch(sig.data, sig.dt, geo)
                a.speed_windows += "Cm_u" in e.values
                for c in PITCH:
                    a.rows.append(WindowRow(cond, c, e.values[c], e.stderr[c], base.values[c], truth["time"][c],
                                            truth["band"][c], truth["time_u"][c], "Cm_u" in e.values))
    a.speed_term = speed_term_table(out)
    a.csv_sample = csv_sample(out)
    a.noise_free = noise_free_check(model)
    return a


def _pct(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{100 * x:+.1f} %"


def _apct(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{100 * x:.1f} %"


def groups(a: Analysis):
    """``(condition, coefficient, columns)`` per condition and coefficient with windows; ``columns`` holds
    arrays ``ours``, ``se``, ``baseline`` and one per truth (:data:`TRUTHS`)."""
    for cond in CONDITION_NAMES:
        for c in PITCH:
            rs = [r for r in a.rows if r.condition == cond and r.coefficient == c]
            if rs:
                yield cond, c, {k: np.array([getattr(r, k) for r in rs])
                                for k in ("ours", "se", "baseline", *(f"truth_{t}" for t in TRUTHS))}


def estimation_table(a: Analysis) -> list[str]:
    """Per condition and coefficient: the truths, our mean error and ±2σ coverage against each, and the mean
    absolute error of ours and of the rtpid-style baseline against each."""
    names = " / ".join(TRUTHS.values())
    out = [f"| condition | coefficient | windows | truth of the window ({names}) | ours: mean error vs {names} | "
           f"ours: within ±2σ of {names} | mean reported σ | MAE ours / rtpid-style vs {names} |",
           "|---|---|---|---|---|---|---|---|"]
    for cond, c, g in groups(a):
        v, se, b = g["ours"], g["se"], g["baseline"]
        ts = [g[f"truth_{t}"] for t in TRUTHS]
        out.append(f"| {CONDITION_NAMES[cond]} | {c} | {len(v)} | " + " / ".join(f"{np.mean(t):.4g}" for t in ts)
                   + " | " + " / ".join(_pct(np.mean((v - t) / np.abs(t))) for t in ts)
                   + " | " + " / ".join(f"{100 * np.mean(np.abs(v - t) <= 2 * se):.0f} %" for t in ts)
                   + f" | {_apct(np.mean(se / np.abs(ts[0])))} | "
                   + " / ".join(f"{_apct(np.mean(np.abs(v - t) / np.abs(t)))} : "
                                f"{_apct(np.mean(np.abs(b - t) / np.abs(t)))}" for t in ts) + " |")
    return out


def detection_lines(a: Analysis) -> list[str]:
    s = a.evaluation["methods"]["detect"]
    by = s["by_condition"]
    faults = sum(v["flights"] for k, v in by.items() if k != "normal")
    detected = sum(v["fault"] for k, v in by.items() if k != "normal")
    normal = by.get("normal", {"flights": 0, "fault": 0, "normal": 0, "undetermined": 0})
    mae = s["stuck_angle_mae_deg"]
    return [
        "| held-out flights | faults detected | false alarms (healthy) | healthy flights \"normal\" | isolation "
        "(surface) | class (stuck / loss) | stuck-angle error |", "|---|---|---|---|---|---|---|",
        f"| {s['flights']} | {detected} of {faults} | {normal['fault']} of {normal['flights']} | {normal['normal']} of "
        f"{normal['flights']} | {_apct(s['isolation_accuracy'] or math.nan)} | "
        f"{_apct(s['class_accuracy'] or math.nan)} | "
        + ("—" if mae is None else f"{mae:.2f} deg mean, {s['stuck_angle_error_deg']['all']['max']:.2f} deg max "
           f"({s['stuck_angle_error_deg']['all']['n']} stuck surfaces)") + " |"]


def criteria(a: Analysis) -> list[str]:
    """The issue's must-show list, each with what was measured and whether it holds."""
    s = a.evaluation["methods"]["detect"]
    by = s["by_condition"]
    faults = sum(v["flights"] for k, v in by.items() if k != "normal")
    detected = sum(v["fault"] for k, v in by.items() if k != "normal")
    normal = by.get("normal", {"flights": 0, "fault": 0, "normal": 0})
    lines = []

    def line(ok: bool, text: str) -> None:
        lines.append(f"- {'met' if ok else '**not met**'}: {text}")

    line(detected >= faults - 1, f"faults detected: {detected} of {faults} (want at least {faults - 1})")
    line(normal["fault"] == 0, f"false alarms: {normal['fault']} of {normal['flights']} healthy flights")
    line(normal["normal"] == normal["flights"],
         f"healthy flights \"normal\": {normal['normal']} of {normal['flights']}")
    line(a.feedback_refused == 0, f"excitation windows refused for feedback: {a.feedback_refused} of "
                                  f"{a.excitation_windows}")
    for truth, what in TRUTHS_LONG.items():
        worst_err, worst_cov, beaten = 0.0, 1.0, []
        for cond, c, g in groups(a):
            v, se, b, t = g["ours"], g["se"], g["baseline"], g[f"truth_{truth}"]
            worst_err = max(worst_err, abs(float(np.mean((v - t) / np.abs(t)))))
            worst_cov = min(worst_cov, float(np.mean(np.abs(v - t) <= 2 * se)))
            if np.mean(np.abs(v - t)) >= np.mean(np.abs(b - t)):
                beaten.append(f"{CONDITION_NAMES[cond]} {c}")
        line(worst_err <= 0.05, f"mean error of Cm_alpha, Cm_q, Cm_de per condition against the {what} truth of "
                                f"the window: worst {100 * worst_err:.1f} % (want within 5 %)")
        line(worst_cov >= 0.9, f"±2σ covering the {what} truth: worst {100 * worst_cov:.0f} % of the windows "
                               f"(want at least 90 %)")
        line(not beaten, f"mean absolute error below the rtpid-style baseline's ({what} truth): "
                         + ("every condition and coefficient" if not beaten else "not for " + ", ".join(beaten)))
    return lines


def section(a: Analysis, title: str) -> list[str]:
    out = [f"### {title}", "", *detection_lines(a), "", f"Excitation windows: {a.excitation_windows} (training and "
           f"held-out), {a.feedback_refused} refused for feedback; elevator windows with coefficients: "
           f"{a.elevator_ok} of {a.elevator_windows}, {a.speed_windows} of them with the airspeed term (Cm_u).", ""]
    if a.not_ok:
        out += [f"- elevator window without coefficients: {n}" for n in a.not_ok[:5]] + [""]
    out += ["What the issue asked for, measured:", "", *criteria(a), "", *estimation_table(a), ""]
    trim_notes = [n for n in a.reference_notes if "trim table" in n]
    if trim_notes:
        out += [f"Reference: {trim_notes[0]}.", ""]
    return out


def speed_term_table(out: Path, condition: str = "normal") -> list[str]:
    """Markdown: the noise-free fits of the ``condition`` training flights' elevator windows (mean over the
    windows) over the samples, the band and each half of it, without and with an airspeed regressor."""
    from durumi_fdi.jobs.detect import flight_estimates
    from durumi_fdi.mcapio.read import read_flight
    from durumi_fdi.validation.jsbsim_window import pitch_fits

    fits: dict[tuple[bool, str], list[dict[str, float]]] = {}
    for p in sorted((out / "est").glob(f"{condition}_*.mcap")):
        arrays = dict(np.load(out / "flights" / "truth" / "train" / f"{p.stem}.npz"))
        for e in flight_estimates(read_flight(p, attachments=False)):
            if e.window.kind == "excitation" and "elevator" in e.window.surface:
                for speed in (False, True):
                    for k, v in pitch_fits(arrays, e.window.start_ns * 1e-9, e.window.end_ns * 1e-9, speed).items():
                        fits.setdefault((speed, k), []).append(v)
    out_rows = ["| model fitted (noise-free, exact moment) | over | " + " | ".join(PITCH) + " |",
                "|---|---|" + "---|" * len(PITCH)]
    where = {"time": "the samples", "band": "the estimator's band", "low": "its lower half", "high": "its upper half"}
    for (speed, k), vs in fits.items():
        model = "alpha, q, de + airspeed" if speed else "alpha, q, de (the estimator's)"
        out_rows.append(f"| {model} | {where[k]} | " + " | ".join(f"{np.mean([v[c] for v in vs]):.4g}" for c in PITCH)
                        + " |")
    return out_rows


def noise_free_check(model: str, seed: int = 1) -> list[str]:
    """Markdown: one healthy flight of the campaign flown without sensor noise, its elevator window estimated
    (segmenter window) and held against the fits of JSBSim's aerodynamic moment and of its total moment (with
    the propeller's), with and without the airspeed term: what the estimator gives when noise is out of the
    question."""
    from dataclasses import replace

    from durumi_fdi.validation.compare import compare_flight
    from durumi_fdi.validation.jsbsim_campaign import SPECS
    from durumi_fdi.validation.jsbsim_flight import AIRCRAFT_FILE, SensorNoise, fly, write_flight
    from durumi_fdi.validation.jsbsim_window import PROPERTIES, pitch_fits, truth_arrays
    from durumi_fdi.validation.jsbsim_xml import aircraft_xml, load_aero_model

    plan = replace(SPECS[model].plan(), noise=SensorNoise(0, 0, 0, 0, 0, 0, 0))
    f = fly(plan, seed, (*PROPERTIES, "moments/m-total-lbsft"))
    aero = load_aero_model(aircraft_xml(model))
    arr = truth_arrays(f.time_s, f.extra, f.clean["elevator_left"], aero.wing_area_ft2, aero.chord_ft)
    total = {**arr, "cm": f.extra["moments/m-total-lbsft"] / (f.extra["aero/qbar-psf"] * aero.wing_area_ft2
                                                              * aero.chord_ft)}
    rows = ["| noise-free flight | " + " | ".join(PITCH) + " |", "|---|" + "---|" * len(PITCH)]
    with tempfile.TemporaryDirectory() as tmp:
        csv, _ = write_flight(f, tmp, "clean")
        comp = compare_flight(csv, segmentation="segment", aircraft=AIRCRAFT_FILE[model])
    for e in comp.estimates:
        if e.window.kind == "excitation" and "elevator" in e.window.surface and e.ok:
            t0, t1 = e.window.start_ns * 1e-9, e.window.end_ns * 1e-9
            ta = pitch_fits(arr, t0, t1)["time"]
            speed = "Cm_u" in e.values
            rows.append(f"| estimate (reported σ){', with Cm_u' if speed else ''} | " + " | ".join(
                f"{e.values[c]:.4g} ({_apct(e.stderr[c] / abs(ta[c]))})" for c in PITCH) + " |")
            for what, moment, u in (("the aerodynamic moment", arr, False),
                                    ("the aerodynamic moment, with the airspeed term", arr, True),
                                    ("the total moment (with the propeller's), with the airspeed term", total, True)):
                t = pitch_fits(moment, t0, t1, u)["time"]
                rows.append(f"| error vs the fit of {what} | " + " | ".join(
                    _pct((e.values[c] - t[c]) / abs(t[c])) for c in PITCH) + " |")
            break
    return rows


def csv_sample(out: Path, columns: Sequence[str] = ("Time", "velocities/vt-fps", "aero/alpha-deg",
                                                    "accelerations/Nz", "fcs/elevator-cmd-norm"), rows: int = 2) -> str:
    """The first ``rows`` lines of the first healthy training log, ``columns`` only (``...`` between)."""
    lines = (out / "flights" / "train" / "normal_00.csv").read_text().splitlines()[:rows + 1]
    head = lines[0].split(",")
    idx = [i for i, h in enumerate(head) if h == "Time" or h.removeprefix("/fdm/jsbsim/") in columns]
    out_lines = []
    for ln in lines:
        cells = ln.split(",")
        out_lines.append(",...,".join(cells[i] if ln is lines[0] else f"{float(cells[i]):.5g}" for i in idx) + ",...")
    return "\n".join(out_lines)


TEMPLATE = (REPO / "src" / "durumi_fdi" / "validation" / "newac_page.md")


def write_page(j3: Analysis, c182: Analysis | None, out: Path, elapsed_s: float,
               counts: tuple[int, int, int], recheck_j3: Sequence[str] = ()) -> Path:
    """Fill the page template (``newac_page.md``) with the figures and write ``out``."""
    from durumi_fdi.mcapio.atomic import atomic_write_text

    text = TEMPLATE.read_text()
    text = text.replace("{{COMMAND}}", COMMAND).replace("{{ELAPSED}}", f"{elapsed_s:.0f}")
    text = text.replace("{{COMMANDS_J3CUB}}", commands("J3Cub", *counts).rstrip())
    text = text.replace("{{COMMANDS_C182}}", commands("c182", *counts).rstrip())
    text = text.replace("{{INSPECT_J3CUB}}", inspect_commands("J3Cub").rstrip())
    text = text.replace("{{RESULTS_J3CUB}}", "\n".join(section(j3, "J3Cub: held-out flights")).rstrip())
    text = text.replace("{{RECHECK_COMMANDS_J3CUB}}", recheck_commands("J3Cub", *counts[1:]).rstrip())
    text = text.replace("{{RECHECK_J3CUB}}", "\n".join(recheck_j3) or "(not run)")
    text = text.replace("{{SPEED_TERM}}", "\n".join(j3.speed_term))
    text = text.replace("{{CSV_SAMPLE}}", j3.csv_sample)
    text = text.replace("{{J3CUB_NOISE_FREE}}", "\n".join(j3.noise_free))
    text = text.replace("{{C182_SPEED_TERM}}", "\n".join(c182.speed_term) if c182 is not None else "(not run)")
    text = text.replace("{{C182_NOISE_FREE}}", "\n".join(c182.noise_free) if c182 is not None else "(not run)")
    text = text.replace("{{RESULTS_C182}}", "\n".join(section(c182, "c182: held-out flights")).rstrip()
                        if c182 is not None else "(not run)")
    atomic_write_text(out, text)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=COMMAND, description="Run docs/new-aircraft.md's commands on the J3Cub and "
                                 "the c182 and write the page with their figures.")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="page to write")
    ap.add_argument("--work", type=Path, default=None, help="work folder (default: a temporary one)")
    ap.add_argument("--train", type=int, default=10)
    ap.add_argument("--heldout", type=int, default=5)
    ap.add_argument("--healthy", type=int, default=10)
    ap.add_argument("--no-c182", action="store_true", help="skip the c182 check")
    a = ap.parse_args(argv)
    counts = (a.train, a.heldout, a.healthy)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        work = a.work or Path(tmp)
        results, rechecked = {}, []
        for model in ("J3Cub",) + (() if a.no_c182 else ("c182",)):
            out = work / model.lower()
            run_commands(commands(model, *counts), out)
            run_commands(inspect_commands(model), out)
            results[model] = analyse(out, model)
            if model == "J3Cub":
                rechecked = recheck(out, model, a.heldout, a.healthy)
            print(json.dumps({"model": model, "criteria": criteria(results[model])}, indent=1), file=sys.stderr)
        page = write_page(results["J3Cub"], results.get("c182"), a.out, time.perf_counter() - t0, counts,
                          rechecked)
    print(page)
    return 0


if __name__ == "__main__":
    sys.exit(main())
