"""Abrupt faults on validation-role runs no training step reads: the first name of each run.

    python bench/abrupt_faults.py [--json bench/results/abrupt_faults.json]

An abrupt change shows first as a transient whose symptom direction need not be the fault's:
early in an abrupt f1 episode the evidence can lean to f3, and a short f3 streak names that
lean (docs/isolation.md, "Data"). ``scenarios/isolation/validation3`` gives training abrupt
runs to choose the episode settings on; this script builds others in memory (f1, f3, and f1
with f4 from the same sample, at 0.5, 1 and 1.5 times nominal under a random, a steps and a
ramps profile, inception 400; seeds 48000 + i, used nowhere else; not written to scenarios/)
and reports, for the shipped isolator, the first class each run names and whether it is one
of the run's faults (UNKNOWN to the end counts as not named).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from gt_fdi import FAULT_LABELS, UNKNOWN
from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.paths import models_dir, project_root
from gt_fdi.scenario import Scenario
from gt_fdi.training.episode_grid import published
from gt_fdi.training.isolator import ISOLATOR_FILE, gate_scheme, prepare

ROOT = project_root()
RESULT = ROOT / "bench" / "results" / "abrupt_faults.json"
PROFILES = ("random", "steps", "ramps")
SIZES = (0.5, 1.0, 1.5)
#: run kind -> the faults (all from sample INCEPTION, abrupt) and the classes a name may be
KINDS = {"f1": ((1,), (1,)), "f3": ((3,), (3,)), "f1_f4": ((1, 4), (1, 4))}
INCEPTION, DURATION = 400, 1500


def abrupt_runs() -> list[tuple[Scenario, str, tuple[int, ...]]]:
    """Validation-role abrupt scenarios (in memory), their kind and the classes each may be
    named."""
    sys.path.insert(0, str(ROOT / "scenarios"))
    from generate_suites import _profiles  # noqa: PLC0415 - scenarios/ is not a package

    out, i = [], 0
    for prof in PROFILES:
        for size in SIZES:
            for kind, (faults, ok) in KINDS.items():
                seed = 48000 + i
                i += 1
                out.append((Scenario.from_dict({
                    "name": f"val_abrupt_{kind}_{prof}_{size:g}", "seed": seed,
                    "duration": DURATION, "role": "validation", "suite": "abrupt-faults",
                    "noise": {"enabled": True}, "profile": _profiles(seed, DURATION, 0)[prof],
                    "faults": [{"type": f"f{f}", "size": size if f != 4 else 1.0,
                                "inception": INCEPTION, "ramp": 0} for f in faults]}),
                            kind, ok))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    model, meta = load_direction_model(models_dir() / ISOLATOR_FILE)
    cfg = EpisodeConfig(**meta["extra"]["episode"]["chosen"])
    built = abrupt_runs()
    runs = prepare(gate_scheme(models_dir()), [s for s, _, _ in built], model.symptom_config)
    per_run = []
    for r, p, (_, _, ok) in zip(runs, published(model, runs, cfg), built, strict=True):
        named = p[np.isin(p, model.faults)]
        first = int(named[0]) if named.size else UNKNOWN
        per_run.append({"run": r.run.name, "first": first, "last": int(named[-1]) if
                        named.size else UNKNOWN, "detected": bool(r.detected.any()),
                        "right": first in ok})
    kinds = {k: [x for x, (_, kind, _) in zip(per_run, built, strict=True) if kind == k]
             for k in KINDS}
    res = {"command": "python bench/abrupt_faults.py", "episode": meta["extra"]["episode"][
        "chosen"], "runs": per_run,
           "by_kind": {k: {"runs": len(v), "detected": sum(x["detected"] for x in v),
                           "first_name_right": sum(x["right"] for x in v),
                           "unknown_to_the_end": sum(x["first"] == UNKNOWN for x in v),
                           "named_another_class": sum(x["first"] not in (UNKNOWN, *KINDS[k][1])
                                                      for x in v)}
                       for k, v in kinds.items()}}
    for k, v in res["by_kind"].items():
        print(f"abrupt {k}: {v['runs']} runs, {v['detected']} detected; first name right "
              f"{v['first_name_right']}, UNKNOWN to the end {v['unknown_to_the_end']}, another "
              f"class first {v['named_another_class']}")
    for x in per_run:
        if not x["right"]:
            print(f"  {x['run']}: first {FAULT_LABELS.get(x['first'], 'unknown')}")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
