"""The isolator training's episode grid: one recursion per window against one per setting.

    python bench/bench_episode_grid.py [--repeats 3] [--max-runs N]

On the validation runs (``scenarios/isolation/validation*``, the validation-role library
faults) and the band rule's chance alarms on their fault-free runs, with the shipped isolator
and its reject levels, every window, ``min_samples`` and ``commit`` of the training grid is
scored two ways in the same process, alternately:

* baseline: the recursion stepped once per setting (``score_runs``, as the grid did before);
* grid: the recursion recorded once per window and every setting decided from the record
  (``gt_fdi.training.episode_grid.score_settings``, what ``choose_episode`` runs).

Prints each way's wall time per repeat, the medians and their ratio, and whether every
setting's scores are identical both ways (the bench fails if not).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import WINDOWS, score_runs, score_settings, settings
from gt_fdi.training.isolator import (
    ISOLATOR_FILE,
    SAME_SIGNATURE,
    VALIDATION_DIRS,
    gate_scheme,
    load_suite,
    prepare,
    stand_in_alarms,
)

ROOT = project_root()


def per_setting(model, val, stand_in, ev, ef) -> list[tuple[dict, dict]]:
    return [(score_runs(model, val, cfg, ev), score_runs(model, stand_in, cfg, ef))
            for cfg in settings()]


def per_window(model, val, stand_in, ev, ef) -> list[tuple[dict, dict]]:
    return [(s, fa) for _, s, fa in score_settings(model, val, stand_in, ev, ef)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--max-runs", type=int, default=None, help="first N validation runs")
    ap.add_argument("--model-dir", default=str(models_dir()))
    args = ap.parse_args()
    scheme = gate_scheme(args.model_dir)
    model, _ = load_direction_model(Path(args.model_dir) / ISOLATOR_FILE)
    va = [s for d in VALIDATION_DIRS for s in load_suite(ROOT / d)][: args.max_runs]
    lib = [s for s in load_suite(ROOT / "scenarios" / "unknown", role="validation")
           if not set(s.fault_labels) & set(SAME_SIGNATURE)]
    val = prepare(scheme, va + lib, model.symptom_config)
    stand_in = stand_in_alarms(scheme, val)
    ev = [model.evaluate(r.symptoms) for r in val]
    ef = [model.evaluate(r.symptoms) for r in stand_in]
    n = len(settings())
    print(f"{len(val)} validation runs, {len(stand_in)} stand-in alarm runs, {n} settings "
          f"(windows {WINDOWS}); shipped isolator, its reject levels")
    times: dict[str, list[float]] = {"baseline": [], "grid": []}
    same = True
    for i in range(args.repeats):
        t0 = time.perf_counter()
        a = per_setting(model, val, stand_in, ev, ef)
        t1 = time.perf_counter()
        b = per_window(model, val, stand_in, ev, ef)
        t2 = time.perf_counter()
        times["baseline"].append(t1 - t0)
        times["grid"].append(t2 - t1)
        same &= a == b
        print(f"repeat {i + 1}: baseline {t1 - t0:.1f} s, grid {t2 - t1:.1f} s")
    mb, mg = statistics.median(times["baseline"]), statistics.median(times["grid"])
    print(f"median: baseline {mb:.1f} s ({mb / n:.2f} s per setting), grid {mg:.1f} s "
          f"({mg / n:.2f} s per setting); baseline / grid = {mb / mg:.1f}x")
    print("every setting's scores identical both ways:", "yes" if same else "NO")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
