"""Training step: the parity residual of toc (``models/toc_parity.json``, :mod:`gt_fdi.toc_parity`).

Least squares on the ``train`` split (fault-free identification runs) for each candidate
number of lags; the one kept has the lowest rms residual on the fault-free runs of the
``validation`` split (role validation). Deterministic: no initialisation, no seed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi.dataset import Dataset
from gt_fdi.toc_parity import COLUMNS, TOC, TOC_PARITY_FILE, TocParityModel

__all__ = ["LAG_CANDIDATES", "fit_toc_parity", "train_toc_parity"]

#: lags compared on the validation runs
LAG_CANDIDATES = (8, 16, 24, 32)


def _design(m: np.ndarray, lags: int, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """Rows k >= lags - 1 of one run: z_c(k - j) for c, j in the model's tap order."""
    Z = (m[:, COLUMNS] - mean) / std
    n = len(m)
    return np.column_stack([Z[lags - 1 - j:n - j, c] for c in range(len(COLUMNS))
                            for j in range(lags)])


def fit_toc_parity(runs: Sequence[np.ndarray], lags: int,
                   metadata: dict[str, Any] | None = None) -> TocParityModel:
    """Least-squares fit on fault-free measurement runs ``(N_i, 6)``."""
    allm = np.vstack(runs)
    mean, std = allm[:, COLUMNS].mean(axis=0), allm[:, COLUMNS].std(axis=0)
    X = np.vstack([_design(m, lags, mean, std) for m in runs])
    y = np.concatenate([m[lags - 1:, TOC] for m in runs])
    A = np.column_stack([np.ones(len(X)), X])
    w = np.linalg.lstsq(A, y, rcond=None)[0]
    return TocParityModel(lags, mean, std, w[1:].reshape(len(COLUMNS), lags), float(w[0]),
                          dict(metadata or {}))


def _rms(model: TocParityModel, runs: Sequence[np.ndarray]) -> float:
    r = np.concatenate([model.residuals(m)["residual"] for m in runs])
    return float(np.sqrt(np.nanmean(r ** 2)))


def train_toc_parity(data: Dataset, out_dir: str | Path,
                     progress: Callable[[str], None] = lambda s: None) -> dict[str, Any]:
    """Fit every :data:`LAG_CANDIDATES` on ``train``, keep the best on ``validation``, write
    ``out_dir/toc_parity.json``; returns the record (file, lags, rms per candidate)."""
    train = [r.measurements for r in data.runs("train") if r.inception is None]
    val = [r.measurements for r in data.runs("validation") if r.inception is None]
    if not train or not val:
        raise ValueError("toc parity: needs fault-free train and validation runs")
    fits = {L: fit_toc_parity(train, L) for L in LAG_CANDIDATES}
    rms = {L: _rms(m, val) for L, m in fits.items()}
    best = min(rms, key=rms.get)
    for L in LAG_CANDIDATES:
        progress(f"toc parity: L = {L:2d}, validation rms {rms[L]:.4f} K"
                 + ("  (kept)" if L == best else ""))
    record = {"selection": {"rule": "lowest rms on the fault-free validation runs",
                            "validation_rms_K": {str(L): rms[L] for L in LAG_CANDIDATES},
                            "lags": best},
              "train_runs": [r.name for r in data.runs("train") if r.inception is None],
              "validation_runs": [r.name for r in data.runs("validation")
                                  if r.inception is None],
              "training_data_hash": data.hash,
              "regenerate": "gt-fdi train (or python -m gt_fdi.training.toc_parity)"}
    model = fits[best]
    model.metadata = record
    path = model.save(Path(out_dir) / TOC_PARITY_FILE)
    progress(f"wrote {path.name}")
    return {"file": str(path), "lags": best, "validation_rms_K": rms[best]}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m gt_fdi.training.toc_parity [--out DIR]``: this model only."""
    import argparse

    from gt_fdi.dataset import generate
    from gt_fdi.paths import models_dir

    ap = argparse.ArgumentParser(prog="python -m gt_fdi.training.toc_parity",
                                 description="the parity residual of toc")
    ap.add_argument("--out", default=None, help="model directory (default models/)")
    a = ap.parse_args(argv)
    # the whole identification data set, as gt-fdi train builds it (same training_data_hash)
    train_toc_parity(generate(None, purpose="training"), a.out or models_dir(),
                     progress=print)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
