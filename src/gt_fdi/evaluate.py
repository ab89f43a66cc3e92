"""Offline evaluation of the FDI scheme on scenario files (DESIGN §7), with the baselines.

Every scenario is simulated (:func:`gt_fdi.plant.simulate`), its residuals are computed with
:func:`gt_fdi.scheme.residuals_for_run` (the residual node's computation) and isolated with
:func:`gt_fdi.isolate.isolate_run` (the classifier node's decisions). No ROS is involved.

Four residual generators ("methods") are scored on the same runs, with the same detection rule
(default: any residual outside its band, the paper's Eq. 4) and the same beta:

``mlp``
    the paper's recipe: the NNARX MLP bank, bands mu +- beta*sigma (Eq. 3) from the
    shipped thresholds, the shipped classifier fed exactly as the classifier node feeds it.
``arx``
    the linear ARX bank with the same orders (``load_scheme(bank="arx")``) and its own
    thresholds. Isolation: by default the shipped classifier (trained on MLP symptoms) on
    the ARX symptoms normalised by the ARX mu, sigma; :func:`train_method_classifiers`
    (``gt-fdi evaluate --baseline-classifiers``, and always in ``gt-fdi reproduce``) gives it
    a classifier of its own, trained the same way on its own residuals of the classifier
    runs. The shipped classifier mis-reads symptoms whose signs differ from the MLP bank's
    (e.g. f3), so compare isolation only with own classifiers.
``raw``
    plain thresholds on the raw measurements: each output y is its own "residual", with the
    band mu_y +- beta*sigma_y of that output over fault-free reference runs (below). It
    alarms whenever the operating point leaves the middle of the range -- the point of this
    baseline. No isolation (there is no fault-free reference to take a change against).
``oracle``
    the perfect-model bound: r = y - y_twin, y_twin the plant's own fault-free, noise-free
    twin (``scenario.twin()``: same seed and profile, fault off, no noise). What remains is
    sensor noise plus the fault's effect; no model can do better with this detection rule.
    Isolation as for ``arx`` (the shipped classifier on oracle symptoms).

**Reference runs** (oracle and raw bands): the fault-free ``threshold`` runs of
``scenarios/ident`` (suite ``ident-threshold``, the runs the shipped MLP/ARX thresholds come
from), simulated with noise and with their twins. The oracle's sigma is then the sigma of pure
sensor noise (with its sensor dynamics); the raw band is the spread of each output over the
whole operating range. Reference runs never include the scenario being scored, and are never
test-role runs.

Metrics per run and method (:func:`gt_fdi.metrics.detection_metrics`): FAR, TDR, detection
delay (first alarm at k >= k0, minus k0), confirmed delay (10 consecutive alarms); isolation
accuracy = fraction of the detected samples at k >= k0 whose published isolated fault equals
the truth (fault runs only); ``isolated_fault`` = the class published at the last detected
sample. Not-ready samples are ignored; the oracle and raw methods use the same ready mask as
the MLP bank (the first ``warmup`` samples are skipped).

**Summaries** per fault class (keys ``"0"``-``"4"``, over the runs of that class): the mean of
FAR, TDR, isolation accuracy; the **median** of the delays over the runs that detect (resp.
confirm), with ``missed`` = runs that never confirm; ``isolated_correct`` = fraction of runs
whose held class is the truth. Class ``"0"`` (fault-free runs) reports FAR only.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import FAULT_LABELS, NONE, OUTPUTS
from gt_fdi.detect import DetectionRule, ThresholdBand
from gt_fdi.metrics import detection_metrics, isolation_metrics
from gt_fdi.scenario import Scenario, ScenarioError, builtin_dir, load_scenario

__all__ = [
    "EVAL_FORMAT",
    "METHODS",
    "METHOD_LABELS",
    "SWEEP_BETAS",
    "TABLE_BETAS",
    "EvaluationError",
    "EvaluationModels",
    "RunEvaluation",
    "EvaluationResult",
    "resolve_scenarios",
    "load_scenarios",
    "load_models",
    "method_residuals",
    "train_method_classifiers",
    "reference_bands",
    "evaluate_run",
    "evaluate",
    "summarise",
    "format_table",
]

EVAL_FORMAT = "gt_fdi.evaluation/1"
METHODS = ("mlp", "arx", "raw", "oracle")
METHOD_LABELS = {"mlp": "MLP bank (paper's recipe)", "arx": "ARX baseline",
                 "raw": "raw thresholds", "oracle": "perfect-model bound"}
#: betas of the paper-style tables (Table 4 at beta = 1, 2, 3)
TABLE_BETAS = (1.0, 2.0, 3.0)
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
    reference: dict[str, ThresholdBand]  #: "oracle", "raw" -> bands
    reference_info: dict[str, Any]
    methods: tuple[str, ...]
    #: per-method classifiers (e.g. from :func:`train_method_classifiers`); a method without
    #: one uses the shipped classifier
    classifiers: dict[str, Any] = field(default_factory=dict)
    #: how reports name the model directory (default: its name)
    label: str | None = None

    def classifier_for(self, method: str) -> Any:
        return self.classifiers.get(method, self.classifier)

    @property
    def beta(self) -> float:
        return self.scheme.beta

    @property
    def rule(self) -> DetectionRule:
        return self.scheme.rule

    def describe(self) -> dict[str, Any]:
        ex = self.scheme.metadata.get("extra", {})
        return {"model_dir": self.label or self.model_dir.name, "bank": self.scheme.bank,
                "mode": self.scheme.mode, "beta": self.beta,
                "rule": {"k": self.rule.k, "n": self.rule.n},
                "training_data_hash": ex.get("training_data_hash"),
                "classifier_sha256": self.classifier_meta.get("weights_sha256"),
                "methods": list(self.methods), "reference": self.reference_info,
                "classifiers": {m: ("own" if m in self.classifiers else "shipped")
                                for m in self.methods if m != "raw"}}


def reference_bands(scenarios: Sequence[Scenario] | None = None,
                    warmup: int = 0) -> tuple[dict[str, ThresholdBand], dict[str, Any]]:
    """Bands of the oracle (y - y_twin) and raw (y) methods from fault-free reference runs.

    Default runs: the ``threshold`` split of ``scenarios/ident`` (see the module docstring).
    Raises :class:`EvaluationError` if a run is faulty or a test-role run.
    """
    from gt_fdi.dataset import load_split_scenarios
    from gt_fdi.plant import simulate

    if scenarios is None:
        scenarios = load_split_scenarios(splits=("threshold",))["threshold"]
    if not scenarios:
        raise EvaluationError("no fault-free reference runs for the oracle / raw bands")
    Ro, Ry = [], []
    for sc in scenarios:
        if sc.fault.code != NONE or sc.role == "test":
            raise EvaluationError(f"reference run '{sc.name}' must be fault-free and not a "
                                  f"test run (fault {sc.fault.code}, role {sc.role})")
        y = simulate(sc).outputs[warmup:]
        Ro.append(y - simulate(sc.twin()).outputs[warmup:])
        Ry.append(y)
    info = {"runs": [s.name for s in scenarios], "n_samples": int(sum(len(r) for r in Ro)),
            "rule": "oracle: mu, sigma of y - y_twin; raw: mu, sigma of y; fault-free "
                    "reference runs (threshold split of scenarios/ident)"}
    bands = {"oracle": ThresholdBand.fit(np.concatenate(Ro)),
             "raw": ThresholdBand.fit(np.concatenate(Ry))}
    info["oracle"] = {"mu": bands["oracle"].mu.tolist(), "sigma": bands["oracle"].sigma.tolist()}
    info["raw"] = {"mu": bands["raw"].mu.tolist(), "sigma": bands["raw"].sigma.tolist()}
    return bands, info


def load_models(model_dir: str | Path | None = None, *, bank: str = "mlp",
                mode: str | None = None, beta: float = 2.0, rule: DetectionRule | None = None,
                baselines: bool = True,
                reference: Sequence[Scenario] | None = None) -> EvaluationModels:
    """Load the residual bank(s) and the classifier of ``model_dir`` and check they belong
    together; compute the reference bands. Every problem raises :class:`EvaluationError`."""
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
    ref, info = reference_bands(reference, warmup=scheme.warmup)
    methods = (bank,) + ((("arx" if bank == "mlp" else "mlp"), "raw", "oracle")
                         if baselines else ())
    return EvaluationModels(model_dir=d, scheme=scheme, schemes=schemes, classifier=clf,
                            classifier_meta=cmeta, reference=ref, reference_info=info,
                            methods=methods)


def method_residuals(models: EvaluationModels, method: str, scenario: Scenario,
                     beta: float | None = None) -> dict[str, np.ndarray]:
    """Residuals, readiness, detection and band of one method on one simulated scenario."""
    from gt_fdi.plant import simulate
    from gt_fdi.scheme import residuals_for_run

    run = simulate(scenario)
    y = run.outputs
    ready = np.arange(len(y)) >= models.scheme.warmup
    if method in ("mlp", "arx"):
        sch = models.schemes[method]
        res = residuals_for_run(sch, run.measurements)
        R, ready, base = res["residual"], res["ready"], sch.stats[sch.mode]
    elif method == "oracle":
        R, base = y - simulate(scenario.twin()).outputs, models.reference["oracle"]
    else:
        R, base = y.copy(), models.reference["raw"]
    det = _detect(base.with_beta(beta or models.beta).alarms(R), ready, models.rule)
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
                if sc.fault.code == NONE:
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


# ----------------------------------------------------------------------------- one run


def _detect(alarm: np.ndarray, ready: np.ndarray, rule: DetectionRule) -> np.ndarray:
    a = np.asarray(alarm, bool)
    if a.ndim == 2:
        a = a.any(axis=1)
    if rule.k == 1 and rule.n == 1:
        return a & ready
    return rule.apply(a, ready)


@dataclass
class MethodRun:
    """One method's signals and scores on one run (at the evaluation beta)."""

    residual: np.ndarray  #: (N, 4)
    ready: np.ndarray  #: (N,)
    band: ThresholdBand  #: at the evaluation beta
    detected: np.ndarray  #: (N,)
    metrics: dict[str, Any]  #: far, tdr, delay, confirmed_delay (+ isolation)
    isolation: Any = None  #: IsolationRun or None
    by_beta: dict[str, dict[str, Any]] = field(default_factory=dict)  #: TABLE_BETAS metrics
    sweep: dict[str, np.ndarray] = field(default_factory=dict)  #: counts per SWEEP_BETAS


@dataclass
class RunEvaluation:
    """The evaluation of one scenario (all methods)."""

    scenario: Scenario
    k0: int | None
    fault: int
    methods: dict[str, MethodRun]
    measurements: np.ndarray
    twin_outputs: np.ndarray

    @property
    def name(self) -> str:
        return self.scenario.name

    def record(self, primary: str) -> dict[str, Any]:
        """The JSON record of the run (primary method at top level, every method below)."""
        m = self.methods[primary].metrics
        o = self.methods.get("oracle")
        rec = {"scenario": self.name, "source": self.scenario.source,
               "suite": self.scenario.suite, "fault": self.fault,
               "fault_size": self.scenario.fault.size if self.fault else 0.0, "k0": self.k0,
               **{k: m.get(k) for k in ("far", "tdr", "delay", "confirmed_delay",
                                        "isolation_accuracy", "isolated_fault",
                                        "correct_from")},
               "oracle_tdr": o.metrics["tdr"] if o else None,
               "oracle_confirmed_delay": o.metrics["confirmed_delay"] if o else None,
               "oracle_far": o.metrics["far"] if o else None,
               "oracle_delay": o.metrics["delay"] if o else None,
               "methods": {name: {**{k: _rnd(v) for k, v in mr.metrics.items()},
                                  "by_beta": mr.by_beta}
                           for name, mr in self.methods.items()}}
        return {k: _rnd(v) for k, v in rec.items()}


def _rnd(x: Any, sig: int = 6) -> Any:
    if isinstance(x, float | np.floating):
        x = float(x)
        return None if not math.isfinite(x) else float(f"{x:.{sig}g}")
    if isinstance(x, np.integer):
        return int(x)
    return x


def _score(R: np.ndarray, ready: np.ndarray, base: ThresholdBand, beta: float,
           rule: DetectionRule, k0: int | None) -> tuple[np.ndarray, dict[str, Any]]:
    det = _detect(base.with_beta(beta).alarms(R), ready, rule)
    return det, detection_metrics(det, k0, ready)


def _sweep_counts(R: np.ndarray, ready: np.ndarray, base: ThresholdBand, rule: DetectionRule,
                  k0: int | None, betas: Sequence[float]) -> dict[str, np.ndarray]:
    k = np.arange(len(ready))
    before = ready & ((k < k0) if k0 is not None else True)
    after = ready & (k >= k0) if k0 is not None else np.zeros(len(ready), bool)
    fa, td = np.zeros(len(betas)), np.zeros(len(betas))
    for i, b in enumerate(betas):
        det = _detect(base.with_beta(b).alarms(R), ready, rule)
        fa[i], td[i] = det[before].sum(), det[after].sum()
    return {"false_alarms": fa, "n_before": np.full(len(betas), before.sum(), float),
            "detections": td, "n_after": np.full(len(betas), after.sum(), float)}


def evaluate_run(models: EvaluationModels, scenario: Scenario, *,
                 sweep_betas: Sequence[float] | None = SWEEP_BETAS) -> RunEvaluation:
    """Simulate one scenario and score every method on it.

    Raises whatever the simulation raises (e.g. :class:`gt_fdi.plant.PlantEnvelopeError`).
    """
    from gt_fdi.isolate import isolate_run
    from gt_fdi.plant import simulate
    from gt_fdi.scheme import residuals_for_run

    run = simulate(scenario)
    twin = simulate(scenario.twin())
    meas = run.measurements
    y, yt = run.outputs, twin.outputs
    fault = int(scenario.fault.code)
    k0 = int(scenario.fault.inception) if fault != NONE else None
    beta, rule = models.beta, models.rule
    out: dict[str, MethodRun] = {}
    W = models.scheme.warmup
    base_ready = np.arange(len(y)) >= W
    for name in models.methods:
        if name in ("mlp", "arx"):
            sch = models.schemes[name]
            res = residuals_for_run(sch, meas)
            R, ready = res["residual"], res["ready"]
            base = sch.stats[sch.mode]
        elif name == "oracle":
            R, ready, base = y - yt, base_ready, models.reference["oracle"]
        else:  # raw
            R, ready, base = y.copy(), base_ready, models.reference["raw"]
        det, met = _score(R, ready, base, beta, rule, k0)
        if name in ("mlp", "arx"):
            # the node's detector output must equal ours (same band, same rule)
            if not np.array_equal(det, res["detected"]):
                raise RuntimeError(f"{name}: detection differs from the residual node's")
        iso = None
        if name != "raw":
            # the classifier node uses the residual statistics stored in the classifier
            c = models.classifier_for(name)
            mu, sd = ((c.residual_mu, c.residual_sigma) if c.residual_mu is not None
                      else (base.mu, base.sigma))
            iso = isolate_run(c, mu, sd, R, det, ready)
            im = isolation_metrics(iso.fault, fault, det, k0)
            if fault == NONE:
                im["isolation_accuracy"], im["correct_from"] = None, None
            met.update(im)
        else:
            met.update({"isolation_accuracy": None, "isolated_fault": None,
                        "correct_from": None})
        by_beta = {}
        for b in TABLE_BETAS:
            by_beta[f"{b:g}"] = {k: _rnd(v) for k, v in
                                 _score(R, ready, base, b, rule, k0)[1].items()}
        sweep = (_sweep_counts(R, ready, base, rule, k0, sweep_betas) if sweep_betas
                 else {})
        out[name] = MethodRun(residual=R, ready=ready, band=base.with_beta(beta), detected=det,
                              metrics=met, isolation=iso, by_beta=by_beta, sweep=sweep)
    return RunEvaluation(scenario=scenario, k0=k0, fault=fault, methods=out,
                         measurements=meas, twin_outputs=yt)


# ----------------------------------------------------------------------------- aggregation


def _mean(v: Iterable[float | None]) -> float | None:
    x = [a for a in v if a is not None]
    return float(np.mean(x)) if x else None


def _median(v: Iterable[float | None]) -> float | None:
    x = [a for a in v if a is not None]
    return float(np.median(x)) if x else None


def summarise(records: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per fault class ``"0"``-``"4"`` over run records (metric dicts with a ``fault`` key):
    means of FAR, TDR, isolation accuracy; medians of the delays; counts."""
    out: dict[str, dict[str, Any]] = {}
    for f in range(5):
        rr = [r for r in records if r["fault"] == f]
        if not rr:
            continue
        s: dict[str, Any] = {"runs": len(rr), "far": _rnd(_mean(r["far"] for r in rr))}
        if f != NONE:
            s.update({
                "tdr": _rnd(_mean(r["tdr"] for r in rr)),
                "delay": _median(r["delay"] for r in rr),
                "confirmed_delay": _median(r["confirmed_delay"] for r in rr),
                "missed": sum(r["confirmed_delay"] is None for r in rr),
                "isolation_accuracy": _rnd(_mean(r.get("isolation_accuracy") for r in rr)),
                "isolated_correct": (_rnd(float(np.mean([r.get("isolated_fault") == f
                                                          for r in rr])))
                                     if any(r.get("isolated_fault") is not None for r in rr)
                                     else None),
            })
            if "oracle_tdr" in rr[0]:
                s["oracle_tdr"] = _rnd(_mean(r["oracle_tdr"] for r in rr))
                s["oracle_confirmed_delay"] = _median(r["oracle_confirmed_delay"] for r in rr)
        out[str(f)] = s
    return out


@dataclass
class EvaluationResult:
    """All runs of one evaluation, the failures, and the aggregates."""

    models: EvaluationModels
    runs: list[RunEvaluation]
    failed: list[dict[str, str]]
    sweep_betas: tuple[float, ...] = SWEEP_BETAS

    @property
    def primary(self) -> str:
        return self.models.methods[0]

    def records(self) -> list[dict[str, Any]]:
        return [r.record(self.primary) for r in self.runs]

    def method_records(self, method: str, beta: float | None = None) -> list[dict[str, Any]]:
        """Per-run metric dicts of one method (at the evaluation beta or a TABLE_BETAS one)."""
        out = []
        for r in self.runs:
            mr = r.methods[method]
            m = dict(mr.metrics) if beta is None else dict(mr.by_beta[f"{beta:g}"])
            if beta is not None:
                m.update({k: mr.metrics.get(k) for k in ("isolation_accuracy",
                                                          "isolated_fault")})
            out.append({"fault": r.fault, **m})
        return out

    def summary(self, method: str | None = None, beta: float | None = None) -> dict[str, Any]:
        if method is None:
            return summarise(self.records())
        return summarise(self.method_records(method, beta))

    def confusion(self, method: str | None = None, raw: bool = False) -> Any:
        """Confusion matrix (Table 6) over the detected samples at k >= k0 of the fault runs;
        published decisions (after the vote), or the per-pattern nearest-code class."""
        from gt_fdi.isolate import confusion_matrix

        method = method or self.primary
        act, pred = [], []
        for r in self.runs:
            mr = r.methods[method]
            if r.fault == NONE or mr.isolation is None:
                continue
            k = np.arange(len(mr.detected))
            mask = mr.detected & mr.ready & (k >= r.k0)
            src = mr.isolation.raw_fault if raw else mr.isolation.fault
            act.append(np.full(int(mask.sum()), r.fault))
            pred.append(src[mask])
        if not act:
            return None
        return confusion_matrix(np.concatenate(act), np.concatenate(pred))

    def signature(self, method: str | None = None, beta: float | None = None) -> Any:
        """Signature table (Table 5) from the symptoms of the fault runs."""
        from gt_fdi.isolate import LabelledRun, signature_table, truth_from_inception

        method = method or self.primary
        runs = []
        for r in self.runs:
            mr = r.methods[method]
            if r.fault == NONE or mr.isolation is None:
                continue
            runs.append(LabelledRun(mr.isolation.symptoms,
                                    truth_from_inception(len(mr.ready), r.fault, r.k0),
                                    mr.detected, name=r.name))
        faults = sorted({r.fault for r in self.runs if r.fault != NONE})
        if not runs:
            return None
        return signature_table(runs, faults=faults, beta=beta or self.models.beta)

    def sweep(self, method: str) -> dict[str, Any]:
        """Detection trade-off: pooled FAR (all fault-free samples) and TDR per fault (pooled
        post-inception samples) for every beta of :data:`SWEEP_BETAS`."""
        fa = n_b = None
        tdr: dict[str, list[float | None]] = {}
        for f in range(1, 5):
            rr = [r.methods[method].sweep for r in self.runs if r.fault == f]
            if rr:
                det = np.sum([s["detections"] for s in rr], axis=0)
                n = np.sum([s["n_after"] for s in rr], axis=0)
                tdr[str(f)] = [_rnd(v, 4) for v in det / np.maximum(n, 1)]
        for r in self.runs:
            s = r.methods[method].sweep
            fa = s["false_alarms"] if fa is None else fa + s["false_alarms"]
            n_b = s["n_before"] if n_b is None else n_b + s["n_before"]
        far = [_rnd(v, 4) for v in fa / np.maximum(n_b, 1)] if fa is not None else []
        return {"beta": list(self.sweep_betas), "far": far, "tdr": tdr}

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "format": EVAL_FORMAT, "models": self.models.describe(),
            "metrics_note": "far/tdr fractions; delays in samples (Ts = 0.08 s); summary: means "
                            "of far, tdr, isolation_accuracy over the runs of each fault class, "
                            "medians of delay and confirmed_delay over the runs that detect / "
                            "confirm, missed = runs without a confirmed detection",
            "beta": self.models.beta, "scenarios": self.records(), "failed": self.failed,
            "summary": self.summary(),
            "methods_summary": {m: {f"{b:g}": self.summary(m, b) for b in TABLE_BETAS}
                                for m in self.models.methods},
        }
        conf = {}
        for m in self.models.methods:
            for raw in (False, True):
                cm = self.confusion(m, raw=raw) if m != "raw" else None
                if cm is not None:
                    conf[m + ("_raw_class" if raw else "")] = {
                        "classes": list(cm.classes), "counts": cm.counts.tolist(),
                        "percent": [[_rnd(v, 4) for v in row] for row in cm.percent],
                        "accuracy": _rnd(cm.accuracy, 4)}
        out["confusion"] = conf
        sig = self.signature() if any(r.fault for r in self.runs) else None
        if sig is not None:
            out["signature"] = {"faults": list(sig.faults), "signs": {str(f): list(v) for f, v in
                                                                      sig.signs.items()},
                                "mean_change_sigma": [[_rnd(v, 4) for v in row]
                                                      for row in sig.mean_change]}
        if self.runs and self.runs[0].methods[self.primary].sweep:
            out["sweep"] = {m: self.sweep(m) for m in self.models.methods}
        return out


def results_digest(data: Mapping[str, Any]) -> str:
    """SHA-256 of a JSON-able mapping (canonical form), to compare two evaluations."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def evaluate(models: EvaluationModels, scenarios: Sequence[Scenario], *,
             progress: Callable[[str], None] = lambda s: None,
             sweep_betas: Sequence[float] | None = SWEEP_BETAS) -> EvaluationResult:
    """Evaluate every scenario; a run that fails (envelope violation or any error while
    simulating or scoring it) is recorded in ``failed`` with its reason and the others go on."""
    runs, failed = [], []
    for i, sc in enumerate(scenarios, 1):
        try:
            runs.append(evaluate_run(models, sc, sweep_betas=sweep_betas))
        except Exception as exc:  # reported per scenario, the evaluation goes on
            failed.append({"scenario": sc.name, "source": sc.source,
                           "reason": f"{type(exc).__name__}: {exc}"})
            progress(f"  {sc.name}: FAILED ({type(exc).__name__}: {exc})")
            continue
        if i % 10 == 0 or i == len(scenarios):
            progress(f"  evaluated {i}/{len(scenarios)} scenarios")
    return EvaluationResult(models=models, runs=runs, failed=failed,
                            sweep_betas=tuple(sweep_betas or ()))


# ----------------------------------------------------------------------------- text output


def _f(x: Any, spec: str) -> str:
    return "—" if x is None else format(x, spec)


def _pct(x: Any) -> str:
    return "—" if x is None else f"{100 * x:.1f}"


def format_table(res: EvaluationResult) -> str:
    """Plain-text per-scenario table and per-fault summary (all methods)."""
    p = res.primary
    mdl = res.models
    lines = [f"models {mdl.model_dir} ({mdl.scheme.bank} bank, {mdl.scheme.mode}, beta "
             f"{mdl.beta:g}, rule {mdl.rule.k}-of-{mdl.rule.n}); FAR/TDR/isolation in %, delays "
             "in samples",
             f"{'scenario':26s} {'f':>1s} {'size':>5s} {'FAR':>5s} {'TDR':>5s} {'delay':>5s} "
             f"{'conf':>5s} {'iso%':>5s} {'held':>4s} | {'orTDR':>5s} {'orConf':>6s}"]
    for r in res.records():
        lines.append(
            f"{r['scenario'][:26]:26s} {r['fault']:1d} {r['fault_size']:5.2f} "
            f"{_pct(r['far']):>5s} {_pct(r['tdr']):>5s} {_f(r['delay'], 'd'):>5s} "
            f"{_f(r['confirmed_delay'], 'd'):>5s} {_pct(r['isolation_accuracy']):>5s} "
            f"{_f(r['isolated_fault'], 'd'):>4s} | {_pct(r['oracle_tdr']):>5s} "
            f"{_f(r['oracle_confirmed_delay'], 'd'):>6s}")
    for fl in res.failed:
        lines.append(f"{fl['scenario'][:26]:26s} FAILED: {fl['reason']}")
    lines += ["", "per fault (mean FAR/TDR/isolation %, median delays over detecting runs): "
              "TDR / FAR / confirmed delay / isolation"]
    head = f"{'fault':7s} " + " ".join(f"{m:>26s}" for m in mdl.methods)
    lines.append(head)
    sums = {m: res.summary(m) for m in mdl.methods}
    for f in range(5):
        key = str(f)
        if key not in sums[p]:
            continue
        cells = []
        for m in mdl.methods:
            s = sums[m][key]
            if f == NONE:
                cells.append(f"{'FAR ' + _pct(s['far']):>26s}")
            else:
                cells.append(f"{_pct(s['tdr'])}/{_pct(s['far'])}/"
                             f"{_f(s['confirmed_delay'], '.0f')}/"
                             f"{_pct(s['isolation_accuracy'])}".rjust(26))
        n = sums[p][key]["runs"]
        lines.append(f"{'f' + key if f else 'none'} ({n:2d}) " + " ".join(cells))
    return "\n".join(lines)


def fault_label(code: int) -> str:
    return "fault-free" if code == NONE else f"f{code} {FAULT_LABELS[code].replace('_', ' ')}"
