"""Choosing the episode settings of the default isolator on validation runs (the grid).

:func:`choose_episode` scores every share of the class MLP, evidence floor, window,
``min_samples``, commit level and streak (:data:`CLASS_WEIGHTS`, :data:`MIN_NORM_QUANTILES`,
:data:`WINDOWS`, :data:`MIN_SAMPLES`, :data:`COMMITS`, :data:`STREAKS`) on the validation runs
and ranks them (:func:`rank`); with a streak chosen, :func:`class_streaks` then sets its length
class by class (docs/isolation.md, "What training chose"); :func:`score_runs` is the score of
one setting.

The grid costs one recursion per window, not per setting. The window sums of the episode
recursion depend on the window, the release and the warm-up, never on ``min_samples``,
``commit`` or ``streak``: naming a class changes what is published, not the evidence that
enters the window. So :func:`record_runs` steps the fleet's batched recursion
(:class:`gt_fdi.fleet.episodes.EpisodeArrays`) once for a window and keeps, per run and
sample, the window's state after the step and the sample's own most probable class; then
:func:`decide` derives, for any ``min_samples``, ``commit`` and ``streak``, the published
class of every sample and each run's near-miss record (the highest wrong-class score and the
longest wrong-class streak before a name) in numpy. Both equal, sample by sample,
stepping the recursion with that setting (``tests/core/test_train_isolator.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from gt_fdi import NONE, UNKNOWN
from gt_fdi.fleet.episodes import EpisodeArrays
from gt_fdi.isolate.direction import DirectionModel, Evidence, most_probable
from gt_fdi.isolate.episode import EpisodeConfig, advance_streaks
from gt_fdi.isolate.online import batch_inputs
from gt_fdi.isolate.symptoms import SymptomConfig

if TYPE_CHECKING:
    from gt_fdi.training.isolator import PreparedRun

__all__ = ["CLASS_STREAKS", "CLASS_WEIGHTS", "COMMITS", "MIN_NORM_QUANTILES", "MIN_SAMPLES",
           "NEAR_MISS_MARGIN", "NEAR_MISS_STREAK", "STREAKS", "WINDOWS", "Recorded",
           "choose_episode", "class_streaks", "decide", "longest_wrong_streaks", "published",
           "published_and_top", "rank", "record_runs", "score_published", "score_runs",
           "score_settings", "settings", "share_reason", "streak_lengths",
           "wrong_streaks_by_run"]

#: the isolator's classes, f1-f4
KNOWN = (1, 2, 3, 4)
#: candidate minimum evidence: quantiles of |v| on validation fault-free alarm samples; 0 is
#: no floor (the noise widening alone keeps weak evidence flat): the sequential detector
#: detects a fuel actuator friction while its symptom is still well under the band rule's
#: chance alarms, so a floor set from those alarms rejects the first hundreds of f4 samples
MIN_NORM_QUANTILES = (0.0, 0.5, 0.9)
#: evidence windows, in detected samples
WINDOWS = (25, 50, 100)
#: fewest detected samples before naming (None = the full window): a short wait names the
#: class sooner, and the noise-widened posterior keeps weak early evidence from committing
MIN_SAMPLES = (5, 20, 40, None)
#: commit levels: the window score a class needs to be named
COMMITS = (0.8, 0.9, 0.95)
#: a run is a near miss when, before any class is named, a wrong class's window score comes
#: within this margin of the commit level (with the window holding ``min_samples``): the
#: setting named the right class there, but a little more noise would have named a wrong one
NEAR_MISS_MARGIN = 0.2
#: streaks tried (None: off): detected samples in a row, each accepted for one class at the
#: commit level or more, that name the class at once (:class:`EpisodeConfig`)
STREAKS = (None, 5, 10, 15, 20)
#: a run is also a near miss when, before any class is named, a wrong class's streak reaches
#: this share of the streak length
NEAR_MISS_STREAK = 0.5
#: per-class streak lengths tried once the grid has chosen a streak: false alarms and other
#: faults lean to some classes and never to others, so one length for all is set by the
#: class they lean to most (:func:`class_streaks`)
CLASS_STREAKS = (3, 5, 8, 10, 12, 15, 20)
#: shares of the class MLP in the class probabilities tried with the episode settings: the
#: signature directions alone (0), the hybrid's mean of both (0.5), the MLP alone (1)
CLASS_WEIGHTS = (0.0, 0.5, 1.0)


def off_length(window: int) -> int:
    """The per-class streak length that stands for the streak off (:func:`class_streaks`):
    twice the window, which names nothing the window would not."""
    return 2 * window


def streak_words(lengths: Sequence[int], window: int) -> list[str]:
    """Per-class streak lengths in words: a length of :func:`off_length` or more is "off"."""
    return ["off" if k >= off_length(window) else str(k) for k in lengths]


@dataclass
class Recorded:
    """The window's state after every sample of ``n`` runs padded to ``T`` samples."""

    lengths: list[int]  #: samples of each run
    #: the window, release and warm-up setting (``EpisodeConfig.warmup``) it was recorded with
    recursion: tuple[int, int, int | None]
    valid: np.ndarray  #: (n, T) valid samples (stepped)
    detected: np.ndarray  #: (n, T) detected valid samples
    evidence: np.ndarray  #: (n, T) samples that added evidence (detected, past the warm-up)
    episode: np.ndarray  #: (n, T) episodes started so far (the current episode's number)
    count: np.ndarray  #: (n, T) samples in the window (0 outside an episode)
    score: np.ndarray  #: (n, T, C) window mean of the evidence (0 where ``count`` is 0)
    wrong: np.ndarray  #: (n, T, C) class c is not the truth of the sample
    accepted: np.ndarray  #: (n, T) the model accepted the sample
    top: np.ndarray  #: (n, T) index of the sample's most probable class
    top_p: np.ndarray  #: (n, T) its probability
    _runs: dict[float, np.ndarray] = field(default_factory=dict, repr=False)

    def wrong_top(self) -> np.ndarray:
        """(n, T) the sample's most probable class is not its truth."""
        return np.take_along_axis(self.wrong, self.top[:, :, None], axis=2)[:, :, 0]

    def runs(self, commit: float) -> np.ndarray:
        """(n, T) streak length at every sample for the commit level ``commit`` (computed
        once per level: every ``min_samples`` and ``streak`` of the grid shares it)."""
        if commit not in self._runs:
            sure = self.evidence & self.accepted & (self.top_p >= commit)
            self._runs[commit] = streak_lengths(sure, self.top)
        return self._runs[commit]


def _record_arrays(model: DirectionModel, config: EpisodeConfig, warmup: int,
                   valid: np.ndarray, detected: np.ndarray, n_valid: np.ndarray,
                   posterior: np.ndarray, accepted: np.ndarray, wrong: np.ndarray,
                   lengths: list[int]) -> Recorded:
    """Step the recursion of ``config``'s window, release and warm-up over padded runs
    (``valid``, ``detected``, ``n_valid``, ``accepted``: (n, T); ``posterior``, ``wrong``:
    (n, T, C)) and record its state; ``min_samples`` and ``commit`` play no part."""
    n, T = valid.shape
    C = len(model.faults)
    # the window alone: no class is named (commit 1.0 and no streak: only the sums matter)
    st = EpisodeArrays(replace(config, commit=1.0, min_samples=None, streak=None, strong=None,
                               strong_streak=None), model, warmup, n)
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
    top = most_probable(posterior)
    top_p = np.take_along_axis(posterior, top[:, :, None], axis=2)[:, :, 0]
    return Recorded(list(lengths), _recursion(config), valid.copy(),
                    valid & detected, evidence, episode, count, score, wrong,
                    accepted & valid, top, np.nan_to_num(top_p, nan=0.0))


def _recursion(config: EpisodeConfig) -> tuple[int, int, int | None]:
    return config.window, config.release, config.warmup


def streak_lengths(sure: np.ndarray, top: np.ndarray) -> np.ndarray:
    """Per sample, the length of the run of consecutive ``sure`` samples of the same ``top``
    class ending there (0 where not ``sure``); ``sure``, ``top``: (n, T)."""
    n, T = sure.shape
    out = np.zeros((n, T), np.int64)
    run, cls = np.zeros(n, np.int64), np.full(n, -1, np.int64)
    for k in range(T):
        run, cls = advance_streaks(run, cls, sure[:, k], top[:, k])
        out[:, k] = run
    return out


def decide(rec: Recorded, config: EpisodeConfig, faults: tuple[int, ...]
           ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """The published class per sample of every run under ``config`` (whose window, release
    and warm-up made ``rec``), and per run the highest window score of a wrong class while
    no class was named and the window held ``min_samples`` (0 if never) and the longest
    streak of a wrong class while no class was named, as a share of that class's streak
    length (the larger of the streak's and the strong streak's; 0 if never, or both off)."""
    if _recursion(config) != rec.recursion:
        raise ValueError("the record is of window, release, warm-up "
                         f"{rec.recursion}; config has {_recursion(config)}")
    n, T, C = rec.score.shape
    if not rec.score.size:  # no runs, or empty ones
        return [np.full(m, NONE, np.int64) for m in rec.lengths], np.zeros(n), np.zeros(n)
    E = rec.episode + np.arange(n)[:, None] * (int(rec.episode.max()) + 1)  # unique per run
    lead = rec.score.max(axis=2)
    best = rec.score.argmax(axis=2)
    enough = rec.count >= config.commit_after
    by_window = rec.evidence & enough & (lead >= config.commit)
    by_run = np.zeros((n, T), bool)
    shares = []  # per streak kind, each sample's streak as a share of its class's length
    for level, lengths in ((config.commit, config.streaks(C)),
                           (config.strong, config.strong_streaks(C))):
        if lengths is not None:
            need = lengths[rec.top]  # the length for the class the sample's streak is of
            share = rec.runs(level) / need
            by_run |= share >= 1.0
            shares.append(share)
    cand = np.flatnonzero(by_window | by_run)
    cls = np.where(by_window, best, rec.top)  # the window's class first on the same sample
    first = np.full(int(E.max()) + 1, n * T)  # flat index of each episode's name, n*T = none
    named = np.full(int(E.max()) + 1, -1)
    ep, i0 = np.unique(E.ravel()[cand], return_index=True)
    first[ep], named[ep] = cand[i0], cls.ravel()[cand[i0]]
    flat = np.arange(n * T).reshape(n, T)
    after = flat >= first[E]  # a class is named at or before this sample in its episode
    out = np.where(rec.detected, UNKNOWN, NONE).astype(np.int64)
    on = rec.evidence & after
    out[on] = np.asarray(faults, np.int64)[named[E[on]]]
    pending = rec.valid & ~after & enough
    sc = np.where(rec.wrong & pending[:, :, None], rec.score, 0.0).max(axis=2)
    top = np.maximum(sc.max(axis=1), 0.0)
    wrong_share = np.zeros(n)
    for share in shares:
        wrong_share = np.maximum(wrong_share, np.where(
            rec.valid & ~after & rec.wrong_top(), share, 0.0).max(axis=1))
    return [out[i, :m] for i, m in enumerate(rec.lengths)], top, wrong_share


def published(model: DirectionModel, runs: Sequence[PreparedRun], config: EpisodeConfig,
              evidence: Sequence[Evidence] | None = None) -> list[np.ndarray]:
    """The published class per sample of every run, all runs stepped together through the
    fleet's batched episode recursion (equal, sample by sample, to
    :func:`gt_fdi.isolate.episode.isolate_episodes` on each run). ``evidence``: the model's
    evidence per run, if already computed."""
    return published_and_top(model, runs, config, evidence)[0]


def published_and_top(model: DirectionModel, runs: Sequence[PreparedRun],
                      config: EpisodeConfig, evidence: Sequence[Evidence] | None = None
                      ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """:func:`published`, and per run the highest window score a wrong class (any class but
    the sample's truth) reached while no class was named yet (0 if none) and the longest
    streak of a wrong class then, as a share of its class's streak length."""
    return decide(record_runs(model, runs, config, evidence), config, model.faults)


def record_runs(model: DirectionModel, runs: Sequence[PreparedRun], config: EpisodeConfig,
                evidence: Sequence[Evidence] | None = None) -> Recorded:
    """The episode recursion of ``config``'s window over prepared runs, recorded for
    :func:`decide` (every ``min_samples`` and ``commit``)."""
    scfg = model.symptom_config or SymptomConfig()
    n, T = len(runs), max((len(r.residual) for r in runs), default=0)
    C = len(model.faults)
    valid = np.zeros((n, T), bool)
    det = np.zeros((n, T), bool)
    count = np.zeros((n, T), np.int64)
    post = np.zeros((n, T, C))
    acc = np.zeros((n, T), bool)
    wrong = np.ones((n, T, C), bool)  # class c is not the truth of run i at sample k
    faults = np.asarray(model.faults)
    for i, r in enumerate(runs):
        # once a run's faults overlap (truth UNKNOWN) a name of either of its f1-f4 is right
        pair = (r.truth == UNKNOWN)[:, None] & np.isin(faults, r.presets)[None, :]
        wrong[i, :len(r.truth)] = (r.truth[:, None] != faults[None, :]) & ~pair
        R, ready = r.isolator_input(model.channels)
        _, d, v, c = batch_inputs(R, r.detected, ready)
        ev = model.evaluate(r.symptoms) if evidence is None else evidence[i]
        N = len(d)
        valid[i, :N], det[i, :N], count[i, :N], acc[i, :N] = v, d, c, ev.accepted
        post[i, :N] = ev.posterior
    return _record_arrays(model, config, config.warmup_samples(scfg), valid, det, count, post,
                          acc, wrong, [len(r.residual) for r in runs])


def score_runs(model: DirectionModel, runs: Sequence[PreparedRun], config: EpisodeConfig,
               evidence: Sequence[Evidence] | None = None) -> dict[str, Any]:
    """Episode decisions on prepared runs: per-run final class, confident false alarms,
    accuracy per validation suite and class (UNKNOWN counts as not right)."""
    return score_published(runs, *published_and_top(model, runs, config, evidence), config)


def score_published(runs: Sequence[PreparedRun], faults: list[np.ndarray], top: np.ndarray,
                    wrong_share: np.ndarray, config: EpisodeConfig) -> dict[str, Any]:
    """:func:`score_runs` on the published classes and near-miss record (``top``,
    ``wrong_share``, see :func:`decide`) of ``runs``."""
    per_run = []
    fa_named = fa_samples = 0
    acc: dict[str, dict[int, list[int]]] = {}
    for r, fault, t, w in zip(runs, faults, top, wrong_share, strict=True):
        f = r.code
        detected = r.detected & r.ready
        pre = r.truth == NONE
        fa = pre & detected
        fa_samples += int(fa.sum())
        fa_named += int((np.isin(fault, KNOWN) & fa).sum())
        post = (r.truth != NONE) & detected
        named = fault[np.isin(fault, KNOWN)]
        if f in KNOWN and post.any():
            a = acc.setdefault(r.run.scenario.suite, {}).setdefault(f, [0, 0])
            a[0] += int((post & (fault == f)).sum())
            a[1] += int(post.sum())
        per_run.append({"run": r.run.name, "fault": f, "detected": bool(post.any()),
                        "final": int(named[-1]) if named.size else UNKNOWN,
                        "named_right": int((post & (fault == f)).sum()),
                        "named_wrong": int((post & (fault != f) & (fault != UNKNOWN)).sum()),
                        "present_detected": int(post.sum()),
                        "wrong_score": round(float(t), 4),
                        "wrong_streak_share": round(float(w), 4)})
    faulty = [p for p in per_run if p["fault"] != NONE and p["detected"]]
    suite_acc = {s: float(np.mean([v[0] / v[1] for v in a.values()])) for s, a in acc.items()}
    near = [p["run"] for p in per_run
            if p["final"] in (UNKNOWN, p["fault"]) and _near_miss(p, config)]
    return {"runs": per_run,
            "final_right": sum(p["final"] == p["fault"] for p in faulty),
            "final_wrong": sum(p["final"] not in (p["fault"], UNKNOWN) for p in faulty),
            "detected_runs": len(faulty),
            "named_wrong": sum(p["named_wrong"] for p in faulty),
            "named_right": sum(p["named_right"] for p in faulty),
            "false_alarm_samples": fa_samples, "false_alarm_named": fa_named,
            "near_misses": len(near), "near_miss_runs": near,
            "suite_accuracy": suite_acc,
            "worst_suite_accuracy": min(suite_acc.values()) if suite_acc else 0.0}



def _near_miss(run: dict[str, Any], config: EpisodeConfig) -> bool:
    """A wrong class came close to being named: its window score within
    :data:`NEAR_MISS_MARGIN` of the commit level, or its streak at :data:`NEAR_MISS_STREAK` of
    its streak length."""
    streaks = config.streak is not None or config.strong is not None
    return (run["wrong_score"] >= config.commit - NEAR_MISS_MARGIN
            or (streaks and run["wrong_streak_share"] >= NEAR_MISS_STREAK))


def _row(s: dict[str, Any], fa: dict[str, Any]) -> dict[str, Any]:
    """The figures of a setting the grid ranks, from its scores on the validation runs
    (``s``) and the stand-in alarms (``fa``)."""
    return {**{k: s[k] for k in ("final_right", "final_wrong", "detected_runs", "named_wrong",
                                 "named_right", "false_alarm_named", "suite_accuracy",
                                 "worst_suite_accuracy")},
            "near_misses": s["near_misses"] + fa["near_misses"],
            "stand_in_alarm_named": fa["false_alarm_named"],
            "stand_in_alarm_samples": fa["false_alarm_samples"]}


def rank(r: dict[str, Any]) -> tuple:
    """The grid's order of settings (smaller is better; see :func:`choose_episode`)."""
    return (r["final_wrong"] + r["false_alarm_named"] + r["stand_in_alarm_named"]
            + r.get("pairs_named_wrong", 0),
            r["detected_runs"] - r["final_right"], r["near_misses"],
            -r["worst_suite_accuracy"])


def pairs_named_wrong(runs: Sequence[PreparedRun], published: Sequence[np.ndarray],
                      faults: Sequence[int]) -> int:
    """How many two-fault runs were ever published as a class that is wrong where it was
    published: not the sample's one fault, nor, once the faults overlap, one of the run's
    f1-f4 (the truth :func:`record_runs` scores with)."""
    n = 0
    for r, out in zip(runs, published, strict=True):
        t = r.truth[:len(out)]
        right = (out == t) | ((t == UNKNOWN) & np.isin(out, r.presets))
        n += bool((np.isin(out, faults) & ~right).any())
    return n


def longest_wrong_streaks(rec: Recorded, commit: float) -> np.ndarray:
    """Per class, the longest streak at ``commit`` that any run of ``rec`` builds for the
    class on samples whose truth is another class (anywhere in the run, named or not)."""
    return wrong_streaks_by_run(rec, commit).max(axis=0, initial=0)


def wrong_streaks_by_run(rec: Recorded, commit: float,
                         where: np.ndarray | None = None) -> np.ndarray:
    """(runs, classes): :func:`longest_wrong_streaks` run by run, on the samples ``where``
    ((runs, samples); None: every sample)."""
    held = rec.wrong_top() & rec.valid
    held = np.where(held if where is None else held & where, rec.runs(commit), 0)
    C = rec.score.shape[2]
    return np.stack([np.where(rec.top == c, held, 0).max(axis=1, initial=0)
                     for c in range(C)], axis=1).astype(np.int64)


def class_streaks(model: DirectionModel, validation: Sequence[PreparedRun],
                  stand_in: Sequence[PreparedRun], ev: Sequence[Evidence],
                  ef: Sequence[Evidence], config: EpisodeConfig,
                  alarms: Sequence[PreparedRun] = (), ea: Sequence[Evidence] = (),
                  lengths: Sequence[int] | None = None, passes: int = 4,
                  strong: float | None = None, pairs: Sequence[PreparedRun] = (),
                  ep: Sequence[Evidence] = ()) -> dict[str, Any]:
    """One streak length per class, from ``config``'s single length, on validation runs
    (with ``strong``, the strong streak's at that level: below).

    With the streak off in ``config`` every class starts from twice the window's length,
    which names nothing the window would not (a streak as long as the window fills it with
    samples at the commit level) and counts no near miss it would not (half of it is a
    wrong streak as long as the window), so a class kept there is named by the window
    alone.
    A class may take any longer length of ``lengths`` (default :data:`CLASS_STREAKS`; not
    the strong streak, below), and one shorter than the grid's only if that is more than
    ``1 / NEAR_MISS_STREAK`` times the longest streak any validation run builds for it as
    the wrong class (:func:`longest_wrong_streaks` over ``validation``, ``stand_in``,
    ``alarms``, the detector's false alarms at looser budgets, and ``pairs``, validation
    two-fault runs, where a class outside the run's pair is the wrong one, with evidence
    ``ev``, ``ef``, ``ea``, ``ep``): a margin for the runs not seen. Among those, class by
    class with the others held, the length :func:`rank` puts first (the alarms are not
    ranked, only the margin uses them; a pair run ever published as a class outside its
    pair, :func:`pairs_named_wrong`, counts as a wrong final class), over the classes again
    until a pass changes nothing (at most ``passes``); a tie keeps the current length.
    Returns the longest wrong streaks (over all and by kind of run), the lengths allowed and
    chosen per class (in ``model.faults`` order) and every setting tried with its figures.

    With ``strong`` (a probability level above ``config.commit``) the same is done for the
    strong streak at that level, ``config``'s streak held: every class starts from its
    streak's length (a strong streak no shorter never names first, since every strong
    streak is a streak too) and the margin is over the wrong-class streaks at ``strong``."""
    lengths = CLASS_STREAKS if lengths is None else tuple(lengths)
    C = len(model.faults)
    start = ([off_length(config.window)] * C if config.streak is None
             else [int(k) for k in config.streaks(C)])
    level, key = (config.commit, "streak") if strong is None else (strong, "strong_streak")
    recs = {name: record_runs(model, runs, EpisodeConfig(window=config.window), e)
            for name, runs, e in (("validation", validation, ev), ("stand_in", stand_in, ef),
                                  ("alarms", alarms, ea), ("pairs", pairs, ep)) if runs}
    by = {name: longest_wrong_streaks(r, level) for name, r in recs.items()}
    longest = np.max(list(by.values()), axis=0)
    allowed = [sorted({start[c]} | {k for k in lengths if longest[c] < NEAR_MISS_STREAK * k
                                    and k < start[c]}
                      # a longer strong streak never names first: only the streak lengthens
                      | {k for k in lengths if k > start[c] and strong is None})
               for c in range(C)]
    seen: dict[tuple[int, ...], dict[str, Any]] = {}

    def score(ks: tuple[int, ...]) -> dict[str, Any]:
        if ks not in seen:
            cfg = (replace(config, streak=ks) if strong is None
                   else replace(config, strong=strong, strong_streak=ks))
            seen[ks] = {key: list(ks), **_row(
                score_published(validation, *decide(recs["validation"], cfg, model.faults),
                                cfg),
                score_published(stand_in, *decide(recs["stand_in"], cfg, model.faults), cfg))}
            if pairs:
                seen[ks]["pairs_named_wrong"] = pairs_named_wrong(
                    pairs, decide(recs["pairs"], cfg, model.faults)[0], model.faults)
        return seen[ks]

    current = list(start)
    score(tuple(current))
    for _ in range(passes):
        moved = False
        for c in range(C):
            here = tuple(current)
            best = min(allowed[c], key=lambda k: (
                rank(score(here[:c] + (k,) + here[c + 1:])), k != current[c]))
            moved |= best != current[c]
            current[c] = best
        if not moved:
            break
    return {"lengths": list(lengths), "start": start,
            "longest_wrong": [int(n) for n in longest],
            "longest_wrong_by": {k: [int(n) for n in v] for k, v in by.items()},
            "pair_runs": len(pairs),
            "allowed": allowed,
            "chosen": current, "tried": list(seen.values())}


def _floored(model: DirectionModel, evidence: Sequence[Evidence]) -> list[Evidence]:
    """The same evidence with the acceptance of ``model``'s current reject levels and sample
    checks (the acceptance :meth:`DirectionModel.evaluate` would give now)."""
    return [replace(e, accepted=model.accepts(e.norm, e.distance)
                    & ~model.checks_reject(e.posterior, e.share, e.corr)) for e in evidence]


def settings() -> list[EpisodeConfig]:
    """The grid's episode settings, window by window (``min_samples`` below the window)."""
    return [EpisodeConfig(window=w, commit=c, min_samples=m, streak=k) for w in WINDOWS
            for m in MIN_SAMPLES if m is None or m < w for c in COMMITS for k in STREAKS]


def score_settings(model: DirectionModel, validation: Sequence[PreparedRun],
                   stand_in: Sequence[PreparedRun], ev: Sequence[Evidence],
                   ef: Sequence[Evidence]) -> Iterator[tuple[EpisodeConfig, dict, dict]]:
    """Every setting of :func:`settings` with its :func:`score_runs` on the validation runs
    and on the stand-in alarms (evidence ``ev``, ``ef``), one recursion per window."""
    rec_v = rec_f = None
    for cfg in settings():
        if rec_v is None or rec_v.recursion[0] != cfg.window:
            rec_v = record_runs(model, validation, EpisodeConfig(window=cfg.window), ev)
            rec_f = record_runs(model, stand_in, EpisodeConfig(window=cfg.window), ef)
        yield (cfg, score_published(validation, *decide(rec_v, cfg, model.faults), cfg),
               score_published(stand_in, *decide(rec_f, cfg, model.faults), cfg))


def choose_episode(model: DirectionModel, validation: Sequence[PreparedRun],
                   free_norm: np.ndarray, stand_in: Sequence[PreparedRun] = (),
                   class_weights: Sequence[float] = (0.0,),
                   alarms: Sequence[PreparedRun] = (),
                   pairs: Sequence[PreparedRun] = ()) -> dict[str, Any]:
    """Share of the class MLP, minimum evidence and episode settings from the grid, on
    validation runs only: the fewest wrong final classes (an unknown fault ending on f1-f4
    is wrong) plus false-alarm samples named (the detector's and the band rule's chance
    alarms ``stand_in``), then the most runs ending right, then the fewest near misses (runs
    where a wrong class came within :data:`NEAR_MISS_MARGIN` of the commit level, or its
    streak to :data:`NEAR_MISS_STREAK` of the streak length, before a name), then the highest
    accuracy of the worst validation suite (the mean of its per-class accuracies), so that
    the choice holds on each suite, not on their sum. ``free_norm``: evidence lengths of
    fault-free alarm samples; ``class_weights``: shares of the MLP tried (0 = the signature
    directions alone; a weight above 0 needs ``model.class_model``). For the best row of
    each share, :func:`class_streaks` then sets one length per class from its streak (from
    twice the window's length when it has none), with the margin it keeps from the streaks of
    ``alarms`` (the detector's false alarms at looser budgets on the fault-free validation
    runs) and ``pairs`` (validation two-fault runs) too, and the share whose per-class
    lengths the same order puts first is chosen (``class_streaks_by_weight``; a tie keeps the
    lower share); ``chosen["streak"]`` is the list, in ``model.faults`` order, and
    ``class_streaks`` records what it tried; in that refinement a two-fault run ever
    published as a class outside its pair counts as a wrong final class too.
    Sets the chosen ``min_norm`` and ``class_weight`` on ``model``."""
    rows = []
    for a in class_weights:
        model.class_weight = float(a)
        evaluate = _shared_evaluation(model)  # the stand-ins are fault-free validation runs
        ev_val = [evaluate(r.symptoms) for r in validation]
        ev_fa = [evaluate(r.symptoms) for r in stand_in]
        for q in MIN_NORM_QUANTILES:
            model.min_norm = float(np.quantile(free_norm, q)) if q > 0 else 0.0
            ev, ef = _floored(model, ev_val), _floored(model, ev_fa)
            for cfg, s, fa in score_settings(model, validation, stand_in, ev, ef):
                rows.append({"class_weight": float(a), "min_norm_quantile": q,
                             "min_norm": model.min_norm, "window": cfg.window,
                             "min_samples": cfg.min_samples, "commit": cfg.commit,
                             "streak": cfg.streak, **_row(s, fa)})

    per_weight = {f"{a:g}": min((r for r in rows if r["class_weight"] == a), key=rank)
                  for a in class_weights}
    refined = {a: _per_class(model, r, validation, stand_in, alarms, pairs)
               for a, r in per_weight.items()}
    a = min(refined, key=lambda a: rank(refined[a][1]))  # a tie keeps the lower share
    best, (per_class, _) = per_weight[a], refined[a]
    model.min_norm, model.class_weight = best["min_norm"], best["class_weight"]
    chosen = {k: best[k] for k in ("window", "commit", "min_samples")}
    chosen["streak"] = list(per_class["chosen"])
    return {"grid": rows, "chosen": chosen, "class_streaks": per_class,
            "class_streaks_by_weight": {w: {"chosen": p["chosen"], **{k: r[k] for k in (
                "final_wrong", "false_alarm_named", "stand_in_alarm_named", "final_right",
                "detected_runs", "near_misses", "worst_suite_accuracy", "pairs_named_wrong")
                if k in r}}
                for w, (p, r) in refined.items()},
            "min_norm_quantile": best["min_norm_quantile"],
            "class_weight": best["class_weight"],
            "best_per_class_weight": {a: {k: r[k] for k in (
                "min_norm_quantile", "window", "commit", "min_samples", "streak", "final_right",
                "final_wrong", "detected_runs", "false_alarm_named", "stand_in_alarm_named",
                "near_misses", "suite_accuracy", "worst_suite_accuracy")}
                for a, r in per_weight.items()}}


def _shared_evaluation(model: DirectionModel) -> Callable[[np.ndarray], Evidence]:
    """``model.evaluate`` that evaluates each symptom array once: runs made from one run with
    another detection (``dataclasses.replace``) share its symptoms. The evidence floor is
    applied afterwards (:func:`_floored`), so one evaluation serves every floor; the share of
    the MLP is not, so make one per share."""
    seen: dict[int, Evidence] = {}

    def evaluate(S: np.ndarray) -> Evidence:
        if id(S) not in seen:
            seen[id(S)] = model.evaluate(S)
        return seen[id(S)]
    return evaluate


def _per_class(model: DirectionModel, best: dict[str, Any], validation: Sequence[PreparedRun],
               stand_in: Sequence[PreparedRun], alarms: Sequence[PreparedRun],
               pairs: Sequence[PreparedRun] = ()) -> tuple[dict[str, Any], dict[str, Any]]:
    """:func:`class_streaks` from one grid row (its share of the MLP and evidence floor set
    on ``model``): the record and the figures of the lengths it chose."""
    model.min_norm, model.class_weight = best["min_norm"], best["class_weight"]
    evaluate = _shared_evaluation(model)  # the alarm runs of each budget share their symptoms
    ev, ef, ea, ep = (_floored(model, [evaluate(r.symptoms) for r in runs])
                      for runs in (validation, stand_in, alarms, pairs))
    cfg = EpisodeConfig(**{k: best[k] for k in ("window", "commit", "min_samples", "streak")})
    per = class_streaks(model, validation, stand_in, ev, ef, cfg, alarms, ea, pairs=pairs,
                        ep=ep)
    return per, next(r for r in per["tried"] if r["streak"] == per["chosen"])


def share_reason(best: dict[str, dict[str, Any]], chosen: float) -> str:
    """Why the chosen share of the MLP won, from the best grid row of each share."""
    def say(a: str) -> str:
        r = best[a]
        return (f"class weight {a}: {r['final_wrong']} wrong final classes, "
                f"{r['false_alarm_named'] + r['stand_in_alarm_named']} false-alarm samples "
                f"named, {r['detected_runs'] - r['final_right']} detected runs not ending "
                f"right, worse-suite accuracy {100 * r['worst_suite_accuracy']:.2f} %")
    return (f"chosen class weight {chosen:g} by the episode rule on validation runs; best "
            "setting per weight: " + "; ".join(say(a) for a in best))
