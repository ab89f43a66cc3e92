"""How early can any isolator name a fault without naming false alarms? A bound, on validation.

    python bench/isolation_bound.py [--json bench/results/isolation_bound.json]

The isolation accuracy counts every present-and-detected sample published UNKNOWN as not
right, so an accuracy goal ``g`` allows at most ``(1 - g)`` of a run's detected samples
before the name. This script asks what evidence there is in those first samples, on the
validation runs of ``scenarios/isolation/validation`` and ``validation2`` (never on test
runs), with the shipped bank, its default (calibrated sequential) detector and the shipped
isolator's symptoms:

* an **oracle bound** per fault: an isolator that knows the true fault and names it, right,
  at the first detected sample whose evidence length ``|v|`` (the symptom vector's length, in
  sigma) reaches a level ``L``, and never before. Its accuracy is an upper bound for every
  rule that names only once the evidence has reached ``L``; the script gives it at the
  shipped isolator's evidence floor and at levels of the detector's own false alarms, and the
  highest ``L`` at which the bound still meets the fault's goal;
* a second oracle that names the fault at the first detected sample the shipped isolator
  accepts (evidence over its floor, direction near a known class) with the true class most
  probable: the bound for rules that name only on accepted evidence pointing the right way,
  beside the shipped isolator's accuracy on the same samples;
* the **false alarms** a rule naming at that level would face: the default detector's own
  detected samples on the fault-free stretches of the same runs (count, episodes, longest
  episode, ``|v|``, and the class their direction leans to), and the band rule's chance
  alarms on the fault-free runs, the stand-in false alarms training scores the episode
  settings on (``gt_fdi.training.isolator.stand_in_alarms``);
* the shipped isolator on the detector's own false alarms at looser budgets
  (:data:`BUDGETS`, episodes per day; ``gt_fdi.training.isolator.budget_alarms``): how many
  of their samples it names, and which fault-free runs end named;
* for every kind of false alarm, the longest streak per class the episode rule would count
  (samples in a row each accepted with that class most probable at the shipped commit level
  or more), against the shipped streak length of that class;
* where the shipped isolator's accuracy goes, per fault: every present-and-detected sample it
  does not publish right, by what the evidence of that sample was (:data:`NOT_RIGHT`): the
  symptom filters still settling after a reset, evidence under the floor, a direction unlike
  every class, a sample check's rejection, another class most probable, the right class most
  probable under the commit level, or at it (the episode rule still waiting); and any sample
  named wrong.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gt_fdi import NONE, UNKNOWN
from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolate.online import batch_inputs
from gt_fdi.metrics import episodes
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import published, score_runs, streak_lengths
from gt_fdi.training.isolator import (
    ISOLATOR_FILE,
    VALIDATION_DIRS,
    budget_alarms,
    gate_scheme,
    load_suite,
    prepare,
    stand_in_alarms,
)

ROOT = project_root()
#: the accuracy goals of the isolation issue, per fault (present-and-detected samples)
GOALS = {1: 0.99, 2: 0.99, 3: 0.99, 4: 0.97}
QUANTILES = (0.5, 0.9, 1.0)
#: false-alarm budgets of the sequential detector (episodes per day) scored on the fault-free
#: validation runs: the default, and looser ones with more of the detector's own false alarms
BUDGETS = (1.0, 10.0, 100.0, 300.0, 1000.0)


#: what a present-and-detected sample the shipped isolator does not publish right was, in
#: the order the categories are tested (each sample counts in the first that holds)
NOT_RIGHT = ("settling", "under_floor", "far", "sample_check", "other_class_on_top",
               "right_under_commit", "right_at_commit", "named_wrong")


def not_right(model, runs, evidence, pub, warmup: int, commit: float) -> dict[int, dict]:
    """Per fault, the present-and-detected samples not published right, by
    :data:`NOT_RIGHT`, and how many of them come after the run's first name."""
    out = {f: dict.fromkeys(NOT_RIGHT + ("after_first_name",), 0) for f in GOALS}
    for r, ev, p in zip(runs, evidence, pub, strict=True):
        if r.code not in GOALS:
            continue
        k = (r.truth != NONE) & r.detected & r.ready
        R, ready = r.isolator_input(model.channels)
        count = batch_inputs(R, r.detected, ready)[3]  # valid samples since the last reset
        top = ev.best == model.index(r.code)
        sure = np.nan_to_num(ev.posterior.max(axis=1)) >= commit
        with np.errstate(invalid="ignore"):
            tests = (count <= warmup, ~(ev.norm >= model.min_norm),
                     ~(ev.distance <= model.max_distance), ~ev.accepted, ~top, ~sure,
                     np.ones_like(top), p != UNKNOWN)
        wrong = k & (p != r.truth)
        left = wrong & (p == UNKNOWN)
        o = out[r.code]
        o["named_wrong"] += int((wrong & (p != UNKNOWN)).sum())
        for name, test in zip(NOT_RIGHT[:-1], tests[:-1], strict=True):
            o[name] += int((left & test).sum())
            left &= ~test
        named = np.flatnonzero(k & (p != UNKNOWN))
        if named.size:
            o["after_first_name"] += int((wrong[named[0]:]).sum())
    return out


def _episodes(mask: np.ndarray) -> list[int]:
    """Lengths of the runs of True in ``mask``."""
    return np.diff(episodes(mask), axis=1).ravel().tolist()


def longest_streaks(model, runs, evidence, mask_of, commit: float) -> dict[str, int]:
    """Per class, the longest streak (the episode rule's, ``EpisodeConfig.streak``) in the
    samples ``mask_of(run)``: consecutive samples each accepted with that class most probable
    at probability ``commit`` or more."""
    out = dict.fromkeys(map(str, model.faults), 0)
    for r, ev in zip(runs, evidence, strict=True):
        top = ev.best
        sure = mask_of(r) & ev.accepted & (np.nan_to_num(ev.posterior.max(axis=1)) >= commit)
        run = streak_lengths(sure[None], top[None])[0]
        for i, f in enumerate(model.faults):
            out[str(f)] = max(out[str(f)], int(run[top == i].max(initial=0)))
    return out


def alarm_figures(model, runs, evidence, mask_of, commit: float) -> dict:
    """Count, episodes, |v| quantiles, direction lean and longest streaks per class (at the
    commit level ``commit``) of the samples ``mask_of(run)`` (``evidence``: the model's
    evidence per run)."""
    norms, best, eps = [np.zeros(0)], [np.zeros(0, np.int64)], []
    for r, ev in zip(runs, evidence, strict=True):
        m = mask_of(r) & np.all(np.isfinite(r.symptoms), axis=1)
        eps += _episodes(m)
        norms.append(ev.norm[m])
        best.append(np.asarray(model.faults)[ev.best[m]])
    n, b = np.concatenate(norms), np.concatenate(best)
    return {"samples": int(n.size), "episodes": len(eps), "longest_episode": max(eps, default=0),
            "norm": {f"{q:g}": round(float(np.quantile(n, q)), 3) for q in QUANTILES}
            if n.size else {}, "norms": n, "best": b,
            "lean": {str(f): int(np.sum(b == f)) for f in model.faults},
            "longest_streak": longest_streaks(model, runs, evidence, mask_of, commit)}


def reached(model, runs, evidence
            ) -> tuple[dict[int, list[np.ndarray]], dict[int, list[np.ndarray]]]:
    """Per fault, per run, over the present-and-detected samples: the running maximum of |v|,
    and whether an accepted sample with the true class most probable has come yet (0/1)."""
    norm: dict[int, list[np.ndarray]] = {f: [] for f in GOALS}
    right: dict[int, list[np.ndarray]] = {f: [] for f in GOALS}
    for r, ev in zip(runs, evidence, strict=True):
        if r.code not in GOALS:
            continue
        k = np.flatnonzero((r.truth != NONE) & r.detected & r.ready)
        if k.size:
            norm[r.code].append(np.maximum.accumulate(np.nan_to_num(ev.norm[k], nan=0.0)))
            ok = ev.accepted[k] & (ev.best[k] == model.index(r.code))
            right[r.code].append(np.maximum.accumulate(ok.astype(float)))
    return norm, right


def bound(runs: list[np.ndarray], level: float) -> float:
    """Accuracy of the oracle that names the fault at the first sample with |v| >= level."""
    n = sum(len(c) for c in runs)
    right = sum(len(c) - int(np.searchsorted(c, level)) for c in runs)
    return right / n


def level_for(runs: list[np.ndarray], goal: float) -> float:
    """The highest level at which the oracle bound still meets ``goal`` (bisection)."""
    lo, hi = 0.0, max(float(c[-1]) for c in runs)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if bound(runs, mid) >= goal else (lo, mid)
    return lo


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(ROOT / "bench" / "results" / "isolation_bound.json"))
    args = ap.parse_args(argv)
    scheme = gate_scheme(models_dir())
    model, meta = load_direction_model(models_dir() / ISOLATOR_FILE)
    scenarios = [s for d in VALIDATION_DIRS for s in load_suite(ROOT / d)]
    if any(s.role == "test" for s in scenarios):
        raise SystemExit("isolation_bound reads validation runs only")
    runs = prepare(scheme, scenarios, model.symptom_config)
    episode = EpisodeConfig(**meta["extra"]["episode"]["chosen"])
    # one evaluation per run: the alarm kinds below change only the detection, not the symptoms
    evidence = [model.evaluate(r.symptoms) for r in runs]
    det = alarm_figures(model, runs, evidence,
                        lambda r: (r.truth == NONE) & r.detected & r.ready, episode.commit)
    free = [r for r in runs if r.code == NONE]
    free_ev = [e for r, e in zip(runs, evidence, strict=True) if r.code == NONE]
    chance = alarm_figures(model, stand_in_alarms(scheme, free), free_ev,
                           lambda r: r.detected & r.ready, episode.commit)
    levels = {"floor": model.min_norm,
              **{f"detector_false_alarm_{q}": det["norm"][q] for q in det["norm"]}}
    res = {"command": "python bench/isolation_bound.py",
           "validation_runs": len(runs), "fault_free_runs": len(free),
           "fault_free_samples": int(sum(int((r.truth == NONE).sum()) for r in runs)),
           "floor": round(model.min_norm, 3), "commit": episode.commit,
           "streak": None if episode.streak is None else {
               str(f): int(k) for f, k in zip(model.faults, episode.streaks(len(model.faults)),
                                              strict=True)},
           "faults": {}}
    norm, right = reached(model, runs, evidence)
    shipped = score_runs(model, runs, episode, evidence)
    for f, cm in norm.items():
        goal = GOALS[f]
        L = level_for(cm, goal)
        lengths = np.array([len(c) for c in cm])
        res["faults"][str(f)] = {
            "goal": goal, "runs": len(cm), "samples": int(lengths.sum()),
            "unknown_allowed_median": int(np.median(np.floor((1 - goal) * lengths))),
            "bound": {k: round(bound(cm, v), 4) for k, v in levels.items()},
            "bound_accepted_right": round(bound(right[f], 1.0), 4),
            "shipped": round(sum(p["named_right"] for p in shipped["runs"] if p["fault"] == f)
                             / int(lengths.sum()), 4),
            "level_for_goal": round(L, 3),
            **{f"{name}_at_or_above": {
                "samples": int(np.sum(d["norms"] >= L)),
                "leaning_to_it": int(np.sum((d["norms"] >= L) & (d["best"] == f)))}
               for name, d in (("detector_false_alarm", det), ("stand_in", chance))}}
    pub = published(model, runs, episode, evidence)
    lost = not_right(model, runs, evidence, pub,
                     episode.warmup_samples(model.symptom_config), episode.commit)
    for f, v in lost.items():
        res["faults"][str(f)]["not_right"] = v
    for d in (det, chance):
        d.pop("norms"), d.pop("best")
    res["budgets"] = {}
    for b in BUDGETS:
        alarms = budget_alarms(scheme, free, b)
        scored = score_runs(model, alarms, episode, free_ev)
        res["budgets"][f"{b:g}"] = {
            "samples": scored["false_alarm_samples"], "named": scored["false_alarm_named"],
            "episodes": sum(len(_episodes(r.detected)) for r in alarms),
            "runs_ending_named": [[p["run"], p["final"]] for p in scored["runs"]
                                  if p["final"] in GOALS],
            "longest_streak": longest_streaks(model, alarms, free_ev,
                                              lambda r: r.detected & r.ready, episode.commit)}
    res["detector_false_alarm"], res["stand_in"] = det, chance
    print(f"{len(runs)} validation runs, {res['fault_free_samples']} fault-free samples; "
          f"shipped evidence floor {res['floor']} sigma")
    for name, d in (("detector's own false alarms", det), ("band-rule chance alarms", chance)):
        print(f"{name}: {d['samples']} samples in {d['episodes']} episodes (longest "
              f"{d['longest_episode']}); |v| quantiles {d['norm']}; lean {d['lean']}; "
              f"longest streak per class {d['longest_streak']}")
    for f, v in res["faults"].items():
        print(f"f{f}: {v['runs']} runs, {v['samples']} samples, goal {100 * v['goal']:g} % "
              f"(median {v['unknown_allowed_median']} UNKNOWN samples allowed per run); bound "
              + ", ".join(f"{k} {100 * b:.2f} %" for k, b in v["bound"].items())
              + f", first accepted and right {100 * v['bound_accepted_right']:.2f} % (the "
              f"shipped isolator {100 * v['shipped']:.2f} %); goal "
              f"needs a name by |v| {v['level_for_goal']} sigma, reached by " + " and ".join(
                  f"{v[k]['samples']} {name} ({v[k]['leaning_to_it']} leaning to f{f})"
                  for k, name in (("detector_false_alarm_at_or_above",
                                   "detector false-alarm samples"),
                                  ("stand_in_at_or_above", "chance alarms"))))
    for f, v in res["faults"].items():
        print(f"f{f}: samples not published right, by what their evidence was: {v['not_right']}")
    for b, v in res["budgets"].items():
        print(f"detector at {b} false alarms per day on the fault-free runs: {v['samples']} "
              f"samples in {v['episodes']} episodes, {v['named']} named by the shipped "
              f"isolator; runs ending named: {v['runs_ending_named'] or 'none'}; longest "
              f"streak per class {v['longest_streak']}")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
