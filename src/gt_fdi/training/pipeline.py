"""The training pipeline: every step in order, the model files, the report."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gt_fdi import INPUTS, OUTPUTS
from gt_fdi.dataset import generate
from gt_fdi.detect import ThresholdBand
from gt_fdi.ident import PAPER_ORDERS, NNARXPredictor, save_predictors
from gt_fdi.modelfile import library_versions
from gt_fdi.paths import models_dir, project_root
from gt_fdi.scenario import Scenario
from gt_fdi.scheme import BANK_FILES, SCHEME_FORMAT, predictor_entries_sha256
from gt_fdi.training.classifier import classifier_available, train_classifier
from gt_fdi.training.config import BANKS, TrainConfig, make_scheme
from gt_fdi.training.fuel_path import train_fuel_path
from gt_fdi.training.identification import identify
from gt_fdi.training.modes import decide_mode, evaluate_modes
from gt_fdi.training.thresholds import compute_thresholds
from gt_fdi.training.toc_parity import train_toc_parity


@dataclass
class TrainingReport:
    """What :func:`train` did: Table 1, thresholds, mode decision, files, wall time."""

    table1: dict[str, dict[str, Any]]
    thresholds: dict[str, dict[str, Any]]
    mode_evaluation: dict[str, dict[str, Any]]
    mode_decision: dict[str, Any]
    files: list[str]
    data_hash: str
    wall_time: float
    classifier: dict[str, Any] | None = None
    steps: dict[str, float] = field(default_factory=dict)
    out_dir: str = ""


def train(config: TrainConfig | None = None, *,
          scenarios: Mapping[str, Sequence[Scenario]] | None = None,
          out_dir: str | Path | None = None,
          progress: Callable[[str], None] | None = None) -> TrainingReport:
    """Run the whole pipeline and write the model files into ``out_dir`` (default ``models/``).

    Args:
        config: settings (default :meth:`TrainConfig.full`).
        scenarios: scenarios per split (default: ``scenarios/ident``); any scenario with role
            ``"test"`` raises :class:`gt_fdi.dataset.TestScenarioError`.
        out_dir: output directory.
        progress: callable receiving one progress line per step (default: silent).
    """
    cfg = config or TrainConfig.full()
    say = progress or (lambda s: None)
    t_start = time.perf_counter()
    steps: dict[str, float] = {}
    out = Path(out_dir) if out_dir is not None else models_dir()

    t = time.perf_counter()
    data = generate(scenarios, purpose="training", max_duration=cfg.max_duration)
    for split in ("train", "validation", "threshold"):
        if not data.runs(split):
            raise ValueError(f"split '{split}' has no scenarios")
    steps["data"] = time.perf_counter() - t
    summ = data.summary()
    say("data: " + ", ".join(f"{s} {len(v['runs'])} runs / {v['samples']} samples"
                              for s, v in summ["splits"].items())
        + f" (hash {data.hash[:12]}, {steps['data']:.1f} s)")

    t = time.perf_counter()
    say("identification: NNARX MLP (LM, early stopping) and ARX per output"
        + (f", neuron sweep {cfg.sweep[0]}-{cfg.sweep[-1]}" if cfg.sweep else
           ", paper neuron counts"))
    models = {name: identify(data, cfg, name, say) for name in OUTPUTS}
    steps["identification"] = time.perf_counter() - t
    banks: dict[str, dict[str, NNARXPredictor]] = {
        "mlp": {n: models[n].mlp for n in OUTPUTS},
        "arx": {n: models[n].arx for n in OUTPUTS},
    }

    t = time.perf_counter()
    thresholds = {b: compute_thresholds(banks[b], b, data.runs("threshold")) for b in BANKS}
    steps["thresholds"] = time.perf_counter() - t
    say(f"thresholds: {thresholds['mlp']['one_step']['n_samples']} fault-free samples per mode "
        f"({steps['thresholds']:.1f} s)")

    t = time.perf_counter()
    fault_runs = [r for r in data.runs("modesel") if r.fault_code]
    free_runs = [r for r in data.runs("modesel") if not r.fault_code] + data.runs("validation")
    evaluation = {b: evaluate_modes(banks[b], b, thresholds[b], fault_runs, free_runs, cfg.beta)
                  for b in BANKS} if fault_runs else {}
    if cfg.mode is not None:
        decision = {"default_mode": cfg.mode, "rule": "forced by the configuration",
                    "reason": "TrainConfig.mode / --mode"}
    elif evaluation:
        decision = decide_mode(evaluation["mlp"])
    else:
        decision = {"default_mode": "free_run", "rule": "no mode-selection runs",
                    "reason": "fallback"}
    mode = decision["default_mode"]
    steps["mode_selection"] = time.perf_counter() - t
    if evaluation:
        e = evaluation["mlp"]
        say(f"prediction mode: mean TDR one-step {e['one_step']['mean_tdr']}, free-run "
            f"{e['free_run']['mean_tdr']}; fault-free FAR one-step "
            f"{e['one_step']['fault_free']['far']}, free-run {e['free_run']['fault_free']['far']}"
            f" -> {mode} ({steps['mode_selection']:.1f} s)")

    t = time.perf_counter()
    files = []
    regen = "gt-fdi train" + (" --quick" if cfg.quick else "") + \
        (f" --seed {cfg.seed}" if cfg.seed else "") + \
        ("" if out_dir is None or Path(out).resolve() == models_dir().resolve()
         else f" --out {_shown(Path(out))}")
    for b in BANKS:
        preds = banks[b]
        for p in preds.values():
            p.default_mode = mode
        extra = {
            "scheme_format": SCHEME_FORMAT,
            "bank": b,
            "description": ("the paper's NNARX MLP residual bank" if b == "mlp" else
                            "linear ARX baseline bank with the MLP's orders and normalisation"),
            "outputs": list(OUTPUTS),
            "inputs": list(INPUTS),
            "orders": {n: PAPER_ORDERS[n].to_dict() for n in OUTPUTS},
            "units": {"qoc": "N m", "toc": "K", "pocc": "Pa", "pccb": "Pa", "av": "rad",
                      "ff": "kg/s"},
            "default_mode": mode,
            "beta_default": cfg.beta,
            "thresholds": thresholds[b],
            "threshold_note": "band = mu +- beta*sigma per residual (paper Eq. 3); beta applied "
                              "at run time",
            "mode_decision": decision,
            "mode_evaluation": _strip_runs(evaluation.get(b)),
            "table1": {n: models[n].table1 for n in OUTPUTS},
            "sweep": ({n: models[n].sweep for n in OUTPUTS} if b == "mlp" and cfg.sweep
                      else None),
            "training_data_hash": data.hash,
            "data": summ,
            "training_config": cfg.to_dict(),
            "library_versions": library_versions(),
            "regenerate": regen,
        }
        # predictors_sha256 needs the entries save_predictors writes: save, read, re-save
        wpath, mpath = save_predictors(out / BANK_FILES[b], [preds[n] for n in OUTPUTS],
                                       metadata={**extra, "predictors_sha256": ""})
        entries = json.loads(mpath.read_text())["predictors"]
        extra["predictors_sha256"] = predictor_entries_sha256(entries)
        wpath, mpath = save_predictors(out / BANK_FILES[b], [preds[n] for n in OUTPUTS],
                                       metadata=extra)
        files += [str(wpath), str(mpath)]
    steps["save"] = time.perf_counter() - t
    say(f"wrote {', '.join(Path(f).name for f in files)} to {out}")

    t = time.perf_counter()
    fuel = train_fuel_path(data, cfg, out, progress=say)
    files.append(fuel["file"])
    steps["fuel_path"] = time.perf_counter() - t

    t = time.perf_counter()
    files.append(train_toc_parity(data, out, progress=say)["file"])
    steps["toc_parity"] = time.perf_counter() - t

    clf_rec = None
    if cfg.classifier and data.runs("classifier"):
        if classifier_available():
            t = time.perf_counter()
            say("classifier: symptoms from the MLP bank's residuals, LM training")
            sch = make_scheme(banks["mlp"], "mlp", mode,
                          ThresholdBand.from_dict(thresholds["mlp"][mode]).with_beta(cfg.beta),
                          cfg.beta)
            clf_rec = train_classifier(sch, data.runs("classifier"), out, config=cfg,
                                       validation_runs=data.runs("modesel"),
                                       data_hash=data.hash, progress=say)
            files += [str(out / f) for f in clf_rec["files"]]
            steps["classifier"] = time.perf_counter() - t
        else:
            say("classifier: gt_fdi.isolate is not available; skipped")
    if scenarios is None:  # the shipped data: also the bank with the ambient inputs
        from gt_fdi.extended_bank import train_extended_bank
        files += train_extended_bank(out, seed=cfg.seed, mode=mode, progress=say)["files"]
        # the sequential detector, calibrated on the validation suite (scenarios/validation)
        from gt_fdi.detector_calibration import write_detectors

        t = time.perf_counter()
        files.append(str(write_detectors(out, progress=say)))
        steps["detector"] = time.perf_counter() - t
        # and the default isolator: full runs only (--quick keeps models/isolator.json)
        if cfg.classifier and not cfg.quick:
            from gt_fdi.training.isolator import train_isolator
            files.append(str(out / train_isolator(out, model_dir=out, seed=cfg.seed,
                                                  progress=say)["file"]))
    wall = time.perf_counter() - t_start
    return TrainingReport(table1={n: models[n].table1 for n in OUTPUTS}, thresholds=thresholds,
                          mode_evaluation=evaluation, mode_decision=decision, files=files,
                          data_hash=data.hash, wall_time=wall, classifier=clf_rec, steps=steps,
                          out_dir=str(out))


def _shown(path: Path) -> str:
    """``path`` relative to the project when inside it (no machine paths in model files)."""
    try:
        return str(path.resolve().relative_to(project_root()))
    except ValueError:
        return str(path)


def _strip_runs(ev: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """Mode evaluation without the per-run lists (kept short in the metadata)."""
    if not ev:
        return None
    out = {}
    for mode, v in ev.items():
        out[mode] = {k: val for k, val in v.items() if k != "per_run"}
        out[mode]["per_run"] = [{k: r[k] for k in ("run", "fault", "tdr", "delay",
                                                   "confirmed_delay", "far")}
                                for r in v["per_run"]]
    return out
