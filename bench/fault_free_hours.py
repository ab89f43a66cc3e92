"""The default isolator on twelve hours of fault-free validation operation: the streak
margin with and without them (validation runs only).

    python bench/fault_free_hours.py [--gains 0.25] [--json bench/results/fault_free_hours.json]

Each class's streak length keeps a margin over the longest wrong-class streak the validation
false alarms build (``episode_grid.class_streaks``), those of the detector at looser budgets
(``MARGIN_BUDGETS``) among them. The isolation validation suites hold about 2 h of fault-free
operation; training now adds the ten fault-free runs of ``scenarios/validation`` (suite
``validation-fault-free``, 54000 samples each, 12 h in all: ``HOURS_SUITE``) to that margin.
This script scores isolators on those 12 h: the detector's own false alarms at its default
budget and at looser ones (:data:`BUDGETS`, episodes per day;
``gt_fdi.training.isolator.budget_alarms``) and the band rule's chance alarms
(``stand_in_alarms``). Per kind of alarm it counts the alarm samples and detected stretches,
those published with a fault name, the runs with any name, and the longest streak per class
the episode rule counts (samples in a row each accepted with that class most probable at
the commit level or more).

The isolators: the shipped model, and for each gain of ``--gains`` two whole refits of the
default isolator at that noise gain (``fit_prepared``, as ``bench/noise_widening.py`` refits,
about 5 min each), one with the 12 h in the margin (as training fits now) and one without
(as it fitted before), with what each chose and its validation figures (and in the JSON its
``episode_grid.rank``, to set beside the shipped gain's). No test run is read and the shipped
model is not changed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from gt_fdi import SAMPLE_TIME
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.metrics import episodes
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import KNOWN, published_and_top, rank, score_published
from gt_fdi.training.isolator import (
    HOURS_SUITE,
    budget_alarms,
    fit_prepared,
    gate_scheme,
    residual_stats,
    shipped_isolator,
    stand_in_alarms,
)

ROOT = project_root()
sys.path.insert(0, str(ROOT / "bench"))
from isolation_bound import BUDGETS, longest_streaks  # noqa: E402 - bench/ on sys.path
from parity_channel import simulated  # noqa: E402

RESULT = ROOT / "bench" / "results" / "fault_free_hours.json"
#: noise gains refitted by default: the one the validation scan (``NOISE_GAIN_SCAN``) puts first
GAINS = (0.25,)


def choice(ep: dict, made: str, gain: float | None) -> dict:
    """What an isolator's training chose (its episode record ``ep``) and the validation
    figures the episode rule ranks it by."""
    return {"made": made, "noise_gain": gain,
            "margin_long_runs": len(ep.get("margin_alarms", {}).get("long_runs", [])),
            "class_weight": ep["class_weight"], "episode": ep["chosen"],
            "validation": ep["class_streaks_by_weight"][f"{ep['class_weight']:g}"],
            "longest_wrong_by": ep["class_streaks"]["longest_wrong_by"]}


def refit(scheme, prepared: dict, gain: float, hours: bool) -> tuple:
    """A refit at noise ``gain``, the long runs in its margin or not: (model, episode, row)."""
    runs = prepared if hours else {**prepared, "hours": []}
    t = time.perf_counter()
    model, rec = fit_prepared(scheme, runs, stats=residual_stats(scheme), noise_gain=gain)
    ep = rec["episode"]
    made = f"refit at noise gain {gain:g}, the 12 h {'in' if hours else 'not in'} the margin"
    return model, EpisodeConfig(**ep["chosen"]), {
        **choice(ep, made, gain), "fit_seconds": round(time.perf_counter() - t, 1)}


def alarm_row(model, episode, alarms, evidence) -> dict:
    """What the isolator publishes on one kind of false alarm (``alarms``: the fault-free runs
    with that alarm as their detection)."""
    pub, top, wrong = published_and_top(model, alarms, episode, evidence)
    scored = score_published(alarms, pub, top, wrong, episode)
    spans = named = 0
    named_runs = []
    for r, p in zip(alarms, pub, strict=True):
        se = episodes(r.detected & r.ready)
        known = np.isin(p, KNOWN)
        spans += len(se)
        named += sum(bool(known[s:e].any()) for s, e in se)
        if known.any():
            named_runs.append([r.run.name, sorted({int(c) for c in p[known]})])
    return {"samples": scored["false_alarm_samples"], "named": scored["false_alarm_named"],
            "stretches": spans, "stretches_named": named, "runs_named": named_runs,
            "longest_streak": longest_streaks(model, alarms, evidence,
                                              lambda r: r.detected & r.ready, episode.commit)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gains", nargs="+", type=float, default=list(GAINS))
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    scheme = gate_scheme(models_dir())
    _, model, meta, episode = shipped_isolator(models_dir())
    prepared, _ = simulated(scheme)
    runs = prepared["hours"]  # fault-free, suite HOURS_SUITE: training_scenarios checks it
    made = [("shipped", model, episode,
             choice(meta["extra"]["episode"], "the shipped model",
                    model.training.get("noise_gain")))]
    for g in args.gains:
        for hours in (True, False):
            made.append((f"{g:g} {'with' if hours else 'without'} the 12 h",
                         *refit(scheme, prepared, g, hours)))
    kinds = {"chance alarms": stand_in_alarms(scheme, runs),
             **{f"detector at {b:g} per day": budget_alarms(scheme, runs, b) for b in BUDGETS}}
    samples = sum(len(r.ready) for r in runs)
    res = {"command": "python bench/fault_free_hours.py", "suite": HOURS_SUITE,
           "runs": len(runs), "samples": samples,
           "hours": round(samples * SAMPLE_TIME / 3600, 2), "isolators": {}}
    for name, m, ep, row in made:
        evidence = [m.evaluate(r.symptoms) for r in runs]
        res["isolators"][name] = {**row, "rank": list(rank(row["validation"])),
                                  "kinds": {k: alarm_row(m, ep, a, evidence)
                                            for k, a in kinds.items()}}
    res["seconds"] = round(time.perf_counter() - t0, 1)
    print(f"{res['runs']} fault-free validation runs, {samples} samples ({res['hours']} h)")
    for name, v in res["isolators"].items():
        val = v["validation"]
        print(f"{name} ({v['made']}): streaks {v['episode']['streak']}; validation worst suite "
              f"{100 * val['worst_suite_accuracy']:.2f} %, {val['final_right']} of "
              f"{val['detected_runs']} end right, {val['near_misses']} near misses; rank "
              f"{v['rank']}; longest wrong streaks {v['longest_wrong_by']}")
        for k, row in v["kinds"].items():
            print(f"  {k}: {row['samples']} samples in {row['stretches']} stretches; named "
                  f"{row['named']} samples in {row['stretches_named']} stretches; runs named "
                  f"{row['runs_named'] or 'none'}; longest streak {row['longest_streak']}")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


def _lengths(ks) -> str:
    return ", ".join(map(str, ks))


def hours_block(res: dict) -> str:
    """The docs/isolation.md block of this script's JSON."""
    iso = res["isolators"]
    lines = [f"Measured by `{res['command']}` on the {res['runs']} fault-free runs of suite "
             f"`{res['suite']}` ({res['samples']} samples, {res['hours']:g} h; no test run). "
             "Each column is one isolator: the shipped model, or a whole refit of the default "
             "isolator at a noise gain, with the 12 h in its streak margin (as training fits "
             "now) or not (as it fitted before):", "",
             "| | " + " | ".join(iso) + " |", "|---|" + "---|" * len(iso)]

    def row(label: str, cell) -> None:
        lines.append(f"| {label} | " + " | ".join(cell(v) for v in iso.values()) + " |")

    row("how it was made", lambda v: v["made"])
    row("streak f1, f2, f3, f4 (commit level)",
        lambda v: f"{_lengths(v['episode']['streak'])} ({v['episode']['commit']:g})")
    row("validation: detected runs ending right (wrong); near misses; worst-suite accuracy",
        lambda v: f"{v['validation']['final_right']} of {v['validation']['detected_runs']} "
                  f"({v['validation']['final_wrong']}); {v['validation']['near_misses']}; "
                  f"{100 * v['validation']['worst_suite_accuracy']:.2f} %")
    row("longest wrong-class streak in training's margin: detector false alarms at looser "
        "budgets", lambda v: _lengths(v["longest_wrong_by"].get("alarms", [])))
    for kind in next(iter(iso.values()))["kinds"]:
        row(f"{kind} on the 12 h: samples named (stretches named); longest streak",
            lambda v, k=kind: f"{v['kinds'][k]['named']} of {v['kinds'][k]['samples']} "
                              f"({v['kinds'][k]['stretches_named']} of "
                              f"{v['kinds'][k]['stretches']}); "
                              f"{_lengths(v['kinds'][k]['longest_streak'].values())}")
    said = []
    for name, v in iso.items():
        named = sorted({f"`{r}` ({', '.join(f'f{c}' for c in cs)})"
                        for row_ in v["kinds"].values() for r, cs in row_["runs_named"]})
        said.append(f"{name}: {', '.join(named) if named else 'none'}")
    lines += ["", "Runs with a false alarm published with a fault name, at any budget: "
              + "; ".join(said) + "."]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
