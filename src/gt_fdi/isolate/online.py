"""Online fault isolator for the classifier node, and its batch equivalent.

Given the sample index, the :class:`Isolator` first applies the sample-order policy of
:class:`gt_fdi.ingest.SampleOrder`: a repeat of the last sample is ignored and an older (late)
one dropped (``push`` returns None, nothing is published; both counted), a forward jump (gap) or
a jump far back (restart) resets the symptom filters and the vote.

Per residual sample the :class:`Isolator` filters the symptoms (:class:`SymptomFilter`), runs
the classifier and decodes its output to the nearest code word (Eq. 5), then publishes:

* ``ready=False`` or a non-finite residual: ``NONE`` with ``detected=False`` and NaN output;
  the symptom filters and the vote are reset (a gap), and the sample is counted
  (``n_not_ready`` / ``n_nonfinite``). Such samples never yield a fault class.
* not detected: ``NONE`` (the classifier is applied only when a fault is detected, as in the
  paper); the raw output and distance are still reported for monitoring.
* detected, within ``warmup`` valid samples of a reset: ``UNKNOWN`` -- the post-filters have
  not yet settled after a gap, so no class is claimed (default warmup: ``tau_signed / Ts``,
  25 samples).
* detected otherwise: the **majority vote** over the raw classes of the last ``vote_window``
  detected samples (default 15 = 1.2 s); a tie goes to the tied class voted most recently.
  The vote window is emptied on a gap and after ``release`` consecutive undetected samples
  (default 25 = 2 s), so a new detection episode starts afresh while brief alarm drop-outs
  inside one episode keep the vote. ``vote_window=1`` disables the smoothing.

Optionally (``reject_distance``), a raw output farther than that from every code word votes
``UNKNOWN`` instead of a fault. ``Decision.distance`` is the distance of the raw output to the
code word of the published class when that class is in the code table, else to the nearest
code word. :func:`isolate_run` computes the same decisions for a whole run with the batch
symptom filter and batch classifier.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gt_fdi import FAULT_LABELS, NONE, UNKNOWN
from gt_fdi.ingest import DROPPED, RESTART_BACK, SampleOrder
from gt_fdi.isolate.classifier import FaultClassifier
from gt_fdi.isolate.codes import decode
from gt_fdi.isolate.symptoms import SymptomConfig, SymptomFilter, compute_symptoms

__all__ = ["IsolatorConfig", "Decision", "Isolator", "IsolationRun", "isolate_run"]


@dataclass(frozen=True)
class IsolatorConfig:
    """Decision logic settings of the isolator (see the module docstring).

    Attributes:
        vote_window: detected samples in the majority vote (1 = no smoothing).
        release: consecutive undetected samples after which the vote is cleared.
        warmup: valid samples after a reset during which a detection reports ``UNKNOWN``;
            ``None`` = ``round(tau_signed / sample_time)`` of the symptom filter.
        reject_distance: raw outputs farther than this from every code word vote ``UNKNOWN``
            (``None``: never).
    """

    vote_window: int = 15
    release: int = 25
    warmup: int | None = None
    reject_distance: float | None = None

    def __post_init__(self) -> None:
        if self.vote_window < 1 or self.release < 1:
            raise ValueError("vote_window and release must be >= 1")
        if self.warmup is not None and self.warmup < 0:
            raise ValueError("warmup must be >= 0")
        if self.reject_distance is not None and not self.reject_distance > 0:
            raise ValueError("reject_distance must be > 0")

    def warmup_samples(self, symptoms: SymptomConfig) -> int:
        if self.warmup is not None:
            return int(self.warmup)
        return int(round(symptoms.tau_signed / symptoms.sample_time))


@dataclass(frozen=True)
class Decision:
    """One isolator answer (the content of a ``FaultIsolation`` message)."""

    fault: int  #: gt_fdi fault code (NONE, f1..f4, UNKNOWN)
    label: str  #: FAULT_LABELS[fault]
    output: np.ndarray  #: raw classifier output (n_bits,), NaN when not ready
    distance: float  #: distance to the published class's code word (NaN when not ready)
    detected: bool  #: a fault was detected on a valid sample
    #: score of the published class (0 = NONE; NaN for the paper preset): the window mean of
    #: its calibrated per-sample probability, see ``gt_fdi.isolate.episode``
    confidence: float = math.nan
    size: float = math.nan  #: size estimate in ``size_unit`` (NaN before a class is named)
    size_sd: float = math.nan  #: 1-sigma uncertainty of ``size``
    size_unit: str = ""  #: unit of ``size``


class _Vote:
    """Majority vote over the raw classes of the last ``window`` detected samples."""

    def __init__(self, window: int, release: int) -> None:
        self.votes: deque[int] = deque(maxlen=window)
        self.release = release
        self.undetected = 0

    def clear(self) -> None:
        self.votes.clear()
        self.undetected = 0

    def idle(self) -> None:
        self.undetected += 1
        if self.undetected >= self.release:
            self.votes.clear()

    def vote(self, raw: int) -> int:
        self.undetected = 0
        self.votes.append(int(raw))
        counts: dict[int, int] = {}
        last: dict[int, int] = {}
        for i, v in enumerate(self.votes):
            counts[v] = counts.get(v, 0) + 1
            last[v] = i
        return max(counts, key=lambda c: (counts[c], last[c]))


def admit(order: SampleOrder, sample: int | None, reset: Callable[[], None]) -> bool:
    """The sample-order policy for one pushed sample: False for a duplicate or late one
    (nothing is published); a gap or restart calls ``reset``. ``sample=None``: always True."""
    if sample is None:
        return True
    verdict = order.check(sample)
    if verdict in DROPPED:
        return False
    if verdict in ("gap", "restart"):
        reset()
    return True


def _distance_to(fault: int, output: np.ndarray, nearest: float,
                 clf: FaultClassifier) -> float:
    if fault in clf.codes.faults:
        return float(np.linalg.norm(output - clf.codes.words[clf.codes.index(fault)]))
    return float(nearest)


def _check(clf: FaultClassifier, cfg: SymptomConfig, mu: np.ndarray) -> None:
    k = cfg.n_symptoms(np.asarray(mu).size)
    if k != clf.n_in:
        raise ValueError(f"symptom filter gives {k} symptoms, classifier expects {clf.n_in}")


class Isolator:
    """Streaming fault isolation: ``push`` one residual sample, get a :class:`Decision`.

    Args:
        classifier: trained classifier.
        mu, sigma: ``(4,)`` fault-free residual mean and standard deviation (threshold stage).
        config: decision logic; defaults to ``IsolatorConfig()``.
        symptom_config: symptom filter; defaults to the classifier's (or ``SymptomConfig()``).
        restart_back: backward jump [samples] beyond which a sample is a restart, not late.
    """

    def __init__(
        self,
        classifier: FaultClassifier,
        mu: np.ndarray,
        sigma: np.ndarray,
        config: IsolatorConfig | None = None,
        symptom_config: SymptomConfig | None = None,
        restart_back: int = RESTART_BACK,
    ) -> None:
        self.classifier = classifier
        self.config = config or IsolatorConfig()
        scfg = symptom_config or classifier.symptom_config or SymptomConfig()
        _check(classifier, scfg, mu)
        self.filter = SymptomFilter(mu, sigma, scfg)
        self.warmup = self.config.warmup_samples(scfg)
        self._vote = _Vote(self.config.vote_window, self.config.release)
        self._nan_out = np.full(classifier.n_out, np.nan)
        self.n_samples = 0  #: samples pushed
        self.n_not_ready = 0  #: samples pushed with ready=False
        self.n_nonfinite = 0  #: ready samples with a non-finite residual
        self.n_resets = 0  #: gaps that reset the filters (a run of invalid samples counts once)
        self._in_gap = False
        self.order = SampleOrder(restart_back)  #: sample-order policy and its counts

    @classmethod
    def from_classifier(cls, classifier: FaultClassifier,
                        config: IsolatorConfig | None = None) -> Isolator:
        """Isolator with the residual statistics stored in the classifier."""
        if classifier.residual_mu is None or classifier.residual_sigma is None:
            raise ValueError("classifier carries no residual mu/sigma; pass them explicitly")
        return cls(classifier, classifier.residual_mu, classifier.residual_sigma, config)

    @property
    def symptom_config(self) -> SymptomConfig:
        return self.filter.config

    def reset(self) -> None:
        """Start afresh (new run): filters in the fault-free state, empty vote, counters kept."""
        self.filter.reset()
        self._vote.clear()

    def push(self, residual: np.ndarray, detected: bool, ready: bool = True,
             sample: int | None = None) -> Decision | None:
        """Process one residual sample ``(4,)`` with the detector's flag and readiness.

        With ``sample`` the order policy applies: None for a duplicate or late sample."""
        if not admit(self.order, sample, self.reset):
            return None
        self.n_samples += 1
        r = np.asarray(residual, dtype=np.float64).reshape(-1)
        finite = bool(np.all(np.isfinite(r)))
        if not ready or not finite:
            if not ready:
                self.n_not_ready += 1
            else:
                self.n_nonfinite += 1
            if not self._in_gap:
                self.n_resets += 1
                self._in_gap = True
            self.reset()
            return Decision(NONE, FAULT_LABELS[NONE], self._nan_out.copy(), float("nan"), False)
        self._in_gap = False
        s = self.filter.push(r)
        y = self.classifier.outputs(s)[0]
        raw, dist = decode(y, self.classifier.codes)
        raw_f, d = int(raw[0]), float(dist[0])
        rej = self.config.reject_distance
        if rej is not None and d > rej:
            raw_f = UNKNOWN
        if not detected:
            self._vote.idle()
            return Decision(NONE, FAULT_LABELS[NONE], y, d, False)
        if self.filter.n_samples <= self.warmup:
            return Decision(UNKNOWN, FAULT_LABELS[UNKNOWN], y, d, True)
        f = self._vote.vote(raw_f)
        dist = _distance_to(f, y, d, self.classifier)
        return Decision(f, FAULT_LABELS.get(f, "unknown"), y, dist, True)


@dataclass
class IsolationRun:
    """Decisions of a whole run (one row per residual sample)."""

    fault: np.ndarray  #: (N,) published fault codes
    output: np.ndarray  #: (N, n_bits) raw outputs (NaN when not ready)
    distance: np.ndarray  #: (N,) distance to the published class's code word
    detected: np.ndarray  #: (N,) detected on a valid sample
    raw_fault: np.ndarray  #: (N,) nearest-code class before the vote (UNKNOWN when invalid)
    symptoms: np.ndarray  #: (N, k) symptoms (NaN when not ready)

    def decisions(self) -> list[Decision]:
        return [Decision(int(f), FAULT_LABELS.get(int(f), "unknown"), o, float(d), bool(t))
                for f, o, d, t in zip(self.fault, self.output, self.distance, self.detected,
                                      strict=True)]


def batch_inputs(residuals: np.ndarray, detected: np.ndarray, ready: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Checked ``(R, detected, valid, count)`` of one run for the batch isolators: ``valid`` =
    ready and finite, ``count`` = valid samples since the last reset (1 = first after a gap)."""
    R = np.asarray(residuals, dtype=np.float64)
    N = R.shape[0]
    det = np.asarray(detected, dtype=bool).reshape(-1)
    rd = np.ones(N, bool) if ready is None else np.asarray(ready, dtype=bool).reshape(-1)
    if det.shape != (N,) or rd.shape != (N,):
        raise ValueError(f"detected and ready must be ({N},)")
    valid = rd & np.all(np.isfinite(R), axis=1)
    count = np.arange(1, N + 1) - np.maximum.accumulate(np.where(~valid, np.arange(1, N + 1), 0))
    return R, det, valid, count


def isolate_run(
    classifier: FaultClassifier,
    mu: np.ndarray,
    sigma: np.ndarray,
    residuals: np.ndarray,
    detected: np.ndarray,
    ready: np.ndarray | None = None,
    config: IsolatorConfig | None = None,
    symptom_config: SymptomConfig | None = None,
) -> IsolationRun:
    """Batch form of :class:`Isolator`: the same decisions for a whole run.

    Args:
        classifier, mu, sigma, config, symptom_config: as for :class:`Isolator`.
        residuals: ``(N, 4)`` residuals.
        detected: ``(N,)`` detector flags.
        ready: ``(N,)`` residual readiness (default all ready).
    """
    cfg = config or IsolatorConfig()
    scfg = symptom_config or classifier.symptom_config or SymptomConfig()
    _check(classifier, scfg, mu)
    R, det, valid, count = batch_inputs(residuals, detected, ready)
    N = R.shape[0]
    S = compute_symptoms(R, mu, sigma, scfg, valid)
    Y = np.full((N, classifier.n_out), np.nan)
    raw = np.full(N, UNKNOWN, dtype=np.int64)
    dist = np.full(N, np.nan)
    if valid.any():
        Y[valid] = classifier.outputs(S[valid])
        raw[valid], dist[valid] = decode(Y[valid], classifier.codes)
        if cfg.reject_distance is not None:
            raw[valid & (dist > cfg.reject_distance)] = UNKNOWN
    warm = cfg.warmup_samples(scfg)
    fault = np.full(N, NONE, dtype=np.int64)
    out_dist = dist.copy()
    vote = _Vote(cfg.vote_window, cfg.release)
    for k in range(N):
        if not valid[k]:
            vote.clear()
        elif not det[k]:
            vote.idle()
        elif count[k] <= warm:
            fault[k] = UNKNOWN
        else:
            f = vote.vote(int(raw[k]))
            fault[k] = f
            out_dist[k] = _distance_to(f, Y[k], dist[k], classifier)
    return IsolationRun(fault=fault, output=Y, distance=out_dist, detected=valid & det,
                        raw_fault=raw, symptoms=S)
