"""Synthetic residual runs with four known, distinct fault behaviours (tests and benchmarks).

Not a model of the turbine: residuals are coloured Gaussian noise (AR(1), coefficient 0.5,
scaled to the standard deviations :data:`SIGMA` around the means :data:`MU`, in arbitrary
physical units), and each fault adds, from the inception sample on, a ramp reaching its full
size ``size`` (in sigmas) after ``ramp`` samples:

* f1: ``qoc`` down by ``size``, ``pocc`` up by ``0.8 size``
* f2: ``toc`` up by ``size``
* f3: ``pocc`` down by ``size``, ``pccb`` up by ``size``
* f4: no mean shift; the noise standard deviation of ``qoc`` and ``pocc`` grows by a factor
  ``1 + size / 2`` (a fault visible only in the dynamics, like the actuator friction)

The detector flag is set from ``inception + detect_delay`` on, and the first ``not_ready``
samples are marked not ready (delay lines filling). :func:`unknown_fault_run` gives a fault
unlike the four (``pccb`` down alone).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gt_fdi import NONE
from gt_fdi.isolate.patterns import LabelledRun, truth_from_inception
from gt_fdi.isolate.symptoms import SymptomConfig, compute_symptoms

__all__ = ["MU", "SIGMA", "SIGNATURES", "SyntheticRun", "synthetic_residual_run", "labelled_runs",
           "unknown_fault_run", "synthetic_direction_model"]

MU = np.array([0.1, -0.05, 0.0, 0.02])
SIGMA = np.array([1.0, 0.5, 2.0, 0.3])
#: expected signs of the signed symptoms (qoc, toc, pocc, pccb) per fault
SIGNATURES = {1: ("-", "0", "+", "0"), 2: ("0", "+", "0", "0"), 3: ("0", "0", "-", "+"),
              4: ("0", "0", "0", "0")}
_SHIFT = {1: np.array([-1.0, 0.0, 0.8, 0.0]), 2: np.array([0.0, 1.0, 0.0, 0.0]),
          3: np.array([0.0, 0.0, -1.0, 1.0])}
_AR = 0.5


@dataclass
class SyntheticRun:
    residuals: np.ndarray  #: (N, 4)
    truth: np.ndarray  #: (N,) fault code per sample
    detected: np.ndarray  #: (N,) bool
    ready: np.ndarray  #: (N,) bool
    fault: int
    size: float
    inception: int | None


def synthetic_residual_run(
    fault: int, seed: int, n: int = 700, inception: int = 250, ramp: int = 150,
    size: float | None = None, detect_delay: int = 60, not_ready: int = 5,
) -> SyntheticRun:
    """One synthetic run of ``fault`` (``NONE`` for fault-free); see the module docstring.

    ``size`` defaults to a draw from U(4, 8) sigmas.
    """
    rng = np.random.default_rng(seed)
    size = float(rng.uniform(4.0, 8.0)) if size is None else float(size)
    w = rng.standard_normal((n, 4)) * np.sqrt(1.0 - _AR**2)
    e = np.empty_like(w)
    e[0] = rng.standard_normal(4)
    for k in range(1, n):
        e[k] = _AR * e[k - 1] + w[k]
    k = np.arange(n)
    k0 = None if fault == NONE else inception
    p = np.zeros(n) if k0 is None else np.clip((k - k0) / ramp, 0.0, 1.0)
    if fault == 4:
        gain = np.ones((n, 4))
        gain[:, [0, 2]] += (size / 2.0) * p[:, None]
        e = e * gain
    z = e + (size * p[:, None] * _SHIFT[fault] if fault in _SHIFT else 0.0)
    R = MU + SIGMA * z
    truth = truth_from_inception(n, fault, k0)
    det = np.zeros(n, bool) if k0 is None else k >= k0 + detect_delay
    ready = k >= not_ready
    R[~ready] = np.nan
    return SyntheticRun(R, truth, det, ready, int(fault), size, k0)


def labelled_runs(
    faults: tuple[int, ...] = (1, 2, 3, 4),
    seeds: tuple[int, ...] = (0, 1, 2),
    config: SymptomConfig | None = None,
    **kwargs: float,
) -> list[tuple[SyntheticRun, LabelledRun]]:
    """Synthetic runs of every fault and seed with their symptoms (seed ``1000 f + s``)."""
    out = []
    for f in faults:
        for s in seeds:
            r = synthetic_residual_run(f, 1000 * f + s, **kwargs)
            S = compute_symptoms(r.residuals, MU, SIGMA, config, valid=r.ready)
            out.append((r, LabelledRun(S, r.truth, r.detected, f"f{f}-seed{s}")))
    return out


def unknown_fault_run(seed: int = 7400, size: float = 6.0
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(residuals, detected, ready)`` of a fault none of the four has: ``pccb`` down by
    ``size`` sigmas, ramped over samples 250-350, detected from sample 280."""
    r = synthetic_residual_run(NONE, seed)
    R = r.residuals.copy()
    k = np.arange(len(R))
    R[:, 3] -= size * SIGMA[3] * np.clip((k - 250) / 100, 0, 1)
    return R, k >= 280, r.ready


def synthetic_direction_model() -> tuple[Any, Any]:
    """A direction model fitted on synthetic runs (seeds 0-2; temperature and maximum
    distance on seed 5; minimum evidence the 0.999 quantile of fault-free evidence lengths)
    and its validation patterns: ``(DirectionModel, Patterns)``."""
    from gt_fdi.isolate.direction import direction_features, fit_direction_model, fit_temperature
    from gt_fdi.isolate.patterns import select_patterns

    runs = [lab for _, lab in labelled_runs(seeds=(0, 1, 2), detect_delay=30)]
    P = select_patterns(runs, per_class=300, seed=0)
    m = fit_direction_model(P.X, P.y, (1, 2, 3, 4), symptom_config=SymptomConfig(),
                            residual_mu=MU, residual_sigma=SIGMA)
    val = select_patterns([lab for _, lab in labelled_runs(seeds=(5,), detect_delay=30)],
                          per_class=200, seed=1)
    m.temperature = fit_temperature(m, val.X, val.y)
    ff = [synthetic_residual_run(NONE, 900 + s) for s in range(4)]
    S = np.concatenate([compute_symptoms(r.residuals, MU, SIGMA, valid=r.ready) for r in ff])
    m.min_norm = float(np.quantile(direction_features(S[np.all(np.isfinite(S), axis=1)])[1],
                                   0.999))
    m.max_distance = float(np.quantile(m.evaluate(val.X).distance, 0.99))
    return m, val
