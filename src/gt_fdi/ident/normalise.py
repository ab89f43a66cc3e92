"""Per-signal normalisation (zero mean, unit standard deviation), stored with the model.

The network of every predictor works entirely in normalised units: each input signal and
the output are mapped by ``(s - mean) / std`` before entering the tapped delay lines, and
the network output is mapped back by ``yhat = mean_y + std_y * yhat_n``. Statistics come
from the fault-free training runs only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gt_fdi.ident.regressors import NNARXOrders, as_runs, regressor_layout

__all__ = ["Normaliser"]

_MIN_STD = 1e-12


@dataclass(frozen=True)
class Normaliser:
    """Mean and standard deviation of the output and of each input (physical units)."""

    y_mean: float
    y_std: float
    u_mean: tuple[float, ...]
    u_std: tuple[float, ...]

    @classmethod
    def fit(
        cls, u: np.ndarray | Sequence[np.ndarray], y: np.ndarray | Sequence[np.ndarray]
    ) -> Normaliser:
        """Statistics over all samples of all runs; a constant signal gets ``std = 1``."""
        u_runs, y_runs = as_runs(u, y)
        uu = np.concatenate(u_runs)
        yy = np.concatenate(y_runs)
        if yy.size == 0:
            raise ValueError("cannot fit a normaliser on empty data")
        u_std = uu.std(axis=0)
        y_std = float(yy.std())
        return cls(
            y_mean=float(yy.mean()),
            y_std=y_std if y_std > _MIN_STD else 1.0,
            u_mean=tuple(float(m) for m in uu.mean(axis=0)),
            u_std=tuple(float(s) if s > _MIN_STD else 1.0 for s in u_std),
        )

    @classmethod
    def identity(cls, n_inputs: int) -> Normaliser:
        return cls(0.0, 1.0, (0.0,) * n_inputs, (1.0,) * n_inputs)

    @property
    def n_inputs(self) -> int:
        return len(self.u_mean)

    def norm_u(self, u: np.ndarray) -> np.ndarray:
        """Normalise inputs, shape ``(..., n_inputs)``."""
        return (np.asarray(u, dtype=np.float64) - np.asarray(self.u_mean)) / np.asarray(
            self.u_std
        )

    def norm_y(self, y: np.ndarray) -> np.ndarray:
        return (np.asarray(y, dtype=np.float64) - self.y_mean) / self.y_std

    def denorm_y(self, yn: np.ndarray) -> np.ndarray:
        return np.asarray(yn) * self.y_std + self.y_mean

    def regressor_stats(self, orders: NNARXOrders) -> tuple[np.ndarray, np.ndarray]:
        """Mean and std of every regressor entry (signal stats gathered by the layout)."""
        cols, _ = regressor_layout(orders)
        means = np.concatenate([[self.y_mean], self.u_mean])
        stds = np.concatenate([[self.y_std], self.u_std])
        return means[cols], stds[cols]

    def to_dict(self) -> dict[str, Any]:
        return {
            "y_mean": self.y_mean,
            "y_std": self.y_std,
            "u_mean": list(self.u_mean),
            "u_std": list(self.u_std),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Normaliser:
        return cls(
            y_mean=float(d["y_mean"]),
            y_std=float(d["y_std"]),
            u_mean=tuple(float(v) for v in d["u_mean"]),
            u_std=tuple(float(v) for v in d["u_std"]),
        )
