"""Per-turbine accounting of a site FDI node (no ROS): the operator state and since when it
holds, the latest decision's confidence and size, absent samples, and a health level per
turbine.

:meth:`SiteTally.update` takes one sample's arrays from the fleet monitor; the node turns
:meth:`SiteTally.turbine_statuses` (with the monitor's per-turbine counters) into
``/diagnostics`` statuses and the state arrays into ``fleet/status``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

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
        self.unit = [""] * n
        self.changed = False  #: a state changed since :meth:`take_changed` was last called
        self._recent_rejects = np.zeros(n, np.int64)

    def update(self, sample: np.ndarray, present: np.ndarray, step, dec,
               states: np.ndarray) -> np.ndarray:
        """Account one sample (``step``/``dec``: the monitor's BatchStep/BatchDecision);
        returns the rows whose measurement was rejected."""
        rejected = step.valid & np.fromiter((r.startswith("rejected") for r in step.reason),
                                            bool, len(step.reason))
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
            units = dec.size_units
            for i in np.flatnonzero(got):
                self.unit[i] = units[i]
        for i in np.flatnonzero(moved & ~named):
            self.unit[i] = ""
        return np.flatnonzero(rejected)

    def take_changed(self) -> bool:
        """Whether a state changed since the last call (then forgets it)."""
        changed, self.changed = self.changed, False
        return changed

    @property
    def names(self) -> list[str]:
        return [STATE_NAMES[int(s)] for s in self.state]

    def counts(self) -> dict[str, int]:
        """Turbines per state group, by FleetStatus field name."""
        s = self.state
        named = (s >= FAULTS[0]) & (s <= FAULTS[-1])
        return {"n_ok": int(np.sum(s == OK)), "n_detecting": int(np.sum(s == DETECTING)),
                "n_fault": int(np.sum(named)), "n_unknown": int(np.sum(s == UNKNOWN)),
                "n_no_data": int(np.sum(s == NO_DATA))}

    def turbine_statuses(self, counts: dict[str, np.ndarray], start: int = 0,
                         stop: int | None = None) -> list[tuple[int, str, dict[str, object]]]:
        """``(level, message, values)`` of turbines ``start .. stop - 1`` (default every
        turbine), with their ``counts`` (the monitor's per-turbine counters); then starts a new
        period for their recent-rejects count, which raises an ok turbine to warn."""
        stop = len(self.ids) if stop is None else min(stop, len(self.ids))
        out = []
        for i in range(start, stop):
            s = int(self.state[i])
            level, name = STATE_LEVEL[s], STATE_NAMES[s]
            msg = name if self.seen[i] else "no sample received yet"
            if s in FAULTS:
                msg = f"{name} (confidence {self.confidence[i]:.2f})"
            if self._recent_rejects[i]:
                msg += f"; {self._recent_rejects[i]} rejected measurement(s) in the last period"
                level = max(level, 1)
            values: dict[str, object] = {"state": name, "since_sample": int(self.since[i]),
                                         "last_sample": int(self.last_sample[i])}
            values.update({k: int(v[i]) for k, v in counts.items()}, absent=int(self.absent[i]))
            if s in FAULTS:
                values.update(confidence=f"{self.confidence[i]:.3f}",
                              size=f"{self.size[i]:.4g}", size_unit=self.unit[i])
            out.append((level, msg, values))
        self._recent_rejects[start:stop] = 0
        return out
