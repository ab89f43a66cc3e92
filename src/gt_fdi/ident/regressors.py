"""NNARX regressors built from tapped delay lines (the paper's Eq. 2, Fig. 4, Table 2).

For one output ``y`` and inputs ``u_j`` the regressor at sample ``k`` is::

    phi(k) = [y(k-1), ..., y(k-ny),
              u_0(k-d_0), ..., u_0(k-d_0-n_0+1),
              u_1(k-d_1), ..., u_1(k-d_1-n_1+1), ...]

and the predictor is ``yhat(k) = f(phi(k))``.

Input delay
-----------
The default input delay is ``d_j = 1`` for every input: ``yhat(k)`` uses inputs up to
``u(k-1)`` only. The simulator samples inputs and outputs at the same instant and holds
the inputs over the following sample interval, so ``y(k)`` can physically depend only on
``u(k-1)`` and earlier; ``d = 1`` is therefore the strictly causal choice and it is the
usual NNARX convention. It also keeps the predictor from exploiting the instantaneous
correlation between the governor's fuel-flow command and the outputs it reacts to.
``d = 0`` (the current input enters the regressor) is supported for experiments.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_INPUT_DELAY",
    "NNARXOrders",
    "PAPER_ORDERS",
    "PAPER_HIDDEN",
    "PAPER_EPOCHS",
    "PAPER_TABLE1_MSE",
    "as_runs",
    "build_regressors",
    "regressor_layout",
]

DEFAULT_INPUT_DELAY = 1


@dataclass(frozen=True)
class NNARXOrders:
    """Orders of one NNARX predictor.

    Attributes:
        ny: number of past outputs ``y(k-1) .. y(k-ny)`` (the paper's denominator order m).
        nu: number of taps per input (the paper's numerator orders n), one per input, in
            input order (``gt_fdi.INPUTS``: av, ff). ``0`` drops that input.
        delay: input delay ``d_j`` per input (samples); ``None`` means
            ``DEFAULT_INPUT_DELAY`` for every input.
    """

    ny: int
    nu: tuple[int, ...]
    delay: tuple[int, ...] = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        nu = tuple(int(n) for n in self.nu)
        delay = (
            tuple([DEFAULT_INPUT_DELAY] * len(nu))
            if self.delay is None
            else tuple(int(d) for d in self.delay)
        )
        if len(delay) != len(nu):
            raise ValueError(f"delay has {len(delay)} entries but nu has {len(nu)}")
        if int(self.ny) < 0 or any(n < 0 for n in nu) or any(d < 0 for d in delay):
            raise ValueError(f"orders must be non-negative: ny={self.ny} nu={nu} delay={delay}")
        if int(self.ny) + sum(nu) == 0:
            raise ValueError("an NNARX predictor needs at least one regressor")
        object.__setattr__(self, "ny", int(self.ny))
        object.__setattr__(self, "nu", nu)
        object.__setattr__(self, "delay", delay)

    @property
    def n_inputs(self) -> int:
        """Number of input signals (including those with zero taps)."""
        return len(self.nu)

    @property
    def n_regressors(self) -> int:
        """Length of the regressor vector ``phi(k)``."""
        return self.ny + sum(self.nu)

    @property
    def max_lag(self) -> int:
        """Largest lag in the regressor: the first sample with a full regressor (0-based)."""
        lags = [self.ny]
        lags += [d + n - 1 for n, d in zip(self.nu, self.delay, strict=True) if n > 0]
        return max(lags)

    def to_dict(self) -> dict[str, Any]:
        return {"ny": self.ny, "nu": list(self.nu), "delay": list(self.delay)}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> NNARXOrders:
        return cls(ny=int(d["ny"]), nu=tuple(d["nu"]), delay=tuple(d["delay"]))


#: The paper's Table 2 (numbers of dynamics), keyed by output name; inputs are (av, ff).
PAPER_ORDERS: dict[str, NNARXOrders] = {
    "qoc": NNARXOrders(ny=3, nu=(3, 4)),
    "toc": NNARXOrders(ny=2, nu=(3, 4)),
    "pocc": NNARXOrders(ny=2, nu=(3, 5)),
    "pccb": NNARXOrders(ny=2, nu=(2, 2)),
}

#: The paper's Table 1: hidden neurons per output model.
PAPER_HIDDEN: dict[str, int] = {"qoc": 6, "toc": 7, "pocc": 7, "pccb": 6}

#: The paper's Table 1: training epochs (Levenberg-Marquardt).
PAPER_EPOCHS = 150

#: The paper's Table 1: (train MSE, validation MSE) per output model, for side-by-side tables.
PAPER_TABLE1_MSE: dict[str, tuple[float, float]] = {
    "qoc": (4e-6, 6.5e-4),
    "toc": (1.6e-6, 3e-3),
    "pocc": (8e-6, 1.2e-4),
    "pccb": (4.9e-6, 4.2e-4),
}


def regressor_layout(orders: NNARXOrders) -> tuple[np.ndarray, np.ndarray]:
    """Signal column and lag of every regressor entry.

    Signals are numbered ``0 = y`` and ``1 + j = u_j``. Returns ``(cols, lags)``, two int
    arrays of length ``orders.n_regressors``, so that ``phi(k)[i] = s[k - lags[i], cols[i]]``.
    """
    cols: list[int] = [0] * orders.ny
    lags: list[int] = list(range(1, orders.ny + 1))
    for j, (n, d) in enumerate(zip(orders.nu, orders.delay, strict=True)):
        cols += [1 + j] * n
        lags += list(range(d, d + n))
    return np.asarray(cols, dtype=np.intp), np.asarray(lags, dtype=np.intp)


def as_runs(
    u: np.ndarray | Sequence[np.ndarray], y: np.ndarray | Sequence[np.ndarray]
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Normalise the (u, y) arguments to lists of runs.

    ``u`` is one array ``(N, n_inputs)`` (or ``(N,)`` for one input) or a sequence of such
    arrays, one per run; ``y`` is ``(N,)`` or a sequence of those. Arrays are float64.
    """
    if isinstance(y, np.ndarray):
        u_runs, y_runs = [u], [y]
    else:
        u_runs, y_runs = list(u), list(y)
    if len(u_runs) != len(y_runs):
        raise ValueError(f"{len(u_runs)} input runs but {len(y_runs)} output runs")
    out_u, out_y = [], []
    for r, (ur, yr) in enumerate(zip(u_runs, y_runs, strict=True)):
        ur = np.asarray(ur, dtype=np.float64)
        yr = np.asarray(yr, dtype=np.float64)
        if ur.ndim == 1:
            ur = ur[:, None]
        if ur.ndim != 2 or yr.ndim != 1 or ur.shape[0] != yr.shape[0]:
            raise ValueError(f"run {r}: u shape {ur.shape} and y shape {yr.shape} do not match")
        out_u.append(ur)
        out_y.append(yr)
    return out_u, out_y


def build_regressors(
    u: np.ndarray | Sequence[np.ndarray],
    y: np.ndarray | Sequence[np.ndarray],
    orders: NNARXOrders,
) -> tuple[np.ndarray, np.ndarray]:
    """Regressor matrix and targets for series-parallel (one-step-ahead) identification.

    Each run contributes the rows ``k = max_lag .. N-1``; no regressor mixes samples from
    two runs. Signals are used as given (normalise them first if the model expects it).

    Returns:
        ``(X, Y)`` with ``X`` of shape ``(M, orders.n_regressors)`` and ``Y`` of shape
        ``(M,)``, ``M = sum_r max(0, N_r - max_lag)``.
    """
    u_runs, y_runs = as_runs(u, y)
    cols, lags = regressor_layout(orders)
    L = orders.max_lag
    xs, ys = [], []
    for r, (ur, yr) in enumerate(zip(u_runs, y_runs, strict=True)):
        if ur.shape[1] != orders.n_inputs:
            raise ValueError(f"run {r}: {ur.shape[1]} inputs, orders expect {orders.n_inputs}")
        n = yr.shape[0]
        if n <= L:
            continue
        s = np.column_stack([yr, ur])
        k = np.arange(L, n)
        xs.append(s[k[:, None] - lags[None, :], cols[None, :]])
        ys.append(yr[L:])
    if not xs:
        return np.empty((0, orders.n_regressors)), np.empty(0)
    return np.concatenate(xs), np.concatenate(ys)
