"""The isolator of a fleet, built the way ``fdi_classifier_node`` builds its own.

:class:`IsolatorModel` holds the loaded models and the decision settings of one isolator kind
(``default``: the shipped direction model -- class probabilities from the signature
directions, mixed with the class MLP's by the share chosen on validation -- with one decision
per episode; ``direction``: the same model with the signature directions alone and the episode
settings chosen for them; ``paper``: the paper's coded MLP with a majority vote).
:meth:`IsolatorModel.single` gives a fresh single-turbine isolator, the unit every fleet
isolator must equal turbine by turbine.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gt_fdi.isolate import Isolator, IsolatorConfig, load_classifier
from gt_fdi.isolate.direction import DirectionModel, load_direction_model
from gt_fdi.isolate.episode import DirectionIsolator, EpisodeConfig
from gt_fdi.isolate.symptoms import SymptomConfig
from gt_fdi.paths import models_dir

__all__ = ["ISOLATORS", "IsolatorModel", "direction_settings", "load_isolator_model", "preset"]

ISOLATORS = ("default", "direction", "paper")
CLASSIFIER_FILE = "classifier.json"
ISOLATOR_FILE = "isolator.json"


@dataclass(frozen=True)
class IsolatorModel:
    """One isolator kind with its models and settings.

    Attributes:
        kind: ``"default"``, ``"direction"`` or ``"paper"``.
        direction: the direction model (``isolator.json``), used by ``default`` and
            ``direction``.
        episode: its episode settings.
        classifier: the paper's classifier (``classifier.json``), used by ``paper``.
        paper: the paper isolator's settings.
    """

    kind: str
    direction: DirectionModel | None = None
    episode: EpisodeConfig | None = None
    classifier: Any = None
    paper: IsolatorConfig | None = None

    def __post_init__(self) -> None:
        if self.kind not in ISOLATORS:
            raise ValueError(f"unknown isolator {self.kind!r}; expected one of {ISOLATORS}")
        if self.kind != "paper" and (self.direction is None or self.episode is None):
            raise ValueError(f"the {self.kind} isolator needs a direction model and episode "
                             "settings")
        if self.kind == "paper" and (self.classifier is None or self.paper is None):
            raise ValueError("the paper isolator needs a classifier and its settings")

    def single(self) -> Isolator | DirectionIsolator:
        """A fresh single-turbine isolator."""
        if self.kind == "paper":
            return Isolator.from_classifier(self.classifier, self.paper)
        return DirectionIsolator(self.direction, self.episode)

    @property
    def width(self) -> int:
        """Length of ``Decision.output``."""
        if self.kind == "paper":
            return int(self.classifier.n_out)
        return len(self.direction.faults)

    @property
    def units(self) -> dict[int, str]:
        """Size unit per fault code (only the default isolator estimates sizes)."""
        if self.kind == "paper":
            return {}
        return {int(f): self.direction.unit(f) for f in self.direction.faults}

    @property
    def evidence(self) -> int:
        """Detected samples after which an UNKNOWN answer is final rather than pending: the
        symptom warm-up plus the evidence window (default) or the vote window (paper)."""
        if self.kind == "paper":
            scfg = self.classifier.symptom_config or SymptomConfig()
            return self.paper.warmup_samples(scfg) + self.paper.vote_window
        scfg = self.direction.symptom_config or SymptomConfig()
        return self.episode.warmup_samples(scfg) + self.episode.window


def load_isolator_model(model_dir: str | Path | None = None, isolator: str = "default", *,
                        window: int = 0, commit: float = 0.0, streak: int = 0,
                        vote_window: int = 15, release: int = 25) -> IsolatorModel:
    """Load the isolator like the classifier node with the same parameters (``window`` /
    ``commit`` / ``streak`` 0: the values chosen on validation and stored in
    ``isolator.json``; ``streak`` -1: no naming by a streak).

    Raises:
        ModelFileError: a model file is missing or damaged.
        ValueError: unknown isolator or a setting out of range.
    """
    if isolator not in ISOLATORS:
        raise ValueError(f"unknown isolator {isolator!r}; expected one of {ISOLATORS}")
    path = Path(model_dir or models_dir()) / CLASSIFIER_FILE
    if isolator == "paper":
        classifier, _ = load_classifier(path)
        return IsolatorModel("paper", classifier=classifier,
                             paper=IsolatorConfig(vote_window=vote_window, release=release))
    direction, meta = load_direction_model(path.with_name(ISOLATOR_FILE))
    direction, ep = direction_settings(direction, meta, isolator, window=window, commit=commit,
                                       streak=streak, release=release)
    return IsolatorModel(isolator, direction=direction, episode=ep)


def direction_settings(model: DirectionModel, meta: dict[str, Any], isolator: str, *,
                       window: int = 0, commit: float = 0.0, streak: int = 0,
                       release: int = 25) -> tuple[DirectionModel, EpisodeConfig]:
    """The direction model of ``isolator`` (``"default"`` or ``"direction"``, see
    :func:`preset`) and its episode settings (``window`` / ``commit`` / ``streak`` 0: the
    values chosen on validation; ``streak`` -1: off, and a strong streak the file may carry
    with it).

    Raises:
        ValueError: a setting out of range, or ``commit`` at or above the level of a strong
            streak the file carries.
    """
    model, chosen = preset(model, meta, isolator)
    window = window or int(chosen.get("window", 50))
    least = chosen.get("min_samples")  # None: the full window
    commit = commit or float(chosen.get("commit", 0.9))
    # none in the shipped file (docs/isolation.md, "What the waits protect")
    strong, lengths = chosen.get("strong"), chosen.get("strong_streak")
    if streak == 0:
        streak = chosen.get("streak")  # None (or absent, an older file): off
    elif streak < 0:
        streak = strong = lengths = None
    if strong is not None and commit >= strong:
        raise ValueError(f"commit {commit:g} is at or above the level {strong:g} of the "
                         "strong streak in the isolator file: set streak to -1 to run "
                         "without either streak, or a lower commit")
    return model, EpisodeConfig(window=window, commit=commit, release=release, streak=streak,
                                min_samples=None if least is None else min(int(least), window),
                                strong=strong, strong_streak=lengths)


def preset(model: DirectionModel, meta: dict[str, Any],
           isolator: str) -> tuple[DirectionModel, dict[str, Any]]:
    """The direction model and its episode settings chosen on validation (``window``,
    ``commit``, ``min_samples``, ``streak``) for ``isolator`` ``"default"`` (as shipped) or
    ``"direction"`` (the signature directions alone, with the settings best for them)."""
    ep = meta.get("extra", {}).get("episode", {})
    if isolator == "direction" and model.hybrid:
        best = ep.get("best_per_class_weight", {}).get("0")
        if best is None:
            raise ValueError("the isolator file records no setting for the signature "
                             "directions alone")
        # the grid's best setting for them, with the per-class streaks refined from it
        per = (ep.get("class_streaks_by_weight") or {}).get("0")
        return model.with_class_weight(0.0), (best if per is None
                                              else {**best, "streak": per["chosen"]})
    return model, ep.get("chosen", {})
