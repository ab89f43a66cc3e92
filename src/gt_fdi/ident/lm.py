"""Full-batch Levenberg-Marquardt training with early stopping (the paper's Sec. IV).

The paper trains every predictor with Levenberg-Marquardt for up to 150 epochs and keeps
the network at the minimum of the validation MSE. This module implements that in float64.

Algorithm (one *epoch* = one accepted step)
-------------------------------------------
At parameters ``theta`` with residuals ``e = Y - yhat(theta)`` and Jacobian
``J = d yhat / d theta`` (N x P), solve the damped normal equations

    (J^T J + mu I) dtheta = J^T e

by Cholesky and try ``theta + dtheta``. Damping schedule (Levenberg's ``mu I`` form, as in
the usual neural-network LM trainers):

* the step is accepted if it lowers the training MSE; then ``mu <- max(mu * mu_dec, mu_min)``
  and the epoch ends;
* otherwise (or if the Cholesky factorisation fails) ``mu <- mu * mu_inc`` and the step is
  re-solved from the same ``J^T J`` (no new Jacobian);
* training stops when ``mu > mu_max`` (no descent direction found), when the relative
  training-MSE decrease of an accepted step is below ``min_rel_improvement`` for
  ``patience`` epochs, after ``max_epochs`` epochs, or by early stopping: no new minimum of
  the validation MSE for ``patience`` epochs.

Defaults: ``mu_init = 1e-3``, ``mu_dec = 0.1``, ``mu_inc = 10``, ``mu_min = 1e-12``,
``mu_max = 1e10``, ``max_epochs = 150``, ``patience = 20``.

The returned parameters are those with the minimum validation MSE over epochs
``0 .. n_epochs`` (epoch 0 is the initialisation), not the last ones.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import torch

__all__ = ["LMConfig", "LMResult", "levenberg_marquardt"]


@dataclass(frozen=True)
class LMConfig:
    """Settings of :func:`levenberg_marquardt` (see the module docstring)."""

    max_epochs: int = 150
    mu_init: float = 1e-3
    mu_dec: float = 0.1
    mu_inc: float = 10.0
    mu_min: float = 1e-12
    mu_max: float = 1e10
    #: epochs without a new validation minimum before stopping; ``None`` runs all epochs.
    patience: int | None = 20
    #: an accepted step improving the training MSE by less than this (relative) counts as
    #: stalled; ``patience`` stalled epochs in a row stop training (``None``: never).
    min_rel_improvement: float | None = 1e-12

    def __post_init__(self) -> None:
        if self.max_epochs < 0:
            raise ValueError("max_epochs must be >= 0")
        if not (0 < self.mu_dec < 1 < self.mu_inc):
            raise ValueError("need 0 < mu_dec < 1 < mu_inc")
        if self.patience is not None and self.patience < 1:
            raise ValueError("patience must be >= 1 or None")


@dataclass
class LMResult:
    """Outcome of a training run. MSEs are in the units of the residual function."""

    theta: torch.Tensor  #: parameters at the minimum validation MSE
    best_epoch: int  #: epoch of ``theta`` (0 = initialisation)
    n_epochs: int  #: epochs run
    stop_reason: str  #: "max_epochs", "early_stopping", "mu_max" or "stalled"
    train_mse: list[float] = field(default_factory=list)  #: per epoch, index 0 = init
    val_mse: list[float] = field(default_factory=list)  #: per epoch, index 0 = init
    mu: list[float] = field(default_factory=list)  #: damping after each epoch
    wall_time: list[float] = field(default_factory=list)  #: cumulative seconds per epoch

    @property
    def best_val_mse(self) -> float:
        return self.val_mse[self.best_epoch]

    @property
    def best_train_mse(self) -> float:
        return self.train_mse[self.best_epoch]


def levenberg_marquardt(
    forward: Callable[[torch.Tensor, bool], tuple[torch.Tensor, torch.Tensor | None]],
    targets: torch.Tensor,
    theta0: torch.Tensor,
    validation_mse: Callable[[torch.Tensor], float] | None = None,
    config: LMConfig | None = None,
) -> LMResult:
    """Minimise ``mean((targets - forward(theta))**2)`` by Levenberg-Marquardt.

    Args:
        forward: ``forward(theta, with_jacobian) -> (yhat (N,), J (N, P) or None)``.
        targets: ``(N,)`` float64.
        theta0: initial parameters ``(P,)`` float64.
        validation_mse: MSE on validation data for given parameters; ``None`` uses the
            training MSE (so "early stopping" keeps the training minimum).
        config: settings; defaults to ``LMConfig()``.
    """
    cfg = config or LMConfig()
    t0 = time.perf_counter()
    theta = theta0.detach().clone().to(torch.float64)
    P = theta.numel()
    eye = torch.eye(P, dtype=torch.float64)

    yhat, J = forward(theta, True)
    e = targets - yhat
    loss = float(torch.dot(e, e)) / e.numel()
    val = validation_mse(theta) if validation_mse is not None else loss
    res = LMResult(theta=theta.clone(), best_epoch=0, n_epochs=0, stop_reason="max_epochs")
    res.train_mse.append(loss)
    res.val_mse.append(val)
    res.mu.append(cfg.mu_init)
    res.wall_time.append(time.perf_counter() - t0)
    best_val = val
    mu = cfg.mu_init
    stalled = 0

    for epoch in range(1, cfg.max_epochs + 1):
        Jn = J.numpy()
        H = torch.from_numpy(Jn.T @ Jn)  # numpy dispatches A.T @ A to syrk: half the flops
        g = J.T @ e
        accepted = False
        while mu <= cfg.mu_max:
            L, info = torch.linalg.cholesky_ex(H + mu * eye)
            if int(info) == 0:
                dtheta = torch.cholesky_solve(g[:, None], L).squeeze(1)
                cand = theta + dtheta
                y_c, _ = forward(cand, False)
                e_c = targets - y_c
                loss_c = float(torch.dot(e_c, e_c)) / e_c.numel()
                if loss_c < loss:
                    accepted = True
                    break
            mu *= cfg.mu_inc
        if not accepted:
            res.stop_reason = "mu_max"
            break
        rel = (loss - loss_c) / max(loss, 1e-300)
        theta, loss = cand, loss_c
        mu = max(mu * cfg.mu_dec, cfg.mu_min)
        yhat, J = forward(theta, True)
        e = targets - yhat
        val = validation_mse(theta) if validation_mse is not None else loss
        res.n_epochs = epoch
        res.train_mse.append(loss)
        res.val_mse.append(val)
        res.mu.append(mu)
        res.wall_time.append(time.perf_counter() - t0)
        if val < best_val:
            best_val = val
            res.best_epoch = epoch
            res.theta = theta.clone()
        if cfg.patience is not None and epoch - res.best_epoch >= cfg.patience:
            res.stop_reason = "early_stopping"
            break
        if cfg.min_rel_improvement is not None:
            stalled = stalled + 1 if rel < cfg.min_rel_improvement else 0
            if stalled >= (cfg.patience or 10):
                res.stop_reason = "stalled"
                break
    return res
