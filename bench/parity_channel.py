"""The toc parity channel of the default isolator against the five channels without it
(validation runs only).

    python bench/parity_channel.py [--json bench/results/parity_channel.json]

The default isolator takes six residual channels: the bank's four, the fuel-path residual and
the parity residual of toc (``gt_fdi.toc_parity``), which a thermocouple drift passes whole.
Without that last channel, the bank's toc predictor (it sees only av and ff) leaves a slow
model error in the toc residual beside the thermocouple's noise, and that wander is what the
band rule's chance alarms lean to f2 with (docs/isolation.md, "How early a name can come").

This script refits the whole default isolator (``fit_isolator``: every fit and choice of
``gt-fdi train --isolator-only``) twice on the same simulated runs, with the six channels (the
shipped design) and with the five of the bank and the fuel path (the baseline, as shipped
before), and prints what each fit chose and its figures on the validation runs: f1-f4
accuracy on present-and-detected samples, runs ending right, false-alarm samples named, the
longest streak each kind of run builds for a wrong class. No test run is read and the shipped
model is not changed.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gt_fdi import FAULT_LABELS
from gt_fdi.isolate.direction import isolator_input
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolate.symptoms import compute_symptoms
from gt_fdi.isolation_eval import score
from gt_fdi.paths import models_dir, project_root
from gt_fdi.training.episode_grid import streak_words
from gt_fdi.training.isolator import (
    FIXED_NOISE_GAIN,
    ISOLATOR_CHANNELS,
    ISOLATOR_SYMPTOMS,
    PreparedRun,
    fit_prepared,
    gate_scheme,
    prepare,
    residual_stats,
    trained_noise_gain,
    training_scenarios,
)

ROOT = project_root()
RESULT = ROOT / "bench" / "results" / "parity_channel.json"
#: (name, residual channels) of the two fits
VARIANTS = (("six channels (shipped)", ISOLATOR_CHANNELS),
            ("five channels (without the toc parity residual)", ISOLATOR_CHANNELS - 1))


def with_channels(runs: list[PreparedRun], channels: int, mu: np.ndarray,
                  sd: np.ndarray) -> list[PreparedRun]:
    """The same runs with the symptoms of an isolator of ``channels`` residual channels."""
    if channels == ISOLATOR_CHANNELS:
        return list(runs)
    out = []
    for r in runs:  # ready: the bank's residuals (NaN while not) and the fuel path's
        R, ready = isolator_input(channels, r.residual, np.isfinite(r.residual).all(axis=1),
                                  r.fuel_residual, parity_residual=r.parity_residual)
        S = compute_symptoms(R, mu, sd, ISOLATOR_SYMPTOMS, ready)
        # the detector takes the parity channel too, so every detected sample stays ready
        out.append(replace(r, ready=ready, detected=r.detected & ready, symptoms=S))
    return out


def simulated(scheme) -> tuple[dict[str, list[PreparedRun]], dict]:
    """The runs of ``gt-fdi train --isolator-only`` simulated once with ``scheme``, and the
    start of a refit bench's JSON: the runs counted, the time taken, no variant yet."""
    t = time.perf_counter()
    prepared = {k: prepare(scheme, v) for k, v in training_scenarios().items()}
    return prepared, {"runs": {k: len(v) for k, v in prepared.items()},
                      "simulate_seconds": round(time.perf_counter() - t, 1), "variants": {}}


def keep(res: dict, name: str, setting: dict, v: dict, path: str | Path) -> None:
    """Add refit ``name`` (its ``setting`` and :func:`fit`'s figures ``v``) to a refit bench's
    JSON ``res``, print its :func:`summary_line` and write ``res`` to ``path`` (after every
    refit, so the ones done survive an interrupted run)."""
    res["variants"][name] = {**setting, **v}
    print(summary_line(name, v), flush=True)
    Path(path).write_text(json.dumps(res, indent=1) + "\n")


def fit(scheme, runs: dict[str, list[PreparedRun]], mu, sd, **kwargs) -> dict:
    """Refit the default isolator on ``runs`` (``fit_prepared``, with ``fit_isolator``'s
    keyword arguments ``kwargs``; the noise gain training chose unless they set one) and
    return what it chose and its figures on the validation runs."""
    t = time.perf_counter()
    kwargs.setdefault("noise_gain", trained_noise_gain(models_dir()))
    model, rec = fit_prepared(scheme, runs, stats=(mu, sd), **kwargs)
    ep = rec["episode"]
    row = next(r for r in ep["class_streaks"]["tried"]
               if r["streak"] == ep["class_streaks"]["chosen"])
    acc = score("default", runs["val"], model=model, episode=EpisodeConfig(**ep["chosen"]))
    return {"fit_seconds": round(time.perf_counter() - t, 1),
            "noise_gain": model.training["noise_gain"],  # None without the widening
            "per_sample_accuracy": {
                "directions": rec["comparison"]["nearest_signature_direction"][
                    "validation_accuracy"],
                "mlp": rec["comparison"]["paper_mlp_25_15_2"]["validation_accuracy"]},
            "class_weight": model.class_weight, "min_norm": model.min_norm,
            "max_distance": model.max_distance, "episode": ep["chosen"],
            # the grid's one streak length, before the per-class step
            "grid_streak": ep["best_per_class_weight"][f"{model.class_weight:g}"]["streak"],
            "pairs_named_wrong": row.get("pairs_named_wrong"),
            "accuracy": {FAULT_LABELS[int(f[1:])]: a for f, a in acc["accuracy"].items()},
            **{k: row[k] for k in ("final_right", "final_wrong", "detected_runs", "near_misses",
                                   "worst_suite_accuracy", "stand_in_alarm_samples",
                                   "stand_in_alarm_named")},
            "longest_wrong_streak": ep["class_streaks"]["longest_wrong_by"],
            "by_class_weight": ep["class_streaks_by_weight"]}


def _streaks(by: dict[str, list[int]]) -> str:
    kinds = {"validation": "validation runs", "stand_in": "chance alarms",
             "alarms": "detector false alarms at looser budgets",
             "pairs": "validation two-fault runs (a class outside the pair)"}
    return "; ".join(f"{kinds[k]} {', '.join(map(str, v))}" for k, v in by.items())


def gain_sentence(gains: set[float | None]) -> str:
    """What noise gain a refit bench's rows were fitted at (a row that records none:
    ``FIXED_NOISE_GAIN``), against the shipped isolator's; "" when the rows differ in it (the
    noise-widening bench)."""
    gains = {FIXED_NOISE_GAIN if g is None else g for g in gains}
    if len(gains) != 1:
        return ""
    (g,) = gains
    shipped = trained_noise_gain(models_dir())
    if g == shipped:
        return f" Every row is fitted at noise gain {g:g}, the one training chose."
    return (f" Every row is fitted at noise gain {g:g}, the fixed gain before the gain became "
            f"a training setting; the shipped isolator's is {shipped:g}, so a row marked "
            "shipped is the shipped design at that gain, not the shipped model.")


def variants_block(res: dict, command: str, first_column: str, gains: bool = True) -> str:
    """A docs/isolation.md block of refits (``res["variants"]``, each :func:`fit`'s figures,
    on the runs counted in ``res["runs"]``) that ``command`` measured; ``first_column``: the
    heading of the variants' names; ``gains``: say the noise gain they were fitted at
    (:func:`gain_sentence`)."""
    n = res["runs"]
    said = gain_sentence({v.get("noise_gain") for v in res["variants"].values()}) if gains else ""
    kinds = [f"{n['train']} training", f"{n['val']} validation",
             f"{n['unknown'] + n['left']} validation library-fault",
             f"{n['pairs']} validation two-fault"]
    if n.get("hours"):
        kinds.append(f"{n['hours']} long fault-free validation")
    lines = [f"Measured by `{command}` on the validation runs only (the "
             f"{', '.join(kinds[:-1])} and {kinds[-1]} runs of `gt-fdi train "
             "--isolator-only`, simulated once); each row "
             f"is a whole refit of the default isolator, in the same run:{said}", "",
             f"| {first_column} | f1 / f2 / f3 / f4 accuracy | detected runs ending right; "
             "wrong | near misses | chance-alarm samples named | worst-suite accuracy | "
             "per-sample accuracy: directions, MLP | MLP share | chosen episode |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, v in res["variants"].items():
        acc = " / ".join(f"{a['percent']:.2f}" for a in v["accuracy"].values())
        ep = v["episode"]
        lines.append(
            f"| {name} | {acc} % | {v['final_right']} of {v['detected_runs']}; "
            f"{v['final_wrong']} | {v['near_misses']} | {v['stand_in_alarm_named']} of "
            f"{v['stand_in_alarm_samples']} | {100 * v['worst_suite_accuracy']:.2f} % | "
            f"{100 * v['per_sample_accuracy']['directions']:.2f} %, "
            f"{100 * v['per_sample_accuracy']['mlp']:.2f} % | {v['class_weight']:g} | "
            f"window {ep['window']}, commit {ep['commit']:g}, min samples "
            f"{ep['min_samples'] or 'the window'}, streak "
            f"{', '.join(streak_words(ep['streak'], ep['window']))} |")
    lines += ["", "The longest streak each kind of validation run builds for a class while it "
              "is the wrong one (f1, f2, f3, f4):", ""]
    lines += [f"- {name}: {_streaks(v['longest_wrong_streak'])}"
              for name, v in res["variants"].items()]
    return "\n".join(lines)


def parity_block(res: dict) -> str:
    """The docs/isolation.md block of this script's JSON."""
    return variants_block(res, "python bench/parity_channel.py", "residual channels")


def summary_line(name: str, v: dict) -> str:
    """One printed line of a refit's figures (:func:`fit`)."""
    acc = " / ".join(f"{a['percent']:.2f}" for a in v["accuracy"].values())
    return (f"{name}: f1-f4 accuracy {acc} %; {v['final_right']} of {v['detected_runs']} "
            f"detected runs end right, {v['final_wrong']} wrong; {v['near_misses']} near "
            f"misses; chance alarms named {v['stand_in_alarm_named']} of "
            f"{v['stand_in_alarm_samples']}; worst suite {100 * v['worst_suite_accuracy']:.2f}"
            f" %; per sample {100 * v['per_sample_accuracy']['directions']:.2f} % "
            f"(directions), {100 * v['per_sample_accuracy']['mlp']:.2f} % (MLP); MLP share "
            f"{v['class_weight']:g}, episode {v['episode']}; longest wrong streaks "
            f"{v['longest_wrong_streak']}; fit {v['fit_seconds']} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(RESULT))
    args = ap.parse_args(argv)
    scheme = gate_scheme(models_dir())
    if scheme.parity is None:
        raise SystemExit("the shipped detector takes no toc parity channel "
                         "(models/toc_parity.json)")
    prepared, res = simulated(scheme)
    for name, channels in VARIANTS:
        mu, sd = residual_stats(scheme, channels)
        runs = {k: with_channels(v, channels, mu, sd) for k, v in prepared.items()}
        keep(res, name, {"channels": channels}, fit(scheme, runs, mu, sd), args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
