"""Wall time of the test suite in one process against on pytest-xdist workers, alternated.

Runs ``python -m pytest`` (inside the project environment: call it through ``./gt run``) with
``-n 0`` and with ``-n N --dist loadfile`` (what ``./gt test`` runs), ``--repeats`` times each
in turn, and prints every wall time, the outcome line of each run, the medians and their
ratio. The whole suite by default; ``--paths`` for a part of it (e.g. ``tests/ros``).

    ./gt run python bench/bench_test_workers.py --repeats 1
"""

from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(paths: list[str], workers: int) -> tuple[float, str]:
    argv = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", str(workers)]
    argv += ["--dist", "loadfile"] if workers else []
    t0 = time.perf_counter()
    p = subprocess.run(argv + paths, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    outcome = [ln for ln in p.stdout.splitlines() if re.search(r"\d+ (passed|failed)", ln)]
    return wall, (outcome[-1].strip("= ") if outcome else f"exit {p.returncode}, no summary")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", nargs="*", default=["tests"], help="pytest paths (default tests)")
    ap.add_argument("--workers", type=int, default=2, help="xdist workers (default 2)")
    ap.add_argument("--repeats", type=int, default=1, help="runs of each, alternated")
    a = ap.parse_args(argv)
    times: dict[int, list[float]] = {0: [], a.workers: []}
    for i in range(a.repeats):
        for w in (0, a.workers):
            wall, outcome = run(a.paths, w)
            times[w].append(wall)
            print(f"run {i + 1}, workers {w}: {wall:.0f} s ({outcome})", flush=True)
    one, many = statistics.median(times[0]), statistics.median(times[a.workers])
    print(f"median wall time: one process {one:.0f} s, {a.workers} workers {many:.0f} s; "
          f"one process / workers = {one / many:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
