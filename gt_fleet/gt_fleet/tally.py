"""Per-turbine accounting of a site FDI node (no ROS): the operator state and since when it
holds, the latest decision's confidence and size, absent samples, and a health level per
turbine.

:meth:`SiteTally.update` takes one sample's arrays from the fleet monitor; the node turns
:meth:`SiteTally.turbine_statuses` (with the monitor's per-turbine counters) into
``/diagnostics`` statuses and the state arrays into ``fleet/status``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gt_fdi.fleet.batch import code_table
from gt_fdi.fleet.status import DETECTING, FAULTS, NO_DATA, OK, STATE_NAMES, UNKNOWN

#: health level of every operator state: 0 ok, 1 warn, 2 error, 3 stale (the DiagnosticStatus
#: levels): a named or unknown fault is an error of that turbine, no data is stale
STATE_LEVEL = {OK: 0, DETECTING: 1, UNKNOWN: 2, NO_DATA: 3, **{f: 2 for f in FAULTS}}


class SiteTally:
    """State history and absent counts of the turbines ``ids`` of one site."""

    def __init__(self, ids: Sequence[str]) -> None:
        self.ids = tuple(ids)
        n = len(self.ids)
        self.absent = np.zeros(n, np.int64)  #: samples the turbine was not listed in
        self.state = np.full(n, NO_DATA, np.uint8)
        self.since = np.zeros(n, np.uint64)
        self.last_sample = np.zeros(n, np.uint64)
        self.seen = np.zeros(n, bool)  #: a sample of the turbine has arrived
        self.confidence = np.full(n, np.nan)
        self.size = np.full(n, np.nan)
        self.unit = np.full(n, "", dtype=object)  #: size unit of the named fault
        self.changed = False  #: a state changed since :meth:`take_changed` was last called
        self._recent_rejects = np.zeros(n, np.int64)

    def update(self, sample: np.ndarray, present: np.ndarray, step, dec,
               states: np.ndarray) -> np.ndarray:
        """Account one sample (``step``/``dec``: the monitor's BatchStep/BatchDecision);
        returns the rows whose measurement was rejected."""
        rejected = step.valid & (np.fromiter((r.startswith("rejected") for r in step.reason),
                                             bool, len(step.reason)) if any(step.reason)
                                 else False)
        self._recent_rejects += rejected
        self.absent += ~present
        self.last_sample[present] = sample[present]
        self.seen |= present
        moved = states != self.state
        if moved.any():
            self.changed = True
            self.since[moved] = np.where(present, sample, self.last_sample)[moved]
        self.state = states.astype(np.uint8)
        named = (self.state >= FAULTS[0]) & (self.state <= FAULTS[-1])
        got = dec.valid & named
        self.confidence[got], self.size[got] = dec.confidence[got], dec.size[got]
        self.confidence[~named] = self.size[~named] = np.nan
        if got.any():
            self.unit[got] = code_table(dec.units, "")[dec.fault[got]]
        self.unit[moved & ~named] = ""
        return np.flatnonzero(rejected)

    def take_changed(self) -> bool:
        """Whether a state changed since the last call (then forgets it)."""
        changed, self.changed = self.changed, False
        return changed

    @property
    def names(self) -> list[str]:
        return _NAMES[self.state].tolist()

    def counts(self) -> dict[str, int]:
        """Turbines per state group, by FleetStatus field name."""
        s = self.state
        named = (s >= FAULTS[0]) & (s <= FAULTS[-1])
        return {"n_ok": int(np.sum(s == OK)), "n_detecting": int(np.sum(s == DETECTING)),
                "n_fault": int(np.sum(named)), "n_unknown": int(np.sum(s == UNKNOWN)),
                "n_no_data": int(np.sum(s == NO_DATA))}

    def turbine_statuses(self, counts: dict[str, np.ndarray], start: int = 0,
                         stop: int | None = None) -> StatusRows:
        """The health of turbines ``start .. stop - 1`` (default every turbine), with their
        ``counts`` (the monitor's per-turbine counters), as columns; then starts a new period
        for their recent-rejects count, which raises an ok turbine to warn."""
        stop = len(self.ids) if stop is None else min(stop, len(self.ids))
        sl = slice(start, stop)
        state = self.state[sl]
        names = _NAMES[state]
        level = _LEVELS[state]
        faulted = _FAULTED[state]
        msgs = np.where(self.seen[sl], names, "no sample received yet")
        conf = self.confidence[sl]
        for i in np.flatnonzero(faulted).tolist():
            msgs[i] = f"{names[i]} (confidence {conf[i]:.2f})"
        rejects = self._recent_rejects[sl]
        for i in np.flatnonzero(rejects).tolist():
            msgs[i] += f"; {rejects[i]} rejected measurement(s) in the last period"
        level = np.where(rejects > 0, np.maximum(level, 1), level)
        values = {"state": names.tolist(), "since_sample": _strs(self.since[sl]),
                  "last_sample": _strs(self.last_sample[sl])}
        values.update({k: _strs(v[sl]) for k, v in counts.items()},
                      absent=_strs(self.absent[sl]))
        fault = {"confidence": [""] * len(state), "size": [""] * len(state),
                 "size_unit": [""] * len(state)}
        size = self.size[sl]
        for i in np.flatnonzero(faulted).tolist():
            fault["confidence"][i] = f"{conf[i]:.3f}"
            fault["size"][i] = f"{size[i]:.4g}"
            fault["size_unit"][i] = self.unit[start + i]
        self.new_period(start, stop)
        return StatusRows(level.tolist(), msgs.tolist(), faulted.tolist(), values, fault)

    def new_period(self, start: int, stop: int) -> None:
        """Start a new period of the recent-rejects count of turbines ``start .. stop - 1``
        (what :meth:`turbine_statuses` does after reporting them)."""
        self._recent_rejects[start:stop] = 0


@dataclass
class StatusRows:
    """The ``/diagnostics`` content of consecutive turbines, one list entry per turbine."""

    level: list[int]  #: 0 ok, 1 warn, 2 error, 3 stale
    message: list[str]
    faulted: list[bool]  #: a named fault: the ``fault`` values follow the others
    values: dict[str, list[str]]  #: key -> value of every turbine, in the status order
    fault: dict[str, list[str]]  #: confidence, size, size_unit ("" where not faulted)


def _strs(x: np.ndarray) -> list[str]:
    """Integers as decimal strings."""
    return list(map(str, x.tolist()))


_NAMES = np.array([STATE_NAMES[s] for s in range(len(STATE_NAMES))], dtype=object)
_LEVELS = np.array([STATE_LEVEL[s] for s in range(len(STATE_NAMES))], np.int64)
_FAULTED = np.isin(np.arange(len(STATE_NAMES)), FAULTS)
