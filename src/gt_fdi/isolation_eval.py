"""Scoring isolators against the goals of generalising isolation (test-role runs only score).

For each run the shipped residual bank gives residuals and the detection
(:func:`gt_fdi.training.isolator.detection`); the default isolator (nearest signature direction
with one decision per episode) and the paper preset (25-15-2 coded MLP with its vote) publish
their classes; the figures are counted as in ``docs/isolation.md``:

* accuracy: published class equal to the truth on samples where the fault is present and
  detected (UNKNOWN counts as not right);
* final class: the last named class of a run whose fault was detected, right in x of N;
* unknown faults: share of their detected samples published UNKNOWN, and runs that end on a
  confident f1-f4;
* two faults at once: the last named class of each run (UNKNOWN, one of the pair, or another);
* size: relative error of the estimate at full severity where the class is right;
* false alarms: detected samples with no fault present that are published with a fault name;
* confidence: the detected samples published with a fault name, by their ``confidence``
  (:data:`CONFIDENCE_BINS`), apart for the single-fault and fault-free runs (how many name the
  sample's true fault) and the unknown-fault runs (where every name is wrong).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import FAULT_LABELS, NONE, UNKNOWN
from gt_fdi.isolate import Isolator, isolate_run, load_classifier
from gt_fdi.isolate.direction import DirectionModel
from gt_fdi.isolate.episode import EpisodeConfig, isolate_episodes
from gt_fdi.training.isolator import FAULTS, PreparedRun, magnitude

NAMED = (1, 2, 3, 4)
#: edges of the confidence bins of the reliability figure (the last bin holds 1.0)
CONFIDENCE_BINS = (0.0, 0.5, 0.8, 0.9, 0.99, 1.0)


def pair_ok(row: dict) -> bool:
    """A two-fault run ends UNKNOWN or on one of its faults (never on another class)."""
    return row["end"] == UNKNOWN or FAULT_LABELS.get(row["end"]) in row["faults"]


def _named(f: np.ndarray) -> np.ndarray:
    return np.isin(f, NAMED)


def decisions(kind: str, r: PreparedRun, model: DirectionModel | None,
              episode: EpisodeConfig | None, paper: Any = None) -> dict[str, np.ndarray]:
    """Published class (and size) per sample of one run for ``kind`` 'default' or 'paper'."""
    if kind == "default":
        R, ready = r.isolator_input(model.channels)
        d = isolate_episodes(model, R, r.detected, ready, episode)
        return {"fault": d.fault, "size": d.size, "detected": d.detected,
                "confidence": d.confidence}
    clf = paper
    iso = Isolator.from_classifier(clf)
    d = isolate_run(clf, clf.residual_mu, clf.residual_sigma, r.residual, r.detected, r.ready,
                    iso.config)
    nan = np.full(len(d.fault), np.nan)  # the paper preset publishes no confidence
    return {"fault": d.fault, "size": nan, "detected": d.detected, "confidence": nan}


def _bin_index(conf: np.ndarray) -> np.ndarray:
    """Bin of each confidence in :data:`CONFIDENCE_BINS` (-1 for NaN)."""
    i = np.searchsorted(CONFIDENCE_BINS, conf, side="right") - 1
    return np.where(np.isfinite(conf), np.clip(i, 0, len(CONFIDENCE_BINS) - 2), -1)


def _add_reliability(rel: list[list[int]], d: dict[str, np.ndarray], truth: np.ndarray) -> None:
    """Count the named detected samples of one run into ``rel`` [right, of] per bin."""
    m = d["detected"] & _named(d["fault"])
    b = _bin_index(d["confidence"][m])
    right = d["fault"][m] == truth[m]
    for i in range(len(rel)):
        rel[i][0] += int((right & (b == i)).sum())
        rel[i][1] += int((b == i).sum())


def _labels(r: PreparedRun) -> list[str]:
    return list(r.run.scenario.fault_labels)


def score(kind: str, known: Sequence[PreparedRun], unknown: Sequence[PreparedRun] = (),
          pairs: Sequence[PreparedRun] = (), model: DirectionModel | None = None,
          episode: EpisodeConfig | None = None, paper: Any = None) -> dict[str, Any]:
    """Every goal figure of one isolator on prepared test runs."""
    acc = {f: [0, 0, 0] for f in FAULTS}
    final = {f: [0, 0] for f in FAULTS}
    size_err: dict[int, list[float]] = {f: [] for f in FAULTS}
    fa = [0, 0]
    changes = []
    wrong_end = []  # detected runs whose last name is another fault
    rel = {k: [[0, 0] for _ in CONFIDENCE_BINS[:-1]] for k in ("known", "unknown")}
    for r in known:
        d = decisions(kind, r, model, episode, paper)
        _add_reliability(rel["known"], d, r.truth)
        f = r.run.fault_code
        fa_mask = (r.truth == NONE) & d["detected"]
        fa[0] += int((fa_mask & _named(d["fault"])).sum())
        fa[1] += int(fa_mask.sum())
        if f == NONE:
            continue
        post = (r.truth == f) & d["detected"]
        acc[f][0] += int((post & (d["fault"] == f)).sum())
        acc[f][1] += int(post.sum())
        acc[f][2] += int((post & _named(d["fault"]) & (d["fault"] != f)).sum())
        if post.any():
            named = d["fault"][post & _named(d["fault"])]
            final[f][1] += 1
            final[f][0] += int(named.size > 0 and named[-1] == f)
            if named.size and named[-1] != f:
                fs = r.run.scenario.fault
                wrong_end.append({"run": r.run.name, "fault": f, "final": int(named[-1]),
                                  "size": fs.size, "ramp": fs.ramp,
                                  "inception": fs.inception})
            changes.append(int(np.sum(named[1:] != named[:-1])))
        full = post & (r.run.fault_size >= r.run.scenario.fault.size * (1 - 1e-9)) \
            & (d["fault"] == f) & np.isfinite(d["size"])
        if full.any():
            true = magnitude(f, r.run.fault_size[full])
            size_err[f].append(float(np.median(np.abs(d["size"][full] - true) / true)))
    unk = {"unknown_samples": 0, "detected_samples": 0, "runs": 0, "runs_end_named": 0,
           "per_run": []}
    for r in unknown:
        d = decisions(kind, r, model, episode, paper)
        _add_reliability(rel["unknown"], d, r.truth)
        post = (r.truth != NONE) & d["detected"]
        if not post.any():
            continue
        unk["runs"] += 1
        unk["detected_samples"] += int(post.sum())
        unk["unknown_samples"] += int((post & ~_named(d["fault"])).sum())
        named = d["fault"][post & _named(d["fault"])]
        end_named = bool(_named(d["fault"][post][-1:]).any())
        unk["runs_end_named"] += int(end_named)
        unk["per_run"].append({"run": r.run.name, "faults": _labels(r),
                               "end": int(d["fault"][post][-1]),
                               "detected": int(post.sum()),
                               "unknown": int(post.sum() - named.size)})
    pair_rows = []
    for r in pairs:
        d = decisions(kind, r, model, episode, paper)
        post = (r.truth != NONE) & d["detected"]
        named = d["fault"][post & _named(d["fault"])]
        end = int(d["fault"][post][-1]) if post.any() else NONE
        pair_rows.append({"run": r.run.name, "faults": _labels(r), "end": end,
                          "last_named": int(named[-1]) if named.size else UNKNOWN,
                          "detected": bool(post.any())})
    return {
        "accuracy": {f"f{f}": {"right": a, "of": n, "named_wrong": w,
                               "percent": 100.0 * a / n if n else None}
                     for f, (a, n, w) in acc.items()},
        "final_class": {f"f{f}": {"right": a, "of": n} for f, (a, n) in final.items()},
        "final_wrong_runs": wrong_end,
        "size_error_median_percent": {f"f{f}": (100.0 * float(np.median(v)) if v else None)
                                      for f, v in size_err.items()},
        "size_runs": {f"f{f}": len(v) for f, v in size_err.items()},
        "false_alarm": {"named": fa[0], "of": fa[1],
                        "percent": 100.0 * fa[0] / fa[1] if fa[1] else None},
        "name_changes_max": max(changes) if changes else None,
        "name_changes_runs": sum(c > 0 for c in changes),
        "unknown": unk, "pairs": pair_rows,
        "confidence_reliability": {k: [
            {"from": lo, "to": hi, "right": a, "of": n}
            for (lo, hi), (a, n) in zip(zip(CONFIDENCE_BINS[:-1], CONFIDENCE_BINS[1:]), v)]
            for k, v in rel.items()},
    }


def load_paper(model_dir: str | Path) -> Any:
    clf, _ = load_classifier(Path(model_dir) / "classifier.json")
    return clf
