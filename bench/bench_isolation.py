"""The isolation goals on test-role runs: the default isolator beside the paper preset.

    python bench/bench_isolation.py [--json bench/results/isolation.json] [--max-runs N]

Runs: ``scenarios/isolation/test`` and ``test2`` (:data:`TEST_DIRS`: f1-f4 at 0.3-2x
nominal, ramps 0-1500, inceptions 200-1500, every profile kind, 30 runs per fault, and
fault-free runs), plus, when present, the held-out library
faults and the two-fault runs of ``scenarios/unknown/`` (test role only). Both
isolators see the same residuals and detection of the shipped bank in the same run; the
figures are defined in ``gt_fdi.isolation_eval`` and docs/isolation.md. A third column is the
default isolator with its streak off (``EpisodeConfig.streak`` None), the streak's baseline;
others are the default without one of its sample checks, and with the classifier node's
``streak:=5`` (a shorter streak the grid does not choose on validation, scored here, not
chosen) and with the strong streak ``bench/episode_levers.py`` records (``choose_strong`` on
the validation runs; scored here, not shipped).
"""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys
from dataclasses import replace
from pathlib import Path

from gt_fdi import UNKNOWN
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolation_eval import load_paper, pair_ok, score
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import longest_wrong_streaks, record_runs
from gt_fdi.training.isolator import (
    ISOLATOR_FILE,
    budget_alarms,
    load_suite,
    prepare,
    shipped_isolator,
    stand_in_alarms,
)

sys.path.insert(0, str(Path(__file__).parent))
from isolation_choices import choices_block, streaks_text  # noqa: E402

ROOT = project_root()
#: the test suites of the known faults (scenarios/generate_isolation_suites.py)
TEST_DIRS = ("scenarios/isolation/test", "scenarios/isolation/test2")
#: looser false-alarm budgets of the sequential detector (episodes per day) whose false alarms
#: on the fault-free test runs are scored too: the default budget raises few there
LOOSER_BUDGETS = (10.0, 100.0, 1000.0)


def _optional(folder: Path) -> list:
    return load_suite(folder) if folder.is_dir() and any(folder.glob("*.toml")) else []


def _pct(a: int, n: int) -> str:
    return f"{100.0 * a / n:.1f} % ({a} of {n})" if n else "—"


def _unknown_by_fault(v: dict) -> dict[str, list[int]]:
    """Per held-out fault: samples not named, detected samples, runs ending named, runs."""
    per: dict[str, list[int]] = {}
    for r in v["unknown"]["per_run"]:
        a = per.setdefault(" + ".join(r["faults"]), [0, 0, 0, 0])
        a[0] += r["unknown"]
        a[1] += r["detected"]
        a[2] += int(r["end"] in (1, 2, 3, 4))
        a[3] += 1
    return per


#: the columns of the goal table: result key and heading (a key absent from the JSON is left
#: out); ``streak_off`` is the default isolator with its streak off, the baseline of the
#: streak, and the two ``*_check_off`` columns the default without one of its sample checks,
#: the baselines of those checks; ``streak_5`` is the default with the classifier node's
#: ``streak:=5`` (5 for every class), a plant's option that the grid does not choose
#: (docs/isolation.md, "What the waits protect"), scored here, not chosen; ``strong`` is the
#: default with the strong streak ``choose_strong`` sets on the validation runs (as
#: ``bench/episode_levers.py`` records it), which the shipped isolator does not carry
COLUMNS = (("default", "default"), ("streak_off", "default, streak off"),
           ("share_check_off", "default, variance-share check off"),
           ("lag_check_off", "default, lag-correlation check off"),
           ("streak_5", "default, streak:=5 (not chosen)"),
           ("strong", "default with the strong streak chosen on validation (not shipped)"),
           ("paper", "paper preset"))
#: the model fields each ``*_check_off`` column sets to None (no check)
CHECKS_OFF = {"share_check_off": "share_limit", "lag_check_off": "corr_limit"}


def _percent_or_dash(e: float | None) -> str:
    return "—" if e is None else f"{e:.1f} %"


def _unknown_cell(not_named: int, detected: int, ended_named: int, runs: int) -> str:
    return f"{_pct(not_named, detected)}; {ended_named} of {runs}"


def _reliability_cell(v: dict, runs: str, i: int) -> str:
    """One confidence bin: right of named (known runs) or named samples (unknown-fault
    runs); a dash for an isolator that publishes no confidence."""
    rel = v["confidence_reliability"]
    if not any(b["of"] for k in rel for b in rel[k]):
        return "—"
    b = rel[runs][i]
    return str(b["of"]) if runs == "unknown" else _pct(b["right"], b["of"])


def _pair_cell(rows: list[dict]) -> str:
    return (f"{sum(pair_ok(r) for r in rows)} of {len(rows)}; "
            f"{sum(r['end'] == UNKNOWN for r in rows)} of {len(rows)}")


def table(res: dict, columns: tuple[tuple[str, str], ...] = COLUMNS) -> str:
    cols = [(res[k], head) for k, head in columns if k in res]
    d = cols[0][0]
    rows = ["| figure | " + " | ".join(h for _, h in cols) + " |",
            "|---|" + "---|" * len(cols)]

    def row(label: str, cell) -> None:
        rows.append(f"| {label} | " + " | ".join(cell(v) for v, _ in cols) + " |")

    for f in ("f1", "f2", "f3", "f4"):
        row(f"{f} accuracy on present-and-detected samples",
            lambda v, f=f: _pct(v["accuracy"][f]["right"], v["accuracy"][f]["of"]))
    for f in ("f1", "f2", "f3", "f4"):
        row(f"{f} present-and-detected samples named another fault",
            lambda v, f=f: _pct(v["accuracy"][f]["named_wrong"], v["accuracy"][f]["of"]))
    row("detected runs whose fault name changes (max changes in one run)",
        lambda v: f"{v['name_changes_runs']} ({v['name_changes_max']})")
    for f in ("f1", "f2", "f3", "f4"):
        row(f"{f} final class right, of detected runs",
            lambda v, f=f: f"{v['final_class'][f]['right']} of {v['final_class'][f]['of']}")
    for f in ("f1", "f2", "f3", "f4"):  # None where an isolator estimates no size
        row(f"{f} size error at full size (median over {d['size_runs'][f]} runs)",
            lambda v, f=f: _percent_or_dash(v["size_error_median_percent"][f]))
    row("false-alarm samples published with a fault name",
        lambda v: _pct(v["false_alarm"]["named"], v["false_alarm"]["of"]))
    if "stand_in_false_alarm" in d:
        row("band-rule chance alarms on the fault-free test runs (stand-in false alarms) "
            "published with a fault name",
            lambda v: _pct(v["stand_in_false_alarm"]["named"], v["stand_in_false_alarm"]["of"]))
    for b in d.get("budget_false_alarm", {}):
        row(f"the detector's own false alarms at a budget of {float(b):g} per day (default "
            f"{res['budget']:g}) on the fault-free test runs, published with a fault name",
            lambda v, b=b: _pct(v["budget_false_alarm"][b]["named"],
                                v["budget_false_alarm"][b]["of"]))
    for runs, what in (("known", "single-fault and fault-free runs, naming the true fault"),
                       ("unknown", "unknown-fault runs (every name wrong)")):
        for i, b in enumerate(d["confidence_reliability"][runs]):
            close = "]" if b["to"] == 1.0 else ")"
            row(f"samples named at confidence [{b['from']:g}, {b['to']:g}{close}: {what}",
                lambda v, runs=runs, i=i: _reliability_cell(v, runs, i))
    unknown = {id(v): _unknown_by_fault(v) for v, _ in cols}
    for name in unknown[id(d)]:
        row(f"unknown fault {name}: detected samples not named f1-f4; runs ending on f1-f4",
            lambda v, name=name: _unknown_cell(*unknown[id(v)][name]))
    for pair in dict.fromkeys(" + ".join(r["faults"]) for r in d["pairs"]):
        row(f"two faults ({pair}): detected runs ending UNKNOWN or on one of the pair; "
            "ending UNKNOWN",
            lambda v, pair=pair: _pair_cell([r for r in v["pairs"] if r["detected"]
                                             and " + ".join(r["faults"]) == pair]))
    return "\n".join(rows)


DOC = ROOT / "docs" / "isolation.md"
RESULT = ROOT / "bench" / "results" / "isolation.json"


def goals_block(res: dict) -> str:
    """The goal table, from bench/results/isolation.json."""
    r = res["runs"]
    return "\n".join([
        f"Measured by `python bench/bench_isolation.py` on {r['test']} test-role runs "
        f"({', '.join(f'`{d}`' for d in r.get('test_dirs', TEST_DIRS))}), {r['unknown']} "
        f"unknown-fault runs and {r['pairs']} "
        f"two-fault runs; every column on the same residuals and detection:", "",
        table(res)])


LEAKS = ROOT / "bench" / "results" / "leaks_vs_f3.json"


def leaks_block(res: dict) -> str:
    """Leaks against f3 on validation runs, from bench/results/leaks_vs_f3.json."""
    kinds = list(res["leaks"])
    head = "| feature | " + " | ".join(f"{k}: AUC, best single threshold" for k in kinds) + " |"
    lines = [
        f"Measured by `python bench/leaks_vs_f3.py` on the present-and-detected samples of "
        f"{res['f3_runs']} f3 validation runs ({res['f3_samples']} samples) and of "
        + ", ".join(f"{v['runs']} validation-role {k} runs ({v['samples']} samples)"
                    for k, v in res["leaks"].items())
        + " (sizes, profiles and seeds in the script; built in memory, read by no training "
        "or calibration step). AUC 0.5 is no separation, 0 or 1 full separation; the best "
        "single threshold is the balanced accuracy of the best cut on that feature alone.", "",
        head, "|---|" + "---|" * len(kinds)]
    for n in res["leaks"][kinds[0]]["features"]:
        cells = [f"{res['leaks'][k]['features'][n]['auc']:.3f}, "
                 f"{100 * res['leaks'][k]['features'][n]['best_threshold_balanced_accuracy']:.1f}"
                 " %" for k in kinds]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    lines += ["", "The shipped isolator on the same leak samples: " + "; ".join(
        f"{k} {100 * v['accepted_as_f3']:.1f} % accepted as f3, {100 * v['rejected']:.1f} % "
        "rejected" for k, v in res["leaks"].items()) + "."]
    return "\n".join(lines)


BOUND = ROOT / "bench" / "results" / "isolation_bound.json"


def _alarms(d: dict, what: str) -> str:
    if not d["samples"]:
        return f"{what}: none"
    lean = ", ".join(f"f{f} {n}" for f, n in d["lean"].items())
    stretches = "stretch" if d["episodes"] == 1 else "stretches"
    return (f"{what}: {d['samples']} samples in {d['episodes']} {stretches} (longest "
            f"{d['longest_episode']} samples), |v| median {d['norm']['0.5']}, 0.9 quantile "
            f"{d['norm']['0.9']}, largest {d['norm']['1']} σ; the class their direction leans "
            f"to: {lean}; longest streak: {streaks_text(d['longest_streak'])}")


def bound_block(res: dict) -> str:
    """The oracle bounds on validation runs, from bench/results/isolation_bound.json."""
    det, si = res["detector_false_alarm"], res["stand_in"]
    lines = [
        f"Measured by `{res['command']}` on the present-and-detected samples of "
        f"{res['validation_runs']} validation runs of the three suites (no test run), with the "
        f"shipped bank, detector and isolator (evidence floor {res['floor']} σ"
        + ("" if res.get("streak") is None else
           f"; streak {streaks_text(res['streak'])} at the commit level {res['commit']:g}; a "
           "false alarm's longest streak counts, per class, the samples in a row it holds "
           "accepted with the class most probable at that level or more, at most what the "
           "rule would count")
        + ").", "",
        "- " + _alarms(det, f"The detector's own false alarms on the {res['fault_free_samples']}"
                       " fault-free samples of these runs"),
        "- " + _alarms(si, f"The band rule's chance alarms on the {res['fault_free_runs']} "
                       "fault-free runs (the stand-in false alarms)"), "",
        "| fault | goal | samples (runs) | UNKNOWN allowed per run, median | shipped isolator | "
        "oracle: first accepted sample with the right class on top | oracle: evidence reaches "
        "the floor | oracle: evidence reaches the detector false alarms' median / largest | "
        "the goal needs a name by evidence | detector false-alarm samples that reach it "
        "(leaning to the fault) | chance alarms that reach it (leaning to the fault) |",
        "|---|---|---|---|---|---|---|---|---|---|---|"]
    for f, v in res["faults"].items():
        b = v["bound"]
        d, c = v["detector_false_alarm_at_or_above"], v["stand_in_at_or_above"]
        lines.append(
            f"| f{f} | {100 * v['goal']:g} % | {v['samples']} ({v['runs']}) | "
            f"{v['unknown_allowed_median']} | {100 * v['shipped']:.2f} % | "
            f"{100 * v['bound_accepted_right']:.2f} % | {100 * b['floor']:.2f} % | "
            f"{100 * b['detector_false_alarm_0.5']:.2f} / "
            f"{100 * b['detector_false_alarm_1']:.2f} % | {v['level_for_goal']} σ | "
            f"{d['samples']} ({d['leaning_to_it']}) | {c['samples']} ({c['leaning_to_it']}) |")
    heads = {"settling": "filters settling after a reset", "under_floor": "evidence under the "
             "floor", "far": "direction unlike every class", "sample_check": "rejected by a "
             "sample check", "other_class_on_top": "another class most probable",
             "right_under_commit": "the right class most probable, under the commit level",
             "right_at_commit": "the right class at the commit level or more (the rule "
             "waiting)", "named_wrong": "named wrong"}
    lost = {f: v["not_right"] for f, v in res["faults"].items() if "not_right" in v}
    if lost:
        after = sum(v["after_first_name"] for v in lost.values())
        lines += ["", "Where the shipped isolator's accuracy goes on the same samples: each "
                  "present-and-detected sample it does not publish right, by what its evidence "
                  "was (a sample counts in the first column that holds; "
                  f"{after} of them come after a run's first name):", "",
                  "| fault | not right | " + " | ".join(heads.values()) + " |",
                  "|---|---|" + "---|" * len(heads)]
        for f, v in lost.items():
            lines.append(f"| f{f} | {sum(v[k] for k in heads)} | "
                         + " | ".join(str(v[k]) for k in heads) + " |")
    lines += ["", f"The shipped isolator on the detector's own false alarms at looser budgets, "
              f"on the {res['fault_free_runs']} fault-free validation runs:", "",
              "| budget (false alarms per day) | detected samples (episodes) | published with a "
              "fault name | runs ending on a fault name | longest streak |",
              "|---|---|---|---|---|"]
    for b, v in res["budgets"].items():
        ends = ", ".join(f"{run} (f{f})" for run, f in v["runs_ending_named"]) or "none"
        lines.append(f"| {b} | {v['samples']} ({v['episodes']}) | {v['named']} | {ends} | "
                     f"{streaks_text(v['longest_streak'])} |")
    return "\n".join(lines)


LEVERS = ROOT / "bench" / "results" / "episode_levers.json"


def strong_episode(ep: EpisodeConfig) -> EpisodeConfig | None:
    """``ep`` with the strong streak ``bench/episode_levers.py`` recorded as ``choose_strong``
    sets it on the validation runs (None: it chose none)."""
    lev = json.loads(LEVERS.read_text())
    shipped = lev["levers"]["shipped"]["streak"]
    if (lev["commit"], shipped) != (ep.commit, [int(k) for k in ep.streaks(len(shipped))]):
        raise SystemExit(f"{LEVERS} is of another isolator (commit {lev['commit']}, streak "
                         f"{shipped}): run python bench/episode_levers.py first")
    chosen = lev["strong_streak"]["chosen"]
    return None if chosen["strong"] is None else replace(ep, **chosen)


def _from_bench(module: str, render: str):
    """The block that bench script ``module`` (on ``sys.path``: bench/) renders from its own
    ``RESULT`` with its function ``render``."""
    def block() -> str:
        m = importlib.import_module(module)
        return getattr(m, render)(json.loads(m.RESULT.read_text()))
    return block


#: the goal figures of the isolator refitted at noise gain 0.25, the validation choice of the
#: noise-gain scan that is not shipped (docs/isolation.md, "Noise widening"): this script's
#: JSON with that isolator in models/
GAIN_RESULT = ROOT / "bench" / "results" / "isolation_noise_x0.25.json"


def gain_block(shipped: dict, other: dict) -> str:
    """The test-run figures of the shipped isolator beside the one at noise gain 0.25."""
    n = shipped["runs"]
    return (f"Measured by `python bench/bench_isolation.py` on the {n['test']} test-role runs, "
            f"{n['unknown']} unknown-fault and {n['pairs']} two-fault runs, once with each "
            "isolator in `models/` (the second run's JSON: "
            f"`bench/results/{GAIN_RESULT.name}`):\n\n"
            + table({"default": shipped["default"], "gain": other["default"],
                     "budget": shipped["budget"]},
                    (("default", "shipped (noise gain 1)"),
                     ("gain", "noise gain 0.25 (validation's first, not shipped)"))))


RENDER = {"isolation-choices": lambda: choices_block(json.loads(
    (ROOT / "models" / ISOLATOR_FILE).read_text())),
          "isolation-goals": lambda: goals_block(json.loads(RESULT.read_text())),
          "isolation-leaks": lambda: leaks_block(json.loads(LEAKS.read_text())),
          "isolation-bound": lambda: bound_block(json.loads(BOUND.read_text())),
          "isolation-filters": _from_bench("symptom_filters", "filters_block"),
          "isolation-noise": _from_bench("noise_faults", "noise_block"),
          "isolation-parity": _from_bench("parity_channel", "parity_block"),
          "isolation-onset": _from_bench("onset_components", "onset_block"),
          "isolation-widening": _from_bench("noise_widening", "widening_block"),
          "isolation-levers": _from_bench("episode_levers", "levers_block"),
          "isolation-losses": _from_bench("isolation_losses", "losses_block"),
          "isolation-two-faults": _from_bench("two_faults", "two_faults_block"),
          "isolation-hours": _from_bench("fault_free_hours", "hours_block"),
          "isolation-widening-test": lambda: gain_block(json.loads(RESULT.read_text()),
                                                        json.loads(GAIN_RESULT.read_text()))}


def block(name: str) -> str:
    text = DOC.read_text()
    m = re.search(f"<!-- {name}:begin -->\n(.*?)\n<!-- {name}:end -->", text, re.S)
    if m is None:
        raise ValueError(f"{DOC.name} has no block {name}")
    return m.group(1)


def update_doc() -> None:
    text = DOC.read_text()
    for name, render in RENDER.items():
        text = re.sub(f"(<!-- {name}:begin -->\n).*?(<!-- {name}:end -->)",
                      lambda m, r=render: m.group(1) + r() + "\n" + m.group(2), text, flags=re.S)
    DOC.write_text(text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    ap.add_argument("--doc", action="store_true", help="only rewrite the blocks of "
                    "docs/isolation.md from the JSON and models/isolator.json")
    ap.add_argument("--max-runs", type=int, default=None, help="first N test runs only")
    ap.add_argument("--model-dir", default=str(models_dir()))
    args = ap.parse_args(argv)
    if args.doc:
        update_doc()
        return 0
    scheme, model, meta, ep = shipped_isolator(args.model_dir)
    paper = load_paper(args.model_dir)
    test = [s for d in TEST_DIRS for s in load_suite(ROOT / d)][: args.max_runs]
    lib = [s for s in _optional(ROOT / "scenarios" / "unknown") if s.role == "test"]
    unknown = [s for s in lib if len(s.fault_labels) == 1]
    pairs = [s for s in lib if len(s.fault_labels) > 1]
    known_r, unk_r, pair_r = (prepare(scheme, s, model.symptom_config)
                              for s in (test, unknown, pairs))
    # the default isolator with its streak off, as the baseline of the streak in the same run
    # and without each of its sample checks, their baselines; and with streak:=5, the option
    episodes = {"default": ep, "streak_off": replace(ep, streak=None),
                "streak_5": replace(ep, streak=5),
                **dict.fromkeys(CHECKS_OFF, ep), "paper": ep}
    if (strong := strong_episode(ep)) is not None:
        episodes["strong"] = strong
    kinds = {k: "paper" if k == "paper" else "default" for k in episodes}
    models = {k: replace(model, **{CHECKS_OFF[k]: None}) if k in CHECKS_OFF else model
              for k in episodes}
    res = {key: score(kinds[key], known_r, unk_r, pair_r, model=models[key],
                      episode=episodes[key], paper=paper) for key in episodes}
    if strong is not None:  # the wrong-class leans at its level that the margin is over
        rec = record_runs(model, known_r, EpisodeConfig(window=strong.window))
        res["strong"]["longest_wrong_streak_at_level"] = [
            int(k) for k in longest_wrong_streaks(rec, strong.strong)]
    # the calibrated detector raises few false alarms on the test runs: the band rule's
    # chance alarms on the same fault-free residuals stand in for them
    stand_in = stand_in_alarms(scheme, known_r)
    # and the detector's own kind of false alarm: the same detector at looser budgets
    looser = {f"{b:g}": budget_alarms(scheme, known_r, b) for b in LOOSER_BUDGETS}
    for key in episodes:
        kind, e = kinds[key], episodes[key]
        m = models[key]
        res[key]["stand_in_false_alarm"] = score(kind, stand_in, model=m, episode=e,
                                                 paper=paper)["false_alarm"]
        res[key]["budget_false_alarm"] = {
            b: score(kind, runs, model=m, episode=e, paper=paper)["false_alarm"]
            for b, runs in looser.items()}
    res["budget"] = scheme.budget
    res["runs"] = {"test": len(test), "test_dirs": list(TEST_DIRS), "unknown": len(unknown),
                   "pairs": len(pairs)}
    res["episode"] = meta["extra"]["episode"]["chosen"]
    print(f"test runs: {len(test)} ({', '.join(TEST_DIRS)}), unknown-fault runs: "
          f"{len(unknown)}, two-fault runs: {len(pairs)}; episode {res['episode']}")
    print(table(res))
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
