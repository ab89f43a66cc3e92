"""The extended residual bank: NNARX MLP predictors that take the measured ambient channels
(tamb, pamb) as inputs beside the paper's two (av, ff).

The paper's bank (``models/residual_bank.*``) keeps its two inputs and is identified at ISA
conditions; on a site whose inlet temperature swings over the day its residuals carry the
ambient effect. This bank is identified on ``scenarios/ambient`` (suites ``ambient_train`` and
``ambient_validation``); its thresholds (mu, sigma per residual) come from that folder's
``ambient_threshold`` runs; it is written to ``models/extended_bank.{pt,json}``. Orders: the
paper's Table 2 orders plus 2 taps of tamb and 1 of pamb; hidden neurons: the paper's Table 1
sizes; the prediction mode is the shipped paper bank's default, so both are compared alike.

``python -m gt_fdi.extended_bank train [--out DIR]`` retrains it (``gt-fdi train`` calls
:func:`train_extended_bank` too).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import OUTPUTS
from gt_fdi.detect import ThresholdBand
from gt_fdi.ident import (
    PAPER_HIDDEN,
    PAPER_ORDERS,
    LMConfig,
    NNARXPredictor,
    fit_mlp,
    load_predictors,
    save_predictors,
)
from gt_fdi.ident.regressors import NNARXOrders
from gt_fdi.ident.train import data_hash
from gt_fdi.paths import models_dir, project_root
from gt_fdi.scenario import Scenario, load_scenario

EXT_INPUTS = ("av", "ff", "tamb", "pamb")
EXT_ORDERS: dict[str, NNARXOrders] = {
    n: NNARXOrders(ny=o.ny, nu=(*o.nu, 2, 1)) for n, o in PAPER_ORDERS.items()
}
BANK_FILE = "extended_bank.pt"
SUITE_DIR = "scenarios/ambient"


def suite(name: str, folder: str | Path | None = None) -> list[Scenario]:
    """Scenarios of ``scenarios/ambient`` whose suite tag is ``ambient_<name>``, sorted by file
    name (train, validation, threshold; test suites isa, daily, biased)."""
    d = Path(folder) if folder is not None else project_root() / SUITE_DIR
    out = [load_scenario(p) for p in sorted(d.glob("*.toml"))]
    picked = [s for s in out if s.suite == f"ambient_{name}"]
    if name in ("train", "validation", "threshold") and any(s.role == "test" for s in picked):
        raise ValueError(f"suite ambient_{name} holds test-role scenarios")
    return picked


def run_arrays(scenario: Scenario, noise: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Simulate one run -> (u (N, 4) av, ff, tamb, pamb; y (N, 4) qoc, toc, pocc, pccb)."""
    from gt_fdi.plant import simulate

    r = simulate(scenario, noise=noise)
    return np.column_stack([r[c] for c in EXT_INPUTS]), np.column_stack([r[c] for c in OUTPUTS])


def paper_mode(model_dir: str | Path | None = None) -> str:
    """Default prediction mode of the shipped paper bank (``one_step`` if not found)."""
    p = Path(model_dir or models_dir()) / "residual_bank.json"
    try:
        return str(json.loads(p.read_text())["extra"]["default_mode"])
    except (OSError, KeyError, ValueError):
        return "one_step"


def residuals(preds: dict[str, NNARXPredictor], u: np.ndarray, y: np.ndarray,
              mode: str) -> np.ndarray:
    """(N, 4) residuals y - yhat (NaN while the delay lines fill)."""
    cols = [y[:, i] - preds[n].predict(u, y[:, i], mode) for i, n in enumerate(OUTPUTS)]
    return np.column_stack(cols)


def train_extended_bank(out_dir: str | Path | None = None, *, seed: int = 0,
                        mode: str | None = None, folder: str | Path | None = None,
                        progress: Callable[[str], None] = lambda s: None) -> dict[str, Any]:
    """Identify, set thresholds and write ``extended_bank.{pt,json}``; returns the metadata."""
    out = Path(out_dir) if out_dir is not None else models_dir()
    mode = mode or paper_mode(out)
    data = {r: [run_arrays(s) for s in suite(r, folder)] for r in
            ("train", "validation", "threshold")}
    for role, runs in data.items():
        if not runs:
            raise ValueError(f"{SUITE_DIR} has no scenarios with role '{role}'")
    u, y = [a for a, _ in data["train"]], [b for _, b in data["train"]]
    uv, yv = [a for a, _ in data["validation"]], [b for _, b in data["validation"]]
    preds: dict[str, NNARXPredictor] = {}
    for i, name in enumerate(OUTPUTS):
        p, res = fit_mlp(u, [b[:, i] for b in y], EXT_ORDERS[name], PAPER_HIDDEN[name],
                         u_val=uv, y_val=[b[:, i] for b in yv], config=LMConfig(), seed=seed,
                         name=name, input_names=EXT_INPUTS)
        p.default_mode = mode
        preds[name] = p
        progress(f"extended bank {name}: {PAPER_HIDDEN[name]} neurons, best epoch "
                 f"{res.best_epoch}, validation MSE {res.best_val_mse:.4g} (normalised)")
    pooled = np.vstack([residuals(preds, a, b, mode) for a, b in data["threshold"]])
    band = ThresholdBand.fit(pooled)
    meta = {
        "bank": "extended",
        "description": "NNARX MLP bank with the ambient channels as inputs",
        "outputs": list(OUTPUTS), "inputs": list(EXT_INPUTS),
        "orders": {n: EXT_ORDERS[n].to_dict() for n in OUTPUTS},
        "neurons": {n: PAPER_HIDDEN[n] for n in OUTPUTS},
        "default_mode": mode,
        "thresholds": {"mu": band.mu.tolist(), "sigma": band.sigma.tolist(),
                       "n_samples": int(np.all(np.isfinite(pooled), axis=1).sum())},
        "scenarios": {r: [s.name for s in suite(r, folder)] for r in data},
        "training_data_hash": data_hash(*u, *y),
        "seed": seed,
        "regenerate": "python -m gt_fdi.extended_bank train",
    }
    wpath, mpath = save_predictors(out / BANK_FILE, [preds[n] for n in OUTPUTS], metadata=meta)
    progress(f"wrote {wpath.name} and {mpath.name} to {out}")
    return {**meta, "files": [str(wpath), str(mpath)]}


def load_extended_bank(model_dir: str | Path | None = None
                       ) -> tuple[dict[str, NNARXPredictor], ThresholdBand, str]:
    """(predictors by output, threshold band at beta = 2, prediction mode)."""
    preds, meta = load_predictors(Path(model_dir or models_dir()) / BANK_FILE)
    extra = meta["extra"]
    if list(extra["inputs"]) != list(EXT_INPUTS) or list(preds) != list(OUTPUTS):
        raise ValueError(f"{BANK_FILE}: inputs {extra['inputs']} / outputs {list(preds)} do "
                         f"not match {EXT_INPUTS} / {OUTPUTS}")
    th = extra["thresholds"]
    return preds, ThresholdBand(np.array(th["mu"]), np.array(th["sigma"])), extra["default_mode"]


def false_alarm_rates(scenarios: Sequence[Scenario], model_dir: str | Path | None = None,
                      paper_dir: str | Path | None = None, *, paper: bool = True
                      ) -> dict[str, list[float]]:
    """Per fault-free run, the share of ready samples on which any residual leaves its band
    (the paper's rule, beta = 2), for the extended bank and (``paper``) the paper's bank from
    ``paper_dir`` (default: ``model_dir``), both in the extended bank's prediction mode."""
    from gt_fdi.scheme import load_scheme, residuals_for_run

    preds, band, mode = load_extended_bank(model_dir)
    scheme = load_scheme(paper_dir or model_dir or models_dir(), mode=mode) if paper else None
    out: dict[str, list[float]] = {"extended": [], "paper": []}
    for s in scenarios:
        if s.first_inception is not None:
            raise ValueError(f"{s.name}: false-alarm rates need fault-free runs")
        u, y = run_arrays(s)
        r = residuals(preds, u, y, mode)
        ready = np.all(np.isfinite(r), axis=1)
        out["extended"].append(float(band.alarms(r[ready]).any(axis=1).mean()))
        if scheme is not None:
            pr = residuals_for_run(scheme, np.column_stack([u[:, :2], y]))
            out["paper"].append(float(pr["detected"][pr["ready"]].mean()))
    return out


def far_report(model_dir: str | Path | None = None, paper_dir: str | Path | None = None,
               suites: Sequence[str] = ("isa", "daily", "biased")) -> dict[str, Any]:
    """FAR per bank and test suite (mean over runs, with the number of runs)."""
    rep: dict[str, Any] = {}
    for name in suites:
        sc = suite(name)
        rates = false_alarm_rates(sc, model_dir, paper_dir)
        rep[name] = {"runs": len(sc), **{b: float(np.mean(v)) for b, v in rates.items()},
                     "per_run": rates}
    return rep


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gt_fdi.extended_bank", description=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="identify the extended bank and write its files")
    t.add_argument("--out", default=None, help="model directory (default models/)")
    t.add_argument("--seed", type=int, default=0)
    f = sub.add_parser("far", help="false-alarm rates of both banks on the test suites")
    f.add_argument("--models", default=None, help="model directory (default models/)")
    f.add_argument("--paper-models", default=None, help="paper bank directory (default: same)")
    args = ap.parse_args(argv)
    if args.cmd == "train":
        train_extended_bank(args.out, seed=args.seed, progress=print)
        return 0
    rep = far_report(args.models, args.paper_models)
    print("false-alarm rate (any residual outside mu +- 2 sigma, ready samples), mean of runs")
    for name, v in rep.items():
        print(f"  suite ambient_{name:7s} ({v['runs']} runs): extended bank {v['extended']:.4f}, "
              f"paper bank {v['paper']:.4f}")
    isa, daily = rep.get("isa"), rep.get("daily")
    if isa and daily:
        print(f"  daily / ISA: extended {daily['extended'] / max(isa['extended'], 1e-12):.2f}x, "
              f"paper {daily['paper'] / max(isa['paper'], 1e-12):.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
