"""Nearest signature direction: a size-independent fault isolator with a reject option.

A fault of a given kind moves the symptom vector (:mod:`.symptoms`, in sigmas) along a
direction that its size hardly changes: a bigger fault lengthens the vector. So the features
are the symptom vector ``v = [s_1..s_n, max(e_1, 0)..max(e_n, 0)]`` (``n`` residual channels:
the bank's four, and for the default isolator the fuel-path residual, :func:`isolator_input`)
normalised to unit length, ``u = v / |v|``, and its length ``|v|`` (the strength of the
evidence) is kept apart.

Per class ``c`` the unit vectors of the training patterns are modelled as a Gaussian (mean
``m_c``, covariance ``C_c + ridge * I``). For one sample:

* ``d_c`` -- the Mahalanobis distance of ``u`` to class ``c``; ``distance = min_c d_c``;
* ``posterior`` -- the softmax of the Gaussian log-likelihoods divided by a temperature ``T``
  (equal priors). ``T`` is fitted on validation patterns by minimising the negative
  log-likelihood of the true class (temperature scaling), so the confidence is calibrated;
* noise -- weak evidence has an uncertain direction: fault-free symptom noise of covariance
  ``N`` (in ``v``) moves ``u`` by about ``N / |v|**2``, so each class's covariance is
  widened per sample to ``C_c + ridge * I + N / |v|**2``. A weak vector then fits every
  class about equally and its posterior stays flat; a strong one is judged by ``C_c`` alone.
  ``N`` is estimated on fault-free validation samples (``None``: no widening);
* ``accepted`` -- ``|v| >= min_norm`` (enough evidence for a direction) and
  ``distance <= max_distance`` (the direction resembles a known fault). A rejected sample
  supports no class: it is evidence for UNKNOWN;
* variance share (``share_limit``, with symptoms of a ``variance_share`` config): the share
  of the leading channel's excess mean square that is a change of variance rather than of
  mean (:func:`.symptoms.variance_share`). A sample whose share exceeds the limit of its
  most probable class (of the posterior, the hybrid's included) is rejected as well: an
  offset or drift class (f1-f3) does not explain a residual that has only grown noisier,
  however its direction looks. The limits are set on validation samples
  (:func:`gt_fdi.training.isolator.share_limits`); a class whose own evidence is a change
  of variance (friction's slips) has none;
* lag correlation (``corr_limit``, with symptoms of a ``lag_correlation`` config): the lag-1
  correlation of the leading channel about its signed change
  (:func:`.symptoms.lag_correlation`). A sample whose correlation is below the limit of its
  most probable class is rejected: friction's slips make the fuel-path residual wander
  slowly, while a noisy fuel-flow meter adds white noise of the same direction. The limits
  are set on validation samples (:func:`gt_fdi.training.isolator.corr_limits`); a class whose
  own evidence is as white as noise has none.

The hybrid (``class_model``, ``class_weight`` ``a > 0``): the posterior is
``(1 - a) * p_directions + a * p_MLP`` with the calibrated class probabilities of a coded MLP
(:mod:`.hybrid`); acceptance, distance and projections stay the directions', so the MLP
changes which class the evidence supports, never whether it is rejected.

Onset (``onset_mean``, ``onset_cov``): an abrupt fault shows first as a transient whose
direction is not the one it settles to (an abrupt turbine efficiency loss lies far from its
own signature for its first tens of detected samples). A second Gaussian per class, fitted on
the first detected samples of abrupt training faults, covers it: the class's likelihood is the
mean of its two densities and its distance the nearer one's. Projections and the size
estimate keep the class's own (settled) mean direction.

Size estimate (the fault's own unit, e.g. K of drift): the projection of ``v`` on the class's
mean direction ``m_c / |m_c|`` (sigmas along the signature) times a gain fitted by least squares
through the origin on training samples at full severity; its uncertainty is the relative RMS
error of that fit on validation samples at full severity, times the estimate.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import logsumexp

from gt_fdi import OUTPUTS
from gt_fdi.isolate.classifier import FaultClassifier
from gt_fdi.isolate.hybrid import code_posterior, mlp_from_dict, mlp_logits, mlp_to_dict
from gt_fdi.isolate.symptoms import SymptomConfig, check_statistics
from gt_fdi.modelfile import ModelFileError, jsonable, library_versions, read_json

__all__ = ["DirectionModel", "Evidence", "direction_features", "fit_direction_model",
           "isolator_input", "run_input", "most_probable", "BANK_CHANNELS",
           "fit_size_gains", "fit_temperature", "load_direction_model", "noise_covariance",
           "save_direction_model", "size_relative_error", "FORMAT"]

FORMAT = "gt_fdi.direction_isolator"
FORMAT_VERSION = 1
EPS = 1e-9
#: residual channels of the bank (qoc, toc, pocc, pccb); a model of one more channel also
#: takes the fuel-path residual of ``ff`` (:mod:`gt_fdi.fuel_path`) as its last channel
BANK_CHANNELS = len(OUTPUTS)


def isolator_input(channels: int, residual: np.ndarray, ready: np.ndarray | bool,
                   fuel_residual: np.ndarray | float | None = None,
                   fuel_ready: np.ndarray | bool | None = None,
                   parity_residual: np.ndarray | float | None = None,
                   parity_ready: np.ndarray | bool | None = None
                   ) -> tuple[np.ndarray, np.ndarray | bool]:
    """The residual columns and readiness an isolator of ``channels`` residual channels
    takes: the bank's four residuals ``(..., 4)``; for a five-channel model the fuel-path
    residual appended, for a six-channel model the toc parity residual after it. A sample
    is ready only when every residual it takes is (a residual None or NaN: not ready)."""
    R = np.asarray(residual, dtype=np.float64)
    if channels == BANK_CHANNELS:
        return R, ready
    if channels not in (BANK_CHANNELS + 1, BANK_CHANNELS + 2):
        raise ValueError(f"an isolator takes {BANK_CHANNELS}, {BANK_CHANNELS + 1} or "
                         f"{BANK_CHANNELS + 2} residual channels, this one {channels}")
    extra = [(fuel_residual, fuel_ready), (parity_residual, parity_ready)]
    ok = np.asarray(ready, bool)
    for x, x_ready in extra[:channels - BANK_CHANNELS]:
        col = np.full(R.shape[:-1], np.nan) if x is None else np.asarray(
            x, dtype=np.float64).reshape(R.shape[:-1])
        fine = np.isfinite(col)
        ok = ok & (fine if x_ready is None else np.asarray(x_ready, bool) & fine)
        R = np.concatenate([R, col[..., None]], axis=-1)
    return R, ok if R.ndim > 1 else bool(ok)


def run_input(channels: int, residuals: dict[str, np.ndarray]
              ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`isolator_input` of a whole run's residuals (the dict of
    :func:`gt_fdi.scheme.residuals_for_run`: ``residual``, ``ready`` and, when the model
    directory has them, ``fuel_residual`` and ``parity_residual``)."""
    return isolator_input(channels, residuals["residual"], residuals["ready"],
                          residuals.get("fuel_residual"),
                          parity_residual=residuals.get("parity_residual"))


def direction_features(symptoms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit direction ``u (N, 2n)`` and evidence length ``|v| (N,)`` of symptoms ``(N, 2n)``
    (signed changes and energies of ``n`` residual channels)."""
    S = np.atleast_2d(np.asarray(symptoms, dtype=np.float64))
    if S.shape[1] % 2:
        raise ValueError(f"symptoms need signed changes and energies, got {S.shape[1]} columns")
    n = S.shape[1] // 2
    v = np.concatenate([S[:, :n], np.maximum(S[:, n:], 0.0)], axis=1)
    norm = np.linalg.norm(v, axis=1)
    u = v / np.maximum(norm, EPS)[:, None]
    return u, norm


@dataclass
class Evidence:
    """Per-sample answers of a :class:`DirectionModel` (NaN rows for non-finite symptoms)."""

    posterior: np.ndarray  #: (N, C) calibrated class probabilities
    distance: np.ndarray  #: (N,) Mahalanobis distance to the nearest class
    norm: np.ndarray  #: (N,) evidence length |v| in sigmas
    accepted: np.ndarray  #: (N,) bool: strong enough and near a known class
    projection: np.ndarray  #: (N, C) |v| along each class's mean direction, sigmas
    #: (N,) variance share of the leading channel (None: the symptoms carry none)
    share: np.ndarray | None = None
    #: (N,) lag-1 correlation of the leading channel (None: the symptoms carry none)
    corr: np.ndarray | None = None

    @property
    def best(self) -> np.ndarray:
        """Index of the most probable class (0 for NaN rows)."""
        return most_probable(self.posterior)


def most_probable(posterior: np.ndarray) -> np.ndarray:
    """Index of the most probable class along the last axis of ``posterior`` (0 where the
    probabilities are NaN)."""
    return np.argmax(np.nan_to_num(posterior, nan=-1.0), axis=-1)


@dataclass(eq=False)
class DirectionModel:
    """Class Gaussians on unit symptom directions, calibration, reject levels, size gains."""

    faults: tuple[int, ...]
    mean: np.ndarray  #: (C, D)
    cov: np.ndarray  #: (C, D, D), ridge included
    temperature: float = 1.0
    min_norm: float = 0.0
    max_distance: float = math.inf
    size_gain: np.ndarray | None = None  #: (C,) magnitude per sigma along the signature
    size_rel_sd: np.ndarray | None = None  #: (C,) relative 1-sigma error of the estimate
    size_units: tuple[str, ...] = ()
    noise_cov: np.ndarray | None = None  #: (D, D) fault-free covariance of v, or None
    #: the hybrid: a coded MLP whose calibrated class probabilities are mixed in
    class_model: FaultClassifier | None = None
    class_temperature: float = 1.0  #: temperature of the class MLP's probabilities
    class_weight: float = 0.0  #: share of the MLP in the class probabilities (0: directions)
    symptom_config: SymptomConfig | None = None
    residual_mu: np.ndarray | None = None
    residual_sigma: np.ndarray | None = None
    #: (C,) largest variance share each class accepts (inf: no limit; None: no check)
    share_limit: np.ndarray | None = None
    #: (C,) smallest lag correlation each class accepts (-inf: no limit; None: no check)
    corr_limit: np.ndarray | None = None
    #: (C, D) and (C, D, D): a second Gaussian per class, the onset of an abrupt fault
    #: (None: one Gaussian per class)
    onset_mean: np.ndarray | None = None
    onset_cov: np.ndarray | None = None
    training: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.faults = tuple(int(f) for f in self.faults)
        self.mean = np.asarray(self.mean, dtype=np.float64)
        self.cov = np.asarray(self.cov, dtype=np.float64)
        C, D = self.mean.shape
        if len(self.faults) != C or self.cov.shape != (C, D, D):
            raise ValueError(f"{len(self.faults)} faults, mean {self.mean.shape} and "
                             f"cov {self.cov.shape} disagree")
        if (self.onset_mean is None) != (self.onset_cov is None):
            raise ValueError("onset_mean and onset_cov come together")
        if self.onset_mean is not None:
            self.onset_mean = np.asarray(self.onset_mean, dtype=np.float64)
            self.onset_cov = np.asarray(self.onset_cov, dtype=np.float64)
            if self.onset_mean.shape != (C, D) or self.onset_cov.shape != (C, D, D):
                raise ValueError(f"onset mean {self.onset_mean.shape} and cov "
                                 f"{self.onset_cov.shape} must be ({C}, {D}) and "
                                 f"({C}, {D}, {D})")
        # the Gaussians: one per class, or the class's and its onset's (component k of class
        # k % C)
        self._means = (self.mean if self.onset_mean is None
                       else np.concatenate([self.mean, self.onset_mean]))
        self._covs = (self.cov if self.onset_cov is None
                      else np.concatenate([self.cov, self.onset_cov]))
        if not (np.all(np.isfinite(self._means)) and np.all(np.isfinite(self._covs))):
            raise ValueError("class means and covariances must be finite")
        self._inv = np.linalg.inv(self._covs)
        sign, logdet = np.linalg.slogdet(self._covs)
        if np.any(sign <= 0):
            raise ValueError("class covariances must be positive definite")
        self._logdet = logdet
        if self.noise_cov is not None:
            self._set_noise(np.asarray(self.noise_cov, dtype=np.float64))
        self._dirs = self.mean / np.maximum(np.linalg.norm(self.mean, axis=1), EPS)[:, None]
        for name in ("size_gain", "size_rel_sd", "residual_mu", "residual_sigma",
                     "share_limit", "corr_limit"):
            v = getattr(self, name)
            if v is not None:
                setattr(self, name, np.asarray(v, dtype=np.float64).reshape(-1))
        if not (self.temperature > 0 and self.class_temperature > 0):
            raise ValueError(f"temperatures must be > 0, got {self.temperature} and "
                             f"{self.class_temperature}")
        if not 0.0 <= self.class_weight <= 1.0 or (self.class_weight > 0
                                                    and self.class_model is None):
            raise ValueError(f"class_weight must be in [0, 1] and needs a class network, got "
                             f"{self.class_weight}")
        if self.class_model is not None and (self.class_model.n_in != D
                                             or self.class_model.codes.faults != self.faults):
            raise ValueError(f"class network ({self.class_model.n_in} inputs, classes "
                             f"{self.class_model.codes.faults}) does not fit the model "
                             f"({D} symptoms, classes {self.faults})")

    @property
    def hybrid(self) -> bool:
        """The class MLP takes part in the class probabilities."""
        return self.class_weight > 0

    def with_class_weight(self, weight: float) -> DirectionModel:
        """The same model with another share of the class MLP (0: the signature directions
        alone, 1: the MLP alone); rejection and size estimate are unchanged."""
        return replace(self, class_weight=float(weight))

    def _set_noise(self, N: np.ndarray) -> None:
        """Joint diagonalisation of every class covariance with the noise covariance ``N``:
        ``W_c.T C_c W_c = diag(lam_c)``, ``W_c.T N W_c = I``, so that the widened inverse and
        log-determinant cost one product per sample."""
        from scipy.linalg import eigh

        D = self.mean.shape[1]
        if N.shape != (D, D) or not np.all(np.isfinite(N)):
            raise ValueError(f"noise covariance must be finite ({D}, {D}), got {N.shape}")
        N = 0.5 * (N + N.T)
        sign, logdet_n = np.linalg.slogdet(N)
        if sign <= 0:
            raise ValueError("noise covariance must be positive definite")
        pairs = [eigh(c, N) for c in self._covs]
        self.noise_cov = N
        self._lam = np.array([p[0] for p in pairs])  # (M, D), M Gaussians
        self._W = np.array([p[1] for p in pairs])  # (M, D, D)
        self._logdet_n = logdet_n

    @property
    def n_in(self) -> int:
        return int(self.mean.shape[1])

    @property
    def n_columns(self) -> int:
        """Symptom columns :meth:`evaluate` takes: the signature's ``n_in``, and the energies
        about the signed change and the lag products when the symptom settings carry them."""
        scfg = self.symptom_config
        return self.n_in if scfg is None else scfg.n_symptoms(self.channels)

    @property
    def channels(self) -> int:
        """Residual channels the symptoms come from: 4 (the bank) or 5 (with the fuel
        path); see :func:`isolator_input`."""
        return BANK_CHANNELS if self.residual_mu is None else int(self.residual_mu.size)

    def index(self, fault: int) -> int:
        return self.faults.index(int(fault))

    def _loglik(self, u: np.ndarray,
                norm: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Class log-likelihoods ``(N, C)`` and Mahalanobis distances of directions ``u``
        (widened by the noise at evidence lengths ``norm`` when the model has a noise). With
        onset Gaussians a class's likelihood is the mean of its two densities and its
        distance the nearer of the two."""
        d = u[:, None, :] - self._means[None, :, :]  # (N, M, D)
        if self.noise_cov is None or norm is None:
            m2 = np.einsum("ncd,cde,nce->nc", d, self._inv, d)
            ll = -0.5 * (m2 + self._logdet[None, :])
        else:
            s = 1.0 / np.maximum(np.asarray(norm, float), EPS) ** 2  # (N,)
            t = np.einsum("ncd,cde->nce", d, self._W)  # coordinates in the joint basis
            den = self._lam[None, :, :] + s[:, None, None]  # (N, M, D)
            m2 = np.sum(t * t / den, axis=2)
            ll = -0.5 * (m2 + self._logdet_n + np.sum(np.log(den), axis=2))
        if self.onset_mean is None:
            return ll, np.sqrt(np.maximum(m2, 0.0))
        C = len(self.faults)
        ll = np.logaddexp(ll[:, :C], ll[:, C:]) - math.log(2.0)
        return ll, np.sqrt(np.maximum(np.minimum(m2[:, :C], m2[:, C:]), 0.0))

    def evaluate(self, symptoms: np.ndarray, temperature: float | None = None) -> Evidence:
        """Posterior, distance, evidence length, acceptance and projections per sample."""
        S = np.atleast_2d(np.asarray(symptoms, dtype=np.float64))
        if S.shape[1] != self.n_columns:
            raise ValueError(f"symptoms must have {self.n_columns} columns, got {S.shape}")
        N, C = S.shape[0], len(self.faults)
        ok = np.all(np.isfinite(S), axis=1)
        share, corr = (check_statistics(S, self.symptom_config, self.channels, finite=ok)
                       if S.shape[1] > self.n_in else (None, None))
        S = S[:, :self.n_in]
        limited = np.zeros(N, bool)
        post = np.full((N, C), np.nan)
        dist = np.full(N, np.nan)
        norm = np.full(N, np.nan)
        proj = np.full((N, C), np.nan)
        if ok.any():
            u, nv = direction_features(S[ok])
            ll, dc = self._loglik(u, nv)
            z = ll / (temperature or self.temperature)
            e = np.exp(z - z.max(axis=1, keepdims=True))
            post[ok] = e / e.sum(axis=1, keepdims=True)
            if self.class_weight > 0:
                a = self.class_weight
                pm = code_posterior(mlp_logits(self.class_model, S[ok]),
                                    self.class_model.codes, self.class_temperature)
                post[ok] = pm if a == 1.0 else (1.0 - a) * post[ok] + a * pm
            limited[ok] = self.checks_reject(post[ok], None if share is None else share[ok],
                                             None if corr is None else corr[ok])
            dist[ok] = dc.min(axis=1)
            norm[ok] = nv
            proj[ok] = (u * nv[:, None]) @ self._dirs.T
        return Evidence(post, dist, norm, ok & self.accepts(norm, dist) & ~limited, proj, share,
                        corr)

    def checks_reject(self, posterior: np.ndarray, share: np.ndarray | None,
                      corr: np.ndarray | None) -> np.ndarray:
        """Samples the sample checks reject: a variance share over, or a lag correlation
        under, the limit of the class the sample supports most (the published posterior's);
        none without the statistics or the limits."""
        best = most_probable(posterior)
        out = np.zeros(len(best), bool)
        if share is not None and self.share_limit is not None:
            out |= share > self.share_limit[best]
        if corr is not None and self.corr_limit is not None:
            out |= corr < self.corr_limit[best]
        return out

    def accepts(self, norm: np.ndarray, distance: np.ndarray) -> np.ndarray:
        """Acceptance at the current reject levels of samples with evidence length ``norm``
        and distance ``distance`` (NaN: not accepted)."""
        with np.errstate(invalid="ignore"):
            return np.isfinite(norm) & (norm >= self.min_norm) & (distance <= self.max_distance)

    def size(self, fault: int, projection: float) -> tuple[float, float]:
        """Size estimate and its 1-sigma uncertainty in the fault's unit (NaN if unknown)."""
        if self.size_gain is None or int(fault) not in self.faults:
            return math.nan, math.nan
        i = self.index(fault)
        est = float(self.size_gain[i] * max(projection, 0.0))
        sd = math.nan if self.size_rel_sd is None else float(self.size_rel_sd[i] * est)
        return est, sd

    def unit(self, fault: int) -> str:
        if int(fault) not in self.faults or not self.size_units:
            return ""
        return self.size_units[self.index(fault)]


def _gaussians(X: np.ndarray, y: np.ndarray, faults: tuple[int, ...], ridge: float,
               what: str = "training") -> tuple[np.ndarray, np.ndarray]:
    """Per class, the mean ``(C, D)`` and ridge-regularised covariance ``(C, D, D)`` of the
    unit directions of the patterns ``X`` labelled ``y``."""
    u, _ = direction_features(X)
    y = np.asarray(y).reshape(-1)
    means, covs = [], []
    for f in faults:
        U = u[y == f]
        if U.shape[0] < 2:
            raise ValueError(f"fault {f} has {U.shape[0]} {what} patterns, need 2 or more")
        means.append(U.mean(axis=0))
        covs.append(np.cov(U, rowvar=False) + ridge * np.eye(u.shape[1]))
    return np.array(means), np.array(covs)


def fit_direction_model(X: np.ndarray, y: np.ndarray, faults: tuple[int, ...],
                        ridge: float = 1e-3,
                        onset: tuple[np.ndarray, np.ndarray] | None = None,
                        **kwargs: Any) -> DirectionModel:
    """Class means and ridge-regularised covariances of the unit directions of ``X``;
    with ``onset`` (patterns and labels from the start of abrupt faults) a second Gaussian
    per class fitted on those."""
    mean, cov = _gaussians(X, y, faults, ridge)
    training = {"ridge": ridge, "patterns": int(len(X))}
    if onset is not None:
        kwargs["onset_mean"], kwargs["onset_cov"] = _gaussians(*onset, faults, ridge, "onset")
        training["onset_patterns"] = int(len(onset[0]))
    return DirectionModel(faults=faults, mean=mean, cov=cov, training=training, **kwargs)


def noise_covariance(symptoms: np.ndarray) -> np.ndarray:
    """Covariance ``(D, D)`` about zero of ``v`` on fault-free symptoms ``(N, D)`` (the spread
    a direction suffers from noise alone; finite rows only)."""
    S = np.atleast_2d(np.asarray(symptoms, dtype=np.float64))
    S = S[np.all(np.isfinite(S), axis=1)]
    if S.shape[0] < 2:
        raise ValueError(f"need 2 or more fault-free symptom rows, got {S.shape[0]}")
    u, norm = direction_features(S)
    v = u * norm[:, None]
    return v.T @ v / v.shape[0]


def fit_temperature(model: DirectionModel, X: np.ndarray, y: np.ndarray) -> float:
    """Temperature minimising the validation negative log-likelihood of the true class."""
    u, norm = direction_features(X)
    ll, _ = model._loglik(u, norm)
    idx = np.array([model.index(f) for f in np.asarray(y).reshape(-1)])

    def nll(log_t: float) -> float:
        z = ll / math.exp(log_t)
        return float(np.mean(logsumexp(z, axis=1) - z[np.arange(len(idx)), idx]))

    res = minimize_scalar(nll, bounds=(-3.0, 8.0), method="bounded")
    return float(math.exp(res.x))


def fit_size_gains(model: DirectionModel, X: np.ndarray, y: np.ndarray,
                   magnitude: np.ndarray) -> np.ndarray:
    """Per class, the least-squares gain (through the origin) from the projection of the
    symptoms on the class direction to the true magnitude; sets and returns ``size_gain``."""
    P = model.evaluate(X).projection
    y = np.asarray(y).reshape(-1)
    m = np.asarray(magnitude, float).reshape(-1)
    gains = []
    for i, f in enumerate(model.faults):
        p, t = P[y == f, i], m[y == f]
        if p.size == 0:
            raise ValueError(f"no full-size sample of fault {f} to fit its size gain")
        gains.append(float(np.dot(p, t) / max(float(np.dot(p, p)), 1e-12)))
    model.size_gain = np.array(gains)
    return model.size_gain


def size_relative_error(model: DirectionModel, X: np.ndarray, y: np.ndarray,
                        magnitude: np.ndarray) -> np.ndarray:
    """Per class, the relative RMS error of the size estimate (NaN for a class without
    samples); sets and returns ``size_rel_sd``."""
    P = model.evaluate(X).projection
    y = np.asarray(y).reshape(-1)
    m = np.asarray(magnitude, float).reshape(-1)
    rel = []
    for i, f in enumerate(model.faults):
        est = model.size_gain[i] * np.maximum(P[y == f, i], 0.0)
        t = m[y == f]
        rel.append(float(np.sqrt(np.mean(((est - t) / t) ** 2))) if t.size else math.nan)
    model.size_rel_sd = np.array(rel)
    return model.size_rel_sd


def save_direction_model(path: str | Path, model: DirectionModel, *,
                         metadata: Mapping[str, Any] | None = None) -> Path:
    """Write the model as one readable JSON file (no pickle, no weights file)."""
    p = Path(path).with_suffix(".json")
    scfg = model.symptom_config
    d = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "versions": library_versions(),
        "faults": list(model.faults), "mean": model.mean.tolist(), "cov": model.cov.tolist(),
        "temperature": model.temperature, "min_norm": model.min_norm,
        "max_distance": None if math.isinf(model.max_distance) else model.max_distance,
        "size_gain": None if model.size_gain is None else jsonable(model.size_gain.tolist()),
        "size_rel_sd": None if model.size_rel_sd is None
        else jsonable(model.size_rel_sd.tolist()),
        "size_units": list(model.size_units),
        "noise_cov": None if model.noise_cov is None else model.noise_cov.tolist(),
        "share_limit": None if model.share_limit is None
        else jsonable(model.share_limit.tolist()),
        "corr_limit": None if model.corr_limit is None
        else jsonable(model.corr_limit.tolist()),
        "onset": None if model.onset_mean is None else {
            "mean": model.onset_mean.tolist(), "cov": model.onset_cov.tolist()},
        "class_model": None if model.class_model is None else {
            **mlp_to_dict(model.class_model), "temperature": model.class_temperature,
            "weight": model.class_weight},
        "symptoms": None if scfg is None else scfg.to_dict(),
        "residual_stats": None if model.residual_mu is None else {
            "mu": model.residual_mu.tolist(), "sigma": model.residual_sigma.tolist()},
        "training": jsonable(model.training), "extra": jsonable(dict(metadata or {})),
    }
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(d, indent=1, allow_nan=False) + "\n")
    return p


def _floats(v: list | None) -> np.ndarray | None:
    """A JSON list with None for non-finite entries back to floats."""
    return None if v is None else np.array([math.nan if x is None else x for x in v], float)


def _limits(v: list | None, none: float = math.inf) -> np.ndarray | None:
    """Limits from JSON: None entries are no limit (``none``: inf for an upper limit, -inf for
    a lower one), as :func:`jsonable` wrote."""
    return None if v is None else np.array([none if x is None else x for x in v], float)


def load_direction_model(path: str | Path) -> tuple[DirectionModel, dict[str, Any]]:
    """Load a model written by :func:`save_direction_model`.

    Raises:
        gt_fdi.ident.io.ModelFileError: missing or unreadable file, wrong format, bad content.
    """
    p = Path(path).with_suffix(".json")
    d = read_json(p, "isolator file not found", "unreadable isolator file: {exc}")
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ModelFileError(p, f"format is {d.get('format') if isinstance(d, dict) else d!r}, "
                                f"expected {FORMAT!r}")
    if d.get("format_version") != FORMAT_VERSION:
        raise ModelFileError(p, f"format_version {d.get('format_version')!r} unsupported")
    try:
        st = d.get("residual_stats")
        cm = d.get("class_model")  # absent or None: class probabilities from the directions
        on = d.get("onset")  # absent or None: one Gaussian per class
        model = DirectionModel(
            faults=tuple(d["faults"]), mean=d["mean"], cov=d["cov"],
            temperature=float(d["temperature"]), min_norm=float(d["min_norm"]),
            max_distance=math.inf if d["max_distance"] is None else float(d["max_distance"]),
            size_gain=_floats(d.get("size_gain")), size_rel_sd=_floats(d.get("size_rel_sd")),
            size_units=tuple(d.get("size_units") or ()),
            noise_cov=d.get("noise_cov"),
            class_model=None if cm is None else mlp_from_dict(cm),
            class_temperature=1.0 if cm is None else float(cm["temperature"]),
            class_weight=0.0 if cm is None else float(cm["weight"]),
            symptom_config=None if d.get("symptoms") is None
            else SymptomConfig.from_dict(d["symptoms"]),
            residual_mu=None if st is None else st["mu"],
            residual_sigma=None if st is None else st["sigma"],
            share_limit=_limits(d.get("share_limit")),
            corr_limit=_limits(d.get("corr_limit"), -math.inf),
            onset_mean=None if on is None else on["mean"],
            onset_cov=None if on is None else on["cov"],
            training=dict(d.get("training") or {}))
    except (KeyError, TypeError, ValueError, AttributeError, np.linalg.LinAlgError) as e:
        raise ModelFileError(p, f"bad isolator content: {e}") from e
    if (model.symptom_config is not None
            and model.symptom_config.n_features(model.channels) != model.n_in):
        raise ModelFileError(p, f"symptom settings give "
                                f"{model.symptom_config.n_features(model.channels)} "
                                f"symptoms but the class means have {model.n_in}")
    for name in ("share_limit", "corr_limit"):
        v = getattr(model, name)
        if v is not None and v.shape != (len(model.faults),):
            raise ModelFileError(p, f"{name} has {v.size} entries for {len(model.faults)} "
                                    "classes")
    return model, d
