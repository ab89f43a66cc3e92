"""Detection and isolation metrics of the evaluation protocol (DESIGN §7).

The isolation confusion matrix (paper Table 6) is :func:`gt_fdi.isolate.confusion_matrix`.

All functions take per-sample arrays of one run indexed by sample number k, with ``ready``
marking the samples the residual node could evaluate; not-ready samples are ignored.
"""

from __future__ import annotations

import numpy as np

from gt_fdi.isolate.evaluate import isolation_time

CONFIRM_SAMPLES = 10  #: consecutive alarms needed for the confirmed detection delay


def _first_run(flags: np.ndarray, start: int, length: int) -> int | None:
    """First index >= start from which ``flags`` stays true for ``length`` samples."""
    run = 0
    for k in range(start, len(flags)):
        run = run + 1 if flags[k] else 0
        if run >= length:
            return k - length + 1
    return None


def detection_metrics(alarm: np.ndarray, k0: int | None, ready: np.ndarray | None = None,
                      confirm: int = CONFIRM_SAMPLES) -> dict:
    """FAR, TDR, detection delay and confirmed delay of one run.

    FAR = alarms among fault-free samples (k < k0, or all for a fault-free run) / their count;
    TDR = alarms among k >= k0 / their count; delay = first alarm at k >= k0 minus k0;
    confirmed delay = first k >= k0 from which the alarm holds ``confirm`` samples, minus k0.
    Delays are None when no (confirmed) detection happens; rates are None with no samples.
    """
    a = np.asarray(alarm, bool)
    rd = np.ones(len(a), bool) if ready is None else np.asarray(ready, bool)
    k = np.arange(len(a))
    before = rd & ((k < k0) if k0 is not None else np.ones(len(a), bool))
    after = rd & (k >= k0) if k0 is not None else np.zeros(len(a), bool)
    far = float(a[before].mean()) if before.any() else None
    out = {"far": far, "tdr": None, "delay": None, "confirmed_delay": None}
    if k0 is None:
        return out
    out["tdr"] = float(a[after].mean()) if after.any() else None
    hits = np.flatnonzero(a & after)
    out["delay"] = int(hits[0] - k0) if len(hits) else None
    # not-ready samples break a confirmation run
    c = _first_run(a & rd, k0, confirm)
    out["confirmed_delay"] = int(c - k0) if c is not None else None
    return out


def isolation_metrics(isolated: np.ndarray, truth: int, detected: np.ndarray,
                      k0: int | None) -> dict:
    """Isolation accuracy over detected samples at k >= k0, the class held at the end of the
    run, and the first sample from which the isolated class is and stays ``truth``."""
    iso = np.asarray(isolated, int)
    det = np.asarray(detected, bool)
    k = np.arange(len(iso))
    mask = det & (k >= (k0 or 0))
    acc = float((iso[mask] == truth).mean()) if mask.any() else None
    held = int(iso[det][-1]) if det.any() else 0
    t = isolation_time(iso, truth, k0 or 0)
    return {"isolation_accuracy": acc, "isolated_fault": held,
            "correct_from": None if t is None else t.sample}
