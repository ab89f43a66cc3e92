"""Per-sample cost of the default isolator's two sample checks on the classifier node's path.

    ./gt run python bench/isolator_checks_cost.py [--rounds 15] [--samples 2000] [--against F]

``DirectionIsolator.push`` (what ``fdi_classifier_node`` runs per residual message) with the
shipped model against the same model without the lag-correlation check (its symptom filters
without the lag products, no limit) and without both sample checks (no energies about the
signed change either), fed the same residuals and detection of one validation f4 run (the
shipped bank and detector, ``scenarios/isolation/validation``). Rounds alternate the three
variants; the figures are medians over rounds in µs per sample, with each variant's ratio to
the shipped model. Also checks that the three publish the same classes on this run, on which
neither check rejects anything. ``--against`` times another isolator model file in the same
rounds, on as many of the run's residual channels as it takes (e.g. a five-channel model of
an earlier commit: ``git show <commit>:models/isolator.json > /tmp/five.json``), with its
own episode settings; its classes are not compared.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.isolate.episode import DirectionIsolator, EpisodeConfig
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.isolator import (
    ISOLATOR_CHANNELS,
    ISOLATOR_FILE,
    gate_scheme,
    load_suite,
    prepare,
)

sys.path.insert(0, str(Path(__file__).parent))
from alternate import alternating  # noqa: E402

RUN = "iso_valid_f4_steps_01"


def variants(model) -> dict:
    """The shipped model and the same model without one, then both, of its sample checks."""
    scfg = model.symptom_config
    no_lag = replace(model, corr_limit=None, symptom_config=replace(scfg, lag_correlation=False))
    none = replace(no_lag, share_limit=None,
                   symptom_config=replace(scfg, lag_correlation=False, variance_share=False))
    return {"shipped": model, "without the lag check": no_lag, "without both checks": none}


def one_pass(model, cfg: EpisodeConfig, R: np.ndarray, det: np.ndarray,
             ready: np.ndarray) -> tuple[float, list[int]]:
    """Seconds for every sample of the run through a fresh isolator, and its classes."""
    iso = DirectionIsolator(model, cfg)
    out = []
    t0 = time.perf_counter()
    for k in range(len(R)):
        out.append(iso.push(R[k], bool(det[k]), bool(ready[k]), sample=k).fault)
    return time.perf_counter() - t0, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--against", default=None, help="another isolator model file to time")
    args = ap.parse_args(argv)
    model, meta = load_direction_model(models_dir() / ISOLATOR_FILE)
    cfg = EpisodeConfig(**meta["extra"]["episode"]["chosen"])
    scheme = gate_scheme(models_dir())
    sc = [s for s in load_suite(project_root() / "scenarios/isolation/validation")
          if s.name == RUN]
    (run,) = prepare(scheme, sc, model.symptom_config)
    R, ready = run.isolator_input(ISOLATOR_CHANNELS)
    n = min(args.samples, len(R))
    R, ready, det = R[:n], ready[:n], run.detected[:n]
    runs = {k: (m, cfg, R, ready) for k, m in variants(model).items()}
    if args.against:
        other, om = load_direction_model(args.against)
        Ro, ro = run.isolator_input(other.channels)
        runs[f"{other.channels}-channel file"] = (
            other, EpisodeConfig(**om["extra"]["episode"]["chosen"]), Ro[:n], ro[:n])
    classes = {}

    def timed(k: str) -> float:
        m, c, Rk, rk = runs[k]
        t, classes[k] = one_pass(m, c, Rk, det, rk)
        return 1e6 * t / n

    times = alternating({k: lambda k=k: timed(k) for k in runs}, args.rounds)
    same = all(classes[k] == classes["shipped"] for k in variants(model))
    base = statistics.median(times["shipped"])
    print(f"DirectionIsolator.push on {RUN} ({n} samples, {int(det.sum())} detected), "
          f"{args.rounds} rounds, median µs per sample:")
    for k, ts in times.items():
        m = statistics.median(ts)
        print(f"  {k:24s} {m:8.1f} µs   ratio to shipped {m / base:.3f}   "
              f"(min {min(ts):.1f}, max {max(ts):.1f})")
    print(f"same classes published by all three: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
