"""Every turbine of a site simulated ahead in blocks, stepped sample by sample as arrays.

Each turbine runs its own :class:`gt_fdi.plant.runner.Simulator` and advances ``block``
samples in one kernel call whenever its buffered samples run out; :meth:`step` hands out one
row per turbine. The turbines' refills are staggered (turbine i of n first simulates
``block - i * block // n`` samples), so every step refills about ``n / block`` turbines
instead of all of them stalling one step in ``block``. Block-wise runs continue a run exactly,
so turbine i's rows equal ``simulate(scenario_i)`` sample by sample, whatever the block. A
turbine is absent (``present`` False, values NaN) once its scenario has ended or its plant
left the envelope (the samples before the violation are still published).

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
        b = self.block
        self._values = np.full((b, n, len(FIELDS)), np.nan)  # ring: sample k at row k % b
        self._fault = np.zeros((b, n), np.uint8)
        self._size = np.zeros((b, n))
        self._phase = (np.arange(n, dtype=np.int64) * b) // max(n, 1)
        self._until = np.zeros(n, np.int64)  # each turbine's samples are buffered up to here
        self.sample = 0  #: index of the next sample
        self.refilled = 0  #: turbines the last :meth:`step` simulated ahead

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def done(self) -> bool:
        """Every turbine has ended (or failed)."""
        return not np.any(self._until > self.sample) and all(
            s is None or s.remaining == 0 or s.failed is not None for s in self.sims)

    def _refill(self, k: int) -> None:
        """Simulate ahead the turbines whose buffer ends at sample ``k``: up to their next
        refill point (``(k + phase) % block == 0``), at most ``block`` samples."""
        b = self.block
        # a turbine is due once per buffer end; one that has ended, failed or never started
        # comes up at most once more and simulates nothing (its buffer end then passes)
        due = np.flatnonzero(self._until == k).tolist()
        self.refilled = 0
        for i in due:
            sim = self.sims[i]
            m = 0 if sim is None or sim.failed is not None else min(
                b - (k + int(self._phase[i])) % b, sim.remaining)
            if m == 0:
                continue
            self.refilled += 1
            try:
                res = sim.run(m)
            except PlantEnvelopeError as exc:
                self.errors[self.ids[i]] = exc
                res = exc.result
            rows = len(res) if res is not None else 0
            if rows:
                at = (k + np.arange(rows)) % b
                self._values[at, i] = np.column_stack([res[c] for c in FIELDS])
                self._fault[at, i] = res.fault
                self._size[at, i] = res.fault_size
            self._until[i] = k + rows

    def step(self) -> SiteSample:
        """The next sample of every turbine (absent ones: ``present`` False, NaN values)."""
        k = self.sample
        self._refill(k)
        self.sample += 1
        row = k % self.block
        present = self._until > k
        values, fault, size = (self._values[row].copy(), self._fault[row].copy(),
                               self._size[row].copy())
        values[~present], fault[~present], size[~present] = np.nan, 0, 0.0
        return SiteSample(k, self.ids, present, values, fault, size)
