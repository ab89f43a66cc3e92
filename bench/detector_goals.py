"""The sequential detector's goals (issue 11) from two ``gt-fdi evaluate --json`` files.

Usage::

    ./gt run gt-fdi evaluate scenarios/test --no-sweep --json test.json
    ./gt run gt-fdi evaluate scenarios/long --no-sweep --json long.json
    ./gt run python bench/detector_goals.py test.json long.json

Prints, per false-alarm budget (1 per day, 1 per hour): the false-alarm episodes of the bank
and of the oracle reference on the long fault-free suite, and per fault and size the runs
confirmed (of n) and the median time to confirmed detection (a miss counted as infinite) of the
bank and of the oracle reference through the same detector, with their ratio, and the oracle
with ``ff`` against the fault-free closed-loop twin (shown, not the reference: it knows the
unmeasured load). f4 is counted only over runs whose valve angle moves after inception.
"""

from __future__ import annotations

import json
import sys

import numpy as np

from gt_fdi.evaluation_setup import resolve_scenarios
from gt_fdi.plant import simulate
from gt_fdi.scenario import load_scenario


def _median(times: list[float | None]) -> float:
    x = np.array([np.inf if t is None else t for t in times])
    return float(np.percentile(x, 50, method="inverted_cdf")) if len(x) else float("nan")


def _valve_moves(path, k0: int) -> bool:
    av = simulate(load_scenario(path)).measurements[k0:, 0]
    return float(np.ptp(av)) > 1e-3


def main(test_json: str, long_json: str) -> None:
    test, long = json.loads(open(test_json).read()), json.loads(open(long_json).read())
    paths = {p.stem: p for p in resolve_scenarios(["scenarios/test"])}
    moving = {r["scenario"]: _valve_moves(paths[r["scenario"]], r["k0"])
              for r in test["scenarios"] if r["fault"] == 4}
    for b in test["models"]["detector"]["budgets_per_day"]:
        key = f"{b:g}"
        print(f"budget {key} false alarms per day")
        for src in ("mlp", "oracle"):
            recs = [r["methods"][src]["sequential"][key] for r in long["scenarios"]]
            hours = sum(r["fault_free_hours"] for r in recs)
            eps = sum(r["false_alarm_episodes"] for r in recs)
            print(f"  long suite, {src}: {eps} false-alarm episodes in {hours:.1f} h "
                  f"= {24 * eps / hours:.2f} per day")
        for size in ("nominal", "small"):
            for f in (1, 2, 3, 4):
                rr = [r for r in test["scenarios"]
                      if r["fault"] == f and r["scenario"].startswith(size)
                      and (f != 4 or moving[r["scenario"]])]
                t = {s: [r["methods"][s]["sequential"][key]["detection_time_s"] for r in rr]
                     for s in ("mlp", "oracle")}
                t["closed"] = [r["methods"]["oracle"].get("sequential_closed_loop", {})
                               .get(key, {}).get("detection_time_s") for r in rr]
                det = {s: sum(x is not None for x in v) for s, v in t.items()}
                m, mo = _median(t["mlp"]), _median(t["oracle"])
                ratio = m / mo if np.isfinite(m) and np.isfinite(mo) and mo > 0 else None
                print(f"  {size} f{f}{' (valve moving)' if f == 4 else ''}: bank "
                      f"{det['mlp']} of {len(rr)}, median {m:.1f} s; oracle {det['oracle']} of "
                      f"{len(rr)}, median {mo:.1f} s; ratio "
                      + ("—" if ratio is None else f"{ratio:.2f}")
                      + (f" (oracle with ff against the closed-loop twin: median "
                         f"{_median(t['closed']):.1f} s, not the reference)"
                         if any(x is not None for x in t["closed"]) else ""))


if __name__ == "__main__":
    main(*sys.argv[1:3])
