"""Per-site arrays of one sample: residual steps (:class:`BatchStep`) and isolation decisions
(:class:`BatchDecision`), field by field the single-turbine ``ResidualStep`` and ``Decision``.

Row i is turbine i. ``valid[i]`` is False where the single-turbine class returns None (a
duplicate or late sample) or the turbine is absent; such a row holds the fill values of
:meth:`BatchStep.empty` / :meth:`BatchDecision.empty`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gt_fdi import FAULT_LABELS

__all__ = ["BatchStep", "BatchDecision", "ABSENT", "DROPPED_REASON", "code_table"]

ABSENT = "absent"  #: reason of a row whose turbine sent nothing
DROPPED_REASON = "dropped"  #: reason of a duplicate or late sample (nothing published)


@dataclass
class BatchStep:
    """One sample of residuals for N turbines (the fields of ``ResidualStep`` as arrays)."""

    sample: np.ndarray  #: (N,) int64
    residual: np.ndarray  #: (N, 4)
    alarm: np.ndarray  #: (N, 4) bool
    detected: np.ndarray  #: (N,) bool
    ready: np.ndarray  #: (N,) bool
    statistic: np.ndarray  #: (N,)
    threshold: np.ndarray  #: (N,)
    restarted: np.ndarray  #: (N,) bool
    ff_residual: np.ndarray  #: (N,)
    ff_alarm: np.ndarray  #: (N,) bool
    ff_ready: np.ndarray  #: (N,) bool
    valid: np.ndarray  #: (N,) bool: False where the single generator returns None
    reason: tuple[str, ...] = ()
    #: (N,) toc parity residual, NaN where not ready or without a parity model
    parity_residual: np.ndarray | None = None
    parity_ready: np.ndarray | None = None  #: (N,) bool (filled by every generator)

    @classmethod
    def empty(cls, sample: np.ndarray, n_outputs: int = 4) -> BatchStep:
        """Every row invalid: NaN residuals, nothing detected, reason ``absent``."""
        s = np.asarray(sample, np.int64)
        n = s.shape[0]
        nan, no = np.full(n, np.nan), np.zeros(n, bool)
        return cls(s.copy(), np.full((n, n_outputs), np.nan), np.zeros((n, n_outputs), bool),
                   no.copy(), no.copy(), nan.copy(), nan.copy(), no.copy(), nan.copy(),
                   no.copy(), no.copy(), no.copy(), (ABSENT,) * n, nan.copy(), no.copy())

    def __len__(self) -> int:
        return int(self.sample.shape[0])


@dataclass
class BatchDecision:
    """One sample of isolation decisions for N turbines (the fields of ``Decision``)."""

    fault: np.ndarray  #: (N,) uint8 fault code (NONE, 1-4, UNKNOWN)
    confidence: np.ndarray  #: (N,)
    size: np.ndarray  #: (N,)
    size_sd: np.ndarray  #: (N,)
    distance: np.ndarray  #: (N,)
    detected: np.ndarray  #: (N,) bool
    valid: np.ndarray  #: (N,) bool: False where the single isolator returns None / no input
    output: np.ndarray  #: (N, k) classifier output or class probabilities
    #: size unit of each fault code that has one (the isolator's class table)
    units: dict[int, str] = field(default_factory=dict)

    @classmethod
    def empty(cls, n: int, k: int, units: dict[int, str] | None = None) -> BatchDecision:
        nan = np.full(n, np.nan)
        return cls(np.zeros(n, np.uint8), nan.copy(), nan.copy(), nan.copy(), nan.copy(),
                   np.zeros(n, bool), np.zeros(n, bool), np.full((n, k), np.nan),
                   dict(units or {}))

    def __len__(self) -> int:
        return int(self.fault.shape[0])

    @property
    def labels(self) -> tuple[str, ...]:
        """``FAULT_LABELS`` of every row's fault."""
        return tuple(FAULT_LABELS.get(int(f), "unknown") for f in self.fault)

    @property
    def size_units(self) -> tuple[str, ...]:
        """Unit of every row's size (empty where the fault has none)."""
        return tuple(self.units.get(int(f), "") for f in self.fault)


def code_table(names: dict[int, str], missing: str) -> np.ndarray:
    """``names`` as an object array indexed by fault code (0-255), ``missing`` elsewhere:
    ``code_table(FAULT_LABELS, "unknown")[fault]`` names every row's code at once."""
    key = (tuple(sorted(names.items())), missing)
    table = _TABLES.get(key)
    if table is None:
        table = np.full(256, missing, dtype=object)
        for code, name in key[0]:
            table[int(code)] = name
        _TABLES[key] = table
    return table


_TABLES: dict[tuple, np.ndarray] = {}
