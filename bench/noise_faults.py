"""Added sensor noise on each measured channel under the shipped isolator (validation runs).

    python bench/noise_faults.py [--json bench/results/noise_faults.json]

The fault library's ``noise`` kind (extra white noise on one sensor) is a fault the isolator
was never trained on, so it should end UNKNOWN. The test suite holds one such fault out (added
noise on the toc thermocouple); this script asks the same of the other five channels on
validation-role runs built in memory: noise of three times the channel's own white-noise
sigma (the toc case is about 2.9 times), under the random, steps and ramps profiles; seeds
47000 + 10 channel + profile, used nowhere else; not written to scenarios/ so that no training
or calibration step reads them.

Per channel it reports, on the samples where the fault is present and detected by the nodes'
default detector, what the shipped isolator publishes (its episode decision): the share
UNKNOWN, the runs that end on a fault name, and the median rejection distance against the
model's largest accepted distance; and, with the distance test set aside, what the
variance-share check alone rejects (the samples' median share, and how many of those the
model would otherwise accept exceed the limit of the class they support most). Where a
channel's noise is named, it compares that channel's samples with the validation runs of the
named class (``scenarios/isolation/validation``) on three statistics of the noisy channel that
the symptom direction does not use (the first is what the variance share is built from), by
the area under the ROC curve:
the energy about the signed change ``sqrt(LPF[(z - s)^2]) - 1``, the first-difference
energy ``sqrt(LPF[(z_t - z_(t-1))^2] / 2) - 1`` (both 0 on white fault-free residuals) and the
lag-1 autocorrelation about the signed change ``LPF[d_t d_(t-1)] / LPF[d_t^2]`` with
``d = z - s`` (0 on white residuals, near 1 on a slow wander).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from gt_fdi import NONE, OUTPUTS, UNKNOWN
from gt_fdi.isolate.direction import load_direction_model
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolate.symptoms import SymptomConfig
from gt_fdi.paths import models_dir, project_root
from gt_fdi.plant.library import NOISE_FRACTION, SENSOR_LIMITS
from gt_fdi.plant.parameters import PlantParameters, derive
from gt_fdi.plant.sensors import UNITS
from gt_fdi.scenario import Scenario
from gt_fdi.training.episode_grid import published
from gt_fdi.training.isolator import (
    ISOLATOR_CHANNELS,
    ISOLATOR_FILE,
    gate_scheme,
    load_suite,
    prepare,
    residual_stats,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from leaks_vs_f3 import auc  # noqa: E402 - bench/ is not a package

ROOT = project_root()
RESULT = ROOT / "bench" / "results" / "noise_faults.json"
#: the channels whose noise is scored here (toc's is the test suite's held-out fault)
CHANNELS = ("av", "ff", "qoc", "pocc", "pccb")
#: the isolator's residual column of each sensor: the bank's outputs, then the fuel-path
#: residual of ff (av, an input only, has none)
RESIDUAL_OF = {c: i for i, c in enumerate((*OUTPUTS, "ff")[:ISOLATOR_CHANNELS])}
TIMES_SIGMA = 3.0
PROFILES = ("random", "steps", "ramps")
TIMING = ((250, 1000), (600, 300), (400, 0))  # (inception, ramp) per profile, as the library's


def noise_size(channel: str) -> float:
    """:data:`TIMES_SIGMA` times the channel's white-noise sigma, within the library's limit."""
    sigma = derive(PlantParameters())[0][f"sig_{channel}"]
    return float(min(TIMES_SIGMA * sigma, NOISE_FRACTION * SENSOR_LIMITS[channel]))


def noise_runs() -> list[Scenario]:
    """Validation-role added-noise scenarios (in memory)."""
    sys.path.insert(0, str(ROOT / "scenarios"))
    from generate_suites import _profiles  # noqa: PLC0415 - scenarios/ is not a package

    out = []
    for i, ch in enumerate(CHANNELS):
        for p, prof in enumerate(PROFILES):
            seed = 47000 + 10 * i + p
            k0, ramp = TIMING[p]
            out.append(Scenario.from_dict({
                "name": f"val_{ch}_noise_{prof}", "seed": seed, "duration": 2000,
                "role": "validation", "suite": "noise-faults", "noise": {"enabled": True},
                "profile": _profiles(seed, 2000, 0)[prof],
                "faults": [{"type": "noise", "channel": ch, "size": noise_size(ch),
                            "inception": k0, "ramp": ramp}]}))
    return out


def difference_energy(z: np.ndarray, alpha: float) -> np.ndarray:
    """``sqrt(LPF[(z_t - z_(t-1))^2] / 2) - 1`` per column, from the fault-free state."""
    d2 = np.diff(z, axis=0, prepend=z[:1]) ** 2
    out, m = np.empty_like(z), np.full(z.shape[1], 2.0)
    for k in range(len(z)):
        m = m + alpha * (d2[k] - m)
        out[k] = m
    return np.sqrt(out / 2.0) - 1.0


def autocorrelation(z: np.ndarray, cfg: SymptomConfig) -> np.ndarray:
    """``LPF[d_t d_(t-1)] / LPF[d_t^2]`` of one column about its signed change ``s``
    (``d = z - s``), from the fault-free state (white: 0)."""
    s = cc = 0.0
    ee, prev = 1.0, 0.0
    out = np.empty_like(z)
    for k, zk in enumerate(z):
        s += cfg.alpha_signed * (zk - s)
        d = zk - s
        ee += cfg.alpha_energy * (d * d - ee)
        cc += cfg.alpha_energy * (d * prev - cc)
        prev = d
        out[k] = cc / ee
    return out


def statistics(runs: list, column: int, mu: np.ndarray, sd: np.ndarray,
               cfg: SymptomConfig) -> dict[str, np.ndarray]:
    """The three statistics of one residual column on present-and-detected samples (the
    energy about the signed change is the runs' own variance-share column)."""
    about, diff, corr = [], [], []
    for r in runs:
        R, ready = r.isolator_input(ISOLATOR_CHANNELS)
        m = (r.truth != NONE) & r.detected & ready
        about.append(r.symptoms[m, cfg.n_features(R.shape[1]) + column])
        z = np.where(ready[:, None], (R - mu) / sd, 0.0)
        diff.append(difference_energy(z, cfg.alpha_energy)[m, column])
        corr.append(autocorrelation(z[:, column], cfg)[m])
    return {"energy_about_signed_change": np.concatenate(about),
            "first_difference_energy": np.concatenate(diff),
            "lag1_autocorrelation": np.concatenate(corr)}


def score(model, cfg: EpisodeConfig, runs: list) -> dict:
    """What the isolator publishes on one channel's runs."""
    ev = [model.evaluate(r.symptoms) for r in runs]
    pub = published(model, runs, cfg, ev)
    det = unk = 0
    ends, dist = [], []
    for r, e, p in zip(runs, ev, pub, strict=True):
        m = (r.truth != NONE) & r.detected & r.ready
        det += int(m.sum())
        unk += int((p[m] == UNKNOWN).sum())
        if m.any() and int(p[m][-1]) in model.faults:
            ends.append([r.run.name, int(p[m][-1])])
        dist.append(e.distance[m])
    d = np.concatenate(dist)
    named = sorted({f for _, f in ends})
    return {"runs": len(runs), "runs_detected": sum(bool(((r.truth != NONE) & r.detected).any())
                                                    for r in runs),
            "detected_samples": det, "unknown_samples": unk,
            "unknown_share": round(unk / det, 4) if det else None,
            "runs_ending_named": ends, "named": named,
            "median_distance": round(float(np.nanmedian(d)), 2) if d.size else None}


def share_check(model, runs: list) -> dict:
    """The variance-share check on one channel's present-and-detected samples, the distance
    test aside: the median share, and of the samples the model would accept without the
    check (evidence strong enough, any distance) how many the check rejects, by the class they
    support most."""
    checked = replace(model, max_distance=math.inf)
    plain = replace(checked, share_limit=None)
    share, kept, rejected, best = [], 0, 0, []
    for r in runs:
        m = (r.truth != NONE) & r.detected & r.ready
        e = plain.evaluate(r.symptoms[m])
        share.append(e.share)
        kept += int(e.accepted.sum())
        rejected += int((e.accepted & ~checked.evaluate(r.symptoms[m]).accepted).sum())
        best.append(np.asarray(model.faults)[e.best[e.accepted]])
    b = np.concatenate(best) if best else np.array([], int)
    sh = np.concatenate(share) if share else np.array([])
    return {"median_share": round(float(np.nanmedian(sh)), 3) if sh.size else None,
            "accepted_without_distance": kept, "rejected_by_share": rejected,
            "most_probable": {str(f): int((b == f).sum()) for f in model.faults
                              if (b == f).any()}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    path = models_dir() / ISOLATOR_FILE
    model, meta = load_direction_model(path)
    cfg = EpisodeConfig(**meta["extra"]["episode"]["chosen"])
    scheme = gate_scheme(models_dir())
    mu, sd = residual_stats(scheme)
    runs = prepare(scheme, noise_runs(), model.symptom_config)
    val = load_suite(ROOT / "scenarios" / "isolation" / "validation")
    res = {"command": "python bench/noise_faults.py",
           "isolator_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
           "max_distance": round(model.max_distance, 2), "times_sigma": TIMES_SIGMA,
           "share_limit": [None if math.isinf(x) else round(float(x), 3)
                           for x in model.share_limit],
           "channels": {}}
    for ch in CHANNELS:
        mine = [r for r in runs if r.run.name.startswith(f"val_{ch}_noise")]
        row = {"size": round(noise_size(ch), 6), **score(model, cfg, mine), "against": {}}
        if row["detected_samples"]:
            row["share_check"] = share_check(model, mine)
        col = RESIDUAL_OF.get(ch)
        named = row["named"] if col is not None else []
        if named:
            a = statistics(mine, col, mu, sd, model.symptom_config)
        for f in named:  # only the named class's validation runs are simulated
            ref = prepare(scheme, [s for s in val if s.fault.code == f], model.symptom_config)
            b = statistics(ref, col, mu, sd, model.symptom_config)
            row["against"][str(f)] = {"runs": len(ref), "samples": int(len(b[next(iter(b))])),
                                      **{k: round(auc(a[k], b[k]), 3) for k in a},
                                      "medians": {k: [round(float(np.median(a[k])), 3),
                                                      round(float(np.median(b[k])), 3)]
                                                  for k in a}}
        res["channels"][ch] = row
        print(f"{ch} noise {row['size']:g}: detected in {row['runs_detected']} of "
              f"{row['runs']} runs, {row['detected_samples']} samples, UNKNOWN "
              f"{row['unknown_samples']} ({row['unknown_share']}), runs ending named "
              f"{row['runs_ending_named']}, median distance {row['median_distance']} "
              f"(largest accepted {res['max_distance']})")
        if "share_check" in row:
            sc = row["share_check"]
            print(f"  variance share: median {sc['median_share']}; the distance test aside, "
                  f"{sc['rejected_by_share']} of {sc['accepted_without_distance']} accepted "
                  f"samples rejected by the share check (most probable {sc['most_probable']})")
        for f, v in row["against"].items():
            print(f"  against f{f} ({v['runs']} validation runs, {v['samples']} samples): AUC "
                  f"energy about the signed change {v['energy_about_signed_change']}, "
                  f"first-difference energy {v['first_difference_energy']}, lag-1 "
                  f"autocorrelation {v['lag1_autocorrelation']}")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


def noise_block(res: dict) -> str:
    """The doc block of docs/isolation.md, from bench/results/noise_faults.json."""
    lines = [
        f"Measured by `{res['command']}` with the shipped isolator on validation-role runs "
        f"built in memory (noise of {res['times_sigma']:g} times the channel's white-noise "
        "sigma, three profiles per channel; seeds in the script; read by no training or "
        "calibration step), on the samples where the fault is present and detected:", "",
        "| sensor | noise sigma | runs detected | detected samples | published UNKNOWN | "
        f"runs ending on a fault name | median distance (largest accepted "
        f"{res['max_distance']:g}) |", "|---|---|---|---|---|---|---|"]
    for ch, v in res["channels"].items():
        share = "-" if v["unknown_share"] is None else f"{100 * v['unknown_share']:.1f} %"
        ends = ", ".join(f"{n} (f{f})" for n, f in v["runs_ending_named"]) or "none"
        med = "-" if v["median_distance"] is None else f"{v['median_distance']:g}"
        lines.append(f"| {ch} | {v['size']:.4g} {UNITS[ch]} | {v['runs_detected']} of "
                     f"{v['runs']} | {v['detected_samples']} | {share} | {ends} | {med} |")
    lim = ", ".join(f"f{i + 1} {'none' if x is None else f'{x:g}'}"
                    for i, x in enumerate(res["share_limit"]))
    lines += ["", "The variance-share check (limits " + lim + ") on the same samples, the "
              "distance test aside: of the samples the model would accept without the check "
              "(evidence strong enough, at any distance), those whose share exceeds the limit "
              "of the class they support most:", "",
              "| sensor | median variance share | accepted without the distance test | "
              "rejected by the share check | most probable class of those accepted |",
              "|---|---|---|---|---|"]
    for ch, v in res["channels"].items():
        if "share_check" in v:
            sc = v["share_check"]
            top = ", ".join(f"f{f} {n}" for f, n in sc["most_probable"].items()) or "-"
            lines.append(f"| {ch} | {sc['median_share']:g} | {sc['accepted_without_distance']} "
                         f"| {sc['rejected_by_share']} | {top} |")
    for ch, v in res["channels"].items():
        for f, a in v["against"].items():
            lines += ["", f"The {ch} noise samples against the {a['samples']} samples of the "
                      f"{a['runs']} f{f} validation runs, on the {ch} residual channel (area "
                      "under the ROC curve; 0.5 is no separation, 0 or 1 full separation): "
                      f"energy about the signed change {a['energy_about_signed_change']:.3f}, "
                      f"first-difference energy {a['first_difference_energy']:.3f}, lag-1 "
                      f"autocorrelation about the signed change "
                      f"{a['lag1_autocorrelation']:.3f} (its median "
                      f"{a['medians']['lag1_autocorrelation'][0]:g} on the noise, "
                      f"{a['medians']['lag1_autocorrelation'][1]:g} on f{f})."]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
