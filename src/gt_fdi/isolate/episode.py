"""One stable decision per fault episode, on the evidence of a :class:`DirectionModel`.

An **episode** starts at the first detected sample and ends after ``release`` consecutive
undetected samples, a gap or a restart. Within an episode the published class changes at most
once, from UNKNOWN to a fault:

* not detected (or not ready): ``NONE``, whatever the evidence (a brief drop-out inside an
  episode publishes ``NONE`` but keeps the episode and its decision);
* detected, during ``warmup`` valid samples after a reset (symptom filters settling), or
  before a class is named: ``UNKNOWN``;
* every detected sample adds its evidence to a window of the last ``window`` detected samples:
  the calibrated class probabilities when the model accepts the sample, zero for every class
  when it rejects it (too weak, or unlike every known fault). The **score** of a class is its
  mean over the window (the samples so far while fewer than ``window``); the first time the
  window holds at least ``min_samples`` samples (all ``window`` by default) and one class
  scores at least ``commit``, that class is named and held until the episode ends;
* with ``streak`` set, a class is also named as soon as ``streak`` detected samples in a row
  were each accepted with that class the most probable at probability ``commit`` or more
  (an undetected, rejected or less certain sample starts the count again); ``streak`` is one
  length for every class or one per class (a class that false alarms and other faults never
  lean to can be named after a shorter run than one they do lean to). Consistent strong
  evidence names the fault without waiting for the window to forget its early zeros; a
  false alarm's sporadic, flat evidence rarely builds such a run (the streak length is
  chosen on validation runs against that, docs/isolation.md);
* with ``strong`` and ``strong_streak`` set, a **strong streak** names a class the same way
  after ``strong_streak`` samples in a row each accepted with that class most probable at
  probability ``strong`` (above ``commit``) or more: a shorter run of surer evidence (one
  length per class, or one for all; a class whose strong length is not shorter than its
  ``streak`` gains nothing). The shipped isolator has none (docs/isolation.md, "What the
  waits protect", says why).

So a false alarm (weak, direction-less evidence) or a fault outside the known four (rejected
evidence) stays UNKNOWN, and a named class is never replaced by another within the episode.
``confidence`` is the score of the published class (of the leading class while UNKNOWN; 0 for
NONE). After naming, the size estimate uses the window mean of the projection on the named
class (:meth:`DirectionModel.size`).

:class:`DirectionIsolator` (streaming, for the node) and :func:`isolate_episodes` (a whole run)
run the same :class:`EpisodeState` on the same evidence and agree sample by sample.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from gt_fdi import FAULT_LABELS, NONE, UNKNOWN
from gt_fdi.ingest import RESTART_BACK, SampleOrder
from gt_fdi.isolate.direction import DirectionModel, isolator_input, most_probable
from gt_fdi.isolate.online import Decision, admit, batch_inputs
from gt_fdi.isolate.symptoms import SymptomConfig, SymptomFilter, compute_symptoms

__all__ = ["EpisodeConfig", "EpisodeState", "DirectionIsolator", "EpisodeRun",
           "advance_streaks", "isolate_episodes", "message_input"]


def advance_streaks(run: np.ndarray, cls: np.ndarray, sure: np.ndarray,
                    top: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One sample of :class:`EpisodeState`'s streak for many runs at once: a ``sure`` sample
    (accepted, its most probable class ``top`` at the commit level or more) extends the
    streak of ``cls`` or starts one of ``top``; any other sample ends it (length 0, class -1).
    Returns the new ``(run, cls)``."""
    return np.where(sure, np.where(top == cls, run + 1, 1), 0), np.where(sure, top, -1)


@dataclass(frozen=True)
class EpisodeConfig:
    """Decision settings (see the module docstring).

    Attributes:
        window: detected samples whose evidence is averaged before a class may be named.
        commit: score a class needs to be named (0..1).
        min_samples: fewest detected samples in the window before a class may be named
            (``None`` = ``window``: the window must be full).
        release: consecutive undetected samples that end an episode.
        warmup: valid samples after a reset that publish UNKNOWN when detected; ``None`` =
            ``round(tau_signed / sample_time)`` of the symptom filter.
        streak: detected samples in a row, each accepted for the same class at probability
            ``commit`` or more, that name that class at once: one length for every class, or
            a tuple (or list, made a tuple) of one length per class in the model's class
            order (``None``: only the window).
        strong: the probability level of the strong streak, above ``commit`` (``None``: no
            strong streak).
        strong_streak: detected samples in a row, each accepted for the same class at
            probability ``strong`` or more, that name that class at once: one length or one
            per class, like ``streak`` (``None``: no strong streak).
    """

    window: int = 50
    commit: float = 0.9
    release: int = 25
    warmup: int | None = None
    min_samples: int | None = None
    streak: int | tuple[int, ...] | None = None
    strong: float | None = None
    strong_streak: int | tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.window < 1 or self.release < 1:
            raise ValueError("window and release must be >= 1")
        if self.min_samples is not None and not 1 <= self.min_samples <= self.window:
            raise ValueError(f"min_samples must be in 1..window ({self.window}), "
                             f"got {self.min_samples}")
        if not 0.0 < self.commit <= 1.0:
            raise ValueError(f"commit must be in (0, 1], got {self.commit}")
        if self.warmup is not None and self.warmup < 0:
            raise ValueError("warmup must be >= 0")
        for name in ("streak", "strong_streak"):
            value = getattr(self, name)
            if isinstance(value, list):  # per-class lengths as stored in a JSON file
                object.__setattr__(self, name, value := tuple(value))
            if value is not None:
                lengths = value if isinstance(value, tuple) else (value,)
                if not lengths or any(isinstance(k, bool) or not isinstance(k, (int, np.integer))
                                      or k < 1 for k in lengths):
                    raise ValueError(f"{name} must be an integer >= 1, a tuple of them (one "
                                     f"per class) or None (off), got {value!r}")
        if (self.strong is None) != (self.strong_streak is None):
            raise ValueError("strong and strong_streak go together: set both or neither, got "
                             f"strong={self.strong!r}, strong_streak={self.strong_streak!r}")
        if self.strong is not None and not self.commit < self.strong <= 1.0:
            raise ValueError(f"strong must be in (commit, 1] = ({self.commit}, 1], "
                             f"got {self.strong}")

    def streaks(self, classes: int) -> np.ndarray | None:
        """The streak length of each of ``classes`` classes (``None``: streak off).

        Raises:
            ValueError: a per-class ``streak`` of another number of classes.
        """
        return _per_class(self.streak, classes, "streak")

    def strong_streaks(self, classes: int) -> np.ndarray | None:
        """The strong streak length of each of ``classes`` classes (``None``: off).

        Raises:
            ValueError: a per-class ``strong_streak`` of another number of classes.
        """
        return _per_class(self.strong_streak, classes, "strong_streak")

    @property
    def commit_after(self) -> int:
        """Detected samples in the window before a class may be named."""
        return self.window if self.min_samples is None else int(self.min_samples)

    def warmup_samples(self, symptoms: SymptomConfig) -> int:
        if self.warmup is not None:
            return int(self.warmup)
        return int(round(symptoms.tau_signed / symptoms.sample_time))


def _per_class(lengths: int | tuple[int, ...] | None, classes: int,
               name: str) -> np.ndarray | None:
    if lengths is None:
        return None
    if isinstance(lengths, tuple):
        if len(lengths) != classes:
            raise ValueError(f"{name} has {len(lengths)} per-class lengths, the model has "
                             f"{classes} classes")
        return np.asarray(lengths, np.int64)
    return np.full(classes, int(lengths), np.int64)


class EpisodeState:
    """The per-sample decision recursion shared by the streaming and batch forms."""

    def __init__(self, config: EpisodeConfig, model: DirectionModel, warmup: int) -> None:
        self.config = config
        self.model = model
        self.warmup = warmup
        C = len(model.faults)
        lengths = config.streaks(C)  # plain ints: the scalar step compares with them
        self._streaks = None if lengths is None else lengths.tolist()
        strong = config.strong_streaks(C)
        self._strong = None if strong is None else strong.tolist()
        self._zero = np.zeros(C)
        self.evidence: deque[np.ndarray] = deque()
        self.projection: deque[np.ndarray] = deque()
        self._sum = np.zeros(C)  # running sums over the window
        self._proj = np.zeros(C)
        self.named: int | None = None
        self.undetected = 0
        self.run = 0  #: detected samples in a row accepted for ``run_class`` (streak on)
        self.run_class = -1
        self.strong_run = 0  #: the same at probability ``strong`` (strong streak on)
        self.strong_class = -1
        self.active = False  #: inside an episode
        self.episodes = 0  #: episodes started
        self.changes = 0  #: classes named (at most one per episode)

    def clear(self) -> None:
        """End the episode (release, gap, restart)."""
        self.evidence.clear()
        self.projection.clear()
        self._sum = np.zeros(len(self.model.faults))
        self._proj = np.zeros(len(self.model.faults))
        self.named = None
        self.undetected = 0
        self.run, self.run_class = 0, -1
        self.strong_run, self.strong_class = 0, -1
        self.active = False

    def step(self, detected: bool, n_valid: int, posterior: np.ndarray, accepted: bool,
             projection: np.ndarray) -> tuple[int, float, float, float]:
        """One valid sample: ``(fault, confidence, size, size_sd)``."""
        if not detected:
            self.undetected += 1
            self.run, self.run_class = 0, -1
            self.strong_run, self.strong_class = 0, -1
            if self.undetected >= self.config.release:
                self.clear()
            return NONE, 0.0, math.nan, math.nan
        if not self.active:
            self.active = True
            self.episodes += 1
        self.undetected = 0
        if n_valid <= self.warmup:
            return UNKNOWN, 0.0, math.nan, math.nan
        e = posterior if accepted else self._zero
        p = np.nan_to_num(projection)
        self.evidence.append(e)
        self.projection.append(p)
        self._sum = self._sum + e
        self._proj = self._proj + p
        if len(self.evidence) > self.config.window:
            self._sum = self._sum - self.evidence.popleft()
            self._proj = self._proj - self.projection.popleft()
        n = len(self.evidence)
        score = self._sum / n
        if self._streaks is not None or self._strong is not None:
            top = int(most_probable(posterior))
            p_top = posterior[top] if accepted else -1.0
            self.run, self.run_class = _advance(self.run, self.run_class, top,
                                                p_top >= self.config.commit)
            if self._strong is not None:
                self.strong_run, self.strong_class = _advance(
                    self.strong_run, self.strong_class, top, p_top >= self.config.strong)
        if self.named is None:
            best = int(np.argmax(score))
            if n >= self.config.commit_after and score[best] >= self.config.commit:
                self.named = self.model.faults[best]
                self.changes += 1
            # run 0 has run_class -1: every length is >= 1, so no class is named then
            elif self._streaks is not None and self.run >= self._streaks[self.run_class]:
                self.named = self.model.faults[self.run_class]
                self.changes += 1
            elif (self._strong is not None
                  and self.strong_run >= self._strong[self.strong_class]):
                self.named = self.model.faults[self.strong_class]
                self.changes += 1
            else:
                return UNKNOWN, float(score[best]), math.nan, math.nan
        i = self.model.index(self.named)
        proj = float(self._proj[i] / n)
        size, sd = self.model.size(self.named, proj)
        return self.named, float(score[i]), size, sd


def _advance(run: int, cls: int, top: int, sure: bool) -> tuple[int, int]:
    """One sample of a streak (the scalar :func:`advance_streaks`)."""
    if not sure:
        return 0, -1
    return (run + 1 if top == cls else 1), top


def _decision(fault: int, conf: float, size: float, sd: float, model: DirectionModel,
              post: np.ndarray, dist: float, detected: bool) -> Decision:
    unit = model.unit(fault) if fault in model.faults else ""
    return Decision(fault, FAULT_LABELS.get(fault, "unknown"), post, dist, detected,
                    confidence=conf, size=size, size_sd=sd, size_unit=unit)


class DirectionIsolator:
    """Streaming isolation with one decision per episode: ``push`` a sample, get a Decision.

    Same sample-order and readiness rules as :class:`gt_fdi.isolate.Isolator`: a duplicate or
    late sample returns None; a gap, restart, non-ready or non-finite sample resets the symptom
    filters and ends the episode. ``Decision.output`` holds the class probabilities (in the
    order of ``model.faults``) and ``distance`` the Mahalanobis distance to the nearest class.
    """

    def __init__(self, model: DirectionModel, config: EpisodeConfig | None = None,
                 restart_back: int = RESTART_BACK) -> None:
        if model.residual_mu is None or model.residual_sigma is None:
            raise ValueError("the isolator model carries no residual mu/sigma")
        self.model = model
        self.config = config or EpisodeConfig()
        scfg = model.symptom_config or SymptomConfig()
        self.filter = SymptomFilter(model.residual_mu, model.residual_sigma, scfg)
        self.state = EpisodeState(self.config, model, self.config.warmup_samples(scfg))
        self.order = SampleOrder(restart_back)
        self._nan = np.full(len(model.faults), np.nan)
        self.n_samples = 0

    def reset(self) -> None:
        self.filter.reset()
        self.state.clear()

    def push(self, residual: np.ndarray, detected: bool, ready: bool = True,
             sample: int | None = None) -> Decision | None:
        if not admit(self.order, sample, self.reset):
            return None
        self.n_samples += 1
        r = np.asarray(residual, dtype=np.float64).reshape(-1)
        if not ready or not np.all(np.isfinite(r)):
            self.reset()
            return _decision(NONE, 0.0, math.nan, math.nan, self.model, self._nan.copy(),
                             math.nan, False)
        s = self.filter.push(r)
        ev = self.model.evaluate(s)
        f, c, sz, sd = self.state.step(bool(detected), self.filter.n_samples, ev.posterior[0],
                                       bool(ev.accepted[0]), ev.projection[0])
        return _decision(f, c, sz, sd, self.model, ev.posterior[0], float(ev.distance[0]),
                         bool(detected))


def message_input(isolator: object, residual: np.ndarray, ready: bool, ff_residual: float,
                  ff_ready: bool, parity_residual: float = math.nan,
                  parity_ready: bool = False) -> tuple[np.ndarray, bool]:
    """The residual row and readiness a single isolator takes from one residual message:
    the bank's residuals, with the fuel-path residual appended for a direction model of
    five channels and the toc parity residual after it for one of six
    (:func:`gt_fdi.isolate.direction.isolator_input`)."""
    if isinstance(isolator, DirectionIsolator):
        return isolator_input(isolator.model.channels, residual, ready, ff_residual, ff_ready,
                              parity_residual, parity_ready)
    return np.asarray(residual, dtype=np.float64), ready


@dataclass
class EpisodeRun:
    """Decisions of a whole run (one row per residual sample)."""

    fault: np.ndarray  #: (N,) published class
    confidence: np.ndarray  #: (N,)
    size: np.ndarray  #: (N,) size estimate in the class's unit (NaN before naming)
    size_sd: np.ndarray  #: (N,)
    detected: np.ndarray  #: (N,) detected on a valid sample
    raw_fault: np.ndarray  #: (N,) per-sample most probable class, UNKNOWN when rejected
    posterior: np.ndarray  #: (N, C)
    accepted: np.ndarray  #: (N,)
    symptoms: np.ndarray  #: (N, model.n_columns)


def isolate_episodes(model: DirectionModel, residuals: np.ndarray, detected: np.ndarray,
                     ready: np.ndarray | None = None,
                     config: EpisodeConfig | None = None) -> EpisodeRun:
    """Batch form of :class:`DirectionIsolator` for consecutive samples of one run."""
    cfg = config or EpisodeConfig()
    scfg = model.symptom_config or SymptomConfig()
    R, det, valid, count = batch_inputs(residuals, detected, ready)
    N = R.shape[0]
    S = compute_symptoms(R, model.residual_mu, model.residual_sigma, scfg, valid)
    ev = model.evaluate(S)
    st = EpisodeState(cfg, model, cfg.warmup_samples(scfg))
    fault = np.full(N, NONE, dtype=np.int64)
    conf = np.zeros(N)
    size = np.full(N, np.nan)
    sd = np.full(N, np.nan)
    for k in range(N):
        if not valid[k]:
            st.clear()
            continue
        if not det[k] and not st.active:
            continue  # outside an episode an undetected sample is NONE and changes nothing
        fault[k], conf[k], size[k], sd[k] = st.step(bool(det[k]), int(count[k]), ev.posterior[k],
                                                    bool(ev.accepted[k]), ev.projection[k])
    raw = np.where(ev.accepted, np.asarray(model.faults)[ev.best], UNKNOWN)
    return EpisodeRun(fault=fault, confidence=conf, size=size, size_sd=sd,
                      detected=valid & det, raw_fault=raw, posterior=ev.posterior,
                      accepted=ev.accepted, symptoms=S)
