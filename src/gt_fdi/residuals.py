"""Online residual generation for one turbine: predictor bank + threshold band + detector.

This is the whole per-message computation of ``fdi_residual_node`` (the node only converts
messages), and the same object produces residuals offline, so evaluation and the node agree.

Per sample, first the sample-order policy (:class:`gt_fdi.ingest.SampleOrder`): a repeat of
the last sample index is ignored and an older (late) sample dropped -- ``push`` returns None
for them, nothing is published -- and both are counted; a forward jump is a gap and a jump far
back (or to 0) a restart: either resets the delay lines (reason "gap" / "restart"), which refill
before alarms resume. Then a measurement with a non-finite or physically impossible value never
enters the delay lines (the step is returned not ready, reason "rejected").

The decision ``detected`` comes from one of two detectors: the paper's rule (any residual
outside its band, optionally k of n; statistic = the largest |r - mu| / sigma, threshold =
beta), or, when a :class:`gt_fdi.sequential.SequentialDetector` is given, its latched decision
(statistic and threshold of that detector). A not-ready sample restarts either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gt_fdi import INPUTS, OUTPUTS
from gt_fdi.detect import DetectionRule, Detector, ThresholdBand
from gt_fdi.ingest import DROPPED, RESTART_BACK, SampleOrder
from gt_fdi.sequential import SequentialDetector

#: Physically possible range of every signal (SI units); outside it a sample is rejected.
PLAUSIBLE = {
    "av": (0.0, np.pi / 2),      # rad, butterfly valve
    "ff": (0.0, 10.0),           # kg/s
    "qoc": (0.0, 1.0e5),         # N m
    "toc": (200.0, 1500.0),      # K
    "pocc": (1.0e4, 1.0e7),      # Pa
    "pccb": (1.0e4, 1.0e7),      # Pa
}
_LO = np.array([PLAUSIBLE[n][0] for n in INPUTS + OUTPUTS])
_HI = np.array([PLAUSIBLE[n][1] for n in INPUTS + OUTPUTS])
_LO_F, _HI_F = _LO.tolist(), _HI.tolist()


def plausible(values: np.ndarray) -> np.ndarray:
    """Per row of ``(..., 6)`` measurements: every value finite and physically possible."""
    v = np.asarray(values, float)
    with np.errstate(invalid="ignore"):
        return np.all(np.isfinite(v) & (v >= _LO) & (v <= _HI), axis=-1)


def implausible(values: np.ndarray) -> str | None:
    """Why a measurement vector (av, ff, qoc, toc, pocc, pccb) is unusable, or None."""
    v = np.asarray(values, float)
    names = INPUTS + OUTPUTS
    for i, x in enumerate(v):
        if not np.isfinite(x):
            return f"{names[i]} is {x}"
        if not (_LO[i] <= x <= _HI[i]):
            return f"{names[i]} = {x:g} outside [{_LO[i]:g}, {_HI[i]:g}]"
    return None


@dataclass
class ResidualStep:
    sample: int
    residual: np.ndarray
    alarm: np.ndarray
    detected: bool
    ready: bool
    reason: str = ""  # "", "filling", "gap", "restart", "rejected: ..."
    statistic: float = float("nan")  #: detector statistic (NaN when not ready)
    threshold: float = float("nan")  #: its threshold
    restarted: bool = False  #: the sequential detector restarted at this sample (after a gap)
    #: fuel-path channel (:mod:`gt_fdi.fuel_path`): its residual [kg/s] (NaN when not ready),
    #: band alarm and readiness; never part of ``alarm``, the detector decides from it
    ff_residual: float = float("nan")
    ff_alarm: bool = False
    ff_ready: bool = False
    #: toc parity channel (:mod:`gt_fdi.toc_parity`): its residual [K] (NaN when not ready or
    #: without a parity model) and readiness; a channel of the default isolator
    parity_residual: float = float("nan")
    parity_ready: bool = False


@dataclass
class Counters:
    processed: int = 0
    rejected: int = 0
    gaps: int = 0
    alarms: int = 0
    detections: int = 0
    extra: dict = field(default_factory=dict)


class ResidualGenerator:
    """Streaming residuals r = y - y_hat with alarms, for one turbine."""

    def __init__(self, bank, band: ThresholdBand, rule: DetectionRule | None = None,
                 restart_back: int = RESTART_BACK,
                 sequential: SequentialDetector | None = None, fuel: Any = None,
                 parity: Any = None, parity_to_detector: bool = True) -> None:
        if bank.n_outputs != len(band.mu):
            raise ValueError(f"bank has {bank.n_outputs} outputs but the band has "
                             f"{len(band.mu)}")
        self.bank, self.band = bank, band
        self.detector = Detector(rule)
        self.sequential = sequential
        #: fuel-path residual stream (:class:`gt_fdi.fuel_path.FuelPathStream`): published as
        #: the step's ``ff_*`` fields, and the ff channel of the sequential detector's input
        #: when that detector has one
        self.fuel = fuel
        #: toc parity stream (:class:`gt_fdi.toc_parity.TocParityStream`): published as the
        #: step's ``parity_*`` fields, and the first channel of the sequential detector's
        #: input when ``parity_to_detector`` (that detector takes it)
        self.parity = parity
        self._parity_to_detector = (sequential is not None and parity is not None
                                    and parity_to_detector)
        self._fuel_to_detector = (sequential is not None and sequential.width
                                  > len(OUTPUTS) + self._parity_to_detector)
        self.order = SampleOrder(restart_back)
        self.count = Counters()
        self._band_of_limits: ThresholdBand | None = None
        self._lims: tuple[list[float], list[float]] = ([], [])

    @property
    def last_sample(self) -> int | None:
        """The last sample index accepted (None before the first or after :meth:`reset`)."""
        return self.order.last

    def set_beta(self, beta: float) -> None:
        self.band = self.band.with_beta(beta)
        if self.fuel is not None:
            self.fuel.set_beta(beta)

    @property
    def threshold(self) -> float:
        """Threshold of the decision statistic in use."""
        return self.sequential.threshold if self.sequential is not None else self.band.beta

    def reset(self) -> None:
        """Start a new run: empty delay lines, detector cleared, no last sample (counts kept)."""
        self._restart_lines()
        self.order.clear()

    def _restart_lines(self) -> None:
        self.bank.reset()
        self.detector.reset()
        if self.sequential is not None:
            self.sequential.reset()
        if self.fuel is not None:
            self.fuel.reset()
        if self.parity is not None:
            self.parity.reset()

    def push(self, sample: int, values: np.ndarray) -> ResidualStep | None:
        """One measurement (av, ff, qoc, toc, pocc, pccb) at index ``sample``; None when the
        sample is a duplicate of the last one or late (ignored, counted)."""
        verdict = self.order.check(sample)  # duplicates, late samples, restarts: order.count
        if verdict in DROPPED:
            return None
        reason = ""
        if verdict in ("gap", "restart"):
            self._restart_lines()
            reason = verdict
            if verdict == "gap":
                self.count.gaps += 1
        n = len(OUTPUTS)
        v = np.asarray(values, float)
        vals = v.tolist()
        if len(vals) != len(_LO_F):
            raise ValueError(f"a measurement has {len(_LO_F)} values (av, ff, qoc, toc, pocc, "
                             f"pccb), got {len(vals)}")
        # NaN compares false, so this is "finite and in range" (the reason only on failure)
        if not all(lo <= x <= hi for lo, x, hi in zip(_LO_F, vals, _HI_F, strict=True)):
            self.count.rejected += 1
            # the bad sample leaves a hole: the next good one starts a fresh delay line
            self._restart_lines()
            return self._not_ready(sample, n, f"rejected: {implausible(values)}")
        u, y = v[: len(INPUTS)], v[len(INPUTS):]
        fuel = None if self.fuel is None else self.fuel.push(vals[0], vals[1])
        par = math.nan if self.parity is None else self.parity.push(vals)
        yhat, ready = self.bank.push(u, y)
        self.count.processed += 1
        if not ready:
            self.detector.push(False, False)
            return _with_channels(self._not_ready(sample, n, reason or "filling"), fuel, par)
        r = y - yhat
        rl = r.tolist()
        lo, hi = self._limits()
        if self.band.upper_only:
            al = [x > h for x, h in zip(rl, hi, strict=True)]
        else:
            al = [x < a or x > b for a, x, b in zip(lo, rl, hi, strict=True)]
        alarm, any_alarm = np.array(al), any(al)
        if self.sequential is None:
            detected = self.detector.push(any_alarm, True)
            stat = float(np.max(np.abs(r - self.band.mu) / self.band.sigma))
            step = ResidualStep(sample, r, alarm, detected, True, reason, stat, self.band.beta)
        else:  # the band rule's window is not used by this decision
            ok = True
            if self._parity_to_detector:
                rl.insert(0, par)
                ok = par == par  # not NaN: the delay line is full
            if self._fuel_to_detector:
                rl.append(fuel.residual)
                ok = ok and fuel.ready
            s = self.sequential.push(rl, ok)
            step = ResidualStep(sample, r, alarm, s.detected, True, reason, s.statistic,
                                self.sequential.threshold)
        self.count.alarms += any_alarm
        self.count.detections += step.detected
        return _with_channels(step, fuel, par)

    def _limits(self) -> tuple[list[float], list[float]]:
        """The band's lower and upper limits as floats (recomputed when the band changes)."""
        if self._band_of_limits is not self.band:
            self._band_of_limits = self.band
            self._lims = (self.band.lower.tolist(), self.band.upper.tolist())
        return self._lims

    def _not_ready(self, sample: int, n: int, reason: str) -> ResidualStep:
        restarted = False
        if self.sequential is not None:
            restarted = self.sequential.push(np.full(self.sequential.width, np.nan),
                                             False).restarted
        return ResidualStep(sample, np.full(n, np.nan), np.zeros(n, bool), False, False, reason,
                            threshold=self.threshold, restarted=restarted)


def _with_channels(step: ResidualStep, fuel: Any, parity: float) -> ResidualStep:
    """``step`` with the fuel-path channel's fields (unchanged when there is no fuel path)
    and the toc parity residual (NaN: not ready, or no parity model)."""
    if fuel is not None:
        step.ff_residual, step.ff_alarm, step.ff_ready = fuel.residual, fuel.alarm, fuel.ready
    step.parity_residual, step.parity_ready = parity, parity == parity
    return step
