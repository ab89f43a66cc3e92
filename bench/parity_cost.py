"""Cost of the toc parity residual on the residual node's path, with the paper's detector.

The residual node computes the toc parity residual on every sample, whatever the detector:
it is a published field (``toc_parity_residual``) the default isolator takes. With the
sequential detector it is also the detector's first channel, so it cannot be left out there;
with ``detector:=paper`` it is computed for the isolator alone. This bench times the node's
per-sample core, :meth:`gt_fdi.residuals.ResidualGenerator.push`, on the same simulated
measurements with the shipped scheme (``detector="paper"``) and with the same scheme without
its parity model, rounds alternating the two so load drifts hit both; figures are medians
over rounds in µs per sample, with their ratio.

    ./gt run python bench/parity_cost.py [--samples N] [--rounds R]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario
from gt_fdi.scheme import ResidualScheme, load_scheme

sys.path.insert(0, str(Path(__file__).parent))
from alternate import alternating  # noqa: E402


def measurements(samples: int) -> np.ndarray:
    """``(samples, 6)`` measurements of the built-in f1 scenario (fault and all)."""
    sc = replace(load_scenario(builtin_dir() / "f1_nominal.toml"), duration=samples)
    return simulate(sc).measurements[:samples]


def per_sample_us(scheme: ResidualScheme, m: np.ndarray) -> float:
    """Wall time of pushing every row of ``m`` through a fresh generator, µs per sample."""
    gen = scheme.generator()
    rows = list(m)
    t0 = time.perf_counter()
    for k, row in enumerate(rows):
        gen.push(k, row)
    return 1e6 * (time.perf_counter() - t0) / len(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=15)
    a = ap.parse_args()
    if a.samples < 100 or a.rounds < 1:
        ap.error("--samples must be >= 100 and --rounds >= 1")
    shipped = load_scheme(detector="paper")
    if shipped.parity is None:
        raise SystemExit("models/ has no toc parity model: nothing to time")
    without = replace(shipped, parity=None)
    m = measurements(a.samples)
    per_sample_us(shipped, m[:200])  # warm caches and the bank's first-call set-up
    per_sample_us(without, m[:200])
    t = alternating({"with": lambda: per_sample_us(shipped, m),
                     "without": lambda: per_sample_us(without, m)}, a.rounds)
    t_with, t_without = t["with"], t["without"]
    w, wo = statistics.median(t_with), statistics.median(t_without)
    print(f"residual generator, detector paper, {a.samples} samples x {a.rounds} alternating "
          "rounds (medians):")
    print(f"  with the toc parity residual (shipped): {w:8.2f} µs per sample")
    print(f"  without it:                             {wo:8.2f} µs per sample")
    print(f"  ratio with / without: {w / wo:.3f}; the parity residual costs "
          f"{w - wo:+.2f} µs per sample")
    print("  per-round ratios: " + ", ".join(f"{x / y:.3f}" for x, y in zip(t_with, t_without)))


if __name__ == "__main__":
    main()
