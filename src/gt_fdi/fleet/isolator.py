"""Fault isolation for N turbines at once, equal turbine by turbine to the single isolators.

:class:`BatchedIsolator` runs, for every turbine of a site, what ``fdi_classifier_node`` runs
for one: the default isolator (:class:`gt_fdi.isolate.episode.DirectionIsolator`, built from a
:class:`~gt_fdi.isolate.direction.DirectionModel`) or the paper preset
(:class:`gt_fdi.isolate.Isolator`, built from a :class:`~gt_fdi.isolate.FaultClassifier`).
Per pushed batch:

* the sample-order policy per turbine (duplicate / late: no decision, ``valid`` False; gap or
  restart: reset), as :class:`gt_fdi.ingest.SampleOrder` -- vectorised;
* not ready or non-finite residual: reset and the single isolator's "not ready" answer;
* the symptom filters, then the class model (direction posterior, distance, acceptance,
  projections; or the MLP outputs decoded to the nearest code word) in one call for all
  turbines with a valid residual -- vectorised;
* the decision recursion: one decision per episode
  (:class:`~gt_fdi.isolate.episode.EpisodeState`) in numpy over turbines
  (:class:`gt_fdi.fleet.episodes.EpisodeArrays`); the paper's majority vote runs as the single
  class's own vote object, one per turbine, but only for turbines that are detected or hold
  votes -- every other turbine publishes NONE without a Python step (an empty vote has nothing
  to forget, so skipping it changes nothing it would compute).

Products over many rows may round differently from the single classes' one-row products, so
the matrix products are one-row products stacked over the turbines: the answers are equal bit
for bit, not only to rounding.

Turbine ``i`` of :meth:`BatchedIsolator.push` sees exactly the residuals, flags and sample
index the single isolator would get from the residual message of that turbine, and the
arrays of :class:`gt_fdi.fleet.batch.BatchDecision` equal the single isolator's
:class:`~gt_fdi.isolate.Decision` field by field (tests/core/test_fleet_isolator.py).
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit

from gt_fdi import FAULT_LABELS, UNKNOWN
from gt_fdi.fleet.batch import BatchDecision, BatchStep
from gt_fdi.fleet.episodes import EpisodeArrays
from gt_fdi.fleet.isolator_model import IsolatorModel
from gt_fdi.ingest import RESTART_BACK, OrderCounts
from gt_fdi.isolate.classifier import FaultClassifier
from gt_fdi.isolate.codes import decode
from gt_fdi.isolate.direction import DirectionModel, direction_features, isolator_input
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolate.hybrid import mlp_logits
from gt_fdi.isolate.online import Decision, IsolatorConfig, _check, _distance_to, _Vote
from gt_fdi.isolate.symptoms import SymptomConfig

__all__ = ["BatchedIsolator", "decision"]


def decision(dec: BatchDecision, i: int) -> Decision | None:
    """Turbine ``i``'s row as the single isolator's :class:`Decision` (None without one)."""
    if not dec.valid[i]:
        return None
    f = int(dec.fault[i])
    return Decision(f, FAULT_LABELS.get(f, "unknown"), dec.output[i].copy(),
                    float(dec.distance[i]), bool(dec.detected[i]),
                    confidence=float(dec.confidence[i]), size=float(dec.size[i]),
                    size_sd=float(dec.size_sd[i]), size_unit=dec.units.get(f, ""))


class _Order:
    """:class:`gt_fdi.ingest.SampleOrder` for N turbines (the same verdicts and counts)."""

    def __init__(self, n: int, restart_back: int) -> None:
        if restart_back < 0:
            raise ValueError(f"restart_back must be >= 0, got {restart_back}")
        self.restart_back = int(restart_back)
        self.last = np.zeros(n, np.int64)
        self.seen = np.zeros(n, bool)
        self.duplicates = np.zeros(n, np.int64)
        self.late = np.zeros(n, np.int64)
        self.gaps = np.zeros(n, np.int64)
        self.restarts = np.zeros(n, np.int64)
        self.skipped = np.zeros(n, np.int64)

    def check(self, k: np.ndarray, pushed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(admitted, reset)`` masks for samples ``k`` of the ``pushed`` turbines."""
        last, seen = self.last, self.seen & pushed
        dup = seen & (k == last)
        gap = seen & (k > last + 1)
        back = seen & (k < last)
        restart = back & ((k == 0) | (k < last - self.restart_back))
        late = back & ~restart
        self.duplicates += dup
        self.late += late
        self.gaps += gap
        self.restarts += restart
        self.skipped += np.where(gap, k - last - 1, 0)
        admitted = pushed & ~dup & ~late
        self.last = np.where(admitted, k, last)
        self.seen |= admitted
        return admitted, gap | restart

    def counts(self, i: int) -> OrderCounts:
        return OrderCounts(int(self.duplicates[i]), int(self.late[i]), int(self.gaps[i]),
                           int(self.restarts[i]), int(self.skipped[i]))


class BatchedIsolator:
    """Streaming fault isolation of ``n`` turbines: ``push`` one batch, get a
    :class:`BatchDecision`.

    Args:
        model: a :class:`DirectionModel` (the default isolator), a :class:`FaultClassifier`
            with its residual statistics (the paper preset), or an :class:`IsolatorModel`
            (either, with the classifier node's settings).
        n: number of turbines.
        config: :class:`EpisodeConfig` for a direction model, :class:`IsolatorConfig` for a
            classifier (default: the IsolatorModel's, else ``EpisodeConfig()`` /
            ``IsolatorConfig()``).
        restart_back: backward jump [samples] beyond which a sample is a restart, not late.
    """

    def __init__(self, model: IsolatorModel | DirectionModel | FaultClassifier, n: int,
                 config: EpisodeConfig | IsolatorConfig | None = None,
                 restart_back: int = RESTART_BACK) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        if isinstance(model, IsolatorModel):  # the node's models and settings
            paper = model.kind == "paper"
            if config is None:
                config = model.paper if paper else model.episode
            model = model.classifier if paper else model.direction
        self.n = int(n)
        self.model = model
        self.paper = isinstance(model, FaultClassifier)
        if self.paper:
            mu, sigma = model.residual_mu, model.residual_sigma
            scfg = model.symptom_config or SymptomConfig()
            want = IsolatorConfig
            self.n_out = int(model.n_out)
            self.units: dict[int, str] = {}
        elif isinstance(model, DirectionModel):
            mu, sigma = model.residual_mu, model.residual_sigma
            scfg = model.symptom_config or SymptomConfig()
            want = EpisodeConfig
            self.n_out = len(model.faults)
            self.units = {f: model.unit(f) for f in model.faults}
        else:
            raise TypeError(f"model must be a DirectionModel or a FaultClassifier, "
                            f"got {type(model).__name__}")
        if mu is None or sigma is None:
            raise ValueError("the isolator model carries no residual mu/sigma")
        config = config or want()
        if not isinstance(config, want):
            raise TypeError(f"a {type(model).__name__} takes a {want.__name__}, "
                            f"got {type(config).__name__}")
        self.mu = np.asarray(mu, np.float64).reshape(-1)
        self.sigma = np.asarray(sigma, np.float64).reshape(-1)
        if self.paper:
            _check(model, scfg, self.mu)
        if not (np.all(np.isfinite(self.sigma)) and np.all(self.sigma > 0)):
            raise ValueError("residual sigma must be finite and > 0")
        self.symptom_config = scfg
        self._a_s, self._a_e = scfg.alpha_signed, scfg.alpha_energy
        self.order = _Order(self.n, restart_back)
        self.n_samples = np.zeros(self.n, np.int64)  #: samples admitted per turbine
        self.configure(config)

    # ------------------------------------------------------------------ state

    def configure(self, config: EpisodeConfig | IsolatorConfig) -> None:
        """New decision settings (a live parameter): every turbine starts afresh as the
        node's rebuilt isolator does (filters reset, no episode); the sample order is kept."""
        want = IsolatorConfig if self.paper else EpisodeConfig
        if not isinstance(config, want):
            raise TypeError(f"expected a {want.__name__}, got {type(config).__name__}")
        self.config = config
        self.warmup = config.warmup_samples(self.symptom_config)
        k = len(self.mu)
        self._s = np.zeros((self.n, k))
        self._ms = np.ones((self.n, k))
        self._msd = np.ones((self.n, k))  # about the signed change (variance share)
        self._d = np.zeros((self.n, k))  # the last z - s, and its lag-1 product's filter
        self._c = np.zeros((self.n, k))
        self.n_valid = np.zeros(self.n, np.int64)  #: valid samples since the last reset
        if self.paper:
            self._voting = np.zeros(self.n, bool)  # a non-empty vote
            self._votes = [_Vote(config.vote_window, config.release) for _ in range(self.n)]
        else:
            self._episodes = EpisodeArrays(config, self.model, self.warmup, self.n)

    def reset(self, which: np.ndarray | None = None) -> None:
        """Filters in the fault-free state and no episode for the turbines in the mask
        ``which`` (default all); sample order and counts are kept."""
        idx = np.arange(self.n) if which is None else np.flatnonzero(which)
        self._s[idx] = 0.0
        self._ms[idx] = 1.0
        self._msd[idx] = 1.0
        self._d[idx] = 0.0
        self._c[idx] = 0.0
        self.n_valid[idx] = 0
        if self.paper:
            for i in idx[self._voting[idx]]:
                self._votes[i].clear()
            self._voting[idx] = False
        else:
            self._episodes.clear(idx)

    @property
    def active(self) -> np.ndarray:
        """Turbines inside an episode (default) or with a non-empty vote (paper)."""
        return (self._voting if self.paper else self._episodes.active).copy()

    def order_counts(self, i: int) -> OrderCounts:
        """Sample-order counts of turbine ``i`` (as ``Isolator.order.count``)."""
        return self.order.counts(i)

    @property
    def episodes(self) -> np.ndarray:
        """Episodes started per turbine (default isolator; zeros for the paper preset)."""
        if self.paper:
            return np.zeros(self.n, np.int64)
        return self._episodes.episodes.copy()

    # ------------------------------------------------------------------ push

    def push(self, step: BatchStep) -> BatchDecision:
        """One residual batch (a :class:`BatchStep`): turbine ``i`` is
        pushed when ``step.valid[i]`` with ``detected & ready`` as the classifier node does
        (a five-channel model takes the fuel-path residual too, a six-channel one the toc
        parity residual after it, :func:`isolator_input`)."""
        R, ready = isolator_input(len(self.mu), step.residual, step.ready, step.ff_residual,
                                  step.ff_ready, step.parity_residual, step.parity_ready)
        return self.push_arrays(step.sample, R, step.detected, ready, step.valid)

    def push_arrays(self, sample: np.ndarray, residual: np.ndarray, detected: np.ndarray,
                    ready: np.ndarray, pushed: np.ndarray | None = None) -> BatchDecision:
        """The same from arrays: ``sample (N,)``, ``residual (N, channels)``, ``detected (N,)``,
        ``ready (N,)``; ``pushed (N,)`` marks the turbines with a residual message (default
        all)."""
        n = self.n
        k = np.asarray(sample).astype(np.int64, copy=False).reshape(-1)
        R = np.asarray(residual, dtype=np.float64)
        rd = np.asarray(ready, dtype=bool).reshape(-1)
        det_in = np.asarray(detected, dtype=bool).reshape(-1)
        sent = np.ones(n, bool) if pushed is None else np.asarray(pushed, bool).reshape(-1)
        if R.shape != (n, len(self.mu)) or k.shape != (n,) or rd.shape != (n,) \
                or det_in.shape != (n,) or sent.shape != (n,):
            raise ValueError(f"expected sample, detected, ready, valid ({n},) and residual "
                             f"({n}, {len(self.mu)}); got {k.shape}, {det_in.shape}, "
                             f"{rd.shape}, {sent.shape}, {R.shape}")
        admitted, restart = self.order.check(k, sent)
        self.n_samples += admitted
        with np.errstate(invalid="ignore"):
            good = admitted & rd & np.all(np.isfinite(R), axis=1)
        fresh = admitted & (restart | ~good)
        if fresh.any():
            self.reset(fresh)
        out = self._blank(admitted)
        g = np.flatnonzero(good)
        if g.size:
            S = self._filter(g, R[g])
            det = det_in[g] & rd[g]
            if self.paper:
                self._paper(out, g, S, det)
            else:
                self._direction(out, g, S, det)
        return out

    def _blank(self, admitted: np.ndarray) -> BatchDecision:
        """Every turbine's answer as for a not-ready residual (NaN where no decision)."""
        out = BatchDecision.empty(self.n, self.n_out, self.units)
        out.valid = admitted
        if not self.paper:
            out.confidence[admitted] = 0.0
        return out

    def _lowpass(self, name: str, g: np.ndarray, every: bool, u: np.ndarray,
                 alpha: float) -> np.ndarray:
        """One step ``x + alpha (u - x)`` of the filter state ``name`` of turbines ``g``."""
        x = getattr(self, name)
        if every:
            x = x + alpha * (u - x)
            setattr(self, name, x)
            return x
        x[g] = x[g] + alpha * (u - x[g])
        return x[g]

    def _swap(self, name: str, g: np.ndarray, every: bool, new: np.ndarray) -> np.ndarray:
        """The state ``name`` of turbines ``g`` before it is set to ``new``."""
        x = getattr(self, name)
        if every:
            setattr(self, name, new)
            return x
        old = x[g]
        x[g] = new
        return old

    def _filter(self, g: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The symptom filters of turbines ``g`` (as ``SymptomFilter.push``)."""
        every = g.size == self.n  # the usual case: no gather/scatter
        z = (R - self.mu) / self.sigma
        s = self._lowpass("_s", g, every, z, self._a_s)
        if every:
            self.n_valid += 1
        else:
            self.n_valid[g] += 1
        if not self.symptom_config.energy:
            return s.copy()
        ms = self._lowpass("_ms", g, every, z * z, self._a_e)
        e = np.sqrt(np.maximum(ms, 0.0)) - 1.0
        if not self.symptom_config.variance_share:
            return np.concatenate([s, e], axis=1)
        d = z - s
        msd = self._lowpass("_msd", g, every, d * d, self._a_e)
        parts = [s, e, np.sqrt(np.maximum(msd, 0.0)) - 1.0]
        if self.symptom_config.lag_correlation:
            prev = self._swap("_d", g, every, d)
            parts.append(self._lowpass("_c", g, every, d * prev, self._a_e))
        return np.concatenate(parts, axis=1)

    def _direction(self, out: BatchDecision, g: np.ndarray, S: np.ndarray,
                   det: np.ndarray) -> None:
        model: DirectionModel = self.model
        ev = model.evaluate(S)
        out.output[g] = ev.posterior
        out.distance[g] = ev.distance
        out.detected[g] = det
        ep = self._episodes
        nv = self.n_valid[g]
        rows = ep.evidence_rows(det, nv)
        proj = _projection(model, S[rows]) if rows.any() else None
        f, c, sz, sd = ep.step(g, det, nv, ev.posterior, ev.accepted, proj)
        out.fault[g], out.confidence[g], out.size[g], out.size_sd[g] = f, c, sz, sd

    def _paper(self, out: BatchDecision, g: np.ndarray, S: np.ndarray,
               det: np.ndarray) -> None:
        clf: FaultClassifier = self.model
        Y = _mlp_outputs(clf, S)
        raw, dist = decode(Y, clf.codes)
        rej = self.config.reject_distance
        if rej is not None:
            raw = np.where(dist > rej, UNKNOWN, raw)
        out.output[g] = Y
        out.distance[g] = dist
        out.detected[g] = det
        warm = self.n_valid[g] <= self.warmup
        out.fault[g[det & warm]] = UNKNOWN
        for j in np.flatnonzero((det & ~warm) | (~det & self._voting[g])):
            i = g[j]
            v = self._votes[i]
            if det[j]:
                f = v.vote(int(raw[j]))
                out.fault[i] = f
                out.distance[i] = _distance_to(f, Y[j], float(dist[j]), clf)
            else:
                v.idle()
            self._voting[i] = len(v.votes) > 0


# The single isolators evaluate one row at a time; a matrix product over many rows may round
# differently from a one-row product, so the products below are one-row products stacked over
# the turbines (numpy runs the same one-row kernel per turbine): bit-equal to the single class.


def _projection(model: DirectionModel, S: np.ndarray) -> np.ndarray:
    """``Evidence.projection`` of symptom rows ``S`` as ``model.evaluate`` gives it row by row."""
    ok = np.all(np.isfinite(S), axis=1)
    out = np.full((S.shape[0], len(model.faults)), np.nan)
    if ok.any():
        u, nv = direction_features(S[ok, :model.n_in])
        out[ok] = np.matmul((u * nv[:, None])[:, None, :], model._dirs.T)[:, 0]
    return out


def _mlp_outputs(clf: FaultClassifier, S: np.ndarray) -> np.ndarray:
    """``clf.outputs(S)`` as the classifier gives it row by row."""
    return expit(mlp_logits(clf, S))
