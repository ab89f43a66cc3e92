"""Every turbine of a site simulated ahead in blocks, stepped sample by sample as arrays.

Each turbine runs its own :class:`gt_fdi.plant.runner.Simulator`; every ``block`` samples all
running turbines advance ``block`` samples in one kernel call each, and :meth:`step` hands out
one row per turbine. Block-wise runs continue a run exactly, so turbine i's rows equal
``simulate(scenario_i)`` sample by sample. A turbine is absent (``present`` False, values NaN)
once its scenario has ended or its plant left the envelope (the samples before the violation
are still published).

Memory: a single Simulator draws its sensor noise in chunks of 4096 samples (512 KiB per
turbine); here each turbine draws exactly the block it simulates instead. numpy's Generator
gives the same normal sequence however it is split, so the samples are unchanged (tested
across a chunk boundary), and a turbine holds its two precomputed profiles (16 bytes per
scenario sample) plus one block.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gt_fdi.fleet.spec import TurbineSpec
from gt_fdi.plant.runner import MEASURED, PlantEnvelopeError, Simulator

__all__ = ["FIELDS", "SiteSample", "FleetSimulator"]

#: columns of ``SiteSample.values`` (the GasTurbineMeasurement order)
FIELDS = MEASURED


@dataclass
class SiteSample:
    """One sample of every turbine of a site."""

    sample: int
    ids: tuple[str, ...]
    present: np.ndarray  #: (N,) bool
    values: np.ndarray  #: (N, 8) float64 av, ff, qoc, toc, pocc, pccb, tamb, pamb
    fault: np.ndarray  #: (N,) uint8 true fault code (0 where absent)
    fault_size: np.ndarray  #: (N,) true fault size (0 where absent)


class FleetSimulator:
    """Simulate ``turbines`` together; ``step()`` gives the next :class:`SiteSample`.

    Args:
        turbines: the turbines (ids unique).
        block: samples each turbine is simulated ahead per kernel call.
    """

    def __init__(self, turbines: Sequence[TurbineSpec], block: int = 125) -> None:
        if block < 1:
            raise ValueError(f"block must be >= 1, got {block}")
        ids = tuple(t.id for t in turbines)
        if len(set(ids)) != len(ids):
            dup = sorted({i for i in ids if ids.count(i) > 1})
            raise ValueError(f"turbine ids must be unique; repeated: {dup}")
        self.ids, self.block = ids, int(block)
        self.turbines = tuple(turbines)
        n = len(ids)
        self.errors: dict[str, PlantEnvelopeError] = {}  #: envelope violations by turbine id
        self.sims: list[Simulator | None] = []
        for t in turbines:
            try:
                sim = Simulator(t.scenario)
            except PlantEnvelopeError as exc:  # no steady state to start from: never present
                self.errors[t.id] = exc
                self.sims.append(None)
                continue
            self.sims.append(sim)
        self._values = np.full((0, n, len(FIELDS)), np.nan)
        self._fault = np.zeros((0, n), np.uint8)
        self._size = np.zeros((0, n))
        self._rows = np.zeros(n, np.int64)  # valid rows of each turbine in the buffer
        self._pos = 0
        self.sample = 0  #: index of the next sample

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def done(self) -> bool:
        """Every turbine has ended (or failed)."""
        return not np.any(self._rows > self._pos) and all(
            s is None or s.remaining == 0 or s.failed is not None for s in self.sims)

    def _refill(self) -> None:
        n, b = len(self.ids), self.block
        vals = np.full((b, n, len(FIELDS)), np.nan)
        fault = np.zeros((b, n), np.uint8)
        size = np.zeros((b, n))
        rows = np.zeros(n, np.int64)
        for i, sim in enumerate(self.sims):
            m = 0 if sim is None or sim.failed is not None else min(b, sim.remaining)
            if m == 0:
                continue
            try:
                res = sim.run(m)
            except PlantEnvelopeError as exc:
                self.errors[self.ids[i]] = exc
                res = exc.result
            k = len(res) if res is not None else 0
            if k:
                vals[:k, i] = np.column_stack([res[c] for c in FIELDS])
                fault[:k, i] = res.fault
                size[:k, i] = res.fault_size
            rows[i] = k
        self._values, self._fault, self._size, self._rows = vals, fault, size, rows
        self._pos = 0

    def step(self) -> SiteSample:
        """The next sample of every turbine (absent ones: ``present`` False, NaN values)."""
        if self._pos >= len(self._values):
            self._refill()
        p = self._pos
        self._pos += 1
        k = self.sample
        self.sample += 1
        return SiteSample(k, self.ids, self._rows > p, self._values[p].copy(),
                          self._fault[p].copy(), self._size[p].copy())
