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


def mishaps(values: np.ndarray, turbine: int, start: int = 300
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per fleet step ``(sample (T, n), values (T, n, 8), present (T, n))`` where only
    ``turbine`` has, from step ``start`` on, a gap (absent), a NaN, an implausible value, a
    swap of two samples (one late), a duplicate and a restart 200 steps later; every other
    turbine streams 0, 1, 2, ..."""
    T, n, _ = values.shape
    k = np.tile(np.arange(T, dtype=np.int64)[:, None], (1, n))
    v, p = values.copy(), np.ones((T, n), bool)
    j, s = turbine, start
    p[s:s + 12, j] = False  # gap
    v[s + 50, j, 3] = np.nan  # NaN toc
    v[s + 80, j, 4] = -5.0  # impossible pocc
    k[s + 120, j], k[s + 121, j] = s + 121, s + 120  # reordered: the older one is late
    v[s + 120, j], v[s + 121, j] = values[s + 121, j], values[s + 120, j]
    k[s + 150, j] = s + 149  # duplicate
    v[s + 150, j] = values[s + 149, j]
    k[s + 200:, j] = np.arange(T - s - 200)  # restart from 0
    return k, v, p
