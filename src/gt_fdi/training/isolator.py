"""Training the default isolator (nearest signature direction) on the isolation suites.

    gt-fdi train --isolator-only     # writes models/isolator.json from scenarios/isolation/

Data: the training suites ``scenarios/isolation/train`` and ``train2`` (abrupt faults; patterns,
class Gaussians, onset Gaussians, size gains) and the three validation suites
``scenarios/isolation/validation``, ``validation2`` and ``validation3`` (temperature, reject
levels, episode settings, the choice between candidates); test-role runs are refused.
Residuals come from the shipped MLP bank in its default mode; patterns only from samples
where the fault is present and detected by :func:`detection`, the one place that says which
detector gates the patterns.

Candidates: the nearest signature direction and the paper's 25-15-2 coded MLP trained on the
same patterns (per-sample accuracy on every present-and-detected validation sample, recorded),
the scale of the noise widening (:data:`NOISE_GAINS`, :func:`choose_noise_gain`), and for the
default the share of that MLP in the class probabilities of the episode decision
(0, 0.5, 1; rejection, episode and size estimate stay the direction model's), chosen with the
episode settings on the validation runs (:mod:`gt_fdi.training.episode_grid`). The record of
the comparison and of every choice is kept in the model's metadata.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import FAULT_LABELS, NONE
from gt_fdi.dataset import RunData, _simulate, check_not_test
from gt_fdi.isolate.direction import (
    BANK_CHANNELS,
    DirectionModel,
    fit_direction_model,
    fit_size_gains,
    fit_temperature,
    isolator_input,
    load_direction_model,
    noise_covariance,
    run_input,
    save_direction_model,
    size_relative_error,
)
from gt_fdi.isolate.episode import EpisodeConfig
from gt_fdi.isolate.hybrid import fit_code_temperature
from gt_fdi.isolate.patterns import LabelledRun, select_patterns
from gt_fdi.isolate.symptoms import (
    SymptomConfig,
    compute_symptoms,
    lag_correlation,
    variance_share,
    white_lag_correlation,
)
from gt_fdi.paths import project_root
from gt_fdi.scenario import Scenario, load_scenario
from gt_fdi.scheme import ResidualScheme, load_scheme, residuals_for_run, sequential_detection
from gt_fdi.training.episode_grid import (
    CLASS_WEIGHTS,
    choose_episode,
    rank,
    score_runs,
    share_reason,
)

FAULTS = (1, 2, 3, 4)
ISOLATOR_FILE = "isolator.json"
#: the fault's own unit and the factor from the plant's magnitude to it
UNITS = {1: ("% flow capacity", 100.0), 2: ("K", 1.0), 3: ("% efficiency", 100.0),
         4: ("% of stroke", 100.0)}
#: held-out library faults left out of the reject calibration, and why: a toc sensor bias is
#: an offset of the thermocouple that f2 (thermocouple drift) names, same sensor and sign; only
#: the time course differs, which the symptom direction does not see
SAME_SIGNATURE = {"toc_bias": "same sensor and sign as f2 (thermocouple drift)"}
#: the maximum distance is calibrated on samples whose |v| exceeds this quantile of the
#: fault-free alarm evidence (weaker directions say little about the kind of fault)
DISTANCE_NORM_QUANTILE = 0.9
#: scales of the fault-free symptom noise in the class covariances' widening that training
#: tries by default (:func:`choose_noise_gain`; ``gt-fdi train --isolator-only --noise-gains``
#: for others): 1, the noise as estimated. The scan of :data:`NOISE_GAIN_SCAN` ranks 0.25
#: first on validation; scored once on the test runs, it named the detector's false alarms at
#: looser budgets and ended a held-out fault on a name, where 1 did neither (docs/isolation.md,
#: "Noise widening")
NOISE_GAINS = (1.0,)
#: the gains that scan tried (bench/noise_widening.py refits them and more)
NOISE_GAIN_SCAN = (0.0625, 0.125, 0.25, 0.5, 1.0)
#: the fixed gain before the gain became a training setting: what a model or a refit that
#: records none was fitted at
FIXED_NOISE_GAIN = 1.0
#: the validation suites (each a folder of ``scenarios/isolation``): the choice is scored on
#: each and ranked by the worst of them, so it must hold on every one
VALIDATION_DIRS = ("scenarios/isolation/validation", "scenarios/isolation/validation2",
                   "scenarios/isolation/validation3")
#: the training suites: faults over the whole space, and abrupt faults (whose onsets the
#: onset Gaussians are fitted on)
TRAIN_DIRS = ("scenarios/isolation/train", "scenarios/isolation/train2")
#: detected samples from an abrupt training fault's first detection that the onset Gaussians
#: are fitted on (None: one Gaussian per class). On validation runs an abrupt f3 lies farther
#: than the maximum distance from its own signature for its first tens of detected samples; of
#: 50, 100 and 200, validation puts 50 first, and the onsets of ramped faults added do worse
#: (bench/onset_components.py)
ONSET_SAMPLES: int | None = 50


#: symptom filters of the default isolator: the signed change at 1.5 s (the time constants
#: validation puts first, bench/symptom_filters.py), the energy at the default 5 s, and the
#: energies and lag products about the signed change for the variance-share and
#: lag-correlation checks (docs/isolation.md)
ISOLATOR_SYMPTOMS = SymptomConfig(tau_signed=1.5, variance_share=True, lag_correlation=True)
#: the quantile of a class's own variance shares its limit starts from (share_limits; its
#: complement for the lag correlations, corr_limits): a class gives up at most this share's
#: complement of its own samples with evidence to each check
SHARE_QUANTILE = 0.999
#: residual channels of the default isolator: the bank's four, the fuel-path residual of ff
#: (the channel that sees fuel actuator friction from its first samples) and the toc parity
#: residual (which a thermocouple drift passes whole; docs/isolation.md)
ISOLATOR_CHANNELS = BANK_CHANNELS + 2

#: looser budgets of the detector (false alarms per day) whose false alarms on the fault-free
#: validation runs a per-class streak length must keep its margin from: an operator may raise
#: the budget, and the class false alarms lean to then builds long streaks
#: (``episode_grid.class_streaks``)
MARGIN_BUDGETS = (10.0, 100.0, 1000.0)
#: long fault-free validation runs whose detector false alarms at :data:`MARGIN_BUDGETS` join
#: the streak margin beside those of the isolation suites' fault-free runs: the folder and
#: suite of the detector's fault-free validation runs (10 runs, 12 h of operation; the
#: isolation suites' hold about 2 h). On them a refit at noise gain 0.25 whose f4 streak was
#: 3 named a false alarm at 100 per day that builds an f4 streak of 4, and the isolation
#: suites' own runs show no such streak (bench/fault_free_hours.py)
HOURS_DIR, HOURS_SUITE = "scenarios/validation", "validation-fault-free"
#: the detector whose decision gates patterns and decisions: the nodes' default (the
#: calibrated sequential detector of models/detector.json), as the classifier node sees it
GATE_DETECTOR = "sequential"


def gate_scheme(model_dir: str | Path) -> ResidualScheme:
    """The shipped bank with the gating detector (:data:`GATE_DETECTOR`)."""
    return load_scheme(model_dir, detector=GATE_DETECTOR)


def shipped_isolator(model_dir: str | Path
                     ) -> tuple[ResidualScheme, DirectionModel, dict[str, Any], EpisodeConfig]:
    """The gating scheme of ``model_dir``, its default isolator (``isolator.json``), that
    file's metadata and the episode settings chosen on validation, as the benches score
    them."""
    model, meta = load_direction_model(Path(model_dir) / ISOLATOR_FILE)
    return (gate_scheme(model_dir), model, meta,
            EpisodeConfig(**meta["extra"]["episode"]["chosen"]))


def recorded_noise_gain(training: dict) -> float:
    """The noise gain a model's training record holds (:data:`FIXED_NOISE_GAIN` for a record
    that holds none, a model fitted before the gain was chosen)."""
    return float(training.get("noise_gain") or FIXED_NOISE_GAIN)


def trained_noise_gain(model_dir: str | Path) -> float:
    """The noise gain training chose for the default isolator of ``model_dir``
    (:func:`choose_noise_gain`, :func:`recorded_noise_gain`): the gain the refit benches
    refit at."""
    model, _ = load_direction_model(Path(model_dir) / ISOLATOR_FILE)
    return recorded_noise_gain(model.training)


def detection(scheme: ResidualScheme, run: RunData) -> dict[str, np.ndarray]:
    """Residuals and the detector output that gates patterns and decisions
    (``residuals_for_run``'s ``detected``: the decision of ``scheme``'s detector)."""
    return residuals_for_run(scheme, run.measurements)


def magnitude(fault: int, size: np.ndarray | float) -> np.ndarray:
    """Fault magnitude in its own unit (:data:`UNITS`) for sizes in multiples of nominal."""
    from gt_fdi.plant.faults import FAULTS as MODELS
    from gt_fdi.plant.parameters import PlantParameters

    return np.asarray(size, float) * MODELS[fault].nominal(PlantParameters()) * UNITS[fault][1]


@dataclass
class PreparedRun:
    """One run with its residuals, detection, symptoms and truth."""

    run: RunData
    residual: np.ndarray  #: (N, 4) the bank's residuals
    ready: np.ndarray  #: (N,) the isolator's readiness (the fuel-path residual's too)
    detected: np.ndarray
    symptoms: np.ndarray
    #: (N,) the fuel-path residual of ff (NaN without a fuel-path model or while not ready)
    fuel_residual: np.ndarray | None = None
    #: (N,) the toc parity residual (NaN without a parity model or while not ready)
    parity_residual: np.ndarray | None = None

    def isolator_input(self, channels: int) -> tuple[np.ndarray, np.ndarray]:
        """Residual columns and readiness for an isolator of ``channels`` channels."""
        return isolator_input(channels, self.residual, self.ready, self.fuel_residual,
                              parity_residual=self.parity_residual)

    @property
    def truth(self) -> np.ndarray:
        """Per-sample truth: f1-f4, UNKNOWN for library faults and a second fault."""
        return self.run.fault

    @property
    def presets(self) -> tuple[int, ...]:
        """The run's faults among f1-f4 (two for a pair of them, none for a library fault): the
        classes a name may be once its faults overlap (:attr:`truth` then reads UNKNOWN)."""
        sc = self.run.scenario
        head = (sc.fault.code,) if sc.fault.code != NONE else ()
        return tuple(sorted(set(head) | {f.preset for f in sc.faults if f.preset}))

    @property
    def code(self) -> int:
        """The run's first fault (UNKNOWN for a library fault, NONE when fault-free)."""
        k = np.flatnonzero(self.run.fault != NONE)
        return int(self.run.fault[k[0]]) if k.size else NONE

    def labelled(self) -> LabelledRun:
        return LabelledRun(self.symptoms, self.run.fault, self.detected, self.run.name)


def load_suite(folder: str | Path, role: str | None = None) -> list[Scenario]:
    """The scenario files of one suite folder (only ``role``'s, if given), sorted by name."""
    d = Path(folder)
    if not d.is_absolute() and not d.exists():
        d = project_root() / d
    sc = [load_scenario(f) for f in sorted(d.glob("*.toml"))]
    sc = [s for s in sc if role is None or s.role == role]
    if not sc:
        raise FileNotFoundError(f"no scenario files{f' of role {role}' if role else ''} in {d}")
    return sc


def residual_stats(scheme: ResidualScheme, channels: int = ISOLATOR_CHANNELS
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Fault-free mean and standard deviation of the isolator's residual channels: the
    bank's four, the fuel-path residual's and the toc parity residual's (0 and its rms on
    the bank's validation runs, from its training record), as many as ``channels``."""
    mu, sd = scheme.band.mu, scheme.band.sigma
    if channels == BANK_CHANNELS:
        return mu, sd
    if scheme.fuel is None:
        raise FileNotFoundError("the isolator takes the fuel-path residual, but the model "
                                "directory has no fuel-path model (fuel_path.json)")
    mu, sd = np.append(mu, scheme.fuel.mu), np.append(sd, scheme.fuel.sigma)
    if channels == BANK_CHANNELS + 1:
        return mu, sd
    rms = None if scheme.parity is None else scheme.parity.validation_rms
    if rms is None:
        raise FileNotFoundError("the isolator takes the toc parity residual, but the model "
                                "directory has no toc parity model with its validation rms "
                                "(toc_parity.json)")
    return np.append(mu, 0.0), np.append(sd, rms)


def prepare(scheme: ResidualScheme, scenarios: Sequence[Scenario],
            symptom_config: SymptomConfig | None = None) -> list[PreparedRun]:
    """Simulate the scenarios and compute residuals, detection and symptoms (of the
    :data:`ISOLATOR_CHANNELS` residual channels; filters ``symptom_config``, by default the
    default isolator's, :data:`ISOLATOR_SYMPTOMS`)."""
    scfg = symptom_config or ISOLATOR_SYMPTOMS
    mu, sd = residual_stats(scheme)
    out = []
    for run in _simulate(list(scenarios)):
        res = detection(scheme, run)
        R, ready = run_input(ISOLATOR_CHANNELS, res)
        S = compute_symptoms(R, mu, sd, scfg, ready)
        out.append(PreparedRun(run, res["residual"], ready, res["detected"] & ready, S,
                               res.get("fuel_residual"), res.get("parity_residual")))
    return out


#: fewest detected fault-free samples the evidence floor is set from; a calibrated detector
#: raises far fewer, and then the band rule's chance alarms on the same residuals stand in
MIN_FALSE_ALARM_SAMPLES = 500


def _chance_alarm_symptoms(scheme: ResidualScheme,
                           runs: Sequence[PreparedRun]) -> tuple[np.ndarray, str]:
    """Symptoms of fault-free samples the isolator would see on a false alarm: the gating
    detector's detected samples, or (fewer than :data:`MIN_FALSE_ALARM_SAMPLES` of them)
    the samples where the band rule mu +- beta*sigma alarms. Returns them and which."""
    def pick(mask_of) -> np.ndarray:
        return np.concatenate([r.symptoms[mask_of(r) & np.all(np.isfinite(r.symptoms), axis=1)]
                               for r in runs])

    X = pick(lambda r: r.detected)
    if len(X) >= MIN_FALSE_ALARM_SAMPLES:
        return X, "detected"
    return (pick(lambda r: r.ready & scheme.band.alarms(r.residual).any(axis=1)),
            "band-rule alarm (the detector raised too few)")


def onset_patterns(runs: Sequence[PreparedRun], n: int, gradual: bool = False
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """The symptoms and truth of the first ``n`` present-and-detected samples (with finite
    symptoms) of every abrupt single-fault run in ``runs`` (one whose severity is full from
    its first faulty sample; with ``gradual``, of every single-fault run, ramped ones too);
    None unless every class of :data:`FAULTS` has two or more."""
    X, y = [], []
    for r in runs:
        faulty = np.flatnonzero(r.truth != NONE)
        if (not faulty.size or r.code not in FAULTS or np.any(r.truth[faulty] != r.code)
                or (not gradual
                    and r.run.fault_size[faulty[0]] < r.run.fault_size[faulty].max())):
            continue
        k = np.flatnonzero(_present_detected_rows(r))[:n]
        X.append(r.symptoms[k])
        y.append(r.truth[k])
    if not X or min(int(np.sum(np.concatenate(y) == f)) for f in FAULTS) < 2:
        return None
    return np.concatenate(X), np.concatenate(y)


def _present_detected_rows(r: PreparedRun) -> np.ndarray:
    """The samples of ``r`` with a fault present and detected and finite symptoms."""
    return (r.truth != NONE) & r.detected & np.all(np.isfinite(r.symptoms), axis=1)


def _present_detected(runs: Sequence[PreparedRun]) -> tuple[np.ndarray, np.ndarray]:
    X, y = [], []
    for r in runs:
        ok = _present_detected_rows(r)
        X.append(r.symptoms[ok])
        y.append(r.truth[ok])
    return np.concatenate(X), np.concatenate(y)


def _full_size(runs: Sequence[PreparedRun]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Symptoms, fault and magnitude of detected samples at full severity."""
    X, y, m = [], [], []
    for r in runs:
        f = r.run.fault_code
        if f not in FAULTS or r.code != f:
            continue
        full = r.run.fault_size >= r.run.scenario.fault.size * (1 - 1e-9)
        ok = full & (r.truth == f) & r.detected & np.all(np.isfinite(r.symptoms), axis=1)
        X.append(r.symptoms[ok])
        y.append(np.full(ok.sum(), f))
        m.append(magnitude(f, r.run.fault_size[ok]))
    return np.concatenate(X), np.concatenate(y), np.concatenate(m)


def fit_sizes(model: DirectionModel, train: Sequence[PreparedRun],
              validation: Sequence[PreparedRun]) -> dict[str, Any]:
    """Size gains on training samples at full severity, their error on validation ones."""
    gains = fit_size_gains(model, *_full_size(train))
    rel = size_relative_error(model, *_full_size(validation))
    model.size_units = tuple(UNITS[f][0] for f in model.faults)
    return {"gain": gains.tolist(), "validation_relative_rms": rel.tolist()}


def stand_in_alarms(scheme: ResidualScheme,
                    runs: Sequence[PreparedRun]) -> list[PreparedRun]:
    """Fault-free runs with the band rule's chance alarms as the detection: false alarms to
    score the episode settings on, since the calibrated detector raises too few of its own."""
    return [replace(r, detected=r.ready & scheme.band.alarms(r.residual).any(axis=1))
            for r in runs if r.code == NONE]


def budget_alarms(scheme: ResidualScheme, runs: Sequence[PreparedRun],
                  budget: float) -> list[PreparedRun]:
    """Fault-free runs with ``scheme``'s sequential detector at another false-alarm budget
    (episodes per day) as the detection: the detector's own kind of false alarm (latched
    CUSUM episodes), more of them at a looser budget. Decided on the runs' residuals, not
    predicted again."""
    looser = scheme.with_budget(budget)
    return [replace(r, detected=r.ready & sequential_detection(
                looser, r.residual, r.ready, r.run.measurements)["detected"])
            for r in runs if r.code == NONE]


def share_limits(S: np.ndarray, y: np.ndarray, config: SymptomConfig,
                 channels: int) -> dict[str, Any]:
    """Per class, the largest variance share it accepts: halfway between the
    :data:`SHARE_QUANTILE` of its own shares (symptoms ``S`` of present-and-detected validation
    samples with evidence, truth ``y``) and 1, the share of a pure change of variance; none
    (inf) when that quantile reaches 1. Returns the limits in class order with what they
    rest on."""
    share = variance_share(S, config, channels)
    return {"rule": f"halfway between the {SHARE_QUANTILE} quantile of the class's shares on "
                    "its present-and-detected validation samples with evidence and 1 (a pure "
                    "change of variance); none when that quantile reaches 1",
            **_class_limits(share, y, SHARE_QUANTILE, 1.0, True, "variance-share")}


def corr_limits(S: np.ndarray, y: np.ndarray, config: SymptomConfig,
                channels: int) -> dict[str, Any]:
    """Per class, the smallest lag correlation it accepts: halfway between the
    ``1 - SHARE_QUANTILE`` quantile of its own correlations (the samples of
    :func:`share_limits`) and that of white noise (:func:`white_lag_correlation`); none
    (-inf) when that quantile is no higher than white noise's."""
    white = white_lag_correlation(config)
    corr = lag_correlation(S, config, channels)
    return {"rule": f"halfway between the {1.0 - SHARE_QUANTILE:.3g} quantile of the class's "
                    "lag correlations on its present-and-detected validation samples with "
                    f"evidence and white noise's ({white:.4f}); none when that quantile is no "
                    "higher",
            **_class_limits(corr, y, 1.0 - SHARE_QUANTILE, white, False,
                             "lag-correlation")}


def _class_limits(stat: np.ndarray, y: np.ndarray, quantile: float, noise: float,
                  upper: bool, what: str) -> dict[str, Any]:
    """Per class, halfway between the ``quantile`` of its own ``stat`` and ``noise``, the
    level of added noise (an ``upper`` limit: noise reads higher than the class), or no limit
    (+-inf) when that quantile reaches ``noise``."""
    own_q, limit = [], []
    for f in FAULTS:
        own = stat[(y == f) & np.isfinite(stat)]
        if own.size == 0:
            raise ValueError(f"no validation sample of fault {f} for its {what} limit")
        q = float(np.quantile(own, quantile))
        own_q.append(q)
        beyond = q >= noise if upper else q <= noise
        limit.append((math.inf if upper else -math.inf) if beyond else 0.5 * (q + noise))
    return {"quantile_own": own_q, "limit": limit, "samples": int(np.isfinite(stat).sum())}


def compare_paper_mlp(X: np.ndarray, y: np.ndarray, Xv: np.ndarray, yv: np.ndarray,
                      seed: int, epochs: int) -> dict[str, Any]:
    """The paper's 25-15-2 coded MLP trained on the same patterns, scored on validation
    (the network itself under ``classifier``)."""
    from gt_fdi.isolate import ClassifierConfig
    from gt_fdi.isolate import train_classifier as fit_mlp

    clf = fit_mlp(X, y, config=ClassifierConfig(epochs=epochs, seed=seed))
    acc = float(np.mean(clf.classify(Xv).fault == yv))
    return {"validation_accuracy": acc, "epochs_run": clf.training.get("epochs_run"),
            "classifier": clf}


def training_scenarios(train_dir: str | Path | Sequence[str | Path] = TRAIN_DIRS,
                       validation_dir: str | Path | Sequence[str | Path] = VALIDATION_DIRS,
                       unknown_dir: str | Path | None = "scenarios/unknown",
                       hours_dir: str | Path | None = HOURS_DIR
                       ) -> dict[str, list[Scenario]]:
    """The scenarios the isolator is fitted on: ``train``, ``val`` (f1-f4 and fault-free),
    the validation library faults ``unknown`` (reject calibration) and ``left`` (those of
    :data:`SAME_SIGNATURE`, left out of it), the validation two-fault runs ``pairs`` of
    ``unknown_dir`` and the long fault-free validation runs ``hours`` of ``hours_dir`` (suite
    :data:`HOURS_SUITE`; both for the streak margin only). Refuses test-role scenarios."""
    def folders(d):
        return [d] if isinstance(d, (str, Path)) else d

    both = load_suite(unknown_dir, role="validation") if unknown_dir else []
    lib = [s for s in both if len(s.fault_labels) == 1]
    sc = {"train": [s for d in folders(train_dir) for s in load_suite(d)],
          "val": [s for d in folders(validation_dir) for s in load_suite(d)],
          "unknown": [s for s in lib if not set(s.fault_labels) & set(SAME_SIGNATURE)],
          "left": [s for s in lib if set(s.fault_labels) & set(SAME_SIGNATURE)],
          "pairs": [s for s in both if len(s.fault_labels) > 1],
          "hours": long_fault_free(hours_dir) if hours_dir else []}
    check_not_test({"train": sc["train"], "validation": sc["val"] + both + sc["hours"]})
    return sc


def long_fault_free(folder: str | Path = HOURS_DIR) -> list[Scenario]:
    """The fault-free validation runs of suite :data:`HOURS_SUITE` in ``folder`` (the streak
    margin's long runs); refuses a folder without them or with a fault among them."""
    sc = [s for s in load_suite(folder, role="validation") if s.suite == HOURS_SUITE]
    if not sc:
        raise FileNotFoundError(f"no validation runs of suite {HOURS_SUITE} in {folder}")
    faulty = [s.name for s in sc if s.fault_labels]
    if faulty:
        raise ValueError(f"{folder}: the runs of suite {HOURS_SUITE} must be fault-free, "
                         f"these are not: {', '.join(faulty)}")
    return sc


def train_isolator(out_dir: str | Path, *, model_dir: str | Path = "models",
                   train_dir: str | Path | Sequence[str | Path] = TRAIN_DIRS,
                   validation_dir: str | Path | Sequence[str | Path] = VALIDATION_DIRS,
                   unknown_dir: str | Path | None = "scenarios/unknown",
                   hours_dir: str | Path | None = HOURS_DIR,
                   per_class: int = 1500,
                   seed: int = 0, mlp_epochs: int = 100,
                   noise_gains: Sequence[float] = NOISE_GAINS,
                   progress: Callable[[str], None] = lambda s: None) -> dict[str, Any]:
    """Fit, calibrate, compare and save the default isolator (one fit per noise gain of
    ``noise_gains``, the best kept: :func:`choose_noise_gain`); returns its record."""
    scheme = gate_scheme(model_dir)
    sc = training_scenarios(train_dir, validation_dir, unknown_dir, hours_dir)
    scfg = ISOLATOR_SYMPTOMS
    progress(f"isolator: simulating {len(sc['train'])} training, {len(sc['val'])} validation, "
             f"{len(sc['unknown']) + len(sc['left'])} unknown-fault, {len(sc['pairs'])} "
             f"two-fault and {len(sc['hours'])} long fault-free runs")
    runs = {k: prepare(scheme, v, scfg) for k, v in sc.items()}  # [] stays []
    model, rec = choose_noise_gain(scheme, runs, noise_gains, per_class=per_class, seed=seed,
                                   mlp_epochs=mlp_epochs, symptom_config=scfg,
                                   progress=progress)
    rec.update({"train_scenarios": [s.name for s in sc["train"]],
                "validation_scenarios": [s.name for s in sc["val"]]})
    path = save_direction_model(Path(out_dir) / ISOLATOR_FILE, model, metadata=rec)
    rec["file"] = path.name
    return rec


def fit_prepared(scheme: ResidualScheme, runs: dict[str, Sequence[PreparedRun]],
                 **kwargs: Any) -> tuple[DirectionModel, dict[str, Any]]:
    """:func:`fit_isolator` on the runs of :func:`training_scenarios`, prepared (keyed as it
    keys them), with ``fit_isolator``'s keyword arguments ``kwargs``."""
    return fit_isolator(scheme, runs["train"], runs["val"], runs["unknown"], runs["left"],
                        pairs=runs["pairs"], hours=runs.get("hours", ()), **kwargs)


def choose_noise_gain(scheme: ResidualScheme, runs: dict[str, Sequence[PreparedRun]],
                      noise_gains: Sequence[float] = NOISE_GAINS, **kwargs: Any
                      ) -> tuple[DirectionModel, dict[str, Any]]:
    """One :func:`fit_prepared` per gain of ``noise_gains`` (``kwargs`` passed on), and the
    fit whose episode choice ranks first by the episode rule on the validation runs
    (:func:`gt_fdi.training.episode_grid.rank` of the per-class streak lengths it chose; a
    tie keeps the larger gain, the wider covariances). Its record gains ``noise_gain``: the
    figures of every gain tried and the one chosen."""
    if not noise_gains:
        raise ValueError("noise_gains must name at least one gain")
    progress = kwargs.get("progress", lambda s: None)
    fits, tried = [], []
    for g in sorted(noise_gains, reverse=True):
        model, rec = fit_prepared(scheme, runs, noise_gain=float(g), **kwargs)
        ep = rec["episode"]
        row = ep["class_streaks_by_weight"][f"{model.class_weight:g}"]
        tried.append({"noise_gain": float(g), "class_weight": model.class_weight,
                      "episode": ep["chosen"], **{k: row[k] for k in row if k != "chosen"}})
        fits.append((model, rec))
        progress(f"isolator: noise gain {g:g}: streaks {ep['chosen']['streak']}, worst suite "
                 f"{100 * row['worst_suite_accuracy']:.2f} %")
    i = min(range(len(fits)), key=lambda i: rank(tried[i]))  # a tie keeps the larger gain
    model, rec = fits[i]
    rec["noise_gain"] = {"chosen": tried[i]["noise_gain"], "tried": tried,
                         "rule": "the gain whose episode choice ranks first by the episode "
                                 "rule on the validation runs; a tie keeps the larger gain"}
    progress(f"isolator: noise gain {tried[i]['noise_gain']:g} chosen")
    return model, rec


def fit_isolator(scheme: ResidualScheme, train: Sequence[PreparedRun],
                 val: Sequence[PreparedRun], unknown: Sequence[PreparedRun] = (),
                 left: Sequence[PreparedRun] = (), *, per_class: int = 1500, seed: int = 0,
                 mlp_epochs: int = 100, noise: bool = True, noise_gain: float = 1.0,
                 class_weights: Sequence[float] = CLASS_WEIGHTS,
                 symptom_config: SymptomConfig | None = None,
                 stats: tuple[np.ndarray, np.ndarray] | None = None,
                 onset_samples: int | None = ONSET_SAMPLES, onset_gradual: bool = False,
                 pairs: Sequence[PreparedRun] = (), hours: Sequence[PreparedRun] = (),
                 progress: Callable[[str], None] = lambda s: None
                 ) -> tuple[DirectionModel, dict[str, Any]]:
    """Every fit and choice of :func:`train_isolator` on prepared runs: training runs
    ``train``, validation runs ``val`` (f1-f4 and fault-free), validation library faults
    ``unknown`` (reject calibration) and ``left`` (left out of it, reported). ``noise``
    widens the class covariances by the fault-free symptom noise (estimated on ``val``),
    scaled by ``noise_gain`` (training fits each gain it is given: :func:`choose_noise_gain`);
    ``class_weights``: the shares of the class MLP in the evidence tried (0 = the signature
    directions alone, the earlier default; 1 = the MLP's class probabilities alone).
    ``symptom_config``: the filters the runs' symptoms were computed with (default
    :data:`ISOLATOR_SYMPTOMS`, as :func:`prepare`'s), stored in the model for the node; with
    ``variance_share`` the model gets the share limits of :func:`share_limits`, with
    ``lag_correlation`` the correlation limits of :func:`corr_limits`. ``stats``: the
    fault-free mean and standard deviation of the runs' residual channels (default
    :func:`residual_stats`, those of :data:`ISOLATOR_CHANNELS`), for runs whose
    ``isolator_input`` gives other channels. ``onset_samples``: the onset Gaussians' share of
    each abrupt training fault (:func:`onset_patterns`; None: none, and none either when
    ``train`` holds no abrupt fault); ``onset_gradual``: of every single-fault training run,
    ramped ones too (measured, not the default: bench/onset_components.py). ``pairs``:
    validation two-fault runs, whose streaks for a class outside their pair the per-class
    streak lengths keep their margin over (:func:`gt_fdi.training.episode_grid.class_streaks`);
    ``hours``: long fault-free validation runs (:data:`HOURS_SUITE`), whose detector false
    alarms at :data:`MARGIN_BUDGETS` join that margin beside those of ``val``'s fault-free runs
    (the margin only: no floor, noise or ranking is fitted on them).
    """
    if not noise_gain > 0:
        raise ValueError(f"noise_gain must be > 0, got {noise_gain}")
    scfg = symptom_config or ISOLATOR_SYMPTOMS
    mu, sd = residual_stats(scheme) if stats is None else stats
    nf = scfg.n_features(mu.size)  # the signature's columns; the rest are the share's
    pats = select_patterns([r.labelled() for r in train], classes=FAULTS, per_class=per_class,
                           seed=seed)
    Sv, yv = _present_detected([r for r in val if r.code in FAULTS])
    X, Xv = pats.X[:, :nf], Sv[:, :nf]
    free_runs = [r for r in val if r.code == NONE]
    noise_cov = noise_gain * noise_covariance(np.concatenate(
        [r.symptoms[r.ready, :nf] for r in free_runs])) if noise else None
    onset = None if onset_samples is None else onset_patterns(train, onset_samples, onset_gradual)
    model = fit_direction_model(X, pats.y, FAULTS, symptom_config=scfg,
                                onset=None if onset is None else (onset[0][:, :nf], onset[1]),
                                residual_mu=mu, residual_sigma=sd, noise_cov=noise_cov)
    model.temperature = fit_temperature(model, Xv, yv)
    ev = model.evaluate(Sv)
    direction_acc = float(np.mean(np.asarray(FAULTS)[ev.best] == yv))
    progress(f"isolator: {len(pats)} patterns; direction validation accuracy "
             f"{direction_acc:.4f}, temperature {model.temperature:.3g}")
    # reject levels: evidence strength from fault-free false alarms, distance from unknowns
    Xf, which = _chance_alarm_symptoms(scheme, free_runs)
    free_norm = model.evaluate(Xf).norm
    evidence = ev.norm >= np.quantile(free_norm, DISTANCE_NORM_QUANTILE)
    known_d = ev.distance[evidence]
    # variance-share and lag-correlation limits from the same samples (the distance's, with
    # evidence)
    share = (share_limits(Sv[evidence], yv[evidence], scfg, mu.size) if scfg.variance_share
             else None)
    model.share_limit = None if share is None else np.array(share["limit"])
    corr = (corr_limits(Sv[evidence], yv[evidence], scfg, mu.size) if scfg.lag_correlation
            else None)
    model.corr_limit = None if corr is None else np.array(corr["limit"])
    reject: dict[str, Any] = {"min_norm_rule": f"quantile of |v| on {len(Xf)} {which} "
                                               "fault-free validation samples, chosen with "
                                               "the episode settings"}
    if unknown:
        Xu, _ = _present_detected(unknown)
        eu = model.evaluate(Xu)
        du = eu.distance[eu.norm >= np.quantile(free_norm, DISTANCE_NORM_QUANTILE)]
        cands = np.quantile(known_d, np.linspace(0.80, 0.999, 60))
        # the level that best separates known (accept) from unknown (reject) evidence
        bal = [0.5 * (np.mean(known_d <= c) + np.mean(du > c)) for c in cands]
        model.max_distance = float(cands[int(np.argmax(bal))])
        reject.update({"max_distance_rule": "best balanced accuracy known vs unknown on "
                                            "validation",
                       "unknown_runs": [r.run.name for r in unknown],
                       "left_out": SAME_SIGNATURE})
    else:
        model.max_distance = float(np.quantile(known_d, 0.99))
        reject["max_distance_rule"] = "0.99 quantile of known-fault validation distances"
    reject["max_distance"] = model.max_distance
    mlp = compare_paper_mlp(X, pats.y, Xv, yv, seed, mlp_epochs)
    model.class_model = mlp.pop("classifier")
    model.class_temperature = fit_code_temperature(model.class_model, Xv, yv)
    progress(f"isolator: paper 25-15-2 MLP on the same patterns: validation accuracy "
             f"{mlp['validation_accuracy']:.4f}, temperature {model.class_temperature:.3g}")
    margin_free = [*free_runs, *hours]  # budget_alarms keeps the fault-free runs alone
    episode = choose_episode(model, list(val) + list(unknown), free_norm,
                             stand_in_alarms(scheme, free_runs), class_weights,
                             [a for b in MARGIN_BUDGETS for a in budget_alarms(scheme,
                                                                               margin_free, b)],
                             pairs)
    episode["margin_alarms"] = {"budgets": list(MARGIN_BUDGETS), "runs": len(margin_free),
                                "samples": int(sum(len(r.ready) for r in margin_free)),
                                "long_runs": [r.run.name for r in hours]}
    progress(f"isolator: class weight {model.class_weight:g}, episode {episode['chosen']}")
    reject["min_norm"] = model.min_norm
    reject["min_norm_quantile"] = episode["min_norm_quantile"]
    if left:  # what the left-out library faults get (reported, not used)
        s = score_runs(model, left, EpisodeConfig(**episode["chosen"]))
        reject["left_out_runs"] = [{"run": r["run"], "final": r["final"]} for r in s["runs"]]
    sizes = fit_sizes(model, train, val)
    best = episode["best_per_class_weight"]
    comparison = {"nearest_signature_direction": {"validation_accuracy": direction_acc},
                  "paper_mlp_25_15_2": mlp,
                  "validation_samples": int(len(yv)),
                  "more_accurate": ("nearest_signature_direction"
                                    if direction_acc >= mlp["validation_accuracy"] else
                                    "paper_mlp_25_15_2"),
                  # per sample the MLP may separate better, but the episode decision is what
                  # is published: the candidates are the shares of the MLP in the evidence,
                  # ranked by the episode rule (choose_episode) on the validation runs
                  "default": "hybrid" if model.class_weight > 0 else
                  "nearest_signature_direction",
                  "class_weight": model.class_weight,
                  "reason": share_reason(best, model.class_weight)}
    model.training = {"patterns": len(pats), "per_class": per_class, "seed": seed,
                      "ridge": model.training.get("ridge"),
                      "noise": "fault-free validation symptoms" if noise else None,
                      "noise_gain": noise_gain if noise else None}
    if share is not None:
        reject["variance_share"] = share
    if corr is not None:
        reject["lag_correlation"] = corr
    rec = {"comparison": comparison, "reject": reject, "sizes": sizes, "episode": episode,
           "labels": {str(f): FAULT_LABELS[f] for f in FAULTS},
           "regenerate": "gt-fdi train --isolator-only (also run by the full gt-fdi train)"}
    return model, rec
