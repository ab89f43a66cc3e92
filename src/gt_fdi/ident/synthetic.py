"""Synthetic dynamic systems of NNARX form, for tests and benchmarks of the identification.

Until the plant model is available the identification is exercised on known systems with
two inputs (standing in for av and ff) and equation-error noise, so that the optimal
one-step predictor's MSE equals the noise variance (the "noise floor").
"""

from __future__ import annotations

import numpy as np

from gt_fdi.ident.regressors import NNARXOrders

__all__ = ["SYNTHETIC_ORDERS", "random_steps", "simulate_system"]

#: Orders that contain the synthetic systems' true regressors.
SYNTHETIC_ORDERS = NNARXOrders(ny=2, nu=(2, 2))


def random_steps(n: int, rng: np.random.Generator, *, low: float = -2.0, high: float = 2.0,
                 min_hold: int = 3, max_hold: int = 25) -> np.ndarray:
    """Amplitude-modulated random steps (APRBS-like): levels held for random durations."""
    out = np.empty(n)
    k = 0
    while k < n:
        hold = int(rng.integers(min_hold, max_hold + 1))
        out[k : k + hold] = rng.uniform(low, high)
        k += hold
    return out


def simulate_system(n: int, seed: int, *, noise_std: float = 0.05,
                    nonlinear: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Simulate one run of a stable two-input system with equation-error noise.

    Nonlinear::

        y(k) = 0.6 y(k-1) - 0.1 y(k-2) + tanh(u1(k-1)) + 0.3 u1(k-2)^2
               + 0.5 u2(k-1) - 0.2 u1(k-1) u2(k-2) + e(k)

    Linear::

        y(k) = 0.6 y(k-1) - 0.1 y(k-2) + 0.8 u1(k-1) + 0.3 u1(k-2) + 0.5 u2(k-1)
               - 0.2 u2(k-2) + e(k)

    with ``e ~ N(0, noise_std**2)`` and random-step inputs in ``[-2, 2]``.

    Returns:
        ``(u (n, 2), y (n,))``.
    """
    rng = np.random.default_rng(seed)
    u1 = random_steps(n, rng)
    u2 = random_steps(n, rng)
    e = rng.normal(0.0, noise_std, n)
    y = np.zeros(n)
    for k in range(2, n):
        if nonlinear:
            f = (np.tanh(u1[k - 1]) + 0.3 * u1[k - 2] ** 2 + 0.5 * u2[k - 1]
                 - 0.2 * u1[k - 1] * u2[k - 2])
        else:
            f = 0.8 * u1[k - 1] + 0.3 * u1[k - 2] + 0.5 * u2[k - 1] - 0.2 * u2[k - 2]
        y[k] = 0.6 * y[k - 1] - 0.1 * y[k - 2] + f + e[k]
    return np.column_stack([u1, u2]), y
