"""MLP fault classifier trained by Levenberg-Marquardt (the paper's Sec. III-B, Fig. 5, Table 6).

Network: ``k`` symptoms -> ``h1`` tanh -> ``h2`` tanh -> ``n_bits`` sigmoid outputs, default
``h1 = 25``, ``h2 = 15`` and two outputs (the paper's classifier). Inputs are standardised by
the mean and standard deviation of the training patterns, stored with the model. The outputs
are trained towards the binary code word of each pattern's class (:mod:`.codes`) by minimising
the mean squared error over all ``N * n_bits`` output components with
:func:`gt_fdi.ident.lm.levenberg_marquardt` (default 300 epochs; with a validation set, the
network at the minimum validation MSE is kept), and decoded to the nearest code word (Eq. 5).

Flat parameter vector (the order of :func:`unflatten`): ``W1 (h1, k)`` row-major, ``b1``,
``W2 (h2, h1)``, ``b2``, ``W3 (n_bits, h2)``, ``b3``. The Jacobian of the flattened outputs
(row ``n * n_bits + j`` is output ``j`` of pattern ``n``) is computed in closed form by
back-propagating the sigmoid and tanh derivatives (:func:`forward_jacobian`).

Initialisation: Glorot-uniform weights ``U(+-sqrt(6 / (fan_in + fan_out)))`` and zero biases,
drawn from a ``torch.Generator`` seeded with ``seed``, so training is deterministic.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from scipy.special import expit

from gt_fdi.ident.lm import LMConfig, levenberg_marquardt
from gt_fdi.isolate.codes import PAPER_CODES, CodeTable, decode
from gt_fdi.isolate.symptoms import SymptomConfig

__all__ = [
    "ClassifierConfig",
    "FaultClassifier",
    "Classification",
    "train_classifier",
    "forward_jacobian",
    "n_params",
    "unflatten",
    "data_hash",
    "PAPER_HIDDEN",
    "PAPER_EPOCHS",
]

PAPER_HIDDEN = (25, 15)  #: hidden neurons of the paper's classifier
PAPER_EPOCHS = 300  #: LM epochs of the paper's classifier


def _shapes(n_in: int, hidden: tuple[int, int], n_out: int) -> list[tuple[str, tuple[int, ...]]]:
    h1, h2 = hidden
    return [("W1", (h1, n_in)), ("b1", (h1,)), ("W2", (h2, h1)), ("b2", (h2,)),
            ("W3", (n_out, h2)), ("b3", (n_out,))]


def n_params(n_in: int, hidden: tuple[int, int], n_out: int) -> int:
    """Number of parameters of an ``n_in``-``h1``-``h2``-``n_out`` classifier."""
    return sum(math.prod(s) for _, s in _shapes(n_in, hidden, n_out))


def unflatten(
    theta: torch.Tensor, n_in: int, hidden: tuple[int, int], n_out: int
) -> dict[str, torch.Tensor]:
    """Views ``W1, b1, W2, b2, W3, b3`` of the flat parameter vector."""
    P = n_params(n_in, hidden, n_out)
    if tuple(theta.shape) != (P,):
        raise ValueError(f"theta has shape {tuple(theta.shape)}, expected ({P},)")
    out, i = {}, 0
    for name, s in _shapes(n_in, hidden, n_out):
        m = math.prod(s)
        out[name] = theta[i : i + m].view(*s)
        i += m
    return out


def forward_jacobian(
    theta: torch.Tensor, X: torch.Tensor, hidden: tuple[int, int], n_out: int,
    *, jacobian: bool = True,
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Outputs ``(N, n_out)`` and the Jacobian ``(N * n_out, P)`` of the flattened outputs.

    With ``a1 = tanh(W1 x + b1)``, ``a2 = tanh(W2 a1 + b2)``, ``y = sigmoid(W3 a2 + b3)``:
    ``dy_j/dz3_j = y_j (1 - y_j)``, ``D2[j] = dy_j/dz2 = y_j(1-y_j) W3[j] * (1 - a2**2)``,
    ``D1[j] = dy_j/dz1 = (D2[j] W2) * (1 - a1**2)``; the weight derivatives are the outer
    products of these with the layer inputs.
    """
    N, k = X.shape
    p = unflatten(theta, k, hidden, n_out)
    a1 = torch.tanh(torch.addmm(p["b1"], X, p["W1"].T))
    a2 = torch.tanh(torch.addmm(p["b2"], a1, p["W2"].T))
    y = torch.sigmoid(torch.addmm(p["b3"], a2, p["W3"].T))
    if not jacobian:
        return y, None
    h1, h2 = hidden
    c = n_out
    g3 = y * (1.0 - y)  # (N, c)
    D2 = g3[:, :, None] * p["W3"][None, :, :] * (1.0 - a2 * a2)[:, None, :]  # (N, c, h2)
    D1 = torch.matmul(D2, p["W2"]) * (1.0 - a1 * a1)[:, None, :]  # (N, c, h1)
    P = n_params(k, hidden, n_out)
    J = torch.zeros((N, c, P), dtype=X.dtype)
    i = 0
    J[:, :, i : i + h1 * k] = (D1[:, :, :, None] * X[:, None, None, :]).reshape(N, c, h1 * k)
    i += h1 * k
    J[:, :, i : i + h1] = D1
    i += h1
    J[:, :, i : i + h2 * h1] = (D2[:, :, :, None] * a1[:, None, None, :]).reshape(N, c, h2 * h1)
    i += h2 * h1
    J[:, :, i : i + h2] = D2
    i += h2
    # dy_j / dW3[j', m] = delta_jj' g3_j a2_m ; dy_j / db3[j'] = delta_jj' g3_j
    W3J = J[:, :, i : i + c * h2].view(N, c, c, h2)
    b3J = J[:, :, i + c * h2 :]
    for j in range(c):
        W3J[:, j, j, :] = g3[:, j : j + 1] * a2
        b3J[:, j, j] = g3[:, j]
    return y, J.reshape(N * c, P)


def data_hash(X: np.ndarray, y: np.ndarray) -> str:
    """SHA-256 of the training patterns (float64 symptoms and int64 classes, C order)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(X, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(y, dtype=np.int64).tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class ClassifierConfig:
    """Training settings (defaults: the paper's 25/15 neurons, 300 LM epochs).

    Attributes:
        hidden: neurons of the two tanh hidden layers.
        epochs: maximum LM epochs.
        seed: seed of the weight initialisation.
        patience: LM early stopping: epochs without a new validation minimum (only used with
            a validation set; without one, all epochs run unless LM stalls).
        mu_init: initial LM damping.
    """

    hidden: tuple[int, int] = PAPER_HIDDEN
    epochs: int = PAPER_EPOCHS
    seed: int = 0
    patience: int = 20
    mu_init: float = 1e-3

    def __post_init__(self) -> None:
        if len(self.hidden) != 2 or min(self.hidden) < 1:
            raise ValueError(f"hidden must be two positive layer sizes, got {self.hidden}")
        if self.epochs < 0 or self.patience < 1:
            raise ValueError("epochs must be >= 0 and patience >= 1")


@dataclass
class Classification:
    """Decoded classifier answers for ``N`` symptom vectors."""

    fault: np.ndarray  #: (N,) fault codes (UNKNOWN for non-finite symptoms)
    output: np.ndarray  #: (N, n_bits) raw sigmoid outputs
    distance: np.ndarray  #: (N,) Euclidean distance to the chosen code word


@dataclass(eq=False)
class FaultClassifier:
    """A trained classifier: weights, input standardisation, code table and provenance.

    ``residual_mu`` / ``residual_sigma`` and ``symptom_config`` record the threshold-stage
    statistics and symptom filter the training symptoms were computed with, so an online
    isolator can be rebuilt from a saved model (:meth:`gt_fdi.isolate.Isolator.from_classifier`).
    """

    weights: dict[str, np.ndarray]
    input_mean: np.ndarray
    input_std: np.ndarray
    codes: CodeTable = PAPER_CODES
    symptom_config: SymptomConfig | None = None
    residual_mu: np.ndarray | None = None
    residual_sigma: np.ndarray | None = None
    training: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.weights = {k: np.array(v, dtype=np.float64) for k, v in self.weights.items()}
        self.input_mean = np.array(self.input_mean, dtype=np.float64).reshape(-1)
        self.input_std = np.array(self.input_std, dtype=np.float64).reshape(-1)
        expect = _shapes(self.n_in, self.hidden, self.n_out)
        for name, s in expect:
            if name not in self.weights:
                raise ValueError(f"missing weight {name}")
            if self.weights[name].shape != s:
                raise ValueError(f"weight {name} has shape {self.weights[name].shape}, "
                                 f"expected {s}")
        if self.input_mean.shape != (self.n_in,) or self.input_std.shape != (self.n_in,):
            raise ValueError("input_mean/input_std must have one entry per symptom")
        if self.n_out != self.codes.n_bits:
            raise ValueError(f"{self.n_out} outputs but code words have {self.codes.n_bits} bits")
        for name in ("residual_mu", "residual_sigma"):
            v = getattr(self, name)
            if v is not None:
                setattr(self, name, np.array(v, dtype=np.float64).reshape(-1))

    @property
    def n_in(self) -> int:
        return int(self.weights["W1"].shape[1])

    @property
    def hidden(self) -> tuple[int, int]:
        return int(self.weights["W1"].shape[0]), int(self.weights["W2"].shape[0])

    @property
    def n_out(self) -> int:
        return int(self.weights["W3"].shape[0])

    @property
    def theta(self) -> torch.Tensor:
        """The flat parameter vector (float64)."""
        return torch.from_numpy(np.concatenate(
            [self.weights[n].reshape(-1) for n, _ in _shapes(self.n_in, self.hidden, self.n_out)]
        ))

    def outputs(self, symptoms: np.ndarray) -> np.ndarray:
        """Raw sigmoid outputs ``(N, n_bits)`` for symptoms ``(N, k)`` (numpy, float64)."""
        X = np.atleast_2d(np.asarray(symptoms, dtype=np.float64))
        if X.shape[1] != self.n_in:
            raise ValueError(f"symptoms must have {self.n_in} columns, got {X.shape}")
        w = self.weights
        Xn = (X - self.input_mean) / self.input_std
        a1 = np.tanh(Xn @ w["W1"].T + w["b1"])
        a2 = np.tanh(a1 @ w["W2"].T + w["b2"])
        return expit(a2 @ w["W3"].T + w["b3"])

    def classify(self, symptoms: np.ndarray) -> Classification:
        """Outputs decoded to the nearest code word (Eq. 5)."""
        Y = self.outputs(symptoms)
        f, d = decode(Y, self.codes)
        return Classification(fault=f, output=Y, distance=d)


def _glorot(n_in: int, hidden: tuple[int, int], n_out: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(int(seed))
    parts = []
    for name, s in _shapes(n_in, hidden, n_out):
        if name.startswith("W"):
            lim = math.sqrt(6.0 / (s[0] + s[1]))
            parts.append((torch.rand(s, generator=g, dtype=torch.float64) * 2 - 1).reshape(-1)
                         * lim)
        else:
            parts.append(torch.zeros(s[0], dtype=torch.float64))
    return torch.cat(parts)


def train_classifier(
    X: np.ndarray,
    y: np.ndarray,
    codes: CodeTable = PAPER_CODES,
    config: ClassifierConfig | None = None,
    X_val: np.ndarray | None = None,
    y_val: np.ndarray | None = None,
    *,
    symptom_config: SymptomConfig | None = None,
    residual_mu: np.ndarray | None = None,
    residual_sigma: np.ndarray | None = None,
) -> FaultClassifier:
    """Train the classifier on symptom patterns by Levenberg-Marquardt.

    Args:
        X: ``(N, k)`` symptom patterns (e.g. from :func:`gt_fdi.isolate.select_patterns`).
        y: ``(N,)`` fault codes, each a class of ``codes``.
        codes: class code words (default: the paper's f1=00 .. f4=11).
        config: network and training settings.
        X_val, y_val: optional validation patterns; LM then keeps the network at the minimum
            validation MSE and stops after ``config.patience`` epochs without a new minimum.
        symptom_config, residual_mu, residual_sigma: provenance of the symptoms, stored with
            the model for the online isolator.

    Returns:
        The trained :class:`FaultClassifier`; ``training`` records sizes, epochs, MSEs, seed,
        data hash and stop reason.
    """
    cfg = config or ClassifierConfig()
    X = np.asarray(X, dtype=np.float64)
    y = np.asarray(y, dtype=np.int64).reshape(-1)
    if X.ndim != 2 or X.shape[0] != y.shape[0] or X.shape[0] == 0:
        raise ValueError(f"need X (N, k) and y (N,) with N > 0, got {X.shape} and {y.shape}")
    if not np.all(np.isfinite(X)):
        raise ValueError("training symptoms must be finite")
    T = codes.targets(y)
    mean = X.mean(axis=0)
    std = X.std(axis=0)
    std = np.where(std > 1e-12, std, 1.0)
    Xt = torch.from_numpy((X - mean) / std)
    Tt = torch.from_numpy(T.reshape(-1).copy())
    c = codes.n_bits
    hidden = (int(cfg.hidden[0]), int(cfg.hidden[1]))

    def forward(theta: torch.Tensor, with_j: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
        Y, J = forward_jacobian(theta, Xt, hidden, c, jacobian=with_j)
        return Y.reshape(-1), J

    val_fn = None
    n_val = 0
    if X_val is not None and y_val is not None and len(y_val) > 0:
        Xv = torch.from_numpy((np.asarray(X_val, dtype=np.float64) - mean) / std)
        Tv = torch.from_numpy(codes.targets(np.asarray(y_val)))
        n_val = int(Xv.shape[0])

        def val_fn(theta: torch.Tensor) -> float:
            Yv, _ = forward_jacobian(theta, Xv, hidden, c, jacobian=False)
            return float(((Yv - Tv) ** 2).mean())

    theta0 = _glorot(X.shape[1], hidden, c, cfg.seed)
    lm_cfg = LMConfig(max_epochs=cfg.epochs, mu_init=cfg.mu_init,
                      patience=cfg.patience if val_fn is not None else None)
    res = levenberg_marquardt(forward, Tt, theta0, validation_mse=val_fn, config=lm_cfg)
    w = {k: v.detach().numpy().copy()
         for k, v in unflatten(res.theta, X.shape[1], hidden, c).items()}
    classes, counts = np.unique(y, return_counts=True)
    training = {
        "n_train": int(X.shape[0]),
        "n_val": n_val,
        "patterns_per_class": {str(int(a)): int(b) for a, b in zip(classes, counts, strict=True)},
        "epochs_max": cfg.epochs,
        "epochs_run": res.n_epochs,
        "best_epoch": res.best_epoch,
        "stop_reason": res.stop_reason,
        "train_mse": res.best_train_mse,
        "val_mse": res.best_val_mse if val_fn is not None else None,
        "seed": cfg.seed,
        "patience": cfg.patience,
        "mu_init": cfg.mu_init,
        "data_sha256": data_hash(X, y),
        "wall_time_s": res.wall_time[-1] if res.wall_time else 0.0,
    }
    return FaultClassifier(weights=w, input_mean=mean, input_std=std, codes=codes,
                           symptom_config=symptom_config, residual_mu=residual_mu,
                           residual_sigma=residual_sigma, training=training)
