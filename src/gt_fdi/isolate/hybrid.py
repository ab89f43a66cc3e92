"""Class probabilities from the coded MLP, for the hybrid isolator.

The paper's classifier (:class:`gt_fdi.isolate.FaultClassifier`, binary code words decoded to
the nearest word) separates the four faults better per sample than the signature directions,
but gives no probability. Here its sigmoid outputs are read as independent bits: with the
pre-sigmoid outputs ``z`` (logits) and a temperature ``T``, a class with code word ``w`` has the
log-likelihood ``sum_j w_j log sigmoid(z_j / T) + (1 - w_j) log sigmoid(-z_j / T)``; the class
probabilities are their softmax over the code table (for a complete table, such as the
paper's four two-bit words, the softmax changes nothing). ``T`` is fitted on validation
patterns by minimising the negative log-likelihood of the true class, as for the direction
model, so the probabilities are calibrated.

The products are one-row products stacked over the rows, so a row's answer does not depend on
how many rows are evaluated with it (a streaming isolator and a batched one agree bit for bit).
The network is stored inside the isolator's JSON file (:func:`mlp_to_dict`): 647 numbers for the
25-15-2 network.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.special import log_expit, logsumexp

from gt_fdi.isolate.classifier import FaultClassifier
from gt_fdi.isolate.codes import CodeTable

__all__ = ["code_loglik", "code_posterior", "fit_code_temperature", "mlp_from_dict",
           "mlp_logits", "mlp_to_dict"]


def mlp_logits(clf: FaultClassifier, symptoms: np.ndarray) -> np.ndarray:
    """Pre-sigmoid outputs ``(N, n_bits)`` of ``clf`` for finite symptom rows ``(N, k)``,
    each row computed as a one-row product (``expit`` of them is ``clf.outputs``)."""
    w = clf.weights
    x = (np.atleast_2d(np.asarray(symptoms, np.float64)) - clf.input_mean) / clf.input_std
    a1 = np.tanh(np.matmul(x[:, None, :], w["W1"].T)[:, 0] + w["b1"])
    a2 = np.tanh(np.matmul(a1[:, None, :], w["W2"].T)[:, 0] + w["b2"])
    return np.matmul(a2[:, None, :], w["W3"].T)[:, 0] + w["b3"]


def code_loglik(logits: np.ndarray, codes: CodeTable, temperature: float = 1.0) -> np.ndarray:
    """Per-class log-likelihoods ``(N, C)`` of the bits ``sigmoid(logits / T)`` (elementwise
    sums, no matrix product: a row does not depend on the other rows)."""
    z = np.atleast_2d(np.asarray(logits, np.float64)) / float(temperature)
    W = codes.words[None]
    return np.sum(log_expit(z)[:, None, :] * W + log_expit(-z)[:, None, :] * (1.0 - W), axis=2)


def code_posterior(logits: np.ndarray, codes: CodeTable, temperature: float = 1.0
                   ) -> np.ndarray:
    """Calibrated class probabilities ``(N, C)`` (softmax of :func:`code_loglik`)."""
    ll = code_loglik(logits, codes, temperature)
    e = np.exp(ll - ll.max(axis=1, keepdims=True))
    return e / e.sum(axis=1, keepdims=True)


def fit_code_temperature(clf: FaultClassifier, X: np.ndarray, y: np.ndarray) -> float:
    """Temperature minimising the validation negative log-likelihood of the true class."""
    z = mlp_logits(clf, X)
    idx = np.array([clf.codes.index(f) for f in np.asarray(y).reshape(-1)])

    def nll(log_t: float) -> float:
        ll = code_loglik(z, clf.codes, math.exp(log_t))
        return float(np.mean(logsumexp(ll, axis=1) - ll[np.arange(len(idx)), idx]))

    res = minimize_scalar(nll, bounds=(-3.0, 5.0), method="bounded")
    return float(math.exp(res.x))


def mlp_to_dict(clf: FaultClassifier) -> dict[str, Any]:
    """The network as JSON-ready lists (weights, input standardisation, code table)."""
    return {"weights": {k: v.tolist() for k, v in clf.weights.items()},
            "input_mean": clf.input_mean.tolist(), "input_std": clf.input_std.tolist(),
            "codes": clf.codes.to_dict(), "training": clf.training}


def mlp_from_dict(d: dict[str, Any]) -> FaultClassifier:
    """The inverse of :func:`mlp_to_dict` (ValueError/KeyError/TypeError on bad content)."""
    w = {k: np.asarray(v, np.float64) for k, v in d["weights"].items()}
    if not all(np.all(np.isfinite(v)) for v in w.values()):
        raise ValueError("class network weights must be finite")
    return FaultClassifier(weights=w, input_mean=d["input_mean"], input_std=d["input_std"],
                           codes=CodeTable.from_dict(d["codes"]),
                           training=dict(d.get("training") or {}))
