"""Can a leak be told from f3 (seal damage) on validation runs? Symptom features compared.

    python bench/leaks_vs_f3.py [--json bench/results/leaks_vs_f3.json]

f3 is a turbine efficiency loss together with a rotor bypass leak, so a pure turbine leak or
a compressor bleed leak moves the residuals much like it. This script builds validation-role
leak runs in memory (the two leak kinds of the fault library at three sizes, under the random,
steps and ramps profiles; seeds 43000 + ..., used nowhere else; not written to scenarios/ so
that no training or calibration step reads them) and compares them with the f3 runs of
``scenarios/isolation/validation`` on the samples where the fault is present and detected by
the nodes' default detector:

* per feature of the unit symptom direction ``u`` (and the evidence length), the area under
  the ROC curve leak vs f3 (0.5: no separation, 0 or 1: full separation);
* the per-sample accuracy of the best single threshold on that feature, and how the shipped
  isolator names the leak samples (share accepted as f3, rejected).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from gt_fdi import NONE, OUTPUTS
from gt_fdi.isolate.direction import direction_features, load_direction_model
from gt_fdi.isolate.symptoms import SymptomConfig, symptom_names
from gt_fdi.paths import models_dir, project_root
from gt_fdi.scenario import Scenario
from gt_fdi.training.isolator import ISOLATOR_FILE, gate_scheme, load_suite, prepare

ROOT = project_root()
LEAKS = ("turbine_leak", "bleed_leak")
SIZES = (1.5, 3.0, 5.0)  # % of the flow
PROFILES = ("random", "steps", "ramps")
TIMING = ((250, 1000), (600, 300), (400, 0))


def leak_runs() -> list[Scenario]:
    """Validation-role leak scenarios (in memory)."""
    import sys

    sys.path.insert(0, str(ROOT / "scenarios"))
    from generate_suites import _profiles

    out = []
    for i, kind in enumerate(LEAKS):
        for j, size in enumerate(SIZES):
            for p, prof in enumerate(PROFILES):
                seed = 43000 + 100 * i + 10 * j + p
                k0, ramp = TIMING[p]
                out.append(Scenario.from_dict({
                    "name": f"val_{kind}_{size:g}_{prof}", "seed": seed, "duration": 2000,
                    "role": "validation", "suite": "leaks-vs-f3", "noise": {"enabled": True},
                    "profile": _profiles(seed, 2000, 0)[prof],
                    "faults": [{"type": kind, "size": size, "inception": k0, "ramp": ramp}]}))
    return out


def auc(a: np.ndarray, b: np.ndarray) -> float:
    """P(a > b) + P(a = b) / 2 (Mann-Whitney)."""
    x = np.concatenate([a, b])
    r = np.argsort(np.argsort(x, kind="stable"), kind="stable").astype(float) + 1
    return float((r[: len(a)].sum() - len(a) * (len(a) + 1) / 2) / (len(a) * len(b)))


def best_split(a: np.ndarray, b: np.ndarray) -> float:
    """Balanced accuracy of the best single threshold separating a from b."""
    cand = np.quantile(np.concatenate([a, b]), np.linspace(0.01, 0.99, 99))
    return float(max(max(0.5 * (np.mean(a > c) + np.mean(b <= c)),
                         0.5 * (np.mean(a <= c) + np.mean(b > c))) for c in cand))


def detected(runs: list) -> np.ndarray:
    return np.concatenate([r.symptoms[(r.truth != NONE) & r.detected
                                      & np.all(np.isfinite(r.symptoms), axis=1)]
                           for r in runs])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(ROOT / "bench" / "results" / "leaks_vs_f3.json"))
    args = ap.parse_args(argv)
    scheme = gate_scheme(models_dir())
    model, _ = load_direction_model(models_dir() / ISOLATOR_FILE)
    f3 = [s for s in load_suite(ROOT / "scenarios" / "isolation" / "validation")
          if s.fault.code == 3]
    P3, PL = (prepare(scheme, s, model.symptom_config) for s in (f3, leak_runs()))
    S3 = detected(P3)
    channels = (*OUTPUTS, "ff", "toc_parity")[:model.channels]
    names = [f"u_{n}" for n in symptom_names(SymptomConfig(), channels)] + ["evidence_length"]
    res = {"f3_runs": len(P3), "f3_samples": int(len(S3)), "leaks": {}}
    u3, n3 = direction_features(S3[:, :model.n_in])
    F3 = np.c_[u3, n3]
    for kind in LEAKS:
        SL = detected([r for r in PL if r.run.name.startswith(f"val_{kind}")])
        uL, nL = direction_features(SL[:, :model.n_in])
        FL = np.c_[uL, nL]
        ev = model.evaluate(SL)
        f3i = model.index(3)
        feats = {n: {"auc": round(auc(FL[:, j], F3[:, j]), 3),
                     "best_threshold_balanced_accuracy": round(best_split(FL[:, j],
                                                                          F3[:, j]), 3)}
                 for j, n in enumerate(names)}
        res["leaks"][kind] = {
            "runs": len(SIZES) * len(PROFILES), "samples": int(len(SL)),
            "accepted_as_f3": round(float(np.mean(ev.accepted & (ev.best == f3i))), 4),
            "rejected": round(float(np.mean(~ev.accepted)), 4),
            "mean_u": np.round(uL.mean(axis=0), 3).tolist(), "features": feats}
    res["f3_mean_u"] = np.round(u3.mean(axis=0), 3).tolist()
    print(f"f3: {len(P3)} validation runs, {len(S3)} present-and-detected samples")
    print("mean u f3   ", res["f3_mean_u"])
    for kind, v in res["leaks"].items():
        print(f"{kind}: {v['runs']} runs, {v['samples']} samples; shipped isolator: "
              f"{100 * v['accepted_as_f3']:.1f} % accepted as f3, {100 * v['rejected']:.1f} % "
              "rejected")
        print("mean u leak ", v["mean_u"])
        for n, f in v["features"].items():
            print(f"  {n:10s} AUC {f['auc']:.3f}  best single threshold "
                  f"{100 * f['best_threshold_balanced_accuracy']:.1f} % balanced")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
