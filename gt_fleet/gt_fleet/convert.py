"""Site arrays to fleet messages and back (struct of arrays, one message per site per sample).

Numeric arrays travel as ``array.array`` (the fast path of the generated message setters and
of their C conversion); readers view them as numpy arrays without copying. Row-wise fields of
several values per turbine (residuals, alarms, isolator outputs) are flattened row-major.
Reading a measurement array checks it: :class:`BadMessage` names what is wrong.
"""

from __future__ import annotations

import array
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from gt_fdi_msgs.msg import (
    FaultIsolationArray,
    FaultTruthArray,
    FleetStatus,
    GasTurbineMeasurementArray,
    ResidualsArray,
)

from gt_fdi import FAULT_LABELS
from gt_fdi.fleet.batch import code_table

#: value columns of a measurement array, in the GasTurbineMeasurement order
FIELDS = ("av", "ff", "qoc", "toc", "pocc", "pccb", "tamb", "pamb")


class BadMessage(ValueError):
    """A measurement array that cannot be read as a whole (e.g. arrays of unequal length)."""


def f64(x: np.ndarray) -> array.array:
    """``x`` as ``array.array('d')`` (what a ``float64[]`` field holds)."""
    return array.array("d", np.ascontiguousarray(x, np.float64).tobytes())


def u64(x: np.ndarray) -> array.array:
    return array.array("Q", np.ascontiguousarray(x, np.uint64).tobytes())


def u8(x: np.ndarray) -> array.array:
    return array.array("B", np.ascontiguousarray(x, np.uint8).tobytes())


def _pick(ids: Sequence[str], rows: np.ndarray) -> list[str]:
    """``ids`` at ``rows`` (sorted row indices; all of them: every id)."""
    return list(ids) if len(rows) == len(ids) else [ids[i] for i in rows.tolist()]


def _rows(ids: Sequence[str], rows: np.ndarray) -> np.ndarray | slice:
    """``rows`` (sorted row indices) as an index: every row is a slice (no copy)."""
    return slice(None) if len(rows) == len(ids) else rows


def bools(x: np.ndarray) -> list[bool]:
    return np.asarray(x, bool).ravel().tolist()


def measurement_array(ids: Sequence[str], sample: np.ndarray, values: np.ndarray
                      ) -> GasTurbineMeasurementArray:
    """A measurement array of the turbines ``ids`` (``values`` (n, 8) in :data:`FIELDS`
    order); the caller sets the header."""
    v = np.asarray(values, np.float64)
    m = GasTurbineMeasurementArray(ids=list(ids), sample=u64(sample))
    for j, name in enumerate(FIELDS):
        setattr(m, name, f64(v[:, j]))
    return m


def truth_array(ids: Sequence[str], sample: np.ndarray, fault: np.ndarray, size: np.ndarray
                ) -> FaultTruthArray:
    return FaultTruthArray(ids=list(ids), sample=u64(sample), fault=u8(fault), size=f64(size))


@dataclass
class Measurements:
    """A measurement array read back: ids, samples (n,) int64 and values (n, 8)."""

    ids: list[str]
    sample: np.ndarray
    values: np.ndarray


def read_measurements(m: GasTurbineMeasurementArray) -> Measurements:
    """The arrays of ``m``; :class:`BadMessage` when a field's length differs from ``ids``."""
    n = len(m.ids)
    cols = {name: getattr(m, name) for name in ("sample", *FIELDS)}
    wrong = [f"{k} has {len(v)}" for k, v in cols.items() if len(v) != n]
    if wrong:
        raise BadMessage(f"{n} ids but {', '.join(wrong)} values; message ignored")
    values = np.empty((n, len(FIELDS)))
    for j, name in enumerate(FIELDS):
        values[:, j] = np.frombuffer(cols[name], np.float64) if n else ()
    sample = np.frombuffer(cols["sample"], np.uint64).astype(np.int64) if n else \
        np.zeros(0, np.int64)
    return Measurements(list(m.ids), sample, values)


@dataclass(frozen=True)
class SiteSettings:
    """The site-wide fields of a residuals array (the same for every turbine)."""

    lower: np.ndarray
    upper: np.ndarray
    ff_lower: float
    ff_upper: float
    beta: float
    mode: str
    detector: str
    false_alarms_per_day: float


def residuals_array(ids: Sequence[str], rows: np.ndarray, step, site: SiteSettings
                    ) -> ResidualsArray:
    """The residuals of the turbines ``rows`` (indices into ``ids`` and the BatchStep
    ``step``), with the site-wide ``site`` fields."""
    r = _rows(ids, rows)
    return ResidualsArray(
        ids=_pick(ids, rows), sample=u64(step.sample[r]), residual=f64(step.residual[r]),
        alarm=bools(step.alarm[r]), fault_detected=bools(step.detected[r]),
        ready=bools(step.ready[r]), ff_residual=f64(step.ff_residual[r]),
        ff_alarm=bools(step.ff_alarm[r]), ff_ready=bools(step.ff_ready[r]),
        toc_parity_residual=f64(step.parity_residual[r]),
        toc_parity_ready=bools(step.parity_ready[r]),
        statistic=f64(step.statistic[r]), threshold=f64(step.threshold[r]),
        lower=np.asarray(site.lower, np.float64), upper=np.asarray(site.upper, np.float64),
        ff_lower=float(site.ff_lower), ff_upper=float(site.ff_upper), beta=float(site.beta),
        mode=site.mode, detector=site.detector,
        false_alarms_per_day=float(site.false_alarms_per_day))


def isolation_array(ids: Sequence[str], rows: np.ndarray, sample: np.ndarray, dec,
                    isolator: str) -> FaultIsolationArray:
    """The decisions of the turbines ``rows`` of the BatchDecision ``dec``."""
    r = _rows(ids, rows)
    fault = dec.fault[r]
    labels, units = code_table(FAULT_LABELS, "unknown"), code_table(dec.units, "")
    return FaultIsolationArray(
        ids=_pick(ids, rows), sample=u64(sample[r]), fault=u8(fault),
        label=labels[fault].tolist(), output_width=int(dec.output.shape[1]),
        output=f64(dec.output[r]), distance=f64(dec.distance[r]),
        detected=bools(dec.detected[r]), confidence=f64(dec.confidence[r]),
        size=f64(dec.size[r]), size_uncertainty=f64(dec.size_sd[r]),
        size_unit=units[fault].tolist(), isolator=isolator)


def fleet_status(site: str, ids: Sequence[str], state: np.ndarray, names: Sequence[str],
                 since: np.ndarray, last_sample: np.ndarray, confidence: np.ndarray,
                 size: np.ndarray, size_unit: Sequence[str], counts: dict[str, int]
                 ) -> FleetStatus:
    """The operator status of a site (``counts``: n_ok, n_detecting, ... by field name)."""
    return FleetStatus(site=site, ids=list(ids), state=u8(state), state_label=list(names),
                       since=u64(since), last_sample=u64(last_sample),
                       confidence=f64(confidence), size=f64(size), size_unit=list(size_unit),
                       **{k: int(v) for k, v in counts.items()})
