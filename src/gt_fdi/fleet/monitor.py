"""Residuals, isolation and the operator state of every turbine of a site, one sample a call.

:class:`ReferenceFleetMonitor` is a plain loop over one single-turbine
:class:`gt_fdi.residuals.ResidualGenerator` and one isolator per turbine, wired exactly like
``fdi_residual_node`` feeding ``fdi_classifier_node``: a sample the generator drops (duplicate,
late) publishes nothing and reaches no isolator; otherwise the isolator gets the residual, the
decision (``detected and ready``), the readiness and the sample index. It is the equality
oracle of the fleet tests. :class:`FleetMonitor` has the same interface and the same results
from the vectorised classes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gt_fdi import OUTPUTS
from gt_fdi.fleet.batch import DROPPED_REASON, BatchDecision, BatchStep
from gt_fdi.fleet.generator import BatchedResidualGenerator
from gt_fdi.fleet.isolator import BatchedIsolator
from gt_fdi.fleet.isolator_model import IsolatorModel
from gt_fdi.fleet.status import NO_DATA, operator_states
from gt_fdi.isolate.episode import message_input
from gt_fdi.scheme import ResidualScheme

__all__ = ["COUNTERS", "ReferenceFleetMonitor", "FleetMonitor", "as_inputs"]

N_VALUES = 6  # av, ff, qoc, toc, pocc, pccb: what the residual generator reads
#: names of the per-turbine counters of :meth:`ReferenceFleetMonitor.counts`
COUNTERS = ("processed", "rejected", "gaps", "alarms", "detections", "duplicates", "late",
            "order_gaps", "restarts", "skipped_samples")


def as_inputs(n: int, sample: int | np.ndarray, values: np.ndarray, present: np.ndarray | None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(sample (n,) int64, values (n, 6) float64, present (n,) bool)`` from a site sample;
    ``sample`` may be one index for every turbine; ``values`` (n, 6) or (n, 8) (ambient last).

    Raises:
        ValueError: an array of the wrong shape (the message names it).
    """
    k = np.broadcast_to(np.asarray(sample, np.int64), (n,)) if np.ndim(sample) == 0 else \
        np.asarray(sample, np.int64)
    if k.shape != (n,):
        raise ValueError(f"sample must be one index or ({n},), got shape {k.shape}")
    v = np.asarray(values, np.float64)
    if v.ndim != 2 or v.shape[0] != n or v.shape[1] < N_VALUES:
        raise ValueError(f"values must be ({n}, 6) or ({n}, 8), got shape {v.shape}")
    p = np.ones(n, bool) if present is None else np.asarray(present, bool)
    if p.shape != (n,):
        raise ValueError(f"present must be ({n},), got shape {p.shape}")
    return k, v[:, :N_VALUES], p


class _Monitor:
    """What both monitors share: ids, live parameters, operator state."""

    def __init__(self, scheme: ResidualScheme, isolator_model: IsolatorModel,
                 ids: Sequence[str]) -> None:
        self.ids = tuple(ids)
        if len(set(self.ids)) != len(self.ids):
            raise ValueError("turbine ids must be unique")
        self.scheme, self.isolator_model = scheme, isolator_model
        n = len(self.ids)
        self.states = np.full(n, NO_DATA, np.uint8)  #: last operator state of every turbine
        self._streak = np.zeros(n, np.int64)

    def __len__(self) -> int:
        return len(self.ids)

    def _states(self, present: np.ndarray, step: BatchStep, dec: BatchDecision) -> np.ndarray:
        ok = dec.valid
        self._streak = np.where(ok & dec.detected, self._streak + 1,
                                np.where(ok | ~present, 0, self._streak))
        self.states = operator_states(self.states, present, step.valid, step.ready,
                                      dec.detected, dec.fault, self._streak,
                                      self.isolator_model.evidence)
        return self.states.copy()


class ReferenceFleetMonitor(_Monitor):
    """The fleet monitor as a loop over single-turbine generators and isolators."""

    def __init__(self, scheme: ResidualScheme, isolator_model: IsolatorModel,
                 ids: Sequence[str]) -> None:
        super().__init__(scheme, isolator_model, ids)
        self.generators = [scheme.generator() for _ in self.ids]
        self.isolators = [isolator_model.single() for _ in self.ids]

    def set_beta(self, beta: float) -> None:
        """Live threshold width (as the residual node: the statistic's state is kept)."""
        self.scheme = self.scheme.with_beta(beta)
        self._thresholds()
        for g in self.generators:
            g.set_beta(beta)

    def set_budget(self, false_alarms_per_day: float) -> None:
        """Live false-alarm budget of the sequential detector (its state is kept)."""
        self.scheme = self.scheme.with_budget(false_alarms_per_day)
        self._thresholds()

    def counts(self) -> dict[str, np.ndarray]:
        """Per turbine ``(N,)`` counters: the residual generator's (processed, rejected, gaps,
        alarms, detections) and its sample-order counts (duplicates, late, gaps, restarts,
        skipped_samples; ``order_gaps`` for the order's gap count)."""
        rows = []
        for g in self.generators:
            c = g.count
            o = g.order.count.as_dict()
            rows.append({"processed": c.processed, "rejected": c.rejected, "gaps": c.gaps,
                         "alarms": c.alarms, "detections": c.detections,
                         "duplicates": o["duplicates"], "late": o["late"],
                         "order_gaps": o["gaps"], "restarts": o["restarts"],
                         "skipped_samples": o["skipped_samples"]})
        return {k: np.array([r[k] for r in rows], np.int64) for k in COUNTERS}

    def set_isolator(self, isolator_model: IsolatorModel) -> None:
        """Live isolator settings, as the classifier node applies them: fresh isolators that
        keep each turbine's last sample and order counts."""
        self.isolator_model = isolator_model
        fresh = [isolator_model.single() for _ in self.ids]
        for new, old in zip(fresh, self.isolators, strict=True):
            new.order = old.order
        self.isolators = fresh

    def _thresholds(self) -> None:
        for g in self.generators:
            if g.sequential is not None:
                g.sequential.set_threshold(self.scheme.threshold)

    def push(self, sample: int | np.ndarray, values: np.ndarray,
             present: np.ndarray | None = None
             ) -> tuple[BatchStep, BatchDecision, np.ndarray]:
        """One sample of every turbine -> (residual steps, decisions, operator states)."""
        n = len(self.ids)
        k, v, p = as_inputs(n, sample, values, present)
        step = BatchStep.empty(k, len(OUTPUTS))
        model = self.isolator_model
        dec = BatchDecision.empty(n, model.width, model.units)
        reason = list(step.reason)
        for i in np.flatnonzero(p):
            st = self.generators[i].push(int(k[i]), v[i])
            if st is None:
                reason[i] = DROPPED_REASON
                continue
            step.residual[i], step.alarm[i] = st.residual, st.alarm
            step.detected[i], step.ready[i] = st.detected, st.ready
            step.statistic[i], step.threshold[i] = st.statistic, st.threshold
            step.restarted[i] = st.restarted
            step.ff_residual[i], step.ff_alarm[i] = st.ff_residual, st.ff_alarm
            step.ff_ready[i], step.valid[i] = st.ff_ready, True
            reason[i] = st.reason
            step.parity_residual[i], step.parity_ready[i] = st.parity_residual, st.parity_ready
            r, rd = message_input(self.isolators[i], st.residual, st.ready, st.ff_residual,
                                  st.ff_ready, st.parity_residual, st.parity_ready)
            d = self.isolators[i].push(r, bool(st.detected) and rd, rd, sample=int(k[i]))
            if d is None:
                continue
            dec.fault[i], dec.confidence[i], dec.size[i] = d.fault, d.confidence, d.size
            dec.size_sd[i], dec.distance[i], dec.detected[i] = d.size_sd, d.distance, d.detected
            dec.output[i], dec.valid[i] = d.output, True
        step.reason = tuple(reason)
        return step, dec, self._states(p, step, dec)


class FleetMonitor(_Monitor):
    """The fleet monitor the nodes run: the vectorised residual generator
    (:class:`gt_fdi.fleet.generator.BatchedResidualGenerator`) and the vectorised isolator
    (:class:`gt_fdi.fleet.isolator.BatchedIsolator`); same interface and, turbine by turbine,
    the same results as :class:`ReferenceFleetMonitor` (residuals and statistics to rounding
    of the predictor products; every flag, reason, fault code and state identical)."""

    def __init__(self, scheme: ResidualScheme, isolator_model: IsolatorModel,
                 ids: Sequence[str]) -> None:
        super().__init__(scheme, isolator_model, ids)
        self.generator = BatchedResidualGenerator(scheme, len(self.ids))
        self.isolator = BatchedIsolator(isolator_model, len(self.ids))

    def set_beta(self, beta: float) -> None:
        """Live threshold width (the statistic's state is kept)."""
        self.generator.set_beta(beta)
        self.scheme = self.generator.scheme

    def set_budget(self, false_alarms_per_day: float) -> None:
        """Live false-alarm budget of the sequential detector (its state is kept)."""
        self.generator.set_budget(false_alarms_per_day)
        self.scheme = self.generator.scheme

    def counts(self) -> dict[str, np.ndarray]:
        """Per turbine counters (as :meth:`ReferenceFleetMonitor.counts`)."""
        g = self.generator
        o = g.order.counts
        out = {k: g.counts[k].copy() for k in ("processed", "rejected", "gaps", "alarms",
                                               "detections")}
        out.update(duplicates=o["duplicates"].copy(), late=o["late"].copy(),
                   order_gaps=o["gaps"].copy(), restarts=o["restarts"].copy(),
                   skipped_samples=o["skipped_samples"].copy())
        return out

    def set_isolator(self, isolator_model: IsolatorModel) -> None:
        """Live isolator settings (as :meth:`ReferenceFleetMonitor.set_isolator`)."""
        order = self.isolator.order
        self.isolator = BatchedIsolator(isolator_model, len(self.ids))
        self.isolator.order = order
        self.isolator_model = isolator_model

    def push(self, sample: int | np.ndarray, values: np.ndarray,
             present: np.ndarray | None = None
             ) -> tuple[BatchStep, BatchDecision, np.ndarray]:
        """One sample of every turbine -> (residual steps, decisions, operator states)."""
        k, v, p = as_inputs(len(self.ids), sample, values, present)
        step = self.generator.push(k, v, p)
        dec = self.isolator.push(step)
        return step, dec, self._states(p, step, dec)
