"""Where the default isolator's accuracy goes, run by run: validation and test, scored only.

    python bench/isolation_losses.py [--json bench/results/isolation_losses.json]

The accuracy goals are scored on test runs (``bench/bench_isolation.py``); how early a name
can come is measured on validation runs only (``bench/isolation_bound.py``). This script puts
the two roles side by side with the same figures, so a reader can see whether the test runs
lose the way the validation runs do: per fault, the shipped isolator's accuracy on the
present-and-detected samples, the two oracle bounds of ``isolation_bound`` (a name at the
first sample whose evidence reaches the floor, and at the first accepted sample with the true
class most probable: the best any rule naming on accepted evidence can do with this model),
the accuracy's interval over the runs drawn with replacement (:func:`run_interval`), every
sample not published right by what its evidence was (``isolation_bound.NOT_RIGHT``),
and the runs that lose the most, with what they are (size, ramp, inception, profile).

It chooses nothing and changes nothing: the test figures only score the shipped model, as
the goals table does. ``results/isolation_losses.json`` feeds its block in docs/isolation.md
(``bench_isolation.py --doc``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from gt_fdi import NONE
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import published
from gt_fdi.training.isolator import VALIDATION_DIRS, load_suite, prepare, shipped_isolator

sys.path.insert(0, str(Path(__file__).parent))
from bench_isolation import TEST_DIRS  # noqa: E402
from isolation_bound import GOALS, NOT_RIGHT, bound, not_right, reached  # noqa: E402

ROOT = project_root()
RESULT = ROOT / "bench" / "results" / "isolation_losses.json"
ROLES = {"validation": VALIDATION_DIRS, "test": TEST_DIRS}
#: runs listed per fault, the ones losing the most samples
TOP_RUNS = 2
#: resamples of the runs for the accuracy's interval, its level, and the generator's seed
RESAMPLES, LEVEL, SEED = 4000, 0.95, 0


def run_losses(model, runs, evidence, pub, warmup: int, commit: float) -> list[dict]:
    """Per fault run: its present-and-detected samples, those not published right (``lost``)
    and by :data:`NOT_RIGHT` category (``by``, with ``after_first_name``), and the category
    most of them fall in."""
    out = []
    for r, ev, p in zip(runs, evidence, pub, strict=True):
        if r.code not in GOALS:
            continue
        k = (r.truth != NONE) & r.detected & r.ready
        by = not_right(model, [r], [ev], [p], warmup, commit)[r.code]
        lost = sum(by[c] for c in NOT_RIGHT)
        s = r.run.scenario
        out.append({"run": s.name, "fault": r.code, "description": s.description,
                    "detected": int(k.sum()), "lost": lost, "by": by,
                    "mostly": max(NOT_RIGHT, key=lambda c: by[c]) if lost else None})
    return out


def run_interval(detected: list[int], lost: list[int], rng: np.random.Generator
                 ) -> list[float]:
    """The :data:`LEVEL` interval of the accuracy over runs drawn with replacement from these
    runs (each run's samples together: the losses are heavy-tailed per run, so the samples
    of one run are not independent draws)."""
    n, k = np.asarray(detected, float), np.asarray(lost, float)
    i = rng.integers(0, n.size, (RESAMPLES, n.size))
    acc = 1.0 - k[i].sum(axis=1) / n[i].sum(axis=1)
    lo, hi = np.quantile(acc, [(1 - LEVEL) / 2, (1 + LEVEL) / 2])
    return [round(float(lo), 4), round(float(hi), 4)]


def role_figures(scheme, model, episode: EpisodeConfig, folders) -> dict:
    """The figures of one role's runs (see the module docstring)."""
    scenarios = [s for d in folders for s in load_suite(ROOT / d)]
    runs = prepare(scheme, scenarios, model.symptom_config)
    evidence = [model.evaluate(r.symptoms) for r in runs]
    pub = published(model, runs, episode, evidence)
    warmup = episode.warmup_samples(model.symptom_config)
    norm, right = reached(model, runs, evidence)
    per_run = run_losses(model, runs, evidence, pub, warmup, episode.commit)
    faults = {}
    rng = np.random.default_rng(SEED)
    for f in GOALS:
        mine = [x for x in per_run if x["fault"] == f]
        n, gone = sum(x["detected"] for x in mine), sum(x["lost"] for x in mine)
        faults[str(f)] = {
            "goal": GOALS[f], "runs": len(mine), "samples": n, "not_right": gone,
            "shipped": round(1 - gone / n, 4),
            "shipped_interval": run_interval([x["detected"] for x in mine],
                                             [x["lost"] for x in mine], rng),
            "bound_floor": round(bound(norm[f], model.min_norm), 4),
            "bound_accepted_right": round(bound(right[f], 1.0), 4),
            "by": {c: sum(x["by"][c] for x in mine) for c in NOT_RIGHT},
            "after_first_name": sum(x["by"]["after_first_name"] for x in mine),
            "top_runs": sorted(mine, key=lambda x: -x["lost"])[:TOP_RUNS]}
    return {"folders": list(folders), "runs": len(runs), "faults": faults}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    scheme, model, _, episode = shipped_isolator(models_dir())
    res = {"command": "python bench/isolation_losses.py", "floor": round(model.min_norm, 3),
           "roles": {role: role_figures(scheme, model, episode, folders)
                     for role, folders in ROLES.items()}}
    for role, v in res["roles"].items():
        for f, x in v["faults"].items():
            print(f"{role} f{f}: {x['samples']} samples ({x['runs']} runs), shipped "
                  f"{x['shipped']:.2%} ({x['shipped_interval'][0]:.2%} to "
                  f"{x['shipped_interval'][1]:.2%}), bounds floor {x['bound_floor']:.2%} "
                  "accepted-right "
                  f"{x['bound_accepted_right']:.2%}; lost {x['not_right']}: {x['by']}; most "
                  + "; ".join(f"{t['run']} {t['lost']} of {t['detected']} ({t['mostly']})"
                              for t in x["top_runs"]), flush=True)
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


LOSS_WORDS = {"settling": "filters settling", "under_floor": "under the floor",
              "far": "unlike every class", "sample_check": "a sample check",
              "other_class_on_top": "another class on top",
              "right_under_commit": "right class under the commit level",
              "right_at_commit": "right class at it (the rule waiting)",
              "named_wrong": "named wrong"}


def losses_block(res: dict) -> str:
    """The doc block of ``results/isolation_losses.json``."""
    roles = res["roles"]
    head = ["fault", "goal", "role", "samples (runs)", "shipped",
            f"its {100 * LEVEL:g} % interval over runs", "bound: floor",
            "bound: first accepted and right", "not right"] + [LOSS_WORDS[c] for c in NOT_RIGHT]
    lines = [
        "Measured by `python bench/isolation_losses.py` with the shipped model (evidence floor "
        f"{res['floor']} σ): the validation runs of {', '.join(roles['validation']['folders'])}"
        f" and the test runs of {', '.join(roles['test']['folders'])}, the same figures for "
        "both; nothing is chosen on them. The bounds are those of \"How early a name can "
        "come\": a name at the first detected sample whose evidence reaches the floor, and at "
        "the first accepted sample with the true class most probable. The interval is that "
        f"of the accuracy over {RESAMPLES} draws of the fault's runs with replacement (each "
        "run's samples together). The samples not "
        "published right are counted by what their evidence was, each in the first column "
        "that holds.", "",
        "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f in map(str, GOALS):
        for role in ROLES:
            x = roles[role]["faults"][f]
            lines.append(
                f"| f{f} | {100 * x['goal']:g} % | {role} | {x['samples']} ({x['runs']}) | "
                f"{_pct(x['shipped'])} | {_pct(x['shipped_interval'][0])} to "
                f"{_pct(x['shipped_interval'][1])} | {_pct(x['bound_floor'])} | "
                f"{_pct(x['bound_accepted_right'])} | {x['not_right']} | "
                + " | ".join(str(x["by"][c]) for c in NOT_RIGHT) + " |")
    lines += ["", "The runs that lose the most samples, per fault and role (lost of its "
              "present-and-detected samples, and where most of them go):", ""]
    for f in map(str, GOALS):
        for role in ROLES:
            x = roles[role]["faults"][f]
            lines.append(f"- f{f}, {role}: " + "; ".join(
                f"`{t['run']}` ({t['description']}) {t['lost']} of {t['detected']}"
                + (f", mostly {LOSS_WORDS[t['mostly']]}" if t["mostly"] else "")
                for t in x["top_runs"]) + f"; of the fault's {x['not_right']}")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
