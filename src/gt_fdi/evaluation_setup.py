"""Evaluation set-up: scenario inputs, the models of every method, and their calibration.

Loads and cross-checks the model directory (:func:`load_models`), fits the dynamic-PCA
baseline, sets the reference bands of the oracle, raw and DPCA methods, and calibrates every
method on the fault-free validation runs (:func:`calibrate`). The definitions are in
``docs/evaluation.md``; scoring is :mod:`gt_fdi.evaluate`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import OUTPUTS
from gt_fdi.detect import DetectionRule, ThresholdBand
from gt_fdi.scenario import Scenario, ScenarioError, builtin_dir, load_scenario

EVAL_FORMAT = "gt_fdi.evaluation/1"
METHODS = ("mlp", "arx", "raw", "dpca_t2", "dpca_spe", "oracle")
METHOD_LABELS = {"mlp": "MLP bank (paper's recipe)", "arx": "ARX baseline",
                 "raw": "raw thresholds", "dpca_t2": "dynamic PCA, T²",
                 "dpca_spe": "dynamic PCA, SPE", "oracle": "oracle residuals",
                 "oracle_closed_loop": "oracle residuals, ff against the closed-loop twin "
                                       "(knows the load; not the reference)"}
#: the sequential detector's summary rows: the bank, its oracle reference, and the oracle with
#: ``ff`` against the fault-free closed-loop twin (shown, never used as the reference)
CLOSED_LOOP = "oracle_closed_loop"
SEQUENTIAL_SOURCES = ("mlp", "oracle", CLOSED_LOOP)
#: methods without an isolator (detection only)
DETECT_ONLY = ("raw", "dpca_t2", "dpca_spe")
#: per-sample FAR at which every method is compared in the matched-FAR table
MATCHED_FAR = 0.01
#: betas of the paper-style tables (Table 4 at beta = 1, 2, 3)
TABLE_BETAS = (1.0, 2.0, 3.0)
#: false-alarm budgets [episodes per day] the sequential detector is scored at (1/day, 1/hour)
DETECTOR_BUDGETS = (1.0, 24.0)
#: betas of the detection trade-off curves (TDR against FAR)
SWEEP_BETAS = tuple(float(b) for b in np.round(np.arange(0.5, 5.0001, 0.25), 2))


class EvaluationError(ValueError):
    """Bad input found before any run was evaluated (scenario file or model directory)."""


# ----------------------------------------------------------------------------- inputs


def resolve_scenarios(items: Iterable[str | Path]) -> list[Path]:
    """Scenario paths from command-line items: files, directories (their ``*.toml``, sorted)
    or bare names of files in ``scenarios/`` or ``scenarios/test/``."""
    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            found = sorted(p.glob("*.toml"))
            if not found:
                raise EvaluationError(f"{p}: directory holds no *.toml scenario file")
            out += found
            continue
        if not p.exists() and not p.suffix:
            for d in (builtin_dir(), builtin_dir() / "test"):
                if (d / f"{p}.toml").exists():
                    p = d / f"{p}.toml"
                    break
        out.append(p)
    return out


def load_scenarios(paths: Sequence[str | Path]) -> list[Scenario]:
    """Load and validate every file first; raise one :class:`EvaluationError` listing every
    bad file (nothing is simulated before all files are valid)."""
    scenarios, errors = [], []
    for p in paths:
        try:
            scenarios.append(load_scenario(p))
        except ScenarioError as exc:
            errors.append(f"{p}: {exc}")
    if errors:
        raise EvaluationError("invalid scenario file(s), nothing evaluated:\n  "
                              + "\n  ".join(errors))
    if not scenarios:
        raise EvaluationError("no scenario given")
    names = [s.name for s in scenarios]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise EvaluationError(f"scenario names must be unique, repeated: {dup}")
    return scenarios


# ----------------------------------------------------------------------------- models


@dataclass
class EvaluationModels:
    """Everything the evaluation needs, loaded and cross-checked."""

    model_dir: Path
    scheme: Any  #: primary ResidualScheme (bank, mode, beta, rule)
    schemes: dict[str, Any]  #: bank kind -> ResidualScheme (the primary and its baseline bank)
    classifier: Any
    classifier_meta: dict[str, Any]
    reference: dict[str, ThresholdBand]  #: "oracle", "raw", "dpca_t2", "dpca_spe" -> bands
    reference_info: dict[str, Any]
    methods: tuple[str, ...]
    #: per-method classifiers (e.g. from :func:`train_method_classifiers`); a method without
    #: one uses the shipped classifier
    classifiers: dict[str, Any] = field(default_factory=dict)
    #: how reports name the model directory (default: its name)
    label: str | None = None
    dpca: Any = None  #: fitted :class:`gt_fdi.baselines.DynamicPCA` (None without baselines)
    #: validation calibration (:func:`calibrate`): per method its validation FAR, the
    #: matched oracle beta and its beta at :data:`MATCHED_FAR`; empty = not calibrated
    calibration: dict[str, Any] = field(default_factory=dict)
    #: per method the exceedance series of the validation runs (not serialised)
    validation_sets: dict[str, Any] = field(default_factory=dict, repr=False)
    #: calibrated sequential detectors (``models/detector.json``): ``mlp`` and ``oracle``
    detectors: dict[str, Any] = field(default_factory=dict)
    #: the fuel-path model whose residual is the detectors' ff channel (None: four channels)
    detector_fuel: Any = None
    #: the toc parity model of the bank's detector input (None when it takes none)
    detector_parity: Any = None
    #: the default isolator (``models/isolator.json``: DirectionModel, EpisodeConfig), scored
    #: on the sequential detector's decision as the nodes run it; None without the file
    default_isolator: Any = None

    def classifier_for(self, method: str) -> Any:
        return self.classifiers.get(method, self.classifier)

    @property
    def beta(self) -> float:
        return self.scheme.beta

    @property
    def rule(self) -> DetectionRule:
        return self.scheme.rule

    def band(self, method: str) -> ThresholdBand:
        """The method's band statistics (mu, sigma; beta applied at scoring)."""
        if method in ("mlp", "arx"):
            sch = self.schemes[method]
            return sch.stats[sch.mode]
        return self.reference[method]

    def describe(self) -> dict[str, Any]:
        ex = self.scheme.metadata.get("extra", {})
        return {"model_dir": self.label or self.model_dir.name, "bank": self.scheme.bank,
                "mode": self.scheme.mode, "beta": self.beta,
                "rule": {"k": self.rule.k, "n": self.rule.n},
                "training_data_hash": ex.get("training_data_hash"),
                "classifier_sha256": self.classifier_meta.get("weights_sha256"),
                "methods": list(self.methods), "reference": self.reference_info,
                "dpca": self.dpca.describe() if self.dpca is not None else None,
                "classifiers": {m: ("own" if m in self.classifiers else "shipped")
                                for m in self.methods if m not in DETECT_ONLY},
                "detector": ({"family": self.detectors["mlp"].family,
                              "budgets_per_day": list(DETECTOR_BUDGETS),
                              "threshold": {src: {f"{b:g}": d.threshold(b)
                                                  for b in DETECTOR_BUDGETS}
                                            for src, d in self.detectors.items()}}
                             if self.detectors else None)}


def _fault_free_non_test(scenarios: Sequence[Scenario], what: str) -> None:
    """Refuse faulty runs and test runs (by role, seed or content)."""
    from gt_fdi.dataset import TestScenarioError, check_not_test

    for sc in scenarios:
        if sc.first_inception is not None or sc.role == "test":
            raise EvaluationError(f"{what} run '{sc.name}' must be fault-free and not a "
                                  f"test run (faults {list(sc.fault_labels)}, role {sc.role})")
    try:
        check_not_test({what: scenarios})
    except TestScenarioError as exc:
        raise EvaluationError(str(exc)) from exc


def fit_dpca_baseline(scenarios: Sequence[Scenario] | None = None) -> Any:
    """Dynamic PCA fitted on fault-free training runs (default: the ``train`` split of
    ``scenarios/ident``, the runs the predictor banks are trained on)."""
    from gt_fdi.baselines import fit_dpca
    from gt_fdi.dataset import load_split_scenarios
    from gt_fdi.plant import simulate

    if scenarios is None:
        scenarios = load_split_scenarios(splits=("train",))["train"]
    _fault_free_non_test(scenarios, "dynamic-PCA training")
    return fit_dpca([simulate(sc).measurements for sc in scenarios])


def reference_bands(scenarios: Sequence[Scenario] | None = None, warmup: int = 0,
                    dpca: Any = None) -> tuple[dict[str, ThresholdBand], dict[str, Any]]:
    """Bands of the oracle (y - y_twin), raw (y) and, with ``dpca``, the T2 and SPE methods
    (one-sided) from fault-free reference runs.

    Default runs: the ``threshold`` split of ``scenarios/ident`` (see the module docstring).
    Raises :class:`EvaluationError` if a run is faulty or a test-role run.
    """
    from gt_fdi.dataset import load_split_scenarios
    from gt_fdi.plant import simulate

    if scenarios is None:
        scenarios = load_split_scenarios(splits=("threshold",))["threshold"]
    if not scenarios:
        raise EvaluationError("no fault-free reference runs for the oracle / raw bands")
    _fault_free_non_test(scenarios, "reference")
    Ro, Ry, Rd = [], [], []
    for sc in scenarios:
        run = simulate(sc)
        y = run.outputs[warmup:]
        Ro.append(y - simulate(sc.twin()).outputs[warmup:])
        Ry.append(y)
        if dpca is not None:
            Rd.append(dpca.statistics(run.measurements)[warmup:])
    info = {"runs": [s.name for s in scenarios], "n_samples": int(sum(len(r) for r in Ro)),
            "rule": "oracle: mu, sigma of y - y_twin; raw: mu, sigma of y; dpca: mu, sigma of "
                    "T2 and SPE (one-sided); fault-free reference runs (threshold split of "
                    "scenarios/ident)"}
    bands = {"oracle": ThresholdBand.fit(np.concatenate(Ro)),
             "raw": ThresholdBand.fit(np.concatenate(Ry))}
    if Rd:
        st = ThresholdBand.fit(np.concatenate(Rd))
        for i, m in enumerate(("dpca_t2", "dpca_spe")):
            bands[m] = ThresholdBand(st.mu[i:i + 1], st.sigma[i:i + 1], upper_only=True)
    for m, b in bands.items():
        info[m] = {"mu": b.mu.tolist(), "sigma": b.sigma.tolist()}
    return bands, info


def load_models(model_dir: str | Path | None = None, *, bank: str = "mlp",
                mode: str | None = None, beta: float = 2.0, rule: DetectionRule | None = None,
                baselines: bool = True,
                reference: Sequence[Scenario] | None = None,
                validation: Sequence[Scenario] | None = None,
                dpca_runs: Sequence[Scenario] | None = None,
                methods: Sequence[str] | None = None) -> EvaluationModels:
    """Load the residual bank(s) and the classifier of ``model_dir`` and check they belong
    together; fit the dynamic-PCA baseline, compute the reference bands, and calibrate on the
    ``validation`` runs (default :func:`validation_scenarios`; ``()`` skips the calibration,
    and with it the oracle reference). ``methods`` keeps only these of the baselines (the
    primary bank always comes first). Every problem raises :class:`EvaluationError`."""
    from gt_fdi.ident.io import ModelFileError
    from gt_fdi.isolate import load_classifier
    from gt_fdi.paths import models_dir
    from gt_fdi.scheme import load_scheme

    d = Path(model_dir) if model_dir is not None else models_dir()
    if not d.is_dir():
        raise EvaluationError(f"model directory {d} does not exist")
    banks = [bank] + ([b for b in ("mlp", "arx") if b != bank] if baselines else [])
    schemes = {}
    for b in banks:
        try:
            schemes[b] = load_scheme(d, bank=b, mode=mode, beta=beta, rule=rule)
        except (ModelFileError, ValueError) as exc:
            hint = " (or evaluate without baselines: --no-baselines)" if b != bank else ""
            raise EvaluationError(f"model directory {d}: {exc}{hint}") from exc
    scheme = schemes[bank]
    hashes = {b: s.metadata.get("extra", {}).get("training_data_hash") for b, s in schemes.items()}
    if len(set(hashes.values())) > 1:
        raise EvaluationError(f"model directory {d}: the banks come from different training "
                              f"data (training_data_hash {hashes})")
    try:
        clf, cmeta = load_classifier(d / "classifier.json")
    except (ModelFileError, ValueError) as exc:
        raise EvaluationError(f"model directory {d}: {exc}") from exc
    chash = cmeta.get("extra", {}).get("training_data_hash")
    if chash is not None and chash != hashes[bank]:
        raise EvaluationError(f"model directory {d}: classifier.json was trained with data "
                              f"{str(chash)[:12]}…, the {bank} bank with {str(hashes[bank])[:12]}"
                              "… -- they do not belong together")
    if clf.residual_mu is None or clf.residual_sigma is None:
        raise EvaluationError(f"model directory {d}: classifier.json carries no residual mu/sigma")
    if np.asarray(clf.residual_mu).shape != (len(OUTPUTS),):
        raise EvaluationError(f"model directory {d}: classifier expects "
                              f"{np.asarray(clf.residual_mu).size} residuals, the bank has "
                              f"{len(OUTPUTS)}")
    dpca = fit_dpca_baseline(dpca_runs) if baselines else None
    if dpca is not None and dpca.lags > scheme.warmup:
        raise EvaluationError(f"dynamic PCA needs {dpca.lags} lags, more than the warm-up "
                              f"{scheme.warmup} of the bank")
    ref, info = reference_bands(reference, warmup=scheme.warmup, dpca=dpca)
    chosen = (bank,) + ((("arx" if bank == "mlp" else "mlp"), "raw", "dpca_t2", "dpca_spe",
                         "oracle") if baselines else ())
    if methods is not None:
        unknown = set(methods) - set(METHODS)
        if unknown:
            raise EvaluationError(f"unknown methods {sorted(unknown)}; expected {METHODS}")
        chosen = tuple(m for m in chosen if m == bank or m in methods)
    models = EvaluationModels(model_dir=d, scheme=scheme, schemes=schemes, classifier=clf,
                              classifier_meta=cmeta, reference=ref, reference_info=info,
                              methods=chosen, dpca=dpca)
    if bank == "mlp":
        models.detectors, models.detector_fuel, models.detector_parity = _detectors(d, scheme)
        models.default_isolator = _default_isolator(d)
    if baselines:
        val = validation_scenarios() if validation is None else list(validation)
        if val:
            calibrate(models, val)
    return models


def _default_isolator(d: Path) -> tuple[Any, Any] | None:
    """The default isolator of ``d`` and its episode settings chosen on validation (None
    without ``isolator.json``)."""
    from gt_fdi.isolate.direction import load_direction_model
    from gt_fdi.isolate.episode import EpisodeConfig
    from gt_fdi.training.isolator import ISOLATOR_FILE

    if not (d / ISOLATOR_FILE).is_file():
        return None
    model, meta = load_direction_model(d / ISOLATOR_FILE)
    return model, EpisodeConfig(**meta.get("extra", {}).get("episode", {}).get("chosen", {}))


def _detectors(d: Path, scheme: Any) -> tuple[dict[str, Any], Any, Any]:
    """The calibrated sequential detectors of ``d`` (bank and oracle), checked against the
    scheme, the fuel-path model of their ff channel and the toc parity model of the bank's
    first channel (None when it has none); none without ``detector.json``."""
    from gt_fdi.detector_model import DETECTOR_FILE, load_detector
    from gt_fdi.ident.io import ModelFileError
    from gt_fdi.scheme import _load_fuel, _load_parity, _load_sequential

    if not (d / DETECTOR_FILE).is_file():
        return {}, None, None
    try:
        seq = _load_sequential(d, scheme, "sequential")
        return ({"mlp": seq, "oracle": load_detector(d, "oracle")}, _load_fuel(d, seq),
                _load_parity(d, seq.channels))
    except (ModelFileError, ValueError) as exc:
        raise EvaluationError(f"model directory {d}: {exc}") from exc


def validation_scenarios() -> list[Scenario]:
    """The fault-free validation suite (``scenarios/validation``, suite
    ``validation-fault-free``) the oracle reference and matched-FAR betas are calibrated on."""
    from gt_fdi.scenario import load_scenario

    return [s for s in (load_scenario(p) for p in sorted(
        (builtin_dir() / "validation").glob("*.toml"))) if s.suite == "validation-fault-free"]


def validation_fault_scenarios() -> list[Scenario]:
    """The validation fault runs (``scenarios/validation``, suite ``validation-faults``)."""
    from gt_fdi.scenario import load_scenario

    return [s for s in (load_scenario(p) for p in sorted(
        (builtin_dir() / "validation").glob("*.toml"))) if s.suite == "validation-faults"]


def method_signals(models: EvaluationModels, method: str, run: Any,
             twin_outputs: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, dict | None]:
    """(residual, ready, residual-node output or None) of one method on one simulated run."""
    from gt_fdi.scheme import residuals_for_run

    y = run.outputs
    ready = np.arange(len(y)) >= models.scheme.warmup
    if method in ("mlp", "arx"):
        res = residuals_for_run(models.schemes[method], run.measurements)
        return res["residual"], res["ready"], res
    if method == "oracle":
        if twin_outputs is None:
            raise ValueError("the oracle method needs the twin's outputs")
        return y - twin_outputs, ready, None
    if method == "raw":
        return y.copy(), ready, None
    if method in ("dpca_t2", "dpca_spe"):
        col = 0 if method == "dpca_t2" else 1
        return models.dpca.statistics(run.measurements)[:, col:col + 1], ready, None
    raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")


def calibrate(models: EvaluationModels, scenarios: Sequence[Scenario], *,
              target: float = MATCHED_FAR) -> dict[str, Any]:
    """Calibrate on fault-free validation runs (never test runs): each method's per-sample
    FAR at the evaluation beta and rule, the oracle beta matching it (the method's oracle
    reference), and every method's beta at the per-sample FAR ``target``. Stored in
    ``models.calibration`` and returned."""
    from gt_fdi.calibration import ExceedanceSet, beta_for_far, exceedance, far_at
    from gt_fdi.metrics import SAMPLE_TIME
    from gt_fdi.plant import simulate

    _fault_free_non_test(scenarios, "validation")
    sets = {m: ExceedanceSet([], []) for m in models.methods}
    for sc in scenarios:
        run = simulate(sc)
        yt = simulate(sc.twin()).outputs if "oracle" in models.methods else None
        for m in models.methods:
            R, ready, _ = method_signals(models, m, run, yt)
            sets[m].z.append(exceedance(R, models.band(m)))
            sets[m].ready.append(ready)
    rule = models.rule
    cal: dict[str, Any] = {
        "runs": [s.name for s in scenarios],
        "hours": float(sum(s.duration for s in scenarios) * SAMPLE_TIME / 3600),
        "samples": int(sum(s.duration for s in scenarios)), "target_far": target,
        "rule": {"k": rule.k, "n": rule.n}, "methods": {}}
    for m in models.methods:
        far = far_at(sets[m], models.beta, rule)
        entry = {"validation_far": far,
                 "matched_beta": beta_for_far(sets[m], target, rule)}
        entry["matched_validation_far"] = far_at(sets[m], entry["matched_beta"], rule)
        if "oracle" in sets and m != "oracle":
            ob = beta_for_far(sets["oracle"], far, rule)
            entry.update({"oracle_beta": ob,
                          "oracle_validation_far": far_at(sets["oracle"], ob, rule)})
        cal["methods"][m] = entry
    models.calibration = cal
    models.validation_sets = sets
    return cal


def choose_persistence(models: EvaluationModels, fault_runs: Sequence[Scenario],
                       method: str | None = None) -> dict[str, Any]:
    """The k-of-n rule :func:`gt_fdi.calibration.choose_rule` picks for ``method`` (default:
    the primary bank) at the evaluation beta, on the calibration's fault-free validation runs
    and the validation ``fault_runs`` (never test runs)."""
    from gt_fdi.calibration import choose_rule, exceedance
    from gt_fdi.dataset import TestScenarioError, check_not_test
    from gt_fdi.plant import simulate

    method = method or models.methods[0]
    if method not in models.validation_sets:
        raise EvaluationError("choose_persistence needs a calibrated model set (validation runs)")
    try:
        check_not_test({"validation faults": fault_runs})
    except TestScenarioError as exc:
        raise EvaluationError(str(exc)) from exc
    faults = []
    for sc in fault_runs:
        if sc.first_inception is None:
            raise EvaluationError(f"validation fault run '{sc.name}' has no fault")
        run = simulate(sc)
        yt = simulate(sc.twin()).outputs if method == "oracle" else None
        R, ready, _ = method_signals(models, method, run, yt)
        faults.append((exceedance(R, models.band(method)), ready, int(sc.first_inception)))
    out = choose_rule(models.validation_sets[method], faults, models.beta)
    out.update({"method": method, "validation_fault_runs": [s.name for s in fault_runs],
                "validation_fault_free_runs": models.calibration["runs"]})
    return out


def method_residuals(models: EvaluationModels, method: str, scenario: Scenario,
                     beta: float | None = None) -> dict[str, np.ndarray]:
    """Residuals, readiness, detection and band of one method on one simulated scenario."""
    from gt_fdi.plant import simulate

    run = simulate(scenario)
    yt = simulate(scenario.twin()).outputs if method == "oracle" else None
    R, ready, _ = method_signals(models, method, run, yt)
    base = models.band(method)
    det = detect_samples(base.with_beta(beta or models.beta).alarms(R), ready, models.rule)
    return {"residual": R, "ready": ready, "detected": det, "mu": base.mu, "sigma": base.sigma,
            "fault": np.asarray(run["fault"], np.int64)}


def train_method_classifiers(models: EvaluationModels, methods: Sequence[str] = ("arx", "oracle"),
                             *, train_runs: Sequence[Scenario] | None = None,
                             validation_runs: Sequence[Scenario] | None = None,
                             epochs: int = 300, per_class: int = 600, seed: int = 0,
                             progress: Callable[[str], None] = lambda s: None) -> dict[str, Any]:
    """A classifier per baseline method, trained the way ``gt-fdi train`` trains the shipped
    one (same symptom filter, 25/15 tanh, binary codes, LM, ``per_class`` detected
    post-inception patterns per fault), on that method's own residuals of the ``classifier``
    runs of ``scenarios/ident`` (role train), early-stopped on the ``modesel`` fault runs.
    Test runs are refused. Returns ``{method: FaultClassifier}`` (also stored in ``models``)."""
    from gt_fdi.dataset import check_not_test, load_split_scenarios
    from gt_fdi.isolate import (
        ClassifierConfig,
        LabelledRun,
        SymptomConfig,
        compute_symptoms,
        select_patterns,
    )
    from gt_fdi.isolate import train_classifier as fit

    if train_runs is None or validation_runs is None:
        sp = load_split_scenarios(splits=("classifier", "modesel"))
        train_runs = sp["classifier"] if train_runs is None else train_runs
        validation_runs = sp["modesel"] if validation_runs is None else validation_runs
    check_not_test({"classifier": train_runs, "modesel": validation_runs})
    scfg = models.classifier.symptom_config or SymptomConfig()
    out = {}
    for m in methods:
        def labelled(scs: Sequence[Scenario], method: str = m) -> list[Any]:
            runs = []
            for sc in scs:
                if sc.first_inception is None:
                    continue
                r = method_residuals(models, method, sc)
                S = compute_symptoms(r["residual"], r["mu"], r["sigma"], scfg, r["ready"])
                runs.append(LabelledRun(S, r["fault"], r["detected"], name=sc.name))
            return runs

        tr, va = labelled(train_runs), labelled(validation_runs)
        pats = select_patterns(tr, per_class=per_class, seed=seed)
        vp = select_patterns(va, per_class=per_class, seed=seed + 1) if va else None
        r0 = method_residuals(models, m, train_runs[0])
        ccfg = ClassifierConfig(hidden=tuple(models.classifier.hidden), epochs=epochs, seed=seed)
        clf = fit(pats.X, pats.y, config=ccfg,
                  X_val=None if vp is None else vp.X, y_val=None if vp is None else vp.y,
                  symptom_config=scfg, residual_mu=r0["mu"], residual_sigma=r0["sigma"])
        out[m] = clf
        progress(f"  classifier for {m}: {len(pats)} patterns, "
                 f"{clf.training.get('epochs_run')} epochs")
    models.classifiers.update(out)
    return out


def detect_samples(alarm: np.ndarray, ready: np.ndarray, rule: DetectionRule) -> np.ndarray:
    """Detection output of per-residual (or any-residual) alarms under ``rule``."""
    a = np.asarray(alarm, bool)
    if a.ndim == 2:
        a = a.any(axis=1)
    if rule.k == 1 and rule.n == 1:
        return a & ready
    return rule.apply(a, ready)
