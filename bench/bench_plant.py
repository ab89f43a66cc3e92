"""Plant simulator throughput: simulated samples per wall-clock second.

Prints the median of several repeats for one long run (block path), for a batch of runs in one
C call, for a batch run one after the other from Python, and for the per-sample ``step()`` path
(the live node), with the ratio to real time (12.5 samples/s) and to the 125,000 samples/s
target.  Usage: ``python bench/bench_plant.py [--samples N] [--runs R] [--repeats K]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from gt_fdi import SAMPLE_TIME
from gt_fdi.plant import Simulator, simulate_batch
from gt_fdi.scenario import Scenario, builtin_dir, load_scenario

TARGET = 125_000.0
REAL_TIME = 1.0 / SAMPLE_TIME


def _scenario(base: Scenario, seed: int, n: int) -> Scenario:
    return Scenario.from_dict({**base.to_dict(), "seed": seed, "duration": n})


def _time(fn, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=100_000)
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    base = load_scenario(builtin_dir() / "f1_nominal.toml")
    n, runs = args.samples, args.runs

    one = _scenario(base, 1, n)
    Simulator(one)  # warm the steady-state cache and the kernel
    single = _time(lambda: Simulator(one).run(), args.repeats)

    sc = [_scenario(base, 100 + i, n // 4) for i in range(runs)]
    batch_c = _time(lambda: simulate_batch(sc), args.repeats)
    batch_py = _time(lambda: [Simulator(s).run() for s in sc], args.repeats)

    live_n = 20_000
    live_sc = _scenario(base, 2, live_n)

    def live() -> None:
        sim = Simulator(live_sc)
        for _ in range(live_n):
            sim.step()

    step = _time(live, max(1, args.repeats // 2))

    rows = [
        ("single run (block)", n, single),
        (f"batch of {runs} (one C call)", runs * (n // 4), batch_c),
        (f"batch of {runs} (Python loop)", runs * (n // 4), batch_py),
        ("per-sample step()", live_n, step),
    ]
    print(f"plant bench: median of {args.repeats} repeats, sample time {SAMPLE_TIME} s")
    print(f"{'case':32s} {'samples':>9s} {'wall s':>8s} {'samples/s':>11s} "
          f"{'x real time':>12s} {'x target':>9s}")
    for name, count, wall in rows:
        rate = count / wall
        print(f"{name:32s} {count:9d} {wall:8.3f} {rate:11.0f} {rate / REAL_TIME:12.0f} "
              f"{rate / TARGET:9.2f}")


if __name__ == "__main__":
    main()
