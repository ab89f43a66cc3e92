"""Identification of NNARX predictors from fault-free runs.

:func:`fit_mlp` trains the paper's MLP predictor (Sec. III-A, Table 1) with
Levenberg-Marquardt and early stopping on validation data; :func:`fit_arx` fits the linear
ARX baseline with the same regressors by least squares.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Sequence

import numpy as np
import torch

from gt_fdi.ident.lm import LMConfig, LMResult, levenberg_marquardt
from gt_fdi.ident.mlp import mlp_forward_jacobian, nguyen_widrow_init, unflatten
from gt_fdi.ident.normalise import Normaliser
from gt_fdi.ident.predictor import (
    ARXPredictor,
    Kernel,
    MLPPredictor,
    _free_run_norm,
    check_mode,
)
from gt_fdi.ident.regressors import NNARXOrders, as_runs, build_regressors

__all__ = ["fit_mlp", "fit_arx", "mse", "data_hash"]

Runs = np.ndarray | Sequence[np.ndarray]


def mse(y: Runs, yhat: Runs) -> float:
    """Mean squared error over all samples where ``yhat`` is finite (all runs pooled)."""
    ys = [np.asarray(y)] if isinstance(y, np.ndarray) else [np.asarray(a) for a in y]
    hs = [np.asarray(yhat)] if isinstance(yhat, np.ndarray) else [np.asarray(a) for a in yhat]
    e = np.concatenate([a - b for a, b in zip(ys, hs, strict=True)])
    e = e[np.isfinite(e)]
    return float(np.mean(e * e)) if e.size else float("nan")


def data_hash(*arrays: Runs) -> str:
    """SHA-256 (hex) of the arrays' dtype, shape and bytes, in order (runs flattened)."""
    h = hashlib.sha256()
    for a in arrays:
        for r in [a] if isinstance(a, np.ndarray) else list(a):
            r = np.ascontiguousarray(r, dtype=np.float64)
            h.update(f"{r.dtype.str}{r.shape}".encode())
            h.update(r.tobytes())
    return h.hexdigest()


def _normalised_regressors(
    u: Runs, y: Runs, orders: NNARXOrders, nz: Normaliser
) -> tuple[np.ndarray, np.ndarray]:
    u_runs, y_runs = as_runs(u, y)
    return build_regressors(
        [nz.norm_u(a) for a in u_runs], [nz.norm_y(a) for a in y_runs], orders
    )


def fit_mlp(
    u: Runs,
    y: Runs,
    orders: NNARXOrders,
    n_hidden: int,
    *,
    u_val: Runs | None = None,
    y_val: Runs | None = None,
    config: LMConfig | None = None,
    seed: int = 0,
    name: str = "y",
    input_names: Sequence[str] | None = None,
    val_mode: str = "one_step",
    normaliser: Normaliser | None = None,
) -> tuple[MLPPredictor, LMResult]:
    """Train an NNARX MLP predictor by Levenberg-Marquardt (the paper's Table 1 models).

    Args:
        u, y: training runs (``(N, n_inputs)`` / ``(N,)`` arrays or lists of runs).
        orders: regressor orders, e.g. ``PAPER_ORDERS["qoc"]``.
        n_hidden: tanh hidden neurons.
        u_val, y_val: validation runs for early stopping; ``None`` uses the training MSE.
        config: LM settings (default ``LMConfig()``: 150 epochs, patience 20).
        seed: seeds the Nguyen-Widrow initialisation; training is deterministic.
        val_mode: ``"one_step"`` (validation MSE of the series-parallel predictor) or
            ``"free_run"`` (of the parallel simulation, one pass per epoch: slower).
        normaliser: statistics to use; default fitted on the training runs.

    Returns:
        ``(predictor, result)``: the predictor holds the parameters at the minimum
        validation MSE; ``result`` has the per-epoch histories. MSEs in the histories are
        in *normalised* output units (multiply by ``normaliser.y_std**2`` for physical).
    """
    t0 = time.perf_counter()
    check_mode(val_mode)
    nz = normaliser or Normaliser.fit(u, y)
    X, Y = _normalised_regressors(u, y, orders, nz)
    if X.shape[0] == 0:
        raise ValueError("no training regressors: runs shorter than the max lag")
    Xt, Yt = torch.from_numpy(X), torch.from_numpy(Y)
    p = orders.n_regressors

    def forward(theta: torch.Tensor, jac: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
        return mlp_forward_jacobian(theta, Xt, n_hidden, jacobian=jac)

    val_fn = None
    if (u_val is None) != (y_val is None):
        raise ValueError("give both u_val and y_val, or neither")
    if u_val is not None and val_mode == "one_step":
        Xv, Yv = _normalised_regressors(u_val, y_val, orders, nz)
        Xvt, Yvt = torch.from_numpy(Xv), torch.from_numpy(Yv)

        def val_fn(theta: torch.Tensor) -> float:
            yv, _ = mlp_forward_jacobian(theta, Xvt, n_hidden, jacobian=False)
            return float(torch.mean((Yvt - yv) ** 2))

    elif u_val is not None:
        uv_runs, yv_runs = as_runs(u_val, y_val)
        uvn = [nz.norm_u(a) for a in uv_runs]
        yvn = [nz.norm_y(a) for a in yv_runs]

        def val_fn(theta: torch.Tensor) -> float:
            W1, b1, w2, b2 = (t.numpy() for t in unflatten(theta, p, n_hidden))
            k = Kernel(W1, b1, w2, float(b2[0]), np.zeros(p))
            sims = [_free_run_norm(k, orders, a, b, orders.max_lag) for a, b in
                    zip(uvn, yvn, strict=True)]
            return mse(yvn, sims)

    gen = torch.Generator().manual_seed(int(seed))
    theta0 = nguyen_widrow_init(p, n_hidden, gen)
    result = levenberg_marquardt(forward, Yt, theta0, val_fn, config)
    W1, b1, w2, b2 = (t.numpy().copy() for t in unflatten(result.theta, p, n_hidden))
    info = {
        "trainer": "levenberg_marquardt",
        "seed": int(seed),
        "max_epochs": (config or LMConfig()).max_epochs,
        "epochs_run": result.n_epochs,
        "best_epoch": result.best_epoch,
        "stop_reason": result.stop_reason,
        "train_mse_norm": result.best_train_mse,
        "val_mse_norm": result.best_val_mse,
        "val_mode": val_mode if u_val is not None else "train",
        "n_train_samples": int(X.shape[0]),
        "data_hash": data_hash(*([u, y] + ([u_val, y_val] if u_val is not None else []))),
        "fit_seconds": time.perf_counter() - t0,
    }
    pred = MLPPredictor(orders, nz, W1, b1, w2, float(b2[0]), name=name,
                        input_names=input_names, info=info)
    return pred, result


def fit_arx(
    u: Runs,
    y: Runs,
    orders: NNARXOrders,
    *,
    ridge: float = 0.0,
    name: str = "y",
    input_names: Sequence[str] | None = None,
    normaliser: Normaliser | None = None,
) -> ARXPredictor:
    """Least-squares ARX predictor ``yhat_n = theta . phi_n + c`` on normalised regressors.

    ``ridge > 0`` adds Tikhonov regularisation on ``theta`` (not on ``c``).
    """
    nz = normaliser or Normaliser.fit(u, y)
    X, Y = _normalised_regressors(u, y, orders, nz)
    if X.shape[0] <= X.shape[1]:
        raise ValueError(f"{X.shape[0]} regressors for {X.shape[1] + 1} parameters")
    A = np.column_stack([X, np.ones(X.shape[0])])
    if ridge > 0:
        R = np.sqrt(ridge) * np.eye(A.shape[1])[:-1]
        A = np.vstack([A, R])
        Y = np.concatenate([Y, np.zeros(R.shape[0])])
    sol, *_ = np.linalg.lstsq(A, Y, rcond=None)
    yhat = A[: X.shape[0]] @ sol
    info = {
        "trainer": "least_squares",
        "ridge": float(ridge),
        "train_mse_norm": float(np.mean((Y[: X.shape[0]] - yhat) ** 2)),
        "n_train_samples": int(X.shape[0]),
        "data_hash": data_hash(u, y),
    }
    return ARXPredictor(orders, nz, sol[:-1], sol[-1], name=name, input_names=input_names,
                        info=info)
