"""The one-decision-per-episode recursion for N turbines in numpy.

:class:`EpisodeArrays` is :class:`gt_fdi.isolate.episode.EpisodeState` with one row per
turbine: the same rules (release, warm-up, evidence window, commit, streak, strong streak,
size estimate) and the same floating-point operations in the same order, so every turbine's
answers equal the single class's bit for bit. The evidence windows live in a pool of ring
buffers that only the turbines inside an episode hold (a slot is taken at the first evidence
and given back when the episode ends), so a long window costs memory for the turbines in
episodes only.
"""

from __future__ import annotations

import numpy as np

from gt_fdi import NONE, UNKNOWN
from gt_fdi.isolate.direction import DirectionModel, most_probable
from gt_fdi.isolate.episode import EpisodeConfig, advance_streaks

__all__ = ["EpisodeArrays"]


class EpisodeArrays:
    """EpisodeState of ``n`` turbines (see :class:`gt_fdi.isolate.episode.EpisodeState`)."""

    def __init__(self, config: EpisodeConfig, model: DirectionModel, warmup: int,
                 n: int) -> None:
        self.config, self.model, self.warmup = config, model, int(warmup)
        C = len(model.faults)
        self.W = int(config.window)
        self.faults = np.asarray(model.faults, np.int64)
        self.streaks = config.streaks(C)  #: streak length per class (None: off)
        self.strong = config.strong_streaks(C)  #: strong streak length per class (None: off)
        self.gain = None if model.size_gain is None else np.asarray(model.size_gain, float)
        self.rel_sd = None if model.size_rel_sd is None else np.asarray(model.size_rel_sd,
                                                                        float)
        self.active = np.zeros(n, bool)  #: inside an episode
        self.undetected = np.zeros(n, np.int64)
        self.run = np.zeros(n, np.int64)  #: detected samples in a row accepted for run_class
        self.run_class = np.full(n, -1, np.int64)
        self.strong_run = np.zeros(n, np.int64)  #: the same at probability config.strong
        self.strong_class = np.full(n, -1, np.int64)
        self.named = np.full(n, -1, np.int64)  #: index of the named class, -1 = none yet
        self.count = np.zeros(n, np.int64)  #: samples of evidence in the window
        self.head = np.zeros(n, np.int64)  #: ring position of the oldest evidence
        self.sum = np.zeros((n, C))
        self.proj = np.zeros((n, C))
        self.episodes = np.zeros(n, np.int64)  #: episodes started
        self.changes = np.zeros(n, np.int64)  #: classes named
        self.slot = np.full(n, -1, np.int64)  #: ring buffer of each turbine (-1: none)
        self._ev = np.zeros((0, self.W, C))
        self._pr = np.zeros((0, self.W, C))
        self._free: list[int] = []

    def clear(self, idx: np.ndarray) -> None:
        """End the episodes of turbines ``idx`` (release, gap, restart)."""
        if not idx.size:
            return
        held = self.slot[idx]
        self._free.extend(int(s) for s in held[held >= 0])
        self.slot[idx] = -1
        self.sum[idx] = 0.0
        self.proj[idx] = 0.0
        self.named[idx] = -1
        self.undetected[idx] = 0
        self.run[idx], self.run_class[idx] = 0, -1
        self.strong_run[idx], self.strong_class[idx] = 0, -1
        self.active[idx] = False
        self.count[idx] = 0
        self.head[idx] = 0

    def _slots(self, idx: np.ndarray) -> None:
        """Give every turbine of ``idx`` without one a ring buffer."""
        need = idx[self.slot[idx] < 0]
        if not need.size:
            return
        short = need.size - len(self._free)
        if short > 0:
            old = self._ev.shape[0]
            grow = max(short, old, 8)
            pad = np.zeros((grow,) + self._ev.shape[1:])
            self._ev = np.concatenate([self._ev, pad])
            self._pr = np.concatenate([self._pr, pad])
            self._free.extend(range(old + grow - 1, old - 1, -1))
        self.slot[need] = [self._free.pop() for _ in range(need.size)]

    def step(self, idx: np.ndarray, detected: np.ndarray, n_valid: np.ndarray,
             posterior: np.ndarray, accepted: np.ndarray, projection: np.ndarray | None,
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One valid sample of turbines ``idx``: ``(fault, confidence, size, size_sd)``.

        ``projection`` holds the rows of the evidence samples only (detected and past the
        warm-up, in the order of ``idx``); see :meth:`evidence_rows`."""
        m = idx.size
        fault = np.full(m, NONE, np.int64)
        conf = np.zeros(m)
        size = np.full(m, np.nan)
        sd = np.full(m, np.nan)
        q = idx[~detected & self.active[idx]]  # outside an episode nothing to count or end
        if q.size:
            self.undetected[q] += 1
            self.run[q], self.run_class[q] = 0, -1
            self.strong_run[q], self.strong_class[q] = 0, -1
            end = q[self.undetected[q] >= self.config.release]
            if end.size:
                self.clear(end)
        if not detected.any():
            return fault, conf, size, sd
        d = idx[detected]
        new = d[~self.active[d]]
        self.active[new] = True
        self.episodes[new] += 1
        self.undetected[d] = 0
        fault[detected] = UNKNOWN
        rows = self.evidence_rows(detected, n_valid)
        if not rows.any():
            return fault, conf, size, sd
        J = idx[rows]
        e = np.where(accepted[rows][:, None], posterior[rows], 0.0)
        p = np.nan_to_num(projection)
        self._slots(J)
        s = self.slot[J]
        full = self.count[J] == self.W
        pos = np.where(full, self.head[J], (self.head[J] + self.count[J]) % self.W)
        sums, projs = self.sum[J] + e, self.proj[J] + p
        sums[full] = sums[full] - self._ev[s[full], pos[full]]
        projs[full] = projs[full] - self._pr[s[full], pos[full]]
        self._ev[s, pos], self._pr[s, pos] = e, p
        self.sum[J], self.proj[J] = sums, projs
        self.head[J] = np.where(full, (self.head[J] + 1) % self.W, self.head[J])
        self.count[J] = np.minimum(self.count[J] + 1, self.W)
        n = self.count[J]
        score = sums / n[:, None]
        best = np.argmax(score, axis=1)
        r = np.arange(J.size)
        lead = score[r, best]
        unnamed = self.named[J] < 0
        commit = unnamed & (n >= self.config.commit_after) & (lead >= self.config.commit)
        self.named[J[commit]] = best[commit]
        if self.streaks is not None or self.strong is not None:
            post = posterior[rows]
            top = most_probable(post)
            p_top = np.where(accepted[rows], post[r, top], -1.0)
            self.run[J], self.run_class[J] = advance_streaks(
                self.run[J], self.run_class[J], p_top >= self.config.commit, top)
            # a run of 0 has class -1: every length is >= 1, so no class is named then
            if self.streaks is not None:
                run = unnamed & ~commit & (self.run[J] >= self.streaks[self.run_class[J]])
                self.named[J[run]] = self.run_class[J[run]]
                commit = commit | run
            if self.strong is not None:
                self.strong_run[J], self.strong_class[J] = advance_streaks(
                    self.strong_run[J], self.strong_class[J], p_top >= self.config.strong, top)
                run = unnamed & ~commit & (self.strong_run[J]
                                           >= self.strong[self.strong_class[J]])
                self.named[J[run]] = self.strong_class[J[run]]
                commit = commit | run
        self.changes[J[commit]] += 1
        k = self.named[J]
        out = np.flatnonzero(rows)
        pending = k < 0
        conf[out[pending]] = lead[pending]
        ok = ~pending
        if ok.any():
            c = k[ok]
            fault[out[ok]] = self.faults[c]
            conf[out[ok]] = score[r[ok], c]
            if self.gain is not None:
                est = self.gain[c] * np.maximum(projs[r[ok], c] / n[ok], 0.0)
                size[out[ok]] = est
                if self.rel_sd is not None:
                    sd[out[ok]] = self.rel_sd[c] * est
        return fault, conf, size, sd

    def evidence_rows(self, detected: np.ndarray, n_valid: np.ndarray) -> np.ndarray:
        """Which of the pushed rows add evidence: detected and past the warm-up."""
        return detected & (n_valid > self.warmup)
