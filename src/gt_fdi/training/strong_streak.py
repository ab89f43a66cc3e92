"""The strong streak's level and per-class lengths, chosen on validation runs.

The streak (:func:`gt_fdi.training.episode_grid.class_streaks`) names a class after a run of
samples accepted for it at the commit level; its length keeps a margin over the longest such
run any validation run builds for the class while it is the wrong class. Those wrong-class
leans are mostly of middling confidence, while a fault's own evidence is soon far surer, so
at a higher level the same margin allows a shorter run: the strong streak
(:class:`gt_fdi.isolate.episode.EpisodeConfig`, ``strong`` and ``strong_streak``).

:func:`choose_strong` tries each level of :data:`STRONG_LEVELS` with the chosen episode
settings held: ``class_streaks`` at that level sets one strong length per class (the same
margin, now over the wrong-class streaks at that level, of the validation runs, the band
rule's chance alarms and the detector's false alarms at looser budgets), and the level whose
lengths :func:`gt_fdi.training.episode_grid.rank` puts first is kept (a tie keeps the higher
level). A class whose strong length is its streak's gains nothing from the strong streak;
when that is every class at every level, the strong streak stays off.

``gt-fdi train`` does not call it: set before the validation two-fault runs were among the
runs its margin is over, the strong streak ended an abrupt f1 test run on f3 (no validation
run leaned to f3 at its level, so the margin, twice the longest seen, was none), and taking
it up after that would be choosing on test runs. ``bench/episode_levers.py`` records it and
``bench/bench_isolation.py`` scores it (docs/isolation.md, "What the waits protect").
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from gt_fdi.isolate.direction import DirectionModel
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.training.episode_grid import class_streaks, rank

if TYPE_CHECKING:
    from gt_fdi.training.isolator import PreparedRun

__all__ = ["STRONG_LEVELS", "choose_strong", "strong_words"]

#: probability levels of the strong streak tried, highest first (a tie keeps the higher)
STRONG_LEVELS = (0.998, 0.995, 0.99)


def choose_strong(model: DirectionModel, validation: Sequence[PreparedRun],
                  stand_in: Sequence[PreparedRun], alarms: Sequence[PreparedRun],
                  config: EpisodeConfig, levels: Sequence[float] = STRONG_LEVELS,
                  pairs: Sequence[PreparedRun] = ()) -> dict[str, Any]:
    """The strong streak for ``config`` (the episode settings chosen, streak lengths
    included), on validation runs only: ``{"chosen": {"strong": level, "strong_streak":
    lengths} or {"strong": None, "strong_streak": None}, "levels": {level: record}}``, each
    record :func:`class_streaks`'s at that level (its margin over ``pairs`` too, validation
    two-fault runs). ``model`` carries its chosen reject levels; ``levels`` above
    ``config.commit``."""
    ev, ef, ea, ep = ([model.evaluate(r.symptoms) for r in runs]
                      for runs in (validation, stand_in, alarms, pairs))
    records, best, best_rank, base = {}, None, None, None
    for level in levels:
        per = class_streaks(model, validation, stand_in, ev, ef, config, alarms, ea,
                            strong=float(level), pairs=pairs, ep=ep)
        tried = {tuple(r["strong_streak"]): r for r in per["tried"]}
        row = tried[tuple(per["chosen"])]
        base = base or tried[tuple(per["start"])]  # every class at its streak: none
        records[f"{level:g}"] = {**per, "figures": row}
        if per["chosen"] != per["start"] and (best_rank is None or rank(row) < best_rank):
            best, best_rank = (float(level), list(per["chosen"])), rank(row)
    chosen = ({"strong": None, "strong_streak": None} if best is None
              else {"strong": best[0], "strong_streak": best[1]})
    return {"levels_tried": [float(v) for v in levels], "chosen": chosen,
            "without": base, "levels": records}


def strong_words(lengths: Sequence[int], streak: Sequence[int]) -> list[str]:
    """Per-class strong streak lengths in words: "off" where not shorter than the class's
    streak (such a strong streak never names first)."""
    return ["off" if k >= s else str(k) for k, s in zip(lengths, streak, strict=True)]
