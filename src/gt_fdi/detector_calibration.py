"""Fit, choose and calibrate the sequential detector on validation runs; write models/detector.json.

Only validation-role runs are used (``scenarios/validation``; test runs are refused):

1. the fault-free runs (suite ``validation-fault-free``) give, per residual source, the
   whitening (AR prewhitening per channel, covariance of the innovations) and, per candidate,
   the threshold curve against the false-alarm budget (:mod:`gt_fdi.detector_model`);
2. the validation fault runs (suite ``validation-faults``: f1-f4, nominal and small) score every
   candidate at the default budget: runs detected (confirmed), then the median time to
   detection (a miss counted as infinite). The best candidate of each family is kept, the best
   overall is the default.

Sources: ``mlp`` -- the shipped bank's residuals in its default mode, plus (when the model
directory has ``fuel_path.json``) the fuel-path residual of ``ff`` as a last channel, and
(when it has ``toc_parity.json``) the parity residual of toc (:mod:`gt_fdi.toc_parity`) as the
first;
``oracle`` -- the noisy measurement minus a noise-free twin, channel by channel the noise-free
reference of the bank's residual: the four outputs against the fault-free twin, and (with the
fuel path) ``ff`` against the fuel-path twin (:meth:`gt_fdi.scenario.Scenario.fuel_path_twin`:
every fault but the fuel actuator's kept, so a gas-path fault's governor answer, which needs the
unmeasured load to predict, is not charged to the fuel path), through the same detector (same
family and settings), with its own whitening and curve: the oracle reference at the same
budget. On fault-free runs both twins are the same.

``python -m gt_fdi.detector_calibration [--out models]`` runs it (``gt-fdi train`` also does).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import OUTPUTS
from gt_fdi.detector_model import (
    DEFAULT_BUDGET,
    DETECTOR_FILE,
    DetectorModel,
    fit_detector,
    save_detectors,
)
from gt_fdi.sequential import DetectorConfig
from gt_fdi.toc_parity import CHANNEL

__all__ = ["CANDIDATES", "SOURCES", "detector_inputs", "fuel_twin_measurements",
           "source_residuals", "score_candidates", "calibrate_detectors", "write_detectors"]

#: detector candidates compared on the validation fault runs
CANDIDATES = (
    DetectorConfig("cusum", drift=0.5), DetectorConfig("cusum", drift=0.75),
    DetectorConfig("cusum", drift=1.0),
    DetectorConfig("cusum", drift=0.75, var_allowance=2.0),
    DetectorConfig("cusum", drift=0.75, var_allowance=4.0),
    DetectorConfig("mewma", lam=0.02), DetectorConfig("mewma", lam=0.05),
    DetectorConfig("mewma", lam=0.1),
    DetectorConfig("chi2"),
)
SOURCES = ("mlp", "oracle")


def _name(c: DetectorConfig) -> str:
    var = "" if c.var_allowance is None else f" + variance k={c.var_allowance:g}"
    return {"cusum": f"cusum d={c.drift:g}{var}", "mewma": f"mewma lam={c.lam:g}",
            "chi2": "chi2"}[c.family]


def detector_inputs(source: str, R: np.ndarray, ready: np.ndarray, measurements: np.ndarray,
                    twin_measurements: np.ndarray | None, fuel: Any = None, parity: Any = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The detector's residual vector ``(N, m)`` and readiness of one run: ``R`` (the bank's
    or the oracle's four residuals) with, given a fuel-path model, the ``ff`` channel (the
    fuel-path residual for the bank; for the oracle ff minus the ff of ``twin_measurements``,
    the fuel-path twin's); for the bank, given a toc parity model, its residual first (the
    oracle has none: its toc channel is the noise-free reference of both)."""
    m = np.asarray(measurements, float)
    if parity is not None and source != "oracle":
        p = parity.residuals(m)
        R, ready = np.column_stack([p["residual"], R]), ready & p["ready"]
    if fuel is None:
        return R, ready
    if source == "oracle":
        if twin_measurements is None:
            raise ValueError("the oracle's ff channel needs the twin's measurements")
        return np.column_stack([R, m[:, 1] - twin_measurements[:, 1]]), ready
    f = fuel.residuals(m[:, 0], m[:, 1])
    return np.column_stack([R, f["residual"]]), ready & f["ready"]


def parity_channel(detector_input: np.ndarray) -> np.ndarray:
    """The toc parity channel of a detector input built by :func:`detector_inputs` with a
    parity model (its first column; NaN where the parity residual is not ready)."""
    return detector_input[:, 0]


def fuel_channel(detector_input: np.ndarray) -> np.ndarray:
    """The ``ff`` channel of a detector input built by :func:`detector_inputs` with a
    fuel-path model (its last column)."""
    return detector_input[:, -1]


def source_residuals(scheme: Any, scenario: Any, fuel: Any = None,
                     parity: Any = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{source: (R, ready)}`` of one simulated scenario (the detector's inputs)."""
    from gt_fdi.plant import simulate
    from gt_fdi.scheme import residuals_for_run

    run = simulate(scenario)
    res = residuals_for_run(scheme, run.measurements)
    twin = simulate(scenario.twin())
    ready = np.arange(len(twin.outputs)) >= scheme.warmup
    return {"mlp": detector_inputs("mlp", res["residual"], res["ready"], run.measurements,
                                   None, fuel, parity),
            "oracle": detector_inputs("oracle", run.outputs - twin.outputs, ready,
                                      run.measurements, fuel_twin_measurements(scenario, twin),
                                      fuel)}


def fuel_twin_measurements(scenario: Any, twin: Any) -> np.ndarray:
    """Measurements of ``scenario``'s fuel-path twin (``twin``'s, the fault-free twin's, when
    every fault is in the fuel path: no second simulation)."""
    from gt_fdi import NONE
    from gt_fdi.plant import simulate

    ft = scenario.fuel_path_twin()
    if ft.fault.code == NONE and not ft.faults:
        return twin.measurements
    return simulate(ft).measurements


def score_candidates(models: dict[str, DetectorModel],
                     faults: Sequence[tuple[np.ndarray, np.ndarray, int, int, float]],
                     budget: float = DEFAULT_BUDGET) -> list[dict[str, Any]]:
    """Per candidate family key of ``models``: confirmed detections and detection times on
    the validation fault runs ``(R, ready, k0, fault, size)``."""
    from gt_fdi.metrics import operator_metrics, run_statistics

    rows = []
    for key, m in models.items():
        times = []
        for R, ready, k0, _f, _s in faults:
            det = m.run(R, ready, budget)["detected"]
            times.append(operator_metrics(det, k0, ready)["detection_time_s"])
        st = run_statistics(times)
        rows.append({"candidate": key, "threshold": m.threshold(budget),
                     "detected": st["runs"] - st["missed"], "runs": st["runs"],
                     "median_detection_time_s": st["median"],
                     "per_run_s": times})
    return rows


def _rank(row: dict[str, Any]) -> tuple[int, float]:
    t = row["median_detection_time_s"]
    return (-row["detected"], np.inf if t is None else t)


def calibrate_detectors(scheme: Any, fault_free: Sequence[Any], fault_runs: Sequence[Any], *,
                        candidates: Sequence[DetectorConfig] = CANDIDATES, fuel: Any = None,
                        parity: Any = None, progress: Callable[[str], None] = lambda s: None
                        ) -> tuple[dict[str, DetectorModel], dict[str, Any]]:
    """Fit every candidate on ``fault_free``, choose on ``fault_runs``; returns the detector
    per source and the metadata (selection table, runs, hours)."""
    from gt_fdi.dataset import check_not_test
    from gt_fdi.metrics import SAMPLE_TIME

    check_not_test({"detector fault-free": list(fault_free), "detector faults": list(fault_runs)})
    if any(s.first_inception is not None for s in fault_free):
        raise ValueError("detector calibration: the fault-free runs must be fault-free")
    hours = float(sum(s.duration for s in fault_free) * SAMPLE_TIME / 3600)
    ff = {s: [] for s in SOURCES}
    for sc in fault_free:
        for src, v in source_residuals(scheme, sc, fuel, parity).items():
            ff[src].append(v)
    oracle_channels = list(OUTPUTS) + (["ff"] if fuel is not None else [])
    channels = ([CHANNEL] if parity is not None else []) + oracle_channels
    progress(f"detector: {len(fault_free)} fault-free validation runs, {hours:.1f} h, "
             f"channels {', '.join(channels)}")
    fr = {s: [] for s in SOURCES}
    for sc in fault_runs:
        for src, (R, rd) in source_residuals(scheme, sc, fuel, parity).items():
            code, size = sc.first_fault  # [fault] or [[faults]]
            fr[src].append((R, rd, int(sc.first_inception), int(code),
                            math.nan if size is None else float(size)))
    cands = {_name(c): c for c in candidates}
    fitted = {k: fit_detector(ff["mlp"], hours, configs={c.family: c}, family=c.family)
              for k, c in cands.items()}
    rows = score_candidates(fitted, fr["mlp"])
    for r in rows:
        progress(f"  {r['candidate']:14s} h={r['threshold']:.4g} detected {r['detected']} of "
                 f"{r['runs']}, median {r['median_detection_time_s']} s")
    best: dict[str, str] = {}
    for r in sorted(rows, key=_rank):
        best.setdefault(cands[r["candidate"]].family, r["candidate"])
    default = min(rows, key=_rank)["candidate"]
    configs = {f: cands[k] for f, k in best.items()}
    out = {}
    for src in SOURCES:
        m = fit_detector(ff[src], hours, configs=configs, family=cands[default].family,
                         channels=channels if src == "mlp" else oracle_channels)
        m.info = {"source": src, "validation_hours": hours}
        out[src] = m
    meta = {"default_budget": DEFAULT_BUDGET, "bank": scheme.bank, "mode": scheme.mode,
            "channels": channels,
            "fuel_path_sha256": None if fuel is None else fuel.to_dict()["weights_sha256"],
            "toc_parity_sha256": (None if parity is None
                                  else parity.to_dict()["coefficients_sha256"]),
            "training_data_hash": scheme.metadata.get("extra", {}).get("training_data_hash"),
            "validation_fault_free_runs": [s.name for s in fault_free],
            "validation_fault_runs": [s.name for s in fault_runs],
            "validation_hours": hours,
            "selection": {"budget_per_day": DEFAULT_BUDGET, "default": default,
                          "rule": "most validation fault runs detected (confirmed), then the "
                                  "lowest median time to detection (a miss is infinite)",
                          "candidates": [{k: v for k, v in r.items()} for r in rows]},
            "regenerate": "python -m gt_fdi.detector_calibration --out models"}
    return out, meta


def write_detectors(out_dir: str | Path, scheme: Any = None, *,
                    progress: Callable[[str], None] = lambda s: None) -> Path:
    """Calibrate on ``scenarios/validation`` and write ``out_dir/detector.json`` (with the
    fuel-path channel when ``out_dir`` has ``fuel_path.json``, the toc parity channel when it
    has ``toc_parity.json``)."""
    from gt_fdi.evaluation_setup import validation_fault_scenarios, validation_scenarios
    from gt_fdi.fuel_path import FUEL_PATH_FILE, load_fuel_path
    from gt_fdi.scheme import load_scheme
    from gt_fdi.toc_parity import TOC_PARITY_FILE, load_toc_parity

    scheme = scheme or load_scheme(out_dir)
    fuel = (load_fuel_path(Path(out_dir) / FUEL_PATH_FILE)
            if (Path(out_dir) / FUEL_PATH_FILE).is_file() else None)
    parity = (load_toc_parity(Path(out_dir) / TOC_PARITY_FILE)
              if (Path(out_dir) / TOC_PARITY_FILE).is_file() else None)
    models, meta = calibrate_detectors(scheme, validation_scenarios(),
                                       validation_fault_scenarios(), fuel=fuel, parity=parity,
                                       progress=progress)
    return save_detectors(Path(out_dir) / DETECTOR_FILE, models, meta)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gt_fdi.detector_calibration",
                                 description="calibrate the sequential detector on the "
                                 "validation runs and write detector.json")
    ap.add_argument("--out", default="models", help="model directory (default models/)")
    a = ap.parse_args(argv)
    p = write_detectors(a.out, progress=print)
    print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
