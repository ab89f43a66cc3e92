"""What the default isolator's waits protect: each loosened alone, on validation runs only.

    python bench/episode_levers.py [--json bench/results/episode_levers.json]

On the validation runs (with the validation library faults of reject calibration, as
training scores them) almost all the accuracy the shipped isolator loses is UNKNOWN before
its name (docs/isolation.md, "How early a name can come"): the streak's own length, streaks
broken by a rejected sample, and f4's evidence under the floor. Each lever below loosens one
of them with the shipped model and scores the result with the figures the episode grid ranks
(``gt_fdi.training.episode_grid.rank``) on the same runs training chose on:

* **shorter streaks**: one length for every class, under the shipped ones;
* **a streak held through rejected samples**: a detected sample the model rejects (too weak,
  or unlike every class) pauses the count instead of ending it, up to ``gap`` of them in a
  row (any other sample that is not sure for the class still ends it);
* **a streak counted from before detection**: valid samples past the warm-up that are not
  detected still extend (or end) the count, so a fault whose evidence was sure before the
  detector confirmed it can be named at its first detected samples (a name still comes only
  on a detected sample);
* **a lower floor for f4 alone**: the evidence floor of a sample whose most probable class is
  f4 at a lower quantile of the band rule's chance alarms' ``|v|`` (the shipped floor, the
  same for every class, is the 0.9 quantile).
* **weak evidence at any distance**: a sample whose evidence is under :data:`WEAK_FACTOR`
  times the floor is not rejected for a direction unlike every class (the distance limit,
  set on validation library faults, still rejects stronger evidence); with it, how many of
  the samples the distance rejects are that weak, of the four faults and of the library
  faults;
* **a strong streak**: the level and per-class lengths ``choose_strong`` sets on the same runs
  (``gt_fdi.training.strong_streak``; the shipped isolator has none), recorded with the
  longest wrong-class streak at each level tried; ``bench_isolation.py`` scores it on the
  test runs.

Per lever: accuracy per fault and of the worst suite, runs ending right and wrong (a
validation library fault ending on f1-f4 is wrong), samples named on the validation runs'
false alarms, on the band rule's chance alarms and on the detector's false alarms at looser
budgets (``MARGIN_BUDGETS``), near misses, and per class the longest streak a run builds for
it while it is the wrong class against the shipped length (the margin ``class_streaks``
keeps); and that longest streak per validation suite. Then what a lower floor for f4
would have to tell apart (``friction_figures``): friction's samples under the floor against
the detector's false alarms, by the fuel-path residual's dynamic energy ``e_ff``: its course
over each false-alarm episode, and per level the longest stretch at or over it in every kind
of false alarm and in each f4 run's samples under the floor. No test run is read and the
shipped model is not changed; ``results/episode_levers.json`` feeds its block in docs/isolation.md
(``bench_isolation.py --doc``).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from gt_fdi import NONE
from gt_fdi.isolate.direction import BANK_CHANNELS, most_probable
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolate.online import batch_inputs
from gt_fdi.isolate.symptoms import SymptomConfig
from gt_fdi.metrics import episodes
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import (
    Recorded,
    decide,
    longest_wrong_streaks,
    rank,
    record_runs,
    score_published,
    streak_lengths,
    wrong_streaks_by_run,
)
from gt_fdi.training.isolator import (
    MARGIN_BUDGETS,
    budget_alarms,
    prepare,
    shipped_isolator,
    stand_in_alarms,
    training_scenarios,
)
from gt_fdi.training.strong_streak import choose_strong, strong_words

ROOT = project_root()
RESULT = ROOT / "bench" / "results" / "episode_levers.json"
#: one streak length for every class
SHORT_STREAKS = (5, 3)
#: rejected samples in a row a streak may hold through
GAPS = (1, 2)
#: the lever row of the streak counted from before detection
LEAD_IN = "streak counted from before detection"
#: quantiles of the chance alarms' |v| tried as f4's floor
F4_FLOOR_QUANTILES = (0.8, 0.6)
#: weak evidence, under this many times the floor, is accepted at any distance in that lever
WEAK_FACTOR = 2.0
#: levels of the fuel-path residual's dynamic energy ``e_ff`` (σ) of the friction figures
FUEL_ENERGY_LEVELS = (0.8, 1.0, 1.1)


def held_streak_lengths(sure: np.ndarray, pause: np.ndarray, top: np.ndarray,
                        gap: int) -> np.ndarray:
    """:func:`gt_fdi.training.episode_grid.streak_lengths` with up to ``gap`` ``pause``
    samples in a row keeping the count (0 on every sample that is not ``sure``)."""
    n, T = sure.shape
    out = np.zeros((n, T), np.int64)
    run, cls, held = np.zeros(n, np.int64), np.full(n, -1, np.int64), np.zeros(n, np.int64)
    for k in range(T):
        s, t = sure[:, k], top[:, k]
        held = np.where(pause[:, k], held + 1, 0)
        keep = pause[:, k] & (held <= gap)
        run = np.where(s, np.where(t == cls, run + 1, 1), np.where(keep, run, 0))
        cls = np.where(s, t, np.where(keep, cls, -1))
        out[:, k] = np.where(s, run, 0)
    return out


@dataclass
class HeldRecord(Recorded):
    """A :class:`Recorded` whose streaks hold through ``gap`` rejected samples."""

    gap: int = 1

    def runs(self, commit: float) -> np.ndarray:
        if commit not in self._runs:
            sure = self.evidence & self.accepted & (self.top_p >= commit)
            self._runs[commit] = held_streak_lengths(sure, self.evidence & ~self.accepted,
                                                     self.top, self.gap)
        return self._runs[commit]


def held(rec: Recorded, gap: int) -> HeldRecord:
    """``rec``'s recursion, its streaks counted as :class:`HeldRecord`'s."""
    return HeldRecord(**_fields(rec), gap=gap)


@dataclass
class LeadRecord(Recorded):
    """A :class:`Recorded` whose streaks also count the ``settled`` samples (valid, past the
    warm-up) that are not detected; a streak's length is read on detected samples only, so a
    class is still named on a detected one."""

    settled: np.ndarray | None = None  #: (n, T)

    def runs(self, commit: float) -> np.ndarray:
        if commit not in self._runs:
            sure = self.settled & self.accepted & (self.top_p >= commit)
            self._runs[commit] = lead_streak_lengths(sure, self.top, self.evidence)
        return self._runs[commit]


def lead_streak_lengths(sure: np.ndarray, top: np.ndarray, read: np.ndarray) -> np.ndarray:
    """:func:`gt_fdi.training.episode_grid.streak_lengths` over every sample, read only where
    ``read`` (the detected samples past the warm-up; 0 elsewhere)."""
    return np.where(read, streak_lengths(sure, top), 0)


def lead_in(rec: Recorded, model, ep: EpisodeConfig, runs: list) -> LeadRecord:
    """``rec``'s recursion, its streaks counted from before detection (:class:`LeadRecord`)."""
    warmup = ep.warmup_samples(model.symptom_config or SymptomConfig())
    settled = np.zeros(rec.valid.shape, bool)
    for i, r in enumerate(runs):
        R, ready = r.isolator_input(model.channels)
        _, _, valid, count = batch_inputs(R, r.detected, ready)
        settled[i, :len(valid)] = valid & (count > warmup)
    return LeadRecord(**_fields(rec), settled=settled)


def _fields(rec: Recorded) -> dict:
    return {f.name: getattr(rec, f.name) for f in fields(Recorded) if f.name != "_runs"}


def floored(evidence: list, floors: np.ndarray) -> list:
    """Evidence accepted only at or over the floor of its most probable class (``evidence``
    evaluated with no floor)."""
    out = []
    for e in evidence:
        with np.errstate(invalid="ignore"):
            ok = e.accepted & (e.norm >= floors[most_probable(e.posterior)])
        out.append(replace(e, accepted=ok))
    return out


def within(open_evidence: list, max_distance: float, weak: float = 0.0) -> list:
    """``open_evidence`` (evaluated with no floor and no distance limit) accepted where it is
    within ``max_distance`` of a class or weaker than ``weak`` (0: the distance limit alone,
    the acceptance an evaluation at ``max_distance`` gives)."""
    out = []
    for o in open_evidence:
        with np.errstate(invalid="ignore"):
            ok = o.accepted & ((o.distance <= max_distance) | (o.norm < weak))
        out.append(replace(o, accepted=ok))
    return out


def far_rejected_weak(model, runs: list, open_evidence: list, max_distance: float,
                      weak: float) -> dict[str, dict[str, int]]:
    """Of the present-and-detected samples over the floor that the distance limit rejects,
    how many are weaker than ``weak``: for the four faults' runs and the library faults'."""
    out = {k: {"rejected": 0, "weak": 0} for k in ("faults", "library")}
    for r, o in zip(runs, open_evidence, strict=True):
        if r.code == NONE:
            continue
        with np.errstate(invalid="ignore"):
            far = ((r.truth != NONE) & r.detected & r.ready & o.accepted
                   & (o.norm >= model.min_norm) & ~(o.distance <= max_distance))
        x = out["faults" if r.code in model.faults else "library"]
        x["rejected"] += int(far.sum())
        x["weak"] += int((far & (o.norm < weak)).sum())
    return out


def accuracy(scored: dict, faults: tuple[int, ...]) -> dict[str, float]:
    """Per fault, the share of present-and-detected samples published as it (all suites),
    from the per-run record of :func:`score_published`."""
    n = {f: [0, 0] for f in faults}
    for p in scored["runs"]:
        if p["fault"] in n:
            n[p["fault"]][0] += p["named_right"]
            n[p["fault"]][1] += p["present_detected"]
    return {f"f{f}": round(a / b, 4) for f, (a, b) in n.items() if b}


def lever(model, ep: EpisodeConfig, sets: dict, gap: int | None = None,
          lead: bool = False) -> dict:
    """The grid's figures of ``ep`` on the three sets of ``(runs, evidence)``, with streaks
    holding through ``gap`` rejected samples (None: the shipped rule), or with ``lead``
    counted from before detection."""
    recs = {}
    for name, (runs, ev) in sets.items():
        rec = record_runs(model, runs, EpisodeConfig(window=ep.window), ev)
        recs[name] = (lead_in(rec, model, ep, runs) if lead else
                      rec if gap is None else held(rec, gap))
    out = {}
    for name, rec in recs.items():
        pub, top, share = decide(rec, ep, model.faults)
        out[name] = score_published(sets[name][0], pub, top, share, ep)
    s, f, a = out["validation"], out["stand_in"], out["alarms"]
    longest = np.max([longest_wrong_streaks(r, ep.commit) for r in recs.values()], axis=0)
    row = {"accuracy": accuracy(s, model.faults),
           "worst_suite_accuracy": round(s["worst_suite_accuracy"], 4),
           "final_right": s["final_right"], "final_wrong": s["final_wrong"],
           "detected_runs": s["detected_runs"],
           "false_alarm_named": s["false_alarm_named"],
           "false_alarm_samples": s["false_alarm_samples"],
           "stand_in_alarm_named": f["false_alarm_named"],
           "stand_in_alarm_samples": f["false_alarm_samples"],
           "budget_alarm_named": a["false_alarm_named"],
           "budget_alarm_samples": a["false_alarm_samples"],
           "near_misses": s["near_misses"] + f["near_misses"],
           "near_miss_runs": s["near_miss_runs"] + f["near_miss_runs"],
           "longest_wrong_streak": [int(k) for k in longest],
           "streak": [int(k) for k in ep.streaks(len(model.faults))]}
    row["rank"] = list(rank({**row, "worst_suite_accuracy": s["worst_suite_accuracy"]}))
    return row


def wrong_streaks_by_suite(model, ep: EpisodeConfig, runs: list, evidence: list
                           ) -> dict[str, list[int]]:
    """Per suite, per class, the longest streak (shipped rule) a run builds for the class
    while it is the wrong class."""
    rec = record_runs(model, runs, EpisodeConfig(window=ep.window), evidence)
    out: dict[str, list[int]] = {}
    for r, per in zip(runs, wrong_streaks_by_run(rec, ep.commit).tolist(), strict=True):
        s = r.run.scenario.suite
        out[s] = [max(a, b) for a, b in zip(out.get(s, per), per, strict=True)]
    return out


def fuel_energy(model, runs: list) -> list[np.ndarray]:
    """Per run, the fuel-path residual's dynamic energy ``e_ff`` (σ, NaN as 0): the symptom
    column after the signed changes of the model's channels."""
    return [np.nan_to_num(r.symptoms[:, model.channels + BANK_CHANNELS]) for r in runs]


def longest_true(mask: np.ndarray) -> int:
    """The longest run of True in ``mask``."""
    return int(streak_lengths(mask[None], np.zeros((1, mask.size), np.int64))[0].max(
        initial=0))


def ff_episodes(model, runs: list) -> list[dict]:
    """Every detection episode of ``runs``: its length and ``e_ff`` at its first sample,
    its peak (and where, in samples from the first) and its last sample."""
    out = []
    for r, e in zip(runs, fuel_energy(model, runs), strict=True):
        d = r.detected & r.ready
        for a, b in episodes(d).reshape(-1, 2).tolist() if d.any() else []:
            out.append({"run": r.run.scenario.name, "samples": b - a,
                        "first": round(float(e[a]), 2), "peak": round(float(e[a:b].max()), 2),
                        "peak_at": int(np.argmax(e[a:b])), "last": round(float(e[b - 1]), 2)})
    return out


def friction_figures(model, runs: dict, raw: dict) -> dict:
    """What a lower f4 floor would face: the detector's false alarms on the validation runs
    (:func:`ff_episodes`), those at looser budgets whose ``e_ff`` reaches 1 σ (how many, in
    which runs, and the latest sample of an episode their peak comes at), and per level of
    ``e_ff`` the longest stretch of detected samples at or over it in every kind of false
    alarm, beside the share of f4's present-and-detected samples under the floor that
    reach it and, per f4 run with such samples, their longest stretch at or over it."""
    val = runs["validation"]
    free = [r for r in val if r.code == NONE]
    looser = [x for x in ff_episodes(model, runs["alarms"]) if x["peak"] >= 1.0]
    under, stretch = [], []  # f4's under-floor samples: e_ff, and each run's own mask
    for r, ev, e in zip(val, raw["validation"], fuel_energy(model, val), strict=True):
        if r.code == 4:
            with np.errstate(invalid="ignore"):
                m = (r.truth == 4) & r.detected & r.ready & ~(ev.norm >= model.min_norm)
            under.append(e[m])
            stretch.append((m, e))
    under = np.concatenate(under)
    kinds = {"validation": free, "stand_in": runs["stand_in"], "alarms": runs["alarms"]}
    # per kind of false alarm, each run's detected samples and e_ff
    alarms = {k: [(r.detected & r.ready, e) for r, e in
                  zip(rs, fuel_energy(model, rs), strict=True)] for k, rs in kinds.items()}
    levels = {}
    for L in FUEL_ENERGY_LEVELS:
        levels[f"{L:g}"] = {
            **{k: max(longest_true(d & (e >= L)) for d, e in v) for k, v in alarms.items()},
            "f4_under_floor_share": round(float(np.mean(under >= L)), 3),
            "f4_under_floor_longest": sorted((longest_true(m & (e >= L)) for m, e in stretch
                                              if m.any()), reverse=True)}
    return {"detector_false_alarms": ff_episodes(model, free),
            "looser_budgets_reaching_1": {"episodes": len(looser),
                                          "runs": sorted({x["run"] for x in looser}),
                                          "latest_peak_at": max(x["peak_at"] for x in looser)},
            "f4_under_floor_samples": int(under.size),
            "f4_under_floor_median": round(float(np.median(under)), 2), "levels": levels}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    scheme, model, _, ep = shipped_isolator(models_dir())
    sc = training_scenarios()  # the validation runs and library faults training chose on
    val, unknown, pairs = (prepare(scheme, sc[k], model.symptom_config)
                           for k in ("val", "unknown", "pairs"))
    free = [r for r in val if r.code == NONE]
    # the pairs count only in the margin (the longest wrong-class streaks), as in training
    runs = {"validation": val + unknown, "stand_in": stand_in_alarms(scheme, free),
            "alarms": [a for b in MARGIN_BUDGETS for a in budget_alarms(scheme, free, b)],
            "pairs": pairs}
    # open evidence: no floor and no distance limit, which each lever applies its own way
    shipped_floor, shipped_distance = model.min_norm, model.max_distance
    model.min_norm, model.max_distance = 0.0, math.inf
    open_raw = {k: [model.evaluate(r.symptoms) for r in v] for k, v in runs.items()}
    model.min_norm, model.max_distance = shipped_floor, shipped_distance
    raw = {k: within(v, shipped_distance) for k, v in open_raw.items()}  # the shipped limit
    chance = np.concatenate([e.norm[r.detected & r.ready]
                             for r, e in zip(runs["stand_in"], raw["stand_in"], strict=True)])
    C = len(model.faults)
    shipped = np.full(C, shipped_floor)

    def sets(floors: np.ndarray) -> dict:
        return {k: (runs[k], floored(raw[k], floors)) for k in runs}

    base = sets(shipped)
    levers = {"shipped": lever(model, ep, base)}
    for k in SHORT_STREAKS:
        levers[f"streak {k} for every class"] = lever(model, replace(ep, streak=(k,) * C),
                                                      base)
    for g in GAPS:
        levers[f"streak held through {g} rejected sample{'s' if g > 1 else ''}"] = lever(
            model, ep, base, gap=g)
    levers[LEAD_IN] = lever(model, ep, base, lead=True)
    f4 = model.faults.index(4)
    for q in F4_FLOOR_QUANTILES:
        fl = shipped.copy()
        fl[f4] = float(np.quantile(chance, q))
        levers[f"f4 floor at the {q:g} quantile ({fl[f4]:.3f} σ)"] = lever(model, ep, sets(fl))
    weak = WEAK_FACTOR * shipped_floor
    name = f"evidence under {weak:.3f} σ accepted at any distance"
    levers[name] = lever(model, ep, {
        k: (runs[k], floored(within(open_raw[k], shipped_distance, weak), shipped))
        for k in runs})
    levers[name]["far_rejected_weak"] = far_rejected_weak(
        model, runs["validation"], open_raw["validation"], shipped_distance, weak)
    # the strong streak as choose_strong sets it on these runs (not shipped: the docs)
    strong = choose_strong(model, runs["validation"], runs["stand_in"], runs["alarms"], ep,
                           pairs=runs["pairs"])
    if strong["chosen"]["strong"] is not None:
        cfg = replace(ep, **strong["chosen"])
        levers[strong_name(cfg, C)] = lever(model, cfg, base)
    res = {"command": "python bench/episode_levers.py",
           "validation_runs": len(val), "unknown_runs": len(unknown),
           "stand_in_runs": len(runs["stand_in"]), "budget_alarm_runs": len(runs["alarms"]),
           "pair_runs": len(pairs),
           "budgets": list(MARGIN_BUDGETS), "floor": round(shipped_floor, 3),
           "floor_quantile_of_chance_alarms": round(float(np.mean(chance < shipped_floor)), 3),
           "commit": ep.commit, "levers": levers,
           "longest_wrong_streak_by_suite": wrong_streaks_by_suite(
               model, ep, runs["validation"] + pairs,
               base["validation"][1] + base["pairs"][1]),
           "friction": friction_figures(model, runs, raw),
           "strong_streak": {"chosen": strong["chosen"], "levels": {
               level: {"longest_wrong": per["longest_wrong"], "allowed": per["allowed"],
                       "chosen": per["chosen"]} for level, per in strong["levels"].items()}}}
    for name, v in levers.items():
        print(f"{name}: {v['accuracy']}, worst suite {v['worst_suite_accuracy']:.2%}, "
              f"ends right {v['final_right']}/{v['detected_runs']}, wrong {v['final_wrong']}, "
              f"false alarms named {v['false_alarm_named']}, chance {v['stand_in_alarm_named']}"
              f", budgets {v['budget_alarm_named']}, near misses {v['near_misses']} "
              f"{v['near_miss_runs']}, longest wrong {v['longest_wrong_streak']} vs "
              f"{v['streak']}", flush=True)
    print(f"longest wrong streak by suite: {res['longest_wrong_streak_by_suite']}")
    print(f"friction under the floor against the false alarms: {res['friction']}")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


def strong_name(cfg: EpisodeConfig, classes: int) -> str:
    """The lever row of a strong streak ("off" for a class whose strong length is not
    shorter than its streak)."""
    words = strong_words(cfg.strong_streaks(classes), cfg.streaks(classes))
    return (f"strong streak at {cfg.strong:g}: {_per_class(words)} (as `choose_strong` sets "
            "it on these runs)")


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def _per_class(values: list[int]) -> str:
    return ", ".join(f"f{i + 1} {k}" for i, k in enumerate(values))


def levers_block(res: dict) -> str:
    """The docs/isolation.md block of this script's JSON."""
    lv = res["levers"]
    ship = lv["shipped"]
    budgets = " / ".join(f"{b:g}" for b in res["budgets"])
    lines = [f"Measured by `{res['command']}` on the {res['validation_runs']} validation runs "
             f"and {res['unknown_runs']} validation library-fault runs training chooses on, "
             f"the band rule's chance alarms on the {res['stand_in_runs']} fault-free ones "
             f"and the detector's false alarms on them at {budgets} per day, and in the "
             f"longest wrong-class streaks also the {res['pair_runs']} validation two-fault "
             "runs whose margin training keeps (no test run), with the shipped model: "
             f"evidence floor {res['floor']} σ (the "
             f"{res['floor_quantile_of_chance_alarms']:g} quantile of the chance alarms' "
             f"|v|), streak {_per_class(ship['streak'])} at the commit level {res['commit']}.",
             "",
             "| lever | f1 / f2 / f3 / f4 accuracy | worst suite | runs ending right (wrong) "
             "| false-alarm samples named: validation runs / chance alarms / looser budgets "
             "| near misses | longest wrong-class streak (streak length) |",
             "|---|---|---|---|---|---|---|"]
    for name, v in lv.items():
        acc = " / ".join(_pct(v["accuracy"][f"f{i + 1}"]) for i in range(len(v["streak"])))
        streaks = ", ".join(f"f{i + 1} {a} ({k})" for i, (a, k) in
                            enumerate(zip(v["longest_wrong_streak"], v["streak"])))
        near = str(v["near_misses"]) + (f" ({', '.join(v['near_miss_runs'])})"
                                        if v["near_miss_runs"] else "")
        lines.append(f"| {name} | {acc} | {_pct(v['worst_suite_accuracy'])} | "
                     f"{v['final_right']} of {v['detected_runs']} ({v['final_wrong']}) | "
                     f"{v['false_alarm_named']} of {v['false_alarm_samples']} / "
                     f"{v['stand_in_alarm_named']} of {v['stand_in_alarm_samples']} / "
                     f"{v['budget_alarm_named']} of {v['budget_alarm_samples']} | {near} | "
                     f"{streaks} |")
    lines += ["", "The longest wrong-class streak per suite (shipped rule): " + "; ".join(
        f"{s} {_per_class(v)}" for s, v in res["longest_wrong_streak_by_suite"].items()) + "."]
    for name, v in lv.items():
        if "far_rejected_weak" in v:
            w = v["far_rejected_weak"]
            lines.append("")
            lines.append(f"Of the present-and-detected samples over the floor that the distance "
                         f"limit rejects, those the row \"{name}\" accepts: "
                         f"{w['faults']['weak']} of {w['faults']['rejected']} on the four "
                         f"faults' runs, {w['library']['weak']} of {w['library']['rejected']} "
                         "on the library faults'.")
    return "\n".join(lines + strong_lines(res["strong_streak"], ship["streak"])
                     + friction_lines(res["friction"]))


def strong_lines(st: dict, streak: list[int]) -> list[str]:
    """The block's sentence on the strong streak's levels (``choose_strong``)."""
    def words(lengths: list[int]) -> str:
        return ", ".join(strong_words(lengths, streak))

    per = "; ".join(f"at {level}: longest {_per_class(v['longest_wrong'])}, chosen "
                    f"{words(v['chosen'])}" for level, v in st["levels"].items())
    chosen = st["chosen"]
    kept = ("none" if chosen["strong"] is None else
            f"{chosen['strong']:g} with f1, f2, f3, f4 {words(chosen['strong_streak'])}")
    return ["", "The strong streak as `choose_strong` sets it on these runs, per level tried "
            "(the longest streak a run builds for each class as the wrong class at that "
            f"level, and the strong lengths chosen): {per}; level kept: {kept}."]


def friction_lines(fr: dict) -> list[str]:
    """The block's part on f4 under the floor against the false alarms' ``e_ff``."""
    fa = "; ".join(f"`{x['run']}`, {x['samples']} samples, e_ff {x['first']} σ at its first, "
                   f"{x['peak']} σ at its peak ({x['peak_at']} samples in) and {x['last']} σ "
                   f"at its last" for x in fr["detector_false_alarms"])
    lo = fr["looser_budgets_reaching_1"]
    lines = ["", "Friction under the floor against the false alarms, by the fuel-path "
             "residual's dynamic energy e_ff: f4's present-and-detected samples under the "
             f"floor ({fr['f4_under_floor_samples']}, whether published right or not; e_ff "
             f"median {fr['f4_under_floor_median']} σ); the detector's false alarm on the "
             f"validation runs ({fa}); at looser budgets {lo['episodes']} false-alarm "
             f"episodes reach 1 σ (in {', '.join(f'`{r}`' for r in lo['runs'])}), each at "
             f"its peak by sample {lo['latest_peak_at']} of the episode.", "",
             "| e_ff at or over | share of f4's samples under the floor | longest stretch "
             "of them per f4 run | longest stretch in the detector's false alarms: "
             "validation runs / looser budgets | in the chance alarms |",
             "|---|---|---|---|---|"]
    for L, v in fr["levels"].items():
        lines.append(f"| {L} σ | {_pct(v['f4_under_floor_share'])} | "
                     f"{', '.join(map(str, v['f4_under_floor_longest']))} | "
                     f"{v['validation']} / {v['alarms']} | {v['stand_in']} |")
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
