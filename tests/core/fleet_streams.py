"""Shared inputs of the fleet equality tests: short simulated runs and one turbine's mishaps."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gt_fdi.plant.runner import MEASURED, simulate
from gt_fdi.scenario import load_scenario

SCENARIOS = ("f1_nominal", "fault_free", "f3_nominal", "f2_nominal", "f4_nominal")


def site_runs(n: int, length: int, seed0: int = 0) -> np.ndarray:
    """``(length, n, 8)`` measurements of n turbines (scenarios and seeds cycled)."""
    out = np.empty((length, n, len(MEASURED)))
    for i in range(n):
        sc = load_scenario(f"scenarios/{SCENARIOS[i % len(SCENARIOS)]}.toml")
        sc = replace(sc, seed=sc.seed + seed0 + i, duration=length)
        r = simulate(sc)
        out[:, i] = np.column_stack([r[c] for c in MEASURED])
    return out


def mishaps(values: np.ndarray, turbine: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per fleet step ``(sample (T, n), values (T, n, 8), present (T, n))`` where only
    ``turbine`` has a gap (absent), a NaN, an implausible value, a swap of two samples (one
    late), a duplicate and a restart; every other turbine streams 0, 1, 2, ..."""
    T, n, _ = values.shape
    k = np.tile(np.arange(T, dtype=np.int64)[:, None], (1, n))
    v, p = values.copy(), np.ones((T, n), bool)
    j = turbine
    p[300:312, j] = False  # gap
    v[350, j, 3] = np.nan  # NaN toc
    v[380, j, 4] = -5.0  # impossible pocc
    k[420, j], k[421, j] = 421, 420  # reordered: 420 arrives after 421 (late, dropped)
    v[420, j], v[421, j] = values[421, j], values[420, j]
    k[450, j] = 449  # duplicate of 449
    v[450, j] = values[449, j]
    k[500:, j] = np.arange(T - 500)  # restart from 0
    return k, v, p
