"""Labelled runs and the balanced selection of training patterns (the paper's Sec. IV).

The paper trains its classifier on 600 symptom patterns per fault (2,400 in all) and tests it
on other patterns. :func:`select_patterns` draws such a set from a list of runs: for each class
it pools the samples of all runs whose per-sample truth is that fault, that lie at or after
the run's inception and (by default) where the detector flagged a fault -- the samples the
classifier is applied to online -- and draws the same number from every class (the smallest
pool, capped at ``per_class``) uniformly without replacement with a seeded
``numpy.random.Generator``. A ``NONE`` class (if requested) draws from fault-free samples,
detected or not.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gt_fdi import NONE

__all__ = ["LabelledRun", "Patterns", "select_patterns", "truth_from_inception"]


def truth_from_inception(n_samples: int, fault: int, inception: int | None) -> np.ndarray:
    """Per-sample truth ``(N,)``: ``NONE`` before ``inception``, ``fault`` from it on."""
    t = np.full(n_samples, NONE, dtype=np.int64)
    if inception is not None and fault != NONE:
        t[max(int(inception), 0):] = int(fault)
    return t


@dataclass
class LabelledRun:
    """Symptoms of one run with its truth and detector output.

    Attributes:
        symptoms: ``(N, k)`` symptom vectors (NaN rows where the residuals were not ready).
        truth: ``(N,)`` fault code per sample, ``NONE`` before inception.
        detected: ``(N,)`` detector flag per sample; ``None`` means "everywhere".
        name: label for reports (scenario, seed).
    """

    symptoms: np.ndarray
    truth: np.ndarray
    detected: np.ndarray | None = None
    name: str = ""

    def __post_init__(self) -> None:
        self.symptoms = np.asarray(self.symptoms, dtype=np.float64)
        self.truth = np.asarray(self.truth, dtype=np.int64).reshape(-1)
        n = self.symptoms.shape[0]
        if self.symptoms.ndim != 2 or self.truth.shape != (n,):
            raise ValueError(f"run {self.name!r}: symptoms (N, k) and truth (N,) disagree: "
                             f"{self.symptoms.shape} vs {self.truth.shape}")
        if self.detected is not None:
            self.detected = np.asarray(self.detected, dtype=bool).reshape(-1)
            if self.detected.shape != (n,):
                raise ValueError(f"run {self.name!r}: detected must be ({n},)")

    @property
    def inception(self) -> int | None:
        """First sample with a fault, ``None`` for a fault-free run."""
        idx = np.flatnonzero(self.truth != NONE)
        return int(idx[0]) if idx.size else None

    @property
    def fault(self) -> int:
        """The run's fault code (``NONE`` for a fault-free run)."""
        k0 = self.inception
        return NONE if k0 is None else int(self.truth[k0])

    def detected_mask(self) -> np.ndarray:
        return np.ones(len(self.truth), bool) if self.detected is None else self.detected


@dataclass
class Patterns:
    """A pattern set: symptoms, classes and where each pattern came from."""

    X: np.ndarray  #: (M, k) symptoms
    y: np.ndarray  #: (M,) fault codes
    run: np.ndarray  #: (M,) index of the source run
    sample: np.ndarray  #: (M,) sample index in the source run

    def __len__(self) -> int:
        return int(self.y.shape[0])

    def take(self, idx: np.ndarray) -> Patterns:
        return Patterns(self.X[idx], self.y[idx], self.run[idx], self.sample[idx])

    def split(self, fraction: float, seed: int = 0) -> tuple[Patterns, Patterns]:
        """Stratified split: ``fraction`` of each class goes to the second (validation) set."""
        if not 0.0 <= fraction < 1.0:
            raise ValueError("fraction must be in [0, 1)")
        rng = np.random.default_rng(seed)
        tr, va = [], []
        for c in np.unique(self.y):
            idx = rng.permutation(np.flatnonzero(self.y == c))
            n_va = int(round(fraction * idx.size))
            va.append(idx[:n_va])
            tr.append(idx[n_va:])
        return self.take(np.sort(np.concatenate(tr))), self.take(np.sort(np.concatenate(va)))


def select_patterns(
    runs: Sequence[LabelledRun],
    classes: Sequence[int] = (1, 2, 3, 4),
    per_class: int = 600,
    seed: int = 0,
    *,
    require_detected: bool = True,
    balanced: bool = True,
) -> Patterns:
    """Draw up to ``per_class`` patterns per class from ``runs`` (see the module docstring).

    Args:
        runs: labelled runs.
        classes: fault codes to draw (``NONE`` draws fault-free samples).
        per_class: maximum patterns per class (the paper: 600).
        seed: seed of the draw.
        require_detected: faulty patterns only where the detector flagged the fault.
        balanced: draw the same count from every class (the smallest pool, capped).

    Raises:
        ValueError: a class has no eligible sample.
    """
    rng = np.random.default_rng(seed)
    pools: dict[int, np.ndarray] = {}
    for c in classes:
        rows = []
        for i, run in enumerate(runs):
            ok = np.all(np.isfinite(run.symptoms), axis=1) & (run.truth == c)
            if c != NONE and require_detected:
                ok &= run.detected_mask()
            k = np.flatnonzero(ok)
            rows.append(np.stack([np.full(k.size, i), k], axis=1))
        pool = np.concatenate(rows) if rows else np.zeros((0, 2), dtype=np.int64)
        if pool.shape[0] == 0:
            raise ValueError(f"no eligible pattern for class {c} in {len(runs)} runs")
        pools[int(c)] = pool.astype(np.int64)
    n_bal = min(per_class, min(p.shape[0] for p in pools.values()))
    picks = []
    for c in classes:
        pool = pools[int(c)]
        n = n_bal if balanced else min(per_class, pool.shape[0])
        idx = np.sort(rng.choice(pool.shape[0], size=n, replace=False))
        picks.append(np.column_stack([pool[idx], np.full(n, int(c))]))
    sel = np.concatenate(picks)
    X = np.stack([runs[r].symptoms[k] for r, k in sel[:, :2]])
    return Patterns(X=X, y=sel[:, 2].copy(), run=sel[:, 0].copy(), sample=sel[:, 1].copy())
