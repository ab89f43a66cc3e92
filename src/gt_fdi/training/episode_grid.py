"""Many episode settings scored on the same runs for the cost of one recursion per window.

The window sums of the episode recursion depend on the window, the release and the warm-up,
never on ``min_samples`` or ``commit``: naming a class changes what is published, not the
evidence that enters the window. So :func:`record` steps the fleet's batched recursion
(:class:`gt_fdi.fleet.episodes.EpisodeArrays`) once for a window and keeps, per run and
sample, the window's state after the step; :func:`decide` then derives, for any
``min_samples`` and ``commit``, the published class of every sample and each run's highest
wrong-class score before a name (the near-miss record) in numpy. Both equal, sample by sample,
stepping the recursion with that setting (``tests/core/test_train_isolator.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gt_fdi import NONE, UNKNOWN
from gt_fdi.fleet.episodes import EpisodeArrays
from gt_fdi.isolate.direction import DirectionModel
from gt_fdi.isolate.episode import EpisodeConfig

__all__ = ["Recorded", "record", "decide"]


@dataclass
class Recorded:
    """The window's state after every sample of ``n`` runs padded to ``T`` samples."""

    lengths: list[int]  #: samples of each run
    valid: np.ndarray  #: (n, T) valid samples (stepped)
    detected: np.ndarray  #: (n, T) detected valid samples
    evidence: np.ndarray  #: (n, T) samples that added evidence (detected, past the warm-up)
    episode: np.ndarray  #: (n, T) episodes started so far (the current episode's number)
    count: np.ndarray  #: (n, T) samples in the window (0 outside an episode)
    score: np.ndarray  #: (n, T, C) window mean of the evidence (0 where ``count`` is 0)
    wrong: np.ndarray  #: (n, T, C) class c is not the truth of the sample


def record(model: DirectionModel, config: EpisodeConfig, warmup: int, valid: np.ndarray,
           detected: np.ndarray, n_valid: np.ndarray, posterior: np.ndarray,
           accepted: np.ndarray, wrong: np.ndarray, lengths: list[int]) -> Recorded:
    """Step the recursion of ``config``'s window, release and warm-up over padded runs
    (``valid``, ``detected``, ``n_valid``, ``accepted``: (n, T); ``posterior``, ``wrong``:
    (n, T, C)) and record its state; ``min_samples`` and ``commit`` play no part."""
    n, T = valid.shape
    C = len(model.faults)
    st = EpisodeArrays(replace(config, commit=1.0, min_samples=None), model, warmup, n)
    evidence = np.zeros((n, T), bool)
    episode = np.zeros((n, T), np.int64)
    count = np.zeros((n, T), np.int64)
    score = np.zeros((n, T, C))
    for k in range(T):
        st.clear(np.flatnonzero(~valid[:, k] & st.active))
        a = np.flatnonzero(valid[:, k])
        if not a.size:
            continue
        d, nv = detected[a, k], n_valid[a, k]
        rows = st.evidence_rows(d, nv)
        # the projection feeds only the size estimate, which no setting's score reads
        st.step(a, d, nv, posterior[a, k], accepted[a, k], np.zeros((int(rows.sum()), C)))
        evidence[a, k], episode[a, k], count[a, k] = rows, st.episodes[a], st.count[a]
        z = a[st.count[a] > 0]
        score[z, k] = st.sum[z] / st.count[z][:, None]
    return Recorded(list(lengths), valid.copy(), valid & detected, evidence, episode, count,
                    score, wrong)


def decide(rec: Recorded, config: EpisodeConfig,
           faults: tuple[int, ...]) -> tuple[list[np.ndarray], np.ndarray]:
    """The published class per sample of every run under ``config`` (whose window, release
    and warm-up made ``rec``), and per run the highest window score of a wrong class while
    no class was named and the window held ``min_samples`` (0 if never)."""
    n, T, C = rec.score.shape
    if not rec.score.size:  # no runs, or empty ones
        return [np.full(m, NONE, np.int64) for m in rec.lengths], np.zeros(n)
    E = rec.episode + np.arange(n)[:, None] * (int(rec.episode.max()) + 1)  # unique per run
    lead = rec.score.max(axis=2)
    best = rec.score.argmax(axis=2)
    enough = rec.count >= config.commit_after
    cand = np.flatnonzero(rec.evidence & enough & (lead >= config.commit))
    first = np.full(int(E.max()) + 1, n * T)  # flat index of each episode's name, n*T = none
    named = np.full(int(E.max()) + 1, -1)
    ep, i0 = np.unique(E.ravel()[cand], return_index=True)
    first[ep], named[ep] = cand[i0], best.ravel()[cand[i0]]
    flat = np.arange(n * T).reshape(n, T)
    after = flat >= first[E]  # a class is named at or before this sample in its episode
    out = np.where(rec.detected, UNKNOWN, NONE).astype(np.int64)
    on = rec.evidence & after
    out[on] = np.asarray(faults, np.int64)[named[E[on]]]
    pending = rec.valid & ~after & enough
    sc = np.where(rec.wrong & pending[:, :, None], rec.score, 0.0).max(axis=2)
    top = np.maximum(sc.max(axis=1), 0.0)
    return [out[i, :m] for i, m in enumerate(rec.lengths)], top
