"""Two faults at once on the validation-role pairs training keeps its streak margin over.

    python bench/two_faults.py [--json bench/results/two_faults.json]

The goal for two faults at once is "UNKNOWN or one of the pair, never one confident wrong
class". The per-class streak lengths keep a margin over the wrong-class streaks (more than
``1 / NEAR_MISS_STREAK`` times the longest seen, ``gt_fdi.training.episode_grid.
class_streaks``), and among the runs that margin is over are the validation two-fault runs
of ``scenarios/unknown/`` (suites ``validation-pairs`` and ``validation-pairs2``, the same
30 runs on two sets of seeds: f1 with f4 and f2 with f3 from the same sample, f1 with a
later torque-meter bias; each under the five profile kinds in two variants), where a class
outside the run's pair is the wrong one. This script
reports, for the shipped isolator on those runs:

* per pair: runs detected, runs ending UNKNOWN or on one of the pair, runs ending UNKNOWN,
  runs whose first name is another class;
* per class, the longest streak (as the rule counts it: detected samples in a row accepted
  with the class most probable at the commit level) a run builds for it while it is the
  wrong class (one outside the pair once the faults overlap;
  ``gt_fdi.training.episode_grid.wrong_streaks_by_run``, as training's margin counts it),
  anywhere in the run and before the run's name, with the run, where the streak ends, the
  run's first detected sample and its first name; beside the shipped length.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gt_fdi import UNKNOWN
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import (
    NEAR_MISS_STREAK,
    decide,
    record_runs,
    wrong_streaks_by_run,
)
from gt_fdi.training.isolator import prepare, shipped_isolator, training_scenarios

ROOT = project_root()
RESULT = ROOT / "bench" / "results" / "two_faults.json"
#: the pairs by their fault labels, as the block names them
PAIRS = {"compressor_contamination+fuel_actuator_friction": "f1 + f4 (same sample)",
         "thermocouple_drift+turbine_seal_damage": "f2 + f3 (same sample)",
         "compressor_contamination+qoc_bias": "f1, then a qoc bias at sample 1000"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    scheme, model, meta, cfg = shipped_isolator(models_dir())
    chosen = meta["extra"]["episode"]["chosen"]
    runs = prepare(scheme, training_scenarios()["pairs"], model.symptom_config)
    rec = record_runs(model, runs, cfg)
    pub, _, _ = decide(rec, cfg, model.faults)
    # the wrong-class streaks as training's margin counts them (a class outside the pair
    # once the faults overlap, any class before), anywhere and before the run's name
    longest = wrong_streaks_by_run(rec, cfg.commit)
    pending = np.zeros(rec.top.shape, bool)  # detected and published UNKNOWN: before a name
    for i, p in enumerate(pub):
        pending[i, :len(p)] = p == UNKNOWN
    before = wrong_streaks_by_run(rec, cfg.commit, pending)
    per_run = []
    for r, p, lw in zip(runs, pub, longest, strict=True):
        named = p[np.isin(p, model.faults)]
        per_run.append({"run": r.run.name, "pair": "+".join(r.run.scenario.fault_labels),
                        "allowed": list(r.presets), "detected": bool(r.detected.any()),
                        "first": int(named[0]) if named.size else UNKNOWN,
                        "last": int(named[-1]) if named.size else UNKNOWN,
                        "longest_outside": [int(k) for k in lw]})
    by_pair = {}
    for pair in PAIRS:
        v = [x for x in per_run if x["pair"] == pair]
        by_pair[pair] = {
            "runs": len(v), "detected": sum(x["detected"] for x in v),
            "ending_unknown_or_pair": sum(x["last"] in (UNKNOWN, *x["allowed"]) for x in v),
            "ending_unknown": sum(x["last"] == UNKNOWN for x in v),
            "first_another_class": sum(x["first"] not in (UNKNOWN, *x["allowed"])
                                       for x in v)}
    worst = longest.argmax(axis=0)
    runs_at = rec.runs(cfg.commit)
    where = []  # per class with a streak: its run, where it ends, first detection and name
    for c, i in enumerate(worst):
        if not longest[i, c]:
            where.append(None)
            continue
        named = np.flatnonzero(np.isin(pub[i], model.faults))
        where.append({"run": per_run[i]["run"],
                      "ends_at": int(np.argmax(np.where(rec.top[i] == c, runs_at[i], 0))),
                      "first_detected": int(np.flatnonzero(rec.detected[i])[0]),
                      "first_named": int(named[0]) if named.size else None})
    res = {"command": "python bench/two_faults.py", "episode": chosen,
           "margin": 1.0 / NEAR_MISS_STREAK, "runs": per_run, "by_pair": by_pair,
           "longest_outside": [int(k) for k in longest.max(axis=0)],
           "longest_outside_run": where,
           "longest_outside_before_name": [int(k) for k in before.max(axis=0)],
           "streak": [int(k) for k in cfg.streaks(len(model.faults))]}
    for pair, v in by_pair.items():
        print(f"{pair}: {v['runs']} runs, {v['detected']} detected; ending UNKNOWN or on one "
              f"of the pair {v['ending_unknown_or_pair']} (UNKNOWN {v['ending_unknown']}); "
              f"first named another class {v['first_another_class']}")
    print(f"longest streak outside the pair {res['longest_outside']} "
          f"({res['longest_outside_run']}), before a name "
          f"{res['longest_outside_before_name']}; shipped lengths {res['streak']}")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


def _classes(values: list[int]) -> str:
    return ", ".join(f"f{i + 1} {k}" for i, k in enumerate(values))


def two_faults_block(res: dict) -> str:
    """The docs/isolation.md block of this script's JSON."""
    runs = sum(v["runs"] for v in res["by_pair"].values())
    lines = [f"Measured by `{res['command']}` with the shipped isolator on the {runs} "
             "validation-role two-fault runs of `scenarios/unknown/` (suites "
             "`validation-pairs` and `validation-pairs2`) that training keeps its streak "
             "margin over:", "",
             "| pair | runs detected | ending UNKNOWN or on one of the pair | ending UNKNOWN "
             "| first named another class |", "|---|---|---|---|---|"]
    for pair, v in res["by_pair"].items():
        lines.append(f"| {PAIRS[pair]} | {v['detected']} of {v['runs']} | "
                     f"{v['ending_unknown_or_pair']} | {v['ending_unknown']} | "
                     f"{v['first_another_class']} |")
    worst = [f"f{c + 1} in `{w['run']}` (ending at sample {w['ends_at']}; the run first "
             f"detected at {w['first_detected']}, first named at {w['first_named']})"
             for c, w in enumerate(res["longest_outside_run"]) if w]
    lines += ["", "The longest streak at the commit level a run builds for a class that is "
              f"not one of its faults: {_classes(res['longest_outside'])} (before the run's "
              f"name: {_classes(res['longest_outside_before_name'])}; the longest: "
              f"{', '.join(worst) or 'none'}); the shipped streak lengths "
              f"{_classes(res['streak'])}."]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
