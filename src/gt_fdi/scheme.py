"""The shipped residual scheme: predictor bank + threshold bands + detection rule, loaded safely.

``gt-fdi train`` writes two banks into ``models/`` (see ``models/README.md``):

* ``residual_bank.pt`` + ``residual_bank.json`` -- the paper's four NNARX MLP predictors,
* ``arx_bank.pt`` + ``arx_bank.json`` -- the linear ARX baseline with the same orders,

each JSON holding, beside what :mod:`gt_fdi.ident.io` stores, the threshold statistics
(mu, sigma per residual, for both prediction modes), the default beta and mode, Table 1 and the
neuron sweep. :func:`load_scheme` loads one bank, validates it and returns a
:class:`ResidualScheme`, whose :meth:`~ResidualScheme.generator` builds the per-turbine
streaming :class:`gt_fdi.residuals.ResidualGenerator` the residual node runs (a new one per
run or turbine). :func:`residuals_for_run` computes the same residuals, alarms and detection
flags for a whole run offline; it is equal to feeding the run sample by sample through the
generator (tested), and falls back to that streaming path when a run holds samples the
generator would reject (non-finite or implausible values).

Thresholds are stored as mu and sigma; beta is applied at run time (default 2, the paper's).

The decision: ``detector="paper"`` (default here) is the paper's band rule above;
``detector="sequential"`` (the nodes' default) or a family name (``cusum``, ``mewma``,
``chi2``) loads the calibrated sequential detector of ``models/detector.json``
(:mod:`gt_fdi.detector_model`) at ``budget`` false-alarm episodes per day.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi import INPUTS, OUTPUTS
from gt_fdi.detect import DetectionRule, ThresholdBand
from gt_fdi.detector_model import DEFAULT_BUDGET, DETECTOR_FILE, check_budget
from gt_fdi.ident.bank import PredictorBank
from gt_fdi.ident.io import ModelFileError, load_predictors, metadata_path
from gt_fdi.ident.predictor import MODES, NNARXPredictor
from gt_fdi.paths import project_root
from gt_fdi.residuals import ResidualGenerator, plausible

__all__ = [
    "BANK_FILES",
    "SCHEME_FORMAT",
    "ResidualScheme",
    "load_scheme",
    "predictor_entries_sha256",
    "residuals_for_run",
    "sequential_detection",
    "scheme_paths",
]

#: Weight file of each bank kind inside a model directory.
BANK_FILES = {"mlp": "residual_bank.pt", "arx": "arx_bank.pt"}
#: ``extra.scheme_format`` written by the training pipeline.
SCHEME_FORMAT = "gt_fdi.residual_scheme/1"
#: decision presets: the paper's band rule, the calibrated default family, or a family
DETECTORS = ("sequential", "paper", "cusum", "mewma", "chi2")



def _resolve_dir(model_dir: str | Path) -> Path:
    d = Path(model_dir)
    if not d.is_absolute() and not d.exists():
        alt = project_root() / d
        if alt.exists():
            return alt
    return d


def scheme_paths(model_dir: str | Path = "models", bank: str = "mlp") -> tuple[Path, Path]:
    """(weights, metadata) paths of ``bank`` in ``model_dir``."""
    if bank not in BANK_FILES:
        raise ValueError(f"unknown bank {bank!r}; expected one of {sorted(BANK_FILES)}")
    w = _resolve_dir(model_dir) / BANK_FILES[bank]
    return w, metadata_path(w)


def predictor_entries_sha256(entries: list[dict[str, Any]]) -> str:
    """SHA-256 of the model-defining part of the metadata's predictor entries (name, kind,
    inputs, orders, normalisation, neurons, weight shapes): detects hand edits of the JSON that
    keep the weight shapes consistent (e.g. swapped orders with the same regressor count)."""
    keys = ("name", "kind", "input_names", "orders", "n_hidden", "normalisation", "weights")
    canon = [{k: e.get(k) for k in keys} for e in entries]
    return hashlib.sha256(json.dumps(canon, sort_keys=True).encode()).hexdigest()


@dataclass
class ResidualScheme:
    """A loaded, validated residual bank with its thresholds (one bank kind, one mode).

    Attributes:
        bank: ``"mlp"`` or ``"arx"``.
        mode: prediction mode, ``"one_step"`` or ``"free_run"``.
        beta: threshold width in sigmas (the paper's Eq. 3).
        predictors: one predictor per output, in ``gt_fdi.OUTPUTS`` order.
        stats: per mode the fault-free residual statistics ``{"mu": (4,), "sigma": (4,)}``.
        metadata: the whole JSON metadata.
        rule: detection rule (default: any residual alarm, the paper's Eq. 4).
        path: the weight file.
        sequential, budget, family: the calibrated sequential detector (None: the paper's rule),
            its false-alarm budget [episodes/day] and family (None: the calibrated default).
        fuel: the fuel-path residual model beside the bank (None when its file is absent).
    """

    bank: str
    mode: str
    beta: float
    predictors: dict[str, NNARXPredictor]
    stats: dict[str, ThresholdBand]
    metadata: dict[str, Any]
    rule: DetectionRule = field(default_factory=DetectionRule)
    path: Path | None = None
    #: calibrated sequential detector (:class:`gt_fdi.detector_model.DetectorModel`) or None
    #: for the paper's rule
    sequential: Any = None
    budget: float = DEFAULT_BUDGET  #: false-alarm episodes per day of the sequential detector
    family: str | None = None  #: its family (None: the calibrated default)
    #: fuel-path model (:class:`gt_fdi.fuel_path.FuelPathModel`) when models/ has one: the
    #: ``ff_*`` fields of every step, and the ff channel of a detector that takes it
    fuel: Any = None
    #: toc parity model (:class:`gt_fdi.toc_parity.TocParityModel`) when models/ has one:
    #: the ``parity_*`` fields of every step (a channel of the default isolator), and the
    #: first channel of a sequential detector that takes it (:attr:`parity_to_detector`)
    parity: Any = None

    @property
    def parity_to_detector(self) -> bool:
        """The sequential detector takes the toc parity residual as its first channel."""
        return (self.sequential is not None and self.parity is not None
                and _takes_parity(self.sequential.channels))

    @property
    def detector(self) -> str:
        """Decision in use: "paper" or the sequential family."""
        if self.sequential is None:
            return "paper"
        return self.family or self.sequential.family

    @property
    def threshold(self) -> float:
        """Threshold of the decision statistic (beta for the paper's rule)."""
        if self.sequential is None:
            return self.beta
        return self.sequential.threshold(self.budget, self.family)

    @property
    def band(self) -> ThresholdBand:
        """The threshold band of the scheme's mode at its beta."""
        return self.stats[self.mode].with_beta(self.beta)

    def band_for(self, mode: str, beta: float | None = None) -> ThresholdBand:
        return self.stats[mode].with_beta(self.beta if beta is None else beta)

    @property
    def default_mode(self) -> str:
        return str(self.metadata["extra"]["default_mode"])

    @property
    def warmup(self) -> int:
        return max(p.orders.max_lag for p in self.predictors.values())

    def predictor_bank(self) -> PredictorBank:
        """A fresh fused bank (empty delay lines) in the scheme's mode."""
        return PredictorBank([self.predictors[o] for o in OUTPUTS], self.mode)

    def generator(self) -> ResidualGenerator:
        """A new streaming residual generator (one per run or turbine)."""
        seq = (None if self.sequential is None
               else self.sequential.detector(self.budget, self.family))
        return ResidualGenerator(self.predictor_bank(), self.band, self.rule, sequential=seq,
                                 fuel=None if self.fuel is None else self.fuel.stream(self.beta),
                                 parity=None if self.parity is None
                                 else self.parity.stream(),
                                 parity_to_detector=self.parity_to_detector)

    def with_budget(self, budget: float) -> ResidualScheme:
        return replace(self, budget=check_budget(budget))

    def with_mode(self, mode: str) -> ResidualScheme:
        if mode not in MODES:
            raise ValueError(f"unknown prediction mode {mode!r}; expected one of {MODES}")
        return replace(self, mode=mode)

    def with_beta(self, beta: float) -> ResidualScheme:
        _check_beta(beta)
        return replace(self, beta=float(beta))

    def summary(self) -> str:
        b = self.band
        rows = [f"{self.bank} bank, {self.mode}, beta={self.beta:g}, detector {self.detector}"
                + ("" if self.sequential is None else
                   f" at {self.budget:g} false alarms/day (threshold {self.threshold:.4g})")]
        for i, o in enumerate(OUTPUTS):
            rows.append(f"  {o:5s} mu={b.mu[i]:+.4g} sigma={b.sigma[i]:.4g} "
                        f"band=[{b.lower[i]:.4g}, {b.upper[i]:.4g}]")
        return "\n".join(rows)


def _check_beta(beta: float) -> None:
    if isinstance(beta, bool) or not isinstance(beta, int | float) or not math.isfinite(beta) \
            or beta <= 0:
        raise ValueError(f"beta must be a positive number, got {beta!r}")


def _need(d: Any, key: str, where: str, file: Path) -> Any:
    if not isinstance(d, Mapping) or key not in d:
        raise ModelFileError(file, f"metadata {where} lacks required key {key!r}")
    return d[key]


def load_scheme(model_dir: str | Path = "models", *, bank: str = "mlp", mode: str | None = None,
                beta: float = 2.0, rule: DetectionRule | None = None,
                detector: str = "paper", budget: float = DEFAULT_BUDGET) -> ResidualScheme:
    """Load and validate a shipped residual bank.

    Args:
        model_dir: directory with the bank files (a relative path that does not exist from
            the working directory is looked up from the project root, so the default finds
            the shipped ``models/``).
        bank: ``"mlp"`` (``residual_bank.*``) or ``"arx"`` (``arx_bank.*``).
        mode: prediction mode; ``None`` takes the ``default_mode`` stored by training.
        beta: threshold width (Eq. 3), applied at run time to the stored mu and sigma.
        rule: detection rule of the paper's preset (default: any alarm).
        detector: ``"paper"`` (the band rule), ``"sequential"`` (the calibrated default
            family of ``detector.json``) or a family name.
        budget: false-alarm episodes per day of the sequential detector.

    Raises:
        ModelFileError: missing or corrupt file, or weights, orders, thresholds or metadata
            inconsistent with each other; the message names the file and the mismatch.
        ValueError: unknown bank or mode, or a non-positive beta.
    """
    _check_beta(beta)
    if detector not in DETECTORS:
        raise ValueError(f"unknown detector {detector!r}; expected one of {DETECTORS}")
    budget = check_budget(budget)
    if mode is not None and mode not in MODES:
        raise ValueError(f"unknown prediction mode {mode!r}; expected one of {MODES}")
    wpath, mpath = scheme_paths(model_dir, bank)
    if not mpath.is_file():
        raise ModelFileError(mpath, f"metadata file not found (the {bank} bank; run "
                                    "'gt-fdi train' to regenerate the models)")
    preds, meta = load_predictors(wpath)
    extra = _need(meta, "extra", "top level", mpath)
    fmt = _need(extra, "scheme_format", "extra", mpath)
    if fmt != SCHEME_FORMAT:
        raise ModelFileError(mpath, f"scheme_format {fmt!r}, expected {SCHEME_FORMAT!r}")
    kind = _need(extra, "bank", "extra", mpath)
    if kind != bank:
        raise ModelFileError(mpath, f"file holds the {kind!r} bank, {bank!r} was requested")
    names = list(preds)
    if names != list(OUTPUTS):
        raise ModelFileError(mpath, f"predictors {names}, expected {list(OUTPUTS)} in that order")
    if list(_need(extra, "outputs", "extra", mpath)) != list(OUTPUTS) or \
            list(_need(extra, "inputs", "extra", mpath)) != list(INPUTS):
        raise ModelFileError(mpath, f"extra.outputs/inputs differ from {list(OUTPUTS)} / "
                                    f"{list(INPUTS)}")
    want_sha = _need(extra, "predictors_sha256", "extra", mpath)
    if predictor_entries_sha256(meta["predictors"]) != want_sha:
        raise ModelFileError(mpath, "predictor entries (orders, normalisation, neurons or "
                                    "shapes) were edited after training: their SHA-256 does not "
                                    "match extra.predictors_sha256")
    orders = _need(extra, "orders", "extra", mpath)
    for name, p in preds.items():
        if p.kind != bank:
            raise ModelFileError(mpath, f"{name}: predictor kind {p.kind!r} in the {bank} bank")
        if tuple(p.input_names) != INPUTS:
            raise ModelFileError(mpath, f"{name}: inputs {list(p.input_names)}, expected "
                                        f"{list(INPUTS)}")
        declared = _need(orders, name, "extra.orders", mpath)
        if declared != p.orders.to_dict():
            raise ModelFileError(mpath, f"{name}: orders {p.orders.to_dict()} differ from "
                                        f"extra.orders {declared}")
    thr = _need(extra, "thresholds", "extra", mpath)
    stats: dict[str, ThresholdBand] = {}
    for m in MODES:
        t = _need(thr, m, "extra.thresholds", mpath)
        try:
            band = ThresholdBand.from_dict({"mu": _need(t, "mu", f"thresholds.{m}", mpath),
                                            "sigma": _need(t, "sigma", f"thresholds.{m}",
                                                           mpath)})
        except (TypeError, ValueError) as exc:
            raise ModelFileError(mpath, f"thresholds.{m}: {exc}") from exc
        if band.mu.shape != (len(OUTPUTS),) or not np.all(np.isfinite(band.mu)):
            raise ModelFileError(mpath, f"thresholds.{m}: mu must be {len(OUTPUTS)} finite "
                                        f"values, got shape {band.mu.shape}")
        stats[m] = band
    default_mode = _need(extra, "default_mode", "extra", mpath)
    if default_mode not in MODES:
        raise ModelFileError(mpath, f"default_mode {default_mode!r} unknown; expected {MODES}")
    scheme = ResidualScheme(bank=bank, mode=mode or default_mode, beta=float(beta),
                            predictors=preds, stats=stats, metadata=meta,
                            rule=rule or DetectionRule(), path=wpath)
    if detector == "paper":
        return replace(scheme, fuel=_load_fuel(wpath.parent, needed=False),
                       parity=_load_parity(wpath.parent, needed=False))
    seq = _load_sequential(wpath.parent, scheme, detector)
    return replace(scheme, sequential=seq, budget=budget,
                   family=None if detector == "sequential" else detector,
                   fuel=_load_fuel(wpath.parent, needed="ff" in seq.channels),
                   parity=_load_parity(wpath.parent, needed=_takes_parity(seq.channels)))


def _takes_parity(channels: list[str]) -> bool:
    from gt_fdi.toc_parity import CHANNEL

    return CHANNEL in channels


def _load_parity(model_dir: Path, needed: bool) -> Any:
    """The toc parity model in ``model_dir``; None when absent and not ``needed`` (the
    detector takes its channel, first, checked by :func:`_load_sequential`), ModelFileError
    when damaged or needed and absent."""
    from gt_fdi.toc_parity import TOC_PARITY_FILE, load_toc_parity

    path = model_dir / TOC_PARITY_FILE
    return load_toc_parity(path) if needed or path.is_file() else None


def _load_fuel(model_dir: Path, needed: bool) -> Any:
    """The fuel-path model in ``model_dir``; None when absent and not ``needed`` (the
    detector takes the ff channel), ModelFileError when damaged or needed and absent."""
    from gt_fdi.fuel_path import FUEL_PATH_FILE, load_fuel_path

    path = model_dir / FUEL_PATH_FILE
    return load_fuel_path(path) if needed or path.is_file() else None


def _load_sequential(model_dir: Path, scheme: ResidualScheme, detector: str) -> Any:
    """The calibrated detector of ``scheme``'s bank, checked to belong to it."""
    from gt_fdi.detector_model import load_detector, load_detector_file

    path = model_dir / DETECTOR_FILE
    doc = load_detector_file(path)
    want = {"bank": scheme.bank, "mode": scheme.mode, "training_data_hash":
            scheme.metadata["extra"].get("training_data_hash")}
    got = {k: doc.get(k) for k in want}
    if got != want:
        raise ModelFileError(path, f"the detector was calibrated for {got}, the scheme is "
                                   f"{want} (use detector 'paper', or recalibrate)")
    model = load_detector(model_dir, "mlp")
    if detector != "sequential" and detector not in model.configs:
        raise ModelFileError(path, f"no calibrated {detector!r} detector; has "
                                   f"{sorted(model.configs)}")
    from gt_fdi.toc_parity import CHANNEL

    want_ch = (([CHANNEL] if CHANNEL in model.channels else []) + list(OUTPUTS)
               + (["ff"] if "ff" in model.channels else []))
    if model.channels != want_ch or model.whitening.width != len(want_ch):
        raise ModelFileError(path, f"detector channels {model.channels} (width "
                                   f"{model.whitening.width}), expected {want_ch}")
    return model


def _measurements(run: Any) -> np.ndarray:
    m = getattr(run, "measurements", run)
    m = np.asarray(m, dtype=np.float64)
    if m.ndim != 2 or m.shape[1] != len(INPUTS) + len(OUTPUTS):
        raise ValueError(f"measurements must be (N, {len(INPUTS) + len(OUTPUTS)}) "
                         f"(av, ff, qoc, toc, pocc, pccb), got {m.shape}")
    return m


def _streaming(scheme: ResidualScheme, m: np.ndarray,
               samples: np.ndarray) -> dict[str, np.ndarray]:
    gen = scheme.generator()
    N, n = m.shape[0], len(OUTPUTS)
    R = np.full((N, n), np.nan)
    A = np.zeros((N, n), bool)
    D = np.zeros(N, bool)
    rd = np.zeros(N, bool)
    S, F, P = np.full(N, np.nan), np.full(N, np.nan), np.full(N, np.nan)
    for k in range(N):
        st = gen.push(int(samples[k]), m[k])
        if st is not None:  # a duplicate or late sample leaves its row not ready
            R[k], A[k], D[k], rd[k], S[k] = (st.residual, st.alarm, st.detected, st.ready,
                                             st.statistic)
            F[k] = st.ff_residual if st.ff_ready else np.nan
            P[k] = st.parity_residual
    out = {"residual": R, "alarm": A, "detected": D, "ready": rd, "statistic": S}
    if scheme.fuel is not None:
        out["fuel_residual"] = F
    if scheme.parity is not None:
        out["parity_residual"] = P
    return out


def sequential_detection(scheme: ResidualScheme, R: np.ndarray, ready: np.ndarray,
                         measurements: np.ndarray) -> dict[str, np.ndarray]:
    """The sequential detector's decision on a whole run's bank residuals ``R`` (``ready``
    rows) and ``(N, 6)`` measurements: ``{"detected", "statistic"}`` and, with a fuel-path
    model, ``"fuel_residual"``, with a detector that takes the toc parity channel,
    ``"parity_residual"``. The detection step of :func:`residuals_for_run`, so a
    caller holding the residuals can re-decide at another budget
    (``scheme.with_budget(b)``) without predicting again."""
    from gt_fdi.detector_calibration import detector_inputs, fuel_channel, parity_channel

    if scheme.sequential is None:
        raise ValueError("the scheme has no sequential detector (detector='paper')")
    Rd, rd = detector_inputs("mlp", R, ready, measurements, None, scheme.fuel,
                             scheme.parity if scheme.parity_to_detector else None)
    out = scheme.sequential.run(Rd, rd, scheme.budget, scheme.family)
    res = {"detected": out["detected"], "statistic": out["statistic"]}
    if scheme.fuel is not None:
        res["fuel_residual"] = fuel_channel(Rd)
    if scheme.parity_to_detector:
        res["parity_residual"] = parity_channel(Rd)
    return res


def residuals_for_run(scheme: ResidualScheme, run_or_measurements: Any, *,
                      samples: np.ndarray | None = None, streaming: bool = False,
                      fuel: bool = False) -> dict[str, np.ndarray]:
    """Residuals r = y - yhat, alarms and detection of one whole run, offline.

    Args:
        scheme: a loaded scheme (bank, mode, band, rule).
        run_or_measurements: a :class:`gt_fdi.plant.RunResult` or an ``(N, 6)`` array
            (av, ff, qoc, toc, pocc, pccb).
        samples: sample indices (default ``0..N-1``); a jump resets the delay lines, and a
            duplicate or late sample is ignored (its row not ready), as in the node.
        streaming: force the sample-by-sample path (the node's computation).
        fuel: report the fuel-path residual with the paper's rule too (the sequential
            detector and the sample-by-sample path compute it anyway and always report it).

    Returns:
        ``{"residual": (N, 4), "alarm": (N, 4) bool, "detected": (N,) bool,
        "ready": (N,) bool, "statistic": (N,)}`` and, with a fuel-path model (see
        ``fuel``), ``"fuel_residual": (N,)``, with a toc parity model
        ``"parity_residual": (N,)``; residuals and statistic NaN where not ready;
        ``detected`` is the scheme's decision (paper's rule or sequential detector).
        Equal to pushing every sample through ``scheme.generator()``; consecutive, plausible
        runs use a vectorised path (whole-run one-step prediction, or the free-run recursion
        per predictor).
    """
    m = _measurements(run_or_measurements)
    N = m.shape[0]
    k = np.arange(N) if samples is None else np.asarray(samples, dtype=np.int64)
    if k.shape != (N,):
        raise ValueError(f"samples must be ({N},), got {k.shape}")
    all_plausible = bool(plausible(m).all())
    consecutive = bool(N < 2 or np.all(np.diff(k) == 1))
    if streaming or not (all_plausible and consecutive):
        return _streaming(scheme, m, k)
    W = scheme.warmup
    u = m[:, : len(INPUTS)]
    R = np.full((N, len(OUTPUTS)), np.nan)
    for i, o in enumerate(OUTPUTS):
        y = m[:, len(INPUTS) + i]
        R[:, i] = y - scheme.predictors[o].predict(u, y, scheme.mode, warmup=W)
    ready = np.arange(N) >= W
    alarm = scheme.band.alarms(R)
    extra = {}
    if scheme.sequential is not None:
        out = sequential_detection(scheme, R, ready, m)
        detected, stat = out.pop("detected"), out.pop("statistic")
        extra.update(out)
    else:
        detected = scheme.rule.apply(alarm.any(axis=1), ready)
        b = scheme.band
        with np.errstate(invalid="ignore"):
            stat = np.max(np.abs(R - b.mu) / b.sigma, axis=1)
        if fuel and scheme.fuel is not None:
            extra["fuel_residual"] = scheme.fuel.residuals(m[:, 0], m[:, 1])["residual"]
    if scheme.parity is not None and "parity_residual" not in extra:
        extra["parity_residual"] = scheme.parity.residuals(m)["residual"]
    return {"residual": R, "alarm": alarm, "detected": detected, "ready": ready,
            "statistic": stat, **extra}
