"""Offline evaluation of the FDI scheme on scenario files, with the baselines.

The definitions of every figure are in ``docs/evaluation.md``; this module computes them.
Every scenario is simulated (:func:`gt_fdi.plant.simulate`), its residuals are computed with
:func:`gt_fdi.scheme.residuals_for_run` (the residual node's computation) and isolated with
:func:`gt_fdi.isolate.isolate_run` (the classifier node's decisions). No ROS is involved.

Residual generators ("methods") scored on the same runs, with the same detection rule
(default: any residual outside its band, the paper's Eq. 4) and the same beta:

``mlp``
    the paper's recipe: the NNARX MLP bank, bands mu +- beta*sigma (Eq. 3) from the
    shipped thresholds, the shipped classifier fed exactly as the classifier node feeds it.
``arx``
    the linear ARX bank with the same orders and its own thresholds. Isolation: the shipped
    classifier on the ARX symptoms, or (:func:`train_method_classifiers`, ``gt-fdi evaluate
    --baseline-classifiers``, always in ``gt-fdi reproduce``) a classifier of its own.
``raw``
    plain thresholds on the raw measurements (each output is its own "residual", band from
    the fault-free reference runs). No isolation.
``dpca_t2``, ``dpca_spe``
    dynamic PCA on lagged measurements (:mod:`gt_fdi.baselines.dpca`), fitted on the
    fault-free training runs; Hotelling's T2 and the SPE each with a one-sided band
    mu + beta*sigma from the reference runs. No isolation.
``oracle``
    r = y - y_twin, y_twin the plant's own fault-free, noise-free twin (``scenario.twin()``).
    What remains is sensor noise plus the fault's effect. Its band comes from the reference
    runs; the **oracle reference** of a method is this detector with beta calibrated on the
    validation fault-free runs to the method's own validation FAR (``oracle_reference`` in the
    JSON). A reference, not a bound: a model can beat it on a run.

**Reference runs** (oracle, raw and DPCA bands): the fault-free ``threshold`` runs of
``scenarios/ident`` (the runs the shipped MLP/ARX thresholds come from). **Validation runs**
(``scenarios/validation``, suite ``validation-fault-free``, or any fault-free non-test runs
given): the per-sample FAR of each method at the evaluation setting, the matched oracle beta,
and every method's beta at the matched-FAR target. Neither set is ever a test-role run.

Per run and method: the paper's FAR, TDR, delays and isolation accuracy
(:func:`gt_fdi.metrics.detection_metrics`), and the operator's figures
(:func:`gt_fdi.metrics.operator_metrics`). Summaries per fault class (keys ``"0"``-``"4"``):
means of FAR, TDR, isolation accuracy; medians of the delays over the runs that detect (resp.
confirm) with ``missed``, kept as in the paper tables; the operator summaries
(:func:`gt_fdi.metrics.pool_operator`) treat a miss as infinite.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gt_fdi import NONE
from gt_fdi.detect import DetectionRule, ThresholdBand
from gt_fdi.evaluation_setup import (
    CLOSED_LOOP,
    DETECT_ONLY,
    DETECTOR_BUDGETS,
    EVAL_FORMAT,
    MATCHED_FAR,
    METHOD_LABELS,
    METHODS,
    SEQUENTIAL_SOURCES,
    SWEEP_BETAS,
    TABLE_BETAS,
    EvaluationError,
    EvaluationModels,
    calibrate,
    choose_persistence,
    detect_samples,
    fit_dpca_baseline,
    load_models,
    load_scenarios,
    method_residuals,
    method_signals,
    reference_bands,
    resolve_scenarios,
    train_method_classifiers,
    validation_fault_scenarios,
    validation_scenarios,
)
from gt_fdi.evaluation_text import (
    fault_label,
    format_isolator_table,
    format_operator_table,
    format_sequential_table,
    format_table,
)
from gt_fdi.metrics import detection_metrics, isolation_metrics, operator_metrics, pool_operator
from gt_fdi.scenario import Scenario

__all__ = [
    "DETECT_ONLY",
    "EVAL_FORMAT",
    "MATCHED_FAR",
    "METHODS",
    "METHOD_LABELS",
    "SWEEP_BETAS",
    "TABLE_BETAS",
    "EvaluationError",
    "EvaluationModels",
    "RunEvaluation",
    "EvaluationResult",
    "calibrate",
    "choose_persistence",
    "fit_dpca_baseline",
    "resolve_scenarios",
    "load_scenarios",
    "load_models",
    "method_residuals",
    "train_method_classifiers",
    "reference_bands",
    "validation_scenarios",
    "validation_fault_scenarios",
    "evaluate_run",
    "evaluate",
    "summarise",
    "fault_label",
    "format_table",
    "format_operator_table",
    "format_sequential_table",
    "format_isolator_table",
]

# ----------------------------------------------------------------------------- one run


@dataclass
class MethodRun:
    """One method's signals and scores on one run (at the evaluation beta)."""

    residual: np.ndarray  #: (N, 4); (0, 4) when the signals were dropped (long suites)
    ready: np.ndarray  #: (N,)
    band: ThresholdBand  #: at the evaluation beta
    detected: np.ndarray  #: (N,)
    metrics: dict[str, Any]  #: far, tdr, delay, confirmed_delay (+ isolation)
    isolation: Any = None  #: IsolationRun or None
    by_beta: dict[str, dict[str, Any]] = field(default_factory=dict)  #: TABLE_BETAS metrics
    sweep: dict[str, np.ndarray] = field(default_factory=dict)  #: counts per SWEEP_BETAS
    #: operator figures (:func:`gt_fdi.metrics.operator_metrics`) at the evaluation setting
    operator: dict[str, Any] = field(default_factory=dict)
    #: the method's oracle reference on this run (oracle at the matched beta): paper metrics
    #: and operator figures
    oracle: dict[str, Any] = field(default_factory=dict)
    #: the method at its beta for the matched per-sample FAR (:data:`MATCHED_FAR`)
    matched: dict[str, Any] = field(default_factory=dict)
    #: the calibrated sequential detector per budget (``"1"``, ``"24"`` per day): operator
    #: figures (:func:`_sequential`)
    sequential: dict[str, Any] = field(default_factory=dict)
    #: the oracle only, with the fuel path: the same detector with ``ff`` against the
    #: fault-free closed-loop twin's instead of the fuel-path twin's (it knows the unmeasured
    #: load, so the governor's answer to a gas-path fault shows on ``ff``), per budget; shown
    #: beside the reference, not a reference itself
    sequential_closed_loop: dict[str, Any] = field(default_factory=dict)
    #: its decision at the default budget, and the isolator's published class on it
    seq_detected: np.ndarray | None = None
    seq_fault: np.ndarray | None = None
    #: the nodes' default pair on the bank: the default isolator (one decision per episode,
    #: UNKNOWN possible) on the sequential detector at the default budget: operator figures
    #: and its published class
    default: dict[str, Any] = field(default_factory=dict)
    default_fault: np.ndarray | None = None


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
               "fault_size": self.scenario.first_fault[1] if self.fault else 0.0,
               "k0": self.k0,
               "duration": self.scenario.duration,
               **{k: m.get(k) for k in ("far", "tdr", "delay", "confirmed_delay",
                                        "isolation_accuracy", "isolated_fault",
                                        "correct_from")},
               "oracle_tdr": o.metrics["tdr"] if o else None,
               "oracle_confirmed_delay": o.metrics["confirmed_delay"] if o else None,
               "oracle_far": o.metrics["far"] if o else None,
               "oracle_delay": o.metrics["delay"] if o else None,
               "operator": round_tree(self.methods[primary].operator),
               "methods": {name: {**{k: _rnd(v) for k, v in mr.metrics.items()},
                                  "by_beta": mr.by_beta, "operator": round_tree(mr.operator),
                                  "oracle_reference": round_tree(mr.oracle),
                                  "matched_far": round_tree(mr.matched),
                                  **({"sequential": round_tree(mr.sequential)}
                                     if mr.sequential else {}),
                                  **({"sequential_closed_loop":
                                      round_tree(mr.sequential_closed_loop)}
                                     if mr.sequential_closed_loop else {}),
                                  **({"default_isolator": round_tree(mr.default)}
                                     if mr.default else {})}
                           for name, mr in self.methods.items()}}
        return {k: _rnd(v) for k, v in rec.items()}


def _rnd(x: Any, sig: int = 6) -> Any:
    if isinstance(x, float | np.floating):
        x = float(x)
        return None if not math.isfinite(x) else float(f"{x:.{sig}g}")
    if isinstance(x, np.integer):
        return int(x)
    return x


def round_tree(x: Any, sig: int = 6) -> Any:
    """Floats of a JSON-able tree rounded to ``sig`` significant digits (non-finite: None)."""
    if isinstance(x, Mapping):
        return {k: round_tree(v, sig) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [round_tree(v, sig) for v in x]
    return _rnd(x, sig)


def _score(R: np.ndarray, ready: np.ndarray, base: ThresholdBand, beta: float,
           rule: DetectionRule, k0: int | None) -> tuple[np.ndarray, dict[str, Any]]:
    det = detect_samples(base.with_beta(beta).alarms(R), ready, rule)
    return det, detection_metrics(det, k0, ready)


def _sweep_counts(R: np.ndarray, ready: np.ndarray, base: ThresholdBand, rule: DetectionRule,
                  k0: int | None, betas: Sequence[float]) -> dict[str, np.ndarray]:
    k = np.arange(len(ready))
    before = ready & ((k < k0) if k0 is not None else True)
    after = ready & (k >= k0) if k0 is not None else np.zeros(len(ready), bool)
    fa, td = np.zeros(len(betas)), np.zeros(len(betas))
    for i, b in enumerate(betas):
        det = detect_samples(base.with_beta(b).alarms(R), ready, rule)
        fa[i], td[i] = det[before].sum(), det[after].sum()
    return {"false_alarms": fa, "n_before": np.full(len(betas), before.sum(), float),
            "detections": td, "n_after": np.full(len(betas), after.sum(), float)}


def _at_beta(z: np.ndarray, ready: np.ndarray, beta: float, rule: DetectionRule,
             k0: int | None) -> dict[str, Any]:
    """Paper metrics and operator figures (no isolation) of an exceedance series at beta."""
    det = rule.apply(z > beta, ready)
    return {"beta": beta, **detection_metrics(det, k0, ready),
            **operator_metrics(det, k0, ready)}


def _sequential(models: EvaluationModels, name: str, R: np.ndarray, ready: np.ndarray,
                k0: int | None, fault: int, mr: MethodRun, meas: np.ndarray,
                twin_meas: np.ndarray, closed_loop_meas: np.ndarray | None = None) -> None:
    """Score the calibrated sequential detector of ``name`` at every budget (into ``mr``);
    ``twin_meas``: the fuel-path twin's measurements (the oracle's ``ff`` reference), and
    ``closed_loop_meas`` the fault-free twin's, scored into ``mr.sequential_closed_loop``."""
    from gt_fdi.detector_calibration import detector_inputs, fuel_channel, parity_channel
    from gt_fdi.isolate import isolate_run

    det_model = models.detectors[name]
    Rd, rd = detector_inputs(name, R, ready, meas, twin_meas, models.detector_fuel,
                             models.detector_parity)
    if closed_loop_meas is not None and models.detector_fuel is not None:
        Rc, rc = detector_inputs(name, R, ready, meas, closed_loop_meas, models.detector_fuel)
        for b in DETECTOR_BUDGETS:
            mr.sequential_closed_loop[f"{b:g}"] = {
                "threshold": det_model.threshold(b),
                **operator_metrics(det_model.run(Rc, rc, b)["detected"], k0, rc)}
    for i, b in enumerate(DETECTOR_BUDGETS):
        out = det_model.run(Rd, rd, b)
        det = out["detected"]
        iso = None
        if name not in DETECT_ONLY:
            c = models.classifier_for(name)
            mu, sd = ((c.residual_mu, c.residual_sigma) if c.residual_mu is not None
                      else (mr.band.mu, mr.band.sigma))
            iso = isolate_run(c, mu, sd, R, det, ready).fault
        if i == 0:
            mr.seq_detected, mr.seq_fault = det, iso
            if name == "mlp" and models.default_isolator is not None:
                from gt_fdi.isolate.direction import isolator_input
                from gt_fdi.isolate.episode import isolate_episodes

                model, episode = models.default_isolator
                ff = fuel_channel(Rd) if models.detector_fuel is not None else None
                par = parity_channel(Rd) if models.detector_parity is not None else None
                Ri, ri = isolator_input(model.channels, R, ready, ff, parity_residual=par)
                mr.default_fault = isolate_episodes(model, Ri, det, ri, episode).fault
                mr.default = operator_metrics(det, k0, ready, mr.default_fault, fault)
        mr.sequential[f"{b:g}"] = {"threshold": det_model.threshold(b),
                                   **operator_metrics(det, k0, ready, iso, fault)}


def evaluate_run(models: EvaluationModels, scenario: Scenario, *,
                 sweep_betas: Sequence[float] | None = SWEEP_BETAS,
                 keep_signals: bool = True) -> RunEvaluation:
    """Simulate one scenario and score every method on it.

    ``keep_signals=False`` drops the residual arrays and symptoms of a fault-free run once
    scored (long suites; fault runs keep them for the signature table and figures).
    Raises whatever the simulation raises (e.g. :class:`gt_fdi.plant.PlantEnvelopeError`).
    """
    from gt_fdi.calibration import exceedance
    from gt_fdi.detector_calibration import fuel_twin_measurements
    from gt_fdi.isolate import isolate_run
    from gt_fdi.plant import simulate

    run = simulate(scenario)
    twin = simulate(scenario.twin())
    meas = run.measurements
    yt = twin.outputs
    fault, _ = scenario.first_fault  # [fault] or [[faults]]: UNKNOWN for a library fault
    k0 = scenario.first_inception
    beta, rule = models.beta, models.rule
    cal = models.calibration.get("methods", {})
    drop = not keep_signals and fault == NONE
    out: dict[str, MethodRun] = {}
    z_oracle = None
    for name in models.methods:
        R, ready, res = method_signals(models, name, run, yt)
        base = models.band(name)
        det, met = _score(R, ready, base, beta, rule, k0)
        if res is not None and not np.array_equal(det, res["detected"]):
            # the node's detector output must equal ours (same band, same rule)
            raise RuntimeError(f"{name}: detection differs from the residual node's")
        iso = None
        if name not in DETECT_ONLY:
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
        op = operator_metrics(det, k0, ready, None if iso is None else iso.fault, fault)
        by_beta = {}
        for b in TABLE_BETAS:
            by_beta[f"{b:g}"] = {k: _rnd(v) for k, v in
                                 _score(R, ready, base, b, rule, k0)[1].items()}
        sweep = (_sweep_counts(R, ready, base, rule, k0, sweep_betas) if sweep_betas
                 else {})
        matched = {}
        if name in cal:
            z = exceedance(R, base)
            if name == "oracle":
                z_oracle = (z, ready)
            matched = _at_beta(z, ready, cal[name]["matched_beta"], rule, k0)
        R_full = R
        if drop:
            R = np.empty((0, R.shape[1]))
            if iso is not None:
                iso.symptoms, iso.output = np.empty((0, 0)), np.empty((0, 0))
        out[name] = MethodRun(residual=R, ready=ready, band=base.with_beta(beta), detected=det,
                              metrics=met, isolation=iso, by_beta=by_beta, sweep=sweep,
                              operator=op, matched=matched)
        if name in models.detectors:
            oracle = name == "oracle"
            _sequential(models, name, R_full, ready, k0, fault, out[name], meas,
                        fuel_twin_measurements(scenario, twin) if oracle else twin.measurements,
                        twin.measurements if oracle else None)
    if z_oracle is not None:
        for name, mr in out.items():
            if "oracle_beta" in cal.get(name, {}):
                mr.oracle = _at_beta(*z_oracle, cal[name]["oracle_beta"], rule, k0)
    return RunEvaluation(scenario=scenario, k0=k0, fault=fault, methods=out,
                         measurements=np.empty((0, meas.shape[1])) if drop else meas,
                         twin_outputs=np.empty((0, yt.shape[1])) if drop else yt)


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

    def _classes(self) -> list[int]:
        return sorted({r.fault for r in self.runs})

    def operator_summary(self, method: str | None = None,
                         part: str = "operator") -> dict[str, Any]:
        """Pooled operator figures per fault class (``"0"``-``"4"``) and over ``"all"`` runs;
        ``part``: ``"operator"`` (the method), ``"oracle"`` (its oracle reference) or
        ``"matched"`` (the method at the matched-FAR beta)."""
        method = method or self.primary
        recs = []
        for r in self.runs:
            mr = r.methods[method]
            d = getattr(mr, part)
            if d:
                recs.append((r.fault, d))
        if not recs:
            return {}
        out: dict[str, Any] = {}
        for f in self._classes():
            rr = [d for c, d in recs if c == f]
            s = pool_operator(rr)
            if part in ("oracle", "matched"):
                ts = [d.get("tdr") for d in rr if d.get("tdr") is not None]
                fs = [d.get("far") for d in rr if d.get("far") is not None]
                s["far"] = float(np.mean(fs)) if fs else None
                if f != NONE:
                    s["tdr"] = float(np.mean(ts)) if ts else None
            s["runs"] = len(rr)
            out[str(f)] = s
        out["all"] = pool_operator([d for _, d in recs])
        return out

    def isolator_summary(self) -> dict[str, Any]:
        """Both isolators on the nodes' default detector (the bank's calibrated sequential
        detector at the default budget): ``"paper"`` (the paper classifier) and
        ``"default"`` (the default isolator), pooled operator figures per fault class and
        over ``"all"`` runs; empty without a sequential detector."""
        if not self.models.detectors:
            return {}
        out: dict[str, Any] = {}
        key = f"{DETECTOR_BUDGETS[0]:g}"
        for kind in ("paper", "default"):
            recs = []
            for r in self.runs:
                mr = r.methods.get("mlp")
                d = None if mr is None else (mr.sequential.get(key) if kind == "paper"
                                             else mr.default)
                if d:
                    recs.append((r.fault, d))
            if not recs:
                continue
            s = {str(f): {**pool_operator([d for c, d in recs if c == f]),
                          "runs": sum(c == f for c, _ in recs)} for f in self._classes()}
            s["all"] = pool_operator([d for _, d in recs])
            out[kind] = s
        return out

    def sequential_summary(self) -> dict[str, Any]:
        """The calibrated sequential detector (the nodes' default) for the bank and for the
        oracle reference at the same budget: per budget and fault class the pooled operator
        figures, and the bank's ratio to the oracle of the median detection time."""
        if not self.models.detectors:
            return {}
        out: dict[str, Any] = {"family": self.models.detectors["mlp"].family, "budgets": {}}
        for b in DETECTOR_BUDGETS:
            key = f"{b:g}"
            per: dict[str, Any] = {}
            for m in SEQUENTIAL_SOURCES:
                src, part = ("oracle", "sequential_closed_loop") if m == CLOSED_LOOP else (
                    m, "sequential")
                recs = [(r.fault, getattr(r.methods[src], part)[key]) for r in self.runs
                        if src in r.methods and getattr(r.methods[src], part)]
                if not recs:
                    continue
                s: dict[str, Any] = {"threshold": recs[0][1]["threshold"]}
                for f in self._classes():
                    rr = [d for c, d in recs if c == f]
                    s[str(f)] = {**pool_operator(rr), "runs": len(rr),
                                 "detected": sum(d.get("detection_time_s") is not None
                                                 for d in rr)}
                s["all"] = pool_operator([d for _, d in recs])
                per[m] = s
            for ref, rk in (("oracle", "ratio"), (CLOSED_LOOP, "ratio_closed_loop")):
                if "mlp" in per and ref in per:
                    per[rk] = {str(f): _ratio(
                        per["mlp"][str(f)].get("detection_time_s", {}).get("median"),
                        per[ref][str(f)].get("detection_time_s", {}).get("median"))
                        for f in self._classes() if f != NONE}
            out["budgets"][key] = per
        return out

    def oracle_reference(self) -> dict[str, Any]:
        """Per method: its oracle reference (beta, validation FARs, per-class figures) and the
        ratios method / oracle reference of mean TDR, median detection time and false-alarm
        episodes per hour."""
        cal = self.models.calibration.get("methods", {})
        out: dict[str, Any] = {}
        for m in self.models.methods:
            if "oracle_beta" not in cal.get(m, {}):
                continue
            mine = self.summary(m)
            mop = self.operator_summary(m)
            ref = self.operator_summary(m, "oracle")
            ratio: dict[str, Any] = {}
            for key, s in ref.items():
                if key in ("all", "0"):
                    continue
                t_m = mop.get(key, {}).get("detection_time_s", {}).get("median")
                t_o = s.get("detection_time_s", {}).get("median")
                ratio[key] = {"tdr": _ratio(mine.get(key, {}).get("tdr"), s.get("tdr")),
                              "detection_time_median": _ratio(t_m, t_o)}
            ratio["episodes_per_hour"] = _ratio(mop.get("all", {}).get("episodes_per_hour"),
                                                ref.get("all", {}).get("episodes_per_hour"))
            out[m] = {"beta": cal[m]["oracle_beta"],
                      "method_validation_far": cal[m]["validation_far"],
                      "oracle_validation_far": cal[m]["oracle_validation_far"],
                      "summary": ref, "ratio": ratio}
        return out

    def matched_far(self) -> dict[str, Any]:
        """Every method at its beta for :data:`MATCHED_FAR` on the validation runs."""
        cal = self.models.calibration
        if not cal:
            return {}
        return {"target_far": cal["target_far"],
                "methods": {m: {"beta": cal["methods"][m]["matched_beta"],
                                "validation_far": cal["methods"][m]["matched_validation_far"],
                                "summary": self.operator_summary(m, "matched")}
                            for m in self.models.methods if m in cal["methods"]}}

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
        seq = self.sequential_summary()
        if seq:
            out["sequential"] = round_tree(seq)
        out["operator_note"] = OPERATOR_NOTE
        out["operator"] = {m: round_tree(self.operator_summary(m)) for m in self.models.methods}
        cal = self.models.calibration
        if cal:
            out["validation"] = round_tree({k: v for k, v in cal.items() if k != "methods"})
            out["oracle_reference"] = round_tree(self.oracle_reference())
            out["matched_far"] = round_tree(self.matched_far())
        return out


OPERATOR_NOTE = (
    "operator figures (docs/evaluation.md): a detection is confirmed after 10 consecutive "
    "detected samples; episodes = rising edges of the confirmed output, false-alarm episodes "
    "rise before inception or in fault-free runs, per hour of ready fault-free plant time; "
    "detection_time_s = inception -> confirmation (counted on post-inception samples), over "
    "runs with missed k of n, a miss counting as infinite (a median or p90 landing on a miss "
    "is null); isolation_accuracy pooled over samples with the fault present and detected; "
    "false_alarm_class_share = classes published on detected fault-free samples (0 none, "
    "255 unknown); class_changes_per_episode over confirmed episodes rising after inception; "
    "oracle_reference = oracle residuals at the beta giving the method's own validation FAR; "
    "matched_far = every method at the beta giving the target FAR on the validation runs")


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else float(a) / float(b)


def results_digest(data: Mapping[str, Any]) -> str:
    """SHA-256 of a JSON-able mapping (canonical form), to compare two evaluations."""
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def evaluate(models: EvaluationModels, scenarios: Sequence[Scenario], *,
             progress: Callable[[str], None] = lambda s: None,
             sweep_betas: Sequence[float] | None = SWEEP_BETAS,
             keep_signals: bool = True) -> EvaluationResult:
    """Evaluate every scenario; a run that fails (envelope violation or any error while
    simulating or scoring it) is recorded in ``failed`` with its reason and the others go on."""
    runs, failed = [], []
    for i, sc in enumerate(scenarios, 1):
        try:
            runs.append(evaluate_run(models, sc, sweep_betas=sweep_betas,
                                     keep_signals=keep_signals))
        except Exception as exc:  # reported per scenario, the evaluation goes on
            failed.append({"scenario": sc.name, "source": sc.source,
                           "reason": f"{type(exc).__name__}: {exc}"})
            progress(f"  {sc.name}: FAILED ({type(exc).__name__}: {exc})")
            continue
        if i % 10 == 0 or i == len(scenarios):
            progress(f"  evaluated {i}/{len(scenarios)} scenarios")
    return EvaluationResult(models=models, runs=runs, failed=failed,
                            sweep_betas=tuple(sweep_betas or ()))
