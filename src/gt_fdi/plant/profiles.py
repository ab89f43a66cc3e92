"""Valve-angle operating profiles (rad per sample) from a scenario's ``ProfileSpec``.

Random profiles use their own PCG64 stream (seeded from the scenario seed), separate from the
sensor-noise stream, so a scenario and its fault-free, noise-free twin see the same profile.
"""

from __future__ import annotations

import numpy as np

from gt_fdi.scenario import ProfileSpec


def rng_streams(seed: int) -> tuple[np.random.Generator, np.random.Generator]:
    """(profile generator, noise generator), independent PCG64 streams of one seed."""
    prof, noise = np.random.SeedSequence(seed).spawn(2)
    return np.random.Generator(np.random.PCG64(prof)), np.random.Generator(np.random.PCG64(noise))


def _table(points: list[list[float]], n: int) -> np.ndarray:
    ks = np.array([p[0] for p in points], dtype=np.float64)
    vs = np.array([p[1] for p in points], dtype=np.float64)
    return np.interp(np.arange(n, dtype=np.float64), ks, vs)


def _steps(initial: float, steps: list[list[float]], n: int) -> np.ndarray:
    av = np.full(n, float(initial))
    for k, v in steps:
        if int(k) < n:
            av[int(k):] = v
    return av


def _ramps(p: dict, n: int) -> np.ndarray:
    lo, hi, ramp, hold = p["low"], p["high"], int(p["ramp"]), int(p["hold"])
    a, b = (lo, hi) if p["start"] == "low" else (hi, lo)
    one = np.concatenate([np.full(hold, a), np.linspace(a, b, ramp, endpoint=False),
                          np.full(hold, b), np.linspace(b, a, ramp, endpoint=False)])
    reps = n // len(one) + 1
    return np.tile(one, reps)[:n]


def _random(p: dict, n: int, rng: np.random.Generator) -> np.ndarray:
    lo, hi = p["low"], p["high"]
    v = p["initial"] if p["initial"] is not None else lo + (hi - lo) * rng.random()
    av = np.empty(n)
    k = 0
    while k < n:
        hold = int(rng.integers(p["hold_min"], p["hold_max"] + 1))
        av[k:k + hold] = v
        k += hold
        # next level uniform over [low, high]; moves larger than max_step are ramps no
        # faster than max_rate, smaller ones are steps or (with ramp_fraction) ramps
        target = lo + (hi - lo) * rng.random()
        ramp = rng.random() < p["ramp_fraction"]
        if ramp or abs(target - v) > p["max_step"]:
            length = int(rng.integers(p["ramp_min"], p["ramp_max"] + 1))
            length = max(length, int(np.ceil(abs(target - v) / p["max_rate"])))
            seg = v + (target - v) * np.arange(1, length + 1) / length
            av[k:k + length] = seg[: max(0, min(length, n - k))]
            k += length
        v = target
    return av


def valve_profile(spec: ProfileSpec, n: int, rng: np.random.Generator) -> np.ndarray:
    """Valve angle av [rad] for samples 0..n-1."""
    p = spec.params
    if spec.kind == "constant":
        return np.full(n, float(p["value"]))
    if spec.kind == "steps":
        return _steps(p["initial"], p["steps"], n)
    if spec.kind == "table":
        return _table(p["points"], n)
    if spec.kind == "ramps":
        return _ramps(p, n)
    if spec.kind == "random":
        return _random(p, n, rng)
    raise ValueError(f"unknown profile kind {spec.kind!r}")
