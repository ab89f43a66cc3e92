"""Added sensor noise on each measured channel under the shipped isolator (validation runs).

    python bench/noise_faults.py [--json bench/results/noise_faults.json]

The fault library's ``noise`` kind (extra white noise on one sensor) is a fault the isolator
was never trained on, so it should end UNKNOWN. The test suite holds such faults out (added
noise on the toc thermocouple, and on the fuel-flow meter at four times its sigma); this
script asks the same of the other five channels on validation-role runs built in memory:
noise of three times the channel's own white-noise sigma (the toc case is about 2.9 times),
under the random, steps and ramps profiles; seeds 47000 + 10 channel + profile, used nowhere
else; not written to scenarios/ so that no training or calibration step reads them.

Per channel it reports, on the samples where the fault is present and detected by the nodes'
default detector, what the shipped isolator publishes (its episode decision): the share
UNKNOWN, the runs that end on a fault name, and the median rejection distance against the
model's largest accepted distance, and beside them, in the same run, the share UNKNOWN and
the runs ending named without its two sample checks (variance share, lag correlation); and,
with the distance test set aside, what each check alone rejects (the samples' median
statistic, and how many of those the model would otherwise accept fail the limit of the class
they support most). Where a channel's noise is named without the checks, it compares that
channel's samples with the validation runs of the named class
(``scenarios/isolation/validation``) on three statistics of the noisy channel that the
symptom direction does not use (the first is what the variance share is built from, the third
what the lag-correlation check reads), by the area under the ROC curve:
the energy about the signed change ``sqrt(LPF[(z - s)^2]) - 1``, the first-difference
energy ``sqrt(LPF[(z_t - z_(t-1))^2] / 2) - 1`` (both 0 on white fault-free residuals) and the
lag-1 autocorrelation about the signed change ``LPF[d_t d_(t-1)] / LPF[d_t^2]`` with
``d = z - s`` (about -0.02 on white residuals, near 1 on a slow wander).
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
#: residual of ff (av, an input only, has none; the toc parity residual, the last column,
#: belongs to no one sensor)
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


def statistics(runs: list, column: int, mu: np.ndarray, sd: np.ndarray,
               cfg: SymptomConfig) -> dict[str, np.ndarray]:
    """The three statistics of one residual column on present-and-detected samples (the
    energy about the signed change and the lag-1 autocorrelation from the runs' own columns
    of the two sample checks)."""
    about, diff, corr = [], [], []
    n = ISOLATOR_CHANNELS
    w, c = cfg.n_features(n) + column, cfg.n_features(n) + n + column
    for r in runs:
        R, ready = r.isolator_input(ISOLATOR_CHANNELS)
        m = (r.truth != NONE) & r.detected & ready
        about.append(r.symptoms[m, w])
        z = np.where(ready[:, None], (R - mu) / sd, 0.0)
        diff.append(difference_energy(z, cfg.alpha_energy)[m, column])
        corr.append(r.symptoms[m, c] / (r.symptoms[m, w] + 1.0) ** 2)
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


#: the isolator's sample checks: the model field of each one's limits, and the Evidence field
#: of its statistic
CHECKS = {"share_check": ("share_limit", "share"), "lag_check": ("corr_limit", "corr")}


def without_checks(model):
    """The model without its sample checks (the variance share and the lag correlation)."""
    return replace(model, **{limit: None for limit, _ in CHECKS.values()})


def sample_check(model, runs: list, check: str) -> dict:
    """One of the sample checks (:data:`CHECKS`) alone on one channel's present-and-detected
    samples, the distance test and the other check aside: the median of its statistic, and of
    the samples the model would accept without any check (evidence strong enough, any
    distance) how many this check rejects, by the class they support most."""
    limit, stat = CHECKS[check]
    plain = replace(without_checks(model), max_distance=math.inf)
    checked = replace(plain, **{limit: getattr(model, limit)})
    values, kept, rejected, best = [], 0, 0, []
    for r in runs:
        m = (r.truth != NONE) & r.detected & r.ready
        e = plain.evaluate(r.symptoms[m])
        values.append(getattr(e, stat))
        kept += int(e.accepted.sum())
        rejected += int((e.accepted & ~checked.evaluate(r.symptoms[m]).accepted).sum())
        best.append(np.asarray(model.faults)[e.best[e.accepted]])
    b = np.concatenate(best) if best else np.array([], int)
    v = np.concatenate(values) if values else np.array([])
    return {"median": round(float(np.nanmedian(v)), 3) if v.size else None,
            "accepted_without_distance": kept, "rejected": rejected,
            "most_probable": {str(f): int((b == f).sum()) for f in model.faults
                              if (b == f).any()}}


def _limits(values) -> list:
    return [None if math.isinf(x) else round(float(x), 3) for x in values]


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
           "share_limit": _limits(model.share_limit), "corr_limit": _limits(model.corr_limit),
           "channels": {}}
    for ch in CHANNELS:
        mine = [r for r in runs if r.run.name.startswith(f"val_{ch}_noise")]
        row = {"size": round(noise_size(ch), 6), **score(model, cfg, mine), "against": {}}
        # the baseline in the same run: the same isolator without its sample checks
        off = score(without_checks(model), cfg, mine)
        row["checks_off"] = {k: off[k] for k in ("unknown_samples", "unknown_share",
                                                 "runs_ending_named", "named")}
        if row["detected_samples"]:
            row.update({c: sample_check(model, mine, c) for c in CHECKS})
        col = RESIDUAL_OF.get(ch)
        named = off["named"] if col is not None else []
        if named:
            a = statistics(mine, col, mu, sd, model.symptom_config)
        for f in named:  # only the named class's validation runs are simulated (the class
            # the noise is named without the checks, the statistics' question)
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
              f"(largest accepted {res['max_distance']}); without the sample checks UNKNOWN "
              f"{off['unknown_samples']} ({off['unknown_share']}), runs ending named "
              f"{off['runs_ending_named']}")
        for c, what in (("share_check", "variance share"), ("lag_check", "lag correlation")):
            if c in row:
                sc = row[c]
                print(f"  {what}: median {sc['median']}; the distance test and the other check "
                      f"aside, {sc['rejected']} of {sc['accepted_without_distance']} accepted "
                      f"samples rejected by it (most probable {sc['most_probable']})")
        for f, v in row["against"].items():
            print(f"  against f{f} ({v['runs']} validation runs, {v['samples']} samples): AUC "
                  f"energy about the signed change {v['energy_about_signed_change']}, "
                  f"first-difference energy {v['first_difference_energy']}, lag-1 "
                  f"autocorrelation {v['lag1_autocorrelation']}")
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")
    return 0


def _lim(values: list) -> str:
    return ", ".join(f"f{i + 1} {'none' if x is None else f'{x:g}'}"
                     for i, x in enumerate(values))


def _ends(runs: list) -> str:
    return ", ".join(f"{n} (f{f})" for n, f in runs) or "none"


def _pct(share: float | None) -> str:
    return "-" if share is None else f"{100 * share:.1f} %"


def noise_block(res: dict) -> str:
    """The doc block of docs/isolation.md, from bench/results/noise_faults.json."""
    lines = [
        f"Measured by `{res['command']}` with the shipped isolator on validation-role runs "
        f"built in memory (noise of {res['times_sigma']:g} times the channel's white-noise "
        "sigma, three profiles per channel; seeds in the script; read by no training or "
        "calibration step), on the samples where the fault is present and detected; the last "
        "two columns are the same isolator without its two sample checks (variance share and "
        "lag correlation), in the same run:", "",
        "| sensor | noise sigma | runs detected | detected samples | published UNKNOWN | "
        f"runs ending on a fault name | median distance (largest accepted "
        f"{res['max_distance']:g}) | without the checks: UNKNOWN | runs ending on a fault "
        "name |", "|---|---|---|---|---|---|---|---|---|"]
    for ch, v in res["channels"].items():
        med = "-" if v["median_distance"] is None else f"{v['median_distance']:g}"
        off = v["checks_off"]
        lines.append(f"| {ch} | {v['size']:.4g} {UNITS[ch]} | {v['runs_detected']} of "
                     f"{v['runs']} | {v['detected_samples']} | {_pct(v['unknown_share'])} | "
                     f"{_ends(v['runs_ending_named'])} | {med} | {_pct(off['unknown_share'])} "
                     f"| {_ends(off['runs_ending_named'])} |")
    lines += ["", f"Each sample check alone (variance-share limits {_lim(res['share_limit'])}; "
              f"lag-correlation limits {_lim(res['corr_limit'])}) on the same samples, the "
              "distance test aside: of the samples the model would accept without any check "
              "(evidence strong enough, at any distance), those the check rejects (a share "
              "above, or a lag correlation below, the limit of the class they support most):",
              "",
              "| sensor | most probable class of those accepted | accepted without the distance "
              "test | median variance share | rejected by the share check | median lag "
              "correlation | rejected by the lag check |", "|---|---|---|---|---|---|---|"]
    for ch, v in res["channels"].items():
        if "share_check" in v:
            sc, lc = v["share_check"], v["lag_check"]
            top = ", ".join(f"f{f} {n}" for f, n in sc["most_probable"].items()) or "-"
            lines.append(f"| {ch} | {top} | {sc['accepted_without_distance']} | "
                         f"{sc['median']:g} | {sc['rejected']} | {lc['median']:g} | "
                         f"{lc['rejected']} |")
    for ch, v in res["channels"].items():
        for f, a in v["against"].items():
            lines += ["", f"The {ch} noise samples against the {a['samples']} samples of the "
                      f"{a['runs']} f{f} validation runs (the class it is named without the "
                      f"checks), on the {ch} residual channel (area under the ROC curve; 0.5 "
                      "is no separation, 0 or 1 full separation): energy about the signed "
                      f"change {a['energy_about_signed_change']:.3f}, first-difference energy "
                      f"{a['first_difference_energy']:.3f}, lag-1 autocorrelation about the "
                      f"signed change {a['lag1_autocorrelation']:.3f} (its median "
                      f"{a['medians']['lag1_autocorrelation'][0]:g} on the noise, "
                      f"{a['medians']['lag1_autocorrelation'][1]:g} on f{f})."]
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
