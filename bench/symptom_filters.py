"""Symptom filter time constants of the default isolator, compared on validation runs.

    python bench/symptom_filters.py [--jobs 2] [--json bench/results/symptom_filters.json]

The isolator's symptoms are first-order low-pass filters of the normalised residuals: the
signed change (time constant ``tau_signed``) and the dynamic energy (``tau_energy``,
``gt_fdi.isolate.symptoms``). A faster filter shows a change sooner but noisier, and the
evidence floor, set on fault-free alarms, rises with the noise; a slower one is quieter but
lags the fault. The dynamic energy is measured about the fault-free value (an offset raises it
too) or about the signed change (only a change the signed change does not follow: of
variance, not of mean; ``SymptomConfig.energy_about``); settings about the fault-free value
carry the variance-share and lag-correlation checks of the shipped isolator, which need that
energy, and settings about the signed change go without them. For every setting of
:data:`CANDIDATES` this script recomputes the symptoms
of the same training, validation and validation library-fault runs and refits the whole
default isolator on them (patterns, calibration, rejection, the episode grid and the
per-class streaks: ``gt_fdi.training.isolator.fit_isolator``), then reports the figures of
the setting each fit chose by the episode rule (``gt_fdi.training.episode_grid.rank``:
wrong final classes plus false-alarm samples named, detected runs not ending right, near
misses, worst-suite accuracy). The shipped setting (``models/isolator.json``) is one of them,
so the baseline is in the same run. No test run is read. Each fit takes minutes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from gt_fdi import NONE
from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolate.symptoms import SymptomConfig
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import rank, score_runs, streak_words
from gt_fdi.training.isolator import (
    ISOLATOR_FILE,
    fit_prepared,
    gate_scheme,
    prepare,
    trained_noise_gain,
    training_scenarios,
)

ROOT = project_root()
sys.path.insert(0, str(ROOT / "bench"))
from parity_channel import gain_sentence  # noqa: E402 - bench/ on sys.path

RESULT = ROOT / "bench" / "results" / "symptom_filters.json"
#: (tau_signed, tau_energy) pairs in seconds: the filters' defaults (2, 5), faster and slower
#: ones (fixed, whichever of them is shipped)
TIME_CONSTANTS = ((1.0, 2.5), (1.5, 5.0), (2.0, 5.0), (3.0, 5.0), (2.0, 7.5))
#: (tau_signed, tau_energy, energy_about): every pair with the energy about normal, and the
#: defaults with the energy about the signed change
CANDIDATES = tuple((*t, "normal") for t in TIME_CONSTANTS) + ((2.0, 5.0, "signed"),)
KEYS = ("final_wrong", "false_alarm_named", "stand_in_alarm_named", "detected_runs",
        "final_right", "near_misses", "worst_suite_accuracy")


def setting(cfg: SymptomConfig | dict) -> list:
    """``[tau_signed, tau_energy, energy_about]`` of a symptom config or a result row."""
    d = cfg if isinstance(cfg, dict) else cfg.to_dict()
    return [d["tau_signed"], d["tau_energy"], d.get("energy_about", "normal")]


def fit_one(cand: tuple[float, float, str]) -> dict:
    """Refit the isolator at ``cand`` and score its chosen setting on the validation runs."""
    t0 = time.perf_counter()
    scheme = gate_scheme(models_dir())
    # the sample checks need the energies about normal: the signed variant goes without them
    about_normal = cand[2] == "normal"
    cfg = SymptomConfig(tau_signed=cand[0], tau_energy=cand[1], energy_about=cand[2],
                        variance_share=about_normal, lag_correlation=about_normal)
    # the scenarios of gt-fdi train --isolator-only, their symptoms filtered by cfg
    runs = {k: prepare(scheme, v, cfg) for k, v in training_scenarios().items()}
    gain = trained_noise_gain(models_dir())  # the shipped fit's noise widening
    model, rec = fit_prepared(scheme, runs, symptom_config=cfg, noise_gain=gain)
    ep = rec["episode"]
    chosen = EpisodeConfig(**ep["chosen"])
    if ep["class_streaks"] is not None:
        row = next(r for r in ep["class_streaks"]["tried"]
                   if r["streak"] == ep["class_streaks"]["chosen"])
    else:
        row = min(ep["grid"], key=rank)
    scored = score_runs(model, runs["val"] + runs["unknown"], chosen)
    acc = {}
    for f in model.faults:
        rr = [p for p in scored["runs"] if p["fault"] == f]
        acc[str(f)] = round(sum(p["named_right"] for p in rr)
                            / max(sum(p["present_detected"] for p in rr), 1), 4)
    return {"tau_signed": cand[0], "tau_energy": cand[1], "energy_about": cand[2],
            "noise_gain": gain, "episode": ep["chosen"],
            "class_weight": model.class_weight, "min_norm": round(model.min_norm, 4),
            "max_distance": round(model.max_distance, 4),
            "direction_sample_accuracy": rec["comparison"]["nearest_signature_direction"][
                "validation_accuracy"],
            **{k: row[k] for k in KEYS}, "accuracy": acc,
            "longest_wrong_streak": None if ep["class_streaks"] is None else {
                k: dict(zip(map(str, model.faults), v, strict=True))
                for k, v in ep["class_streaks"]["longest_wrong_by"].items()},
            "fault_free_runs": sum(r.code == NONE for r in runs["val"]),
            "seconds": round(time.perf_counter() - t0)}


def best(rows: list[dict]) -> dict:
    """The row the episode rule puts first."""
    return min(rows, key=rank)


def filters_block(res: dict) -> str:
    """The comparison as a markdown block (from bench/results/symptom_filters.json)."""
    rows = res["rows"]
    top = best(rows)
    out = [f"Measured by `{res['command']}` on the validation runs only (the training, "
           f"validation and validation library-fault runs of `gt-fdi train --isolator-only`); "
           "each row is a whole refit of the default isolator with its symptoms recomputed at "
           "those settings, at the setting that fit chose:"
           + gain_sentence({r.get("noise_gain") for r in rows}), "",
           "| tau signed, energy [s] | energy about | wrong final classes | "
           "false-alarm samples named | detected runs not ending right | near misses | "
           "worst-suite accuracy | f1 / f2 / f3 / f4 accuracy | "
           "per-sample accuracy of the directions | chosen episode |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    about = {"normal": "the fault-free value", "signed": "the signed change"}
    for r in rows:
        mark = " (shipped)" if setting(r) == res["shipped"] else ""
        ep = r["episode"]
        streak = "off" if ep["streak"] is None else (
            ", ".join(streak_words(ep["streak"], ep["window"]))
            if isinstance(ep["streak"], list)
            else str(ep["streak"]))
        least = ep["min_samples"] if ep["min_samples"] is not None else "the window"
        out.append(
            f"| {r['tau_signed']:g}, {r['tau_energy']:g}{mark} | {about[setting(r)[2]]} | "
            f"{r['final_wrong']} | "
            f"{r['false_alarm_named'] + r['stand_in_alarm_named']} | "
            f"{r['detected_runs'] - r['final_right']} of {r['detected_runs']} | "
            f"{r['near_misses']} | {100 * r['worst_suite_accuracy']:.2f} % | "
            + " / ".join(f"{100 * a:.2f}" for a in r["accuracy"].values()) + " % | "
            f"{100 * r['direction_sample_accuracy']:.2f} % | window {ep['window']}, commit "
            f"{ep['commit']:g}, min samples {least}, streak {streak} |")
    kinds = {"validation": "the validation runs (fault, library-fault and fault-free)",
             "stand_in": "the band rule's chance alarms",
             "alarms": "the detector's false alarms at looser budgets",
             "pairs": "the validation two-fault runs (a class outside the pair)"}
    streaks = [r for r in rows if r.get("longest_wrong_streak")
               and (r is top or setting(r)[2] != setting(top)[2])]
    if streaks:
        out += ["", "The longest streak each kind of validation run builds for a class while it "
                "is the wrong one (f1, f2, f3, f4; the margin of the per-class streak lengths "
                "rests on the longest):", ""]
        for r in streaks:
            out.append(f"- {r['tau_signed']:g} s, {r['tau_energy']:g} s, the energy about "
                       f"{about[setting(r)[2]]}: " + "; ".join(
                           f"{kinds.get(k, k)} {', '.join(map(str, v.values()))}"
                           for k, v in r["longest_wrong_streak"].items()))
    out += ["", f"First by the episode rule: {top['tau_signed']:g} s, {top['tau_energy']:g} s, "
            f"the energy about {about[setting(top)[2]]}"
            + (" (the shipped setting)." if setting(top) == res["shipped"]
               else " (not the shipped setting).")]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    ap.add_argument("--jobs", type=int, default=1, help="fits run in parallel")
    ap.add_argument("--relabel", action="store_true", help="refit nothing: mark the setting "
                    "of the shipped models/isolator.json in the JSON's rows (after a retrain "
                    "at one of them)")
    args = ap.parse_args(argv)
    sc = load_direction_model(models_dir() / ISOLATOR_FILE)[0].symptom_config
    if args.relabel:
        res = json.loads(Path(args.json).read_text())
        res["shipped"] = setting(sc) if sc else None
        Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
        print(filters_block(res))
        return 0
    with ProcessPoolExecutor(max_workers=max(args.jobs, 1)) as pool:
        rows = list(pool.map(fit_one, CANDIDATES))
    res = {"command": "python bench/symptom_filters.py", "rows": rows,
           "shipped": setting(sc) if sc else None}
    for r in rows:
        print(f"tau {r['tau_signed']:g}, {r['tau_energy']:g}, about {setting(r)[2]}: rank "
              f"{rank(r)}, accuracy {r['accuracy']}, episode {r['episode']}, {r['seconds']} s")
    print(filters_block(res))
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
