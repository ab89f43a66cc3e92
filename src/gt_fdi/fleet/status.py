"""Operator state of a monitored turbine: one code per turbine per sample (uint8).

``OK`` (monitored, nothing detected), ``DETECTING`` (a fault is detected and the isolator is
still gathering evidence), a fault code 1-4 (the isolator named that fault), ``UNKNOWN``
(detected, the evidence window is full and no known fault fits) and ``NO_DATA`` (the turbine
sent nothing usable: absent, or its residuals are not ready -- delay lines filling after a
start, a gap or a rejected measurement).
"""

from __future__ import annotations

import numpy as np

from gt_fdi import FAULT_LABELS, NONE
from gt_fdi import UNKNOWN as FAULT_UNKNOWN

__all__ = ["OK", "DETECTING", "UNKNOWN", "NO_DATA", "FAULTS", "STATE_NAMES", "state_name",
           "operator_states"]

OK = 0
FAULTS = (1, 2, 3, 4)  #: a named fault: the state is its fault code
DETECTING = 5
UNKNOWN = 6
NO_DATA = 7

#: name of every state code
STATE_NAMES: dict[int, str] = {OK: "ok", DETECTING: "detecting", UNKNOWN: "unknown",
                               NO_DATA: "no_data",
                               **{f: FAULT_LABELS[f] for f in FAULTS}}


def state_name(code: int) -> str:
    """Name of a state code (ValueError for a code that is not a state)."""
    try:
        return STATE_NAMES[int(code)]
    except KeyError:
        raise ValueError(f"unknown operator state {code!r}; states are "
                         f"{sorted(STATE_NAMES)}") from None


def operator_states(previous: np.ndarray, present: np.ndarray, valid: np.ndarray,
                    ready: np.ndarray, detected: np.ndarray, fault: np.ndarray,
                    streak: np.ndarray, evidence: int) -> np.ndarray:
    """``(N,)`` uint8 states from one sample's arrays.

    ``valid`` False on a present turbine (a duplicate or late sample: nothing published) keeps
    its ``previous`` state. ``streak`` is the number of consecutive detected samples up to this
    one; while the isolator answers UNKNOWN the state is DETECTING for the first ``evidence``
    of them (its warm-up and evidence window), UNKNOWN after.
    """
    f = np.asarray(fault, np.int64)
    out = np.full(f.shape, OK, np.uint8)
    named = detected & (f >= FAULTS[0]) & (f <= FAULTS[-1])
    out[named] = f[named]
    unk = detected & (f == FAULT_UNKNOWN)
    out[unk & (streak <= evidence)] = DETECTING
    out[unk & (streak > evidence)] = UNKNOWN
    out[detected & (f == NONE)] = DETECTING
    out[~ready] = NO_DATA
    out[present & ~valid] = np.asarray(previous, np.uint8)[present & ~valid]
    out[~present] = NO_DATA
    return out
