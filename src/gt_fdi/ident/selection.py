"""Model-order selection: hidden neurons x epochs sweep (the paper's Fig. 6 and Table 1).

For each hidden-layer size the MLP is trained by Levenberg-Marquardt (optionally from
several seeds, keeping the one with the lowest validation minimum) and the per-epoch
training and validation MSE curves are kept. ``val_mse[i, e]`` is the validation MSE of
``hidden[i]`` neurons after ``e`` epochs (``nan`` after training stopped), which gives both
the neuron curve (Fig. 6: minimum over epochs against neurons) and the epoch curves.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gt_fdi.ident.lm import LMConfig
from gt_fdi.ident.predictor import MLPPredictor
from gt_fdi.ident.regressors import NNARXOrders
from gt_fdi.ident.train import Runs, fit_mlp

__all__ = ["SweepResult", "neuron_sweep"]


@dataclass
class SweepResult:
    """Train/validation MSE tables of a neuron sweep (normalised output units)."""

    hidden: list[int]
    train_mse: np.ndarray  #: (n_hidden_values, max_epochs + 1), nan after stop
    val_mse: np.ndarray  #: (n_hidden_values, max_epochs + 1), nan after stop
    best_epoch: list[int]
    seed: list[int]  #: seed that gave the kept run for each size
    predictors: list[MLPPredictor] = field(repr=False, default_factory=list)

    @property
    def best_val_mse(self) -> np.ndarray:
        return np.array([self.val_mse[i, e] for i, e in enumerate(self.best_epoch)])

    @property
    def train_mse_at_best(self) -> np.ndarray:
        return np.array([self.train_mse[i, e] for i, e in enumerate(self.best_epoch)])

    def table(self) -> list[dict[str, Any]]:
        """One row per size: neurons, epoch, train MSE, validation MSE (Table 1 columns)."""
        return [
            {"neurons": h, "epoch": e, "train_mse": float(tr), "val_mse": float(va)}
            for h, e, tr, va in zip(self.hidden, self.best_epoch, self.train_mse_at_best,
                                    self.best_val_mse, strict=True)
        ]

    def select(self, rel_tol: float = 0.05) -> int:
        """Smallest size whose best validation MSE is within ``(1 + rel_tol)`` of the best.

        Parsimony rule: the paper prefers small networks once the MSE curve flattens.
        """
        v = self.best_val_mse
        ok = v <= (1.0 + rel_tol) * np.nanmin(v)
        return self.hidden[int(np.flatnonzero(ok)[0])]


def neuron_sweep(
    u: Runs,
    y: Runs,
    u_val: Runs,
    y_val: Runs,
    orders: NNARXOrders,
    hidden: Iterable[int] = range(1, 16),
    *,
    config: LMConfig | None = None,
    seeds: Sequence[int] = (0,),
    val_mode: str = "one_step",
    name: str = "y",
    keep_predictors: bool = False,
) -> SweepResult:
    """Train one MLP per hidden size (and seed) and tabulate the MSE curves.

    ``config`` defaults to ``LMConfig(patience=None)`` so every run covers all
    ``max_epochs`` epochs (full epoch curves). The normaliser is fitted once on the
    training runs and shared by all sizes.
    """
    cfg = config or LMConfig(patience=None)
    E = cfg.max_epochs + 1
    hs = list(hidden)
    tr = np.full((len(hs), E), np.nan)
    va = np.full((len(hs), E), np.nan)
    best_epoch, best_seed, preds = [], [], []
    for i, h in enumerate(hs):
        best = None
        for s in seeds:
            pred, res = fit_mlp(u, y, orders, h, u_val=u_val, y_val=y_val, config=cfg,
                                seed=s, name=name, val_mode=val_mode)
            if best is None or res.best_val_mse < best[1].best_val_mse:
                best = (pred, res, s)
        pred, res, s = best
        n = len(res.train_mse)
        tr[i, :n] = res.train_mse
        va[i, :n] = res.val_mse
        best_epoch.append(res.best_epoch)
        best_seed.append(int(s))
        if keep_predictors:
            preds.append(pred)
    return SweepResult(hs, tr, va, best_epoch, best_seed, preds)
