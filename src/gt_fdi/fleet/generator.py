"""Residual generation for N turbines at once: :class:`BatchedResidualGenerator`.

Turbine by turbine the same computation as :class:`gt_fdi.residuals.ResidualGenerator` (one
generator per turbine, ``scheme.generator()``): the sample-order policy (duplicate and late
samples dropped -- ``valid`` False --, gaps and restarts reset the delay lines), plausibility
(a rejected sample resets them too), the fused predictor bank, the fuel-path residual, the toc
parity residual of the detector's input, the threshold band, and the paper's rule or the
sequential detector with its latch. Each part keeps N states in arrays
(:mod:`gt_fdi.fleet.streams`), so a turbine's gap, NaN or late sample changes only that
turbine's row. Per-turbine counters mirror the single generator's ``count`` and
``order.count``.
"""

from __future__ import annotations

import numpy as np

from gt_fdi import INPUTS, OUTPUTS
from gt_fdi.fleet.batch import ABSENT, DROPPED_REASON, BatchStep
from gt_fdi.fleet.streams import (
    DUPLICATE,
    GAP,
    LATE,
    RESTART,
    BatchedOrder,
    BatchedRule,
    BatchedSequential,
    MaskedBank,
    MaskedStream,
)
from gt_fdi.ingest import RESTART_BACK
from gt_fdi.residuals import implausible, plausible
from gt_fdi.scheme import ResidualScheme

__all__ = ["BatchedResidualGenerator"]

_N_IN, _N_OUT = len(INPUTS), len(OUTPUTS)


class BatchedResidualGenerator:
    """Streaming residuals and detection for ``n`` turbines of one scheme.

    ``push(sample (n,), values (n, 6+), present (n,)) -> BatchStep``; row i equals what
    ``scheme.generator()`` fed turbine i's samples returns (``valid`` False where it returns
    None or the turbine is absent).
    """

    def __init__(self, scheme: ResidualScheme, n: int, restart_back: int = RESTART_BACK
                 ) -> None:
        if n < 1:
            raise ValueError(f"need at least one turbine, got n={n}")
        self.scheme, self.n = scheme, int(n)
        self.band = scheme.band
        self.bank = MaskedBank([scheme.predictors[o] for o in OUTPUTS], n, scheme.mode)
        self.rule = BatchedRule(scheme.rule, n)
        self.sequential = None if scheme.sequential is None else BatchedSequential(
            scheme.sequential.whitening, scheme.sequential.config(scheme.family),
            scheme.threshold, n)
        self.fuel = None
        if scheme.fuel is not None:
            self.fuel = MaskedStream(scheme.fuel.predictor, n, "one_step")
            self._fuel_band(scheme.beta)
        self.parity = None
        if scheme.parity is not None:
            from gt_fdi.toc_parity import TocParityBatch

            self.parity = TocParityBatch(scheme.parity, n)
        self._parity_to_detector = scheme.parity_to_detector
        self._fuel_to_detector = (self.sequential is not None and self.sequential.width
                                  > _N_OUT + self._parity_to_detector)
        self.order = BatchedOrder(n, restart_back)
        #: per turbine, the single generator's ``count`` fields
        self.counts = {k: np.zeros(n, np.int64) for k in
                       ("processed", "rejected", "gaps", "alarms", "detections")}

    # ------------------------------------------------------------ live parameters

    def set_beta(self, beta: float) -> None:
        """Band width of the residual and fuel-path bands (statistic state kept)."""
        self.scheme = self.scheme.with_beta(beta)
        self.band = self.band.with_beta(beta)
        if self.fuel is not None:
            self._fuel_band(beta)

    def set_budget(self, false_alarms_per_day: float) -> None:
        """False-alarm budget of the sequential detector (its state kept)."""
        self.scheme = self.scheme.with_budget(false_alarms_per_day)
        if self.sequential is not None:
            self.sequential.set_threshold(self.scheme.threshold)

    @property
    def threshold(self) -> float:
        return self.sequential.threshold if self.sequential is not None else self.band.beta

    def _fuel_band(self, beta: float) -> None:
        fb = self.scheme.fuel.band(beta).with_beta(beta)
        self._ff_lo, self._ff_hi = float(fb.lower[0]), float(fb.upper[0])

    def reset(self, mask: np.ndarray | None = None) -> None:
        """New runs for the masked turbines (all by default): lines cleared, no last sample."""
        m = np.ones(self.n, bool) if mask is None else np.asarray(mask, bool)
        self._restart_lines(m)
        self.order.clear(m)

    def _restart_lines(self, m: np.ndarray) -> None:
        if not m.any():
            return
        self.bank.reset(m)
        self.rule.reset(m)
        if self.sequential is not None:
            self.sequential.reset(m)
        if self.fuel is not None:
            self.fuel.reset(m)
        if self.parity is not None:
            self.parity.reset(m)

    # ------------------------------------------------------------ one sample

    def push(self, sample: np.ndarray, values: np.ndarray, present: np.ndarray) -> BatchStep:
        """One sample of every turbine (``values`` columns av, ff, qoc, toc, pocc, pccb)."""
        n = self.n
        k = np.asarray(sample, np.int64)
        v = np.asarray(values, np.float64)[:, :_N_IN + _N_OUT]
        p = np.asarray(present, bool)
        verdict = self.order.check(k, p)
        if self.order.steady:  # every turbine sent its next sample
            act, jump = np.ones(n, bool), np.zeros(n, bool)
        else:
            act = p & (verdict != DUPLICATE) & (verdict != LATE)
            jump = act & ((verdict == GAP) | (verdict == RESTART))
            self._restart_lines(jump)
            self.counts["gaps"] += act & (verdict == GAP)
        good = act & plausible(v)
        bad = act & ~good
        self.counts["rejected"] += bad
        self._restart_lines(bad)
        c = self.counts
        c["processed"] += good

        ff_res = np.full(n, np.nan)
        ff_alarm, ff_ready = np.zeros(n, bool), np.zeros(n, bool)
        if self.fuel is not None and good.any():
            ff_hat, ff_ready = self.fuel.push(good, v[:, :1], v[:, 1])
            ff_res = np.where(ff_ready, v[:, 1] - ff_hat, np.nan)
            with np.errstate(invalid="ignore"):
                ff_alarm = ff_ready & ~((self._ff_lo <= ff_res) & (ff_res <= self._ff_hi))
        if self.parity is not None:
            par, par_ready = self.parity.push(good, v)  # NaN where not ready
        else:
            par, par_ready = np.full(n, np.nan), np.zeros(n, bool)
        if good.any():
            yhat, bready = self.bank.push(good, v[:, :_N_IN], v[:, _N_IN:])
        else:
            yhat, bready = np.full((n, _N_OUT), np.nan), np.zeros(n, bool)
        rdy = good & bready
        R = np.where(rdy[:, None], v[:, _N_IN:] - yhat, np.nan)
        alarm = self.band.alarms(R) & rdy[:, None]
        any_alarm = alarm.any(axis=1)
        self.rule.reset(good & ~bready)
        det_rule = self.rule.push(rdy, any_alarm)
        seq_in = act  # every sample that reaches the detector (ready or not)
        if self.sequential is None:
            b = self.band
            with np.errstate(invalid="ignore"):
                stat = np.where(rdy, np.max(np.abs(R - b.mu) / b.sigma, axis=1), np.nan)
            detected = det_rule
            restarted = np.zeros(n, bool)
            threshold = np.full(n, b.beta)
        else:
            Rd, rd_in = R, rdy
            if self._parity_to_detector:
                Rd, rd_in = np.concatenate([par[:, None], Rd], axis=1), rd_in & par_ready
            if self._fuel_to_detector:
                Rd, rd_in = np.concatenate([Rd, ff_res[:, None]], axis=1), rd_in & ff_ready
            stat, det_seq, restarted = self.sequential.push(seq_in, Rd, rd_in)
            detected = rdy & det_seq
            stat = np.where(rdy, stat, np.nan)
            threshold = np.full(n, self.sequential.threshold)
        c["alarms"] += rdy & any_alarm
        c["detections"] += detected
        threshold[~act] = np.nan
        step = BatchStep(k.copy(), R, alarm, detected, rdy, stat, threshold, restarted & ~rdy,
                         ff_res, ff_alarm, ff_ready, act, self._reasons(v, p, act, bad, jump,
                                                                         verdict, good, bready),
                         par, par_ready)
        return step

    def _reasons(self, v: np.ndarray, p: np.ndarray, act: np.ndarray, bad: np.ndarray,
                 jump: np.ndarray, verdict: np.ndarray, good: np.ndarray,
                 bready: np.ndarray) -> tuple[str, ...]:
        """Every row's ``reason`` (the single generator's text; ``absent`` / ``dropped``)."""
        if act.all() and not (bad.any() or jump.any()) and bready.all():
            return ("",) * self.n
        out = np.full(self.n, "", object)
        out[~p] = ABSENT
        out[p & ~act] = DROPPED_REASON
        out[jump & (verdict == GAP)] = "gap"
        out[jump & (verdict == RESTART)] = "restart"
        out[good & ~bready & (out == "")] = "filling"
        for i in np.flatnonzero(bad):
            out[i] = f"rejected: {implausible(v[i])}"
        return tuple(out.tolist())
