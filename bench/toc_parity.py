"""Would a parity residual of toc close the bank's thermocouple-drift gap? (validation runs only)

The bank's toc residual (free-run NNARX from av and ff) carries model error beside the sensor
noise, slow and autocorrelated, so the detector's whitening shrinks a sustained drift and f2
confirms about twice as late as the oracle. A parity relation predicts toc from the *other*
measured outputs (qoc, pocc, pccb) and the inputs, lags 0..L-1 each, linear least squares on
the bank's training runs (:func:`gt_fdi.training.toc_parity.fit_toc_parity`, what ``gt-fdi
train`` ships): a thermocouple drift moves toc and nothing it is predicted from.

Prints, on the fault-free validation runs: rms and lag-1/lag-2 autocorrelation of the toc
residual of the bank, of the parity relation per L, and of the oracle; then, through the
nodes' default detector settings (refitted per channel set on the same fault-free runs, budget
1 per day), per fault and size the validation fault runs confirmed and the median time to
detection of the bank's five channels, the parity residual ahead of them (the decorrelation
is in channel order, so a channel after the bank's toc would lose the drift they share), the
five with the parity residual in place of the bank's toc, and the oracle.

    ./gt run python bench/toc_parity.py [--lags 8 16 24 32]
"""

from __future__ import annotations

import argparse

import numpy as np

from gt_fdi.dataset import load_split_scenarios
from gt_fdi.detector_calibration import source_residuals
from gt_fdi.detector_model import fit_detector, load_detector_file
from gt_fdi.evaluation_setup import validation_fault_scenarios, validation_scenarios
from gt_fdi.fuel_path import load_fuel_path
from gt_fdi.metrics import SAMPLE_TIME, operator_metrics, run_statistics
from gt_fdi.plant import simulate
from gt_fdi.scheme import load_scheme
from gt_fdi.sequential import DetectorConfig
from gt_fdi.training.toc_parity import fit_toc_parity

TOC = 3


def parity_residual(m: np.ndarray, model) -> np.ndarray:
    return model.residuals(m)["residual"]


def acf(x: np.ndarray, k: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[k:], x[:-k]) / np.dot(x, x))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lags", type=int, nargs="+", default=[8, 16, 24, 32])
    ap.add_argument("--per-run", action="store_true", help="print every run's time too")
    a = ap.parse_args()
    scheme, fuel = load_scheme("models"), load_fuel_path("models/fuel_path.json")
    skip = scheme.warmup
    train = [simulate(s).measurements for s in load_split_scenarios(splits=["train"])["train"]]
    free, faults = validation_scenarios(), validation_fault_scenarios()
    hours = sum(s.duration for s in free) * SAMPLE_TIME / 3600
    meas = {s.name: simulate(s).measurements for s in free + faults}
    src = {s.name: source_residuals(scheme, s, fuel) for s in free + faults}

    print(f"toc residual on {len(free)} fault-free validation runs ({hours:.1f} h): "
          "rms K, acf lag 1, lag 2")
    def row(name: str, series: list[np.ndarray]) -> None:
        x = np.concatenate([s[np.isfinite(s)] for s in series])
        print(f"  {name:22s} {np.std(x):6.3f} {acf(x, 1):6.3f} {acf(x, 2):6.3f}")
    row("bank (MLP, free run)", [src[s.name]["mlp"][0][skip:, TOC - 2] for s in free])
    thetas = {}
    for L in a.lags:
        thetas[L] = fit_toc_parity(train, L)
        row(f"parity, L = {L}", [parity_residual(meas[s.name], thetas[L])[skip:]
                                 for s in free])
    row("oracle", [src[s.name]["oracle"][0][skip:, TOC - 2] for s in free])
    best = min(a.lags, key=lambda L: np.nanstd(np.concatenate(
        [parity_residual(meas[s.name], thetas[L])[skip:] for s in free])))
    print(f"parity relation kept for the detector: L = {best} (lowest fault-free rms)")

    sel = load_detector_file("models/detector.json")["selection"]["default"]
    cfg = DetectorConfig("cusum", drift=0.75, var_allowance=2.0)
    assert sel == "cusum d=0.75 + variance k=2", f"default detector changed: {sel}"

    def inputs(name: str, kind: str) -> tuple[np.ndarray, np.ndarray]:
        if kind == "oracle":
            return src[name]["oracle"]
        R, rd = src[name]["mlp"]
        if kind == "bank":
            return R, rd
        p = parity_residual(meas[name], thetas[best])
        if kind == "parity first":
            return np.column_stack([p, R]), rd & np.isfinite(p)
        R = R.copy()
        R[:, TOC - 2] = p
        return R, rd & np.isfinite(p)

    kinds = ("bank", "parity first", "parity for toc", "oracle")
    print(f"\nvalidation fault runs through {sel} at 1 false alarm per day "
          "(each channel set refitted on the fault-free runs): confirmed of n, median s")
    print(f"  {'fault':12s}" + "".join(f"{k:>22s}" for k in kinds))
    dets = {k: fit_detector([inputs(s.name, k) for s in free], hours,
                            configs={"cusum": cfg}, family="cusum") for k in kinds}
    print("  thresholds h: " + ", ".join(f"{k} {dets[k].threshold(1.0):.3f}" for k in kinds))
    groups: dict[tuple[int, str], list] = {}
    for s in faults:
        code, size = s.first_fault
        groups.setdefault((int(code), "small" if size and size < 0.5 else "nominal"),
                          []).append(s)
    for (code, size), runs in sorted(groups.items()):
        cells = []
        for k in kinds:
            t = []
            for s in runs:
                R, rd = inputs(s.name, k)
                det = dets[k].run(R, rd, 1.0)["detected"]
                t.append(operator_metrics(det, s.first_inception, rd)["detection_time_s"])
            st = run_statistics(t)
            med = "inf" if st["median"] is None else f"{st['median']:.1f}"
            cells.append(f"{st['runs'] - st['missed']} of {st['runs']}, {med}")
            if a.per_run:
                print(f"    f{code} {size} {k}: " + ", ".join(
                    "inf" if x is None else f"{x:.1f}" for x in t))
        print(f"  f{code} {size:8s}" + "".join(f"{c:>22s}" for c in cells))


if __name__ == "__main__":
    main()
