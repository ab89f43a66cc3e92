"""The entries of a measurement array placed on a site's rows (no ROS).

A site has a fixed list of turbine ids; a message lists any of them in any order. :meth:`
SiteRows.place` gives the site-wide arrays the fleet monitor takes (a turbine not listed is
absent) and names the entries left out: ids the site does not have, and repeats of an id
(the first entry counts). A message listing the same ids as the last clean one reuses its
placement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Placed:
    """One message on the site's rows."""

    sample: np.ndarray  #: (N,) int64; absent turbines hold ``site_sample``
    values: np.ndarray  #: (N, k) float64; NaN for absent turbines
    present: np.ndarray  #: (N,) bool
    site_sample: int | None  #: the largest sample index listed (None: nothing listed)
    unknown: list[str] = field(default_factory=list)  #: ids the site does not have
    repeated: list[str] = field(default_factory=list)  #: ids listed more than once


class SiteRows:
    """Row of every turbine id of a site."""

    def __init__(self, ids: Sequence[str]) -> None:
        self.ids = tuple(ids)
        self.index = {tid: i for i, tid in enumerate(self.ids)}
        self._last_ids: list[str] | None = None
        self._last = (np.zeros(0, np.int64), np.zeros(0, np.int64))
        self._last_in_order = False  #: ``_last`` lists every turbine in the site's order

    def rows(self, ids: Sequence[str]) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
        """``(rows, entries, unknown, repeated)``: the site row of each kept entry and the
        entry's position in the message, then the ids left out."""
        if ids == self._last_ids:
            return *self._last, [], []
        rows, entries, unknown, repeated, seen = [], [], [], [], set()
        for j, tid in enumerate(ids):
            i = self.index.get(tid)
            if i is None:
                unknown.append(tid)
            elif i in seen:
                repeated.append(tid)
            else:
                seen.add(i)
                rows.append(i)
                entries.append(j)
        out = np.asarray(rows, np.int64), np.asarray(entries, np.int64)
        if len(rows) == len(ids):
            self._last_ids, self._last = list(ids), out
            self._last_in_order = rows == list(range(len(self.ids)))
        return *out, unknown, repeated

    def place(self, ids: Sequence[str], sample: np.ndarray, values: np.ndarray) -> Placed:
        """The message's ``sample`` (n,) and ``values`` (n, k) on the site's rows."""
        rows, entries, unknown, repeated = self.rows(ids)
        n = len(self.ids)
        values = np.asarray(values, np.float64)
        if rows is self._last[0] and self._last_in_order:  # the site's ids, in order
            site_sample = int(sample.max())
            return Placed(np.array(sample, np.int64), values.copy(), np.ones(n, bool),
                          site_sample, unknown, repeated)
        out = Placed(np.zeros(n, np.int64), np.full((n, values.shape[1]), np.nan),
                     np.zeros(n, bool), None, unknown, repeated)
        if len(entries):
            out.sample[rows], out.values[rows] = sample[entries], values[entries]
            out.present[rows] = True
            out.site_sample = int(sample[entries].max())
            out.sample[~out.present] = out.site_sample
        return out
