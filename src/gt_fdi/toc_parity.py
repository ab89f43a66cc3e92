"""Parity residual of toc: the compressor outlet temperature against a linear relation with the
other measured signals, an input of the sequential detector beside the bank.

The bank's toc predictor sees only av and ff, so its free-run residual carries a slow model
error beside the thermocouple's noise (rms 0.88 K against 0.70 K of noise on the validation
runs, autocorrelated), and the detector's whitening shrinks a thermocouple drift with it. The
pressures and the torque respond to the compressor's state as toc does, so toc follows from
them closely: ``r(k) = toc(k) - (b + sum_c sum_j theta[c, j] z_c(k - j))``, z_c the
standardised av, ff, qoc, pocc, pccb, lags j = 0 .. L-1, fitted by least squares on the bank's
fault-free training runs (:mod:`gt_fdi.training.toc_parity`). A drift of the thermocouple moves
toc and none of the signals it is predicted from, so it passes whole into r; a gas-path fault
moves both sides and shows less.

One core serves the residual node (:class:`TocParityStream`, one sample at a time, Python
floats), offline runs (:meth:`TocParityModel.residuals`, vectorised over time) and the fleet
(:class:`TocParityBatch`, vectorised over turbines): the same operations in the same order,
so all three give the same bits. A non-finite value, a rejected sample or a gap empties the
delay line; r is not ready until L good samples have refilled it.

The file ``models/toc_parity.json`` (a few KB) holds the coefficients and is validated on load
(:func:`load_toc_parity`, :class:`gt_fdi.ident.ModelFileError` naming the file and the fault).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi.ident import ModelFileError
from gt_fdi.modelfile import jsonable, read_model_doc
from gt_fdi.paths import models_dir

__all__ = ["TOC_PARITY_FILE", "FORMAT", "PREDICTORS", "COLUMNS", "CHANNEL", "TocParityModel",
           "TocParityStream", "TocParityBatch", "load_toc_parity"]

TOC_PARITY_FILE = "toc_parity.json"
FORMAT, FORMAT_VERSION = "gt_fdi.toc_parity", 1
#: the signals toc is predicted from, and their columns of a measurement row
PREDICTORS = ("av", "ff", "qoc", "pocc", "pccb")
COLUMNS = (0, 1, 2, 4, 5)
TOC = 3
#: the detector's name of this channel
CHANNEL = "toc_parity"


@dataclass
class TocParityModel:
    """The fitted relation: ``lags`` L, standardisation ``mean``/``std`` of the predictors,
    coefficients ``theta`` ``(len(PREDICTORS), L)`` (theta[c, j] multiplies z_c(k - j)) and
    intercept ``bias`` [K]; ``metadata``: the training record."""

    lags: int
    mean: np.ndarray
    std: np.ndarray
    theta: np.ndarray
    bias: float
    metadata: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    def __post_init__(self) -> None:
        self.mean = np.asarray(self.mean, float).reshape(-1)
        self.std = np.asarray(self.std, float).reshape(-1)
        self.theta = np.asarray(self.theta, float).reshape(len(PREDICTORS), -1)
        n = len(PREDICTORS)
        if not (isinstance(self.lags, int) and self.lags >= 1):
            raise ValueError(f"lags must be an integer >= 1, got {self.lags!r}")
        if self.mean.shape != (n,) or self.std.shape != (n,) or \
                self.theta.shape != (n, self.lags):
            raise ValueError(f"shapes: mean {self.mean.shape}, std {self.std.shape}, theta "
                             f"{self.theta.shape}; expected ({n},), ({n},), ({n}, {self.lags})")
        vals = np.r_[self.mean, self.std, self.theta.ravel(), self.bias]
        if not np.all(np.isfinite(vals)) or np.any(self.std <= 0):
            raise ValueError("coefficients must be finite, std > 0")
        # the per-tap order every form accumulates in: bias, then c-major, j-minor
        self._taps = [(c, j, float(self.theta[c, j])) for c in range(n)
                      for j in range(self.lags)]

    def stream(self) -> TocParityStream:
        return TocParityStream(self)

    @property
    def validation_rms(self) -> float | None:
        """The residual's rms on the bank's fault-free validation runs at the chosen lags [K]
        (the training record's ``selection``; None when the record lacks it)."""
        rms = (self.metadata.get("selection") or {}).get("validation_rms_K") or {}
        x = rms.get(str(self.lags))
        return float(x) if isinstance(x, (int, float)) and x > 0 else None

    def fir(self, toc: Any, z: Any) -> Any:
        """``toc - (bias + sum theta z)`` where ``z(c, j)`` gives z_c(k - j): floats or arrays
        (over time or over turbines), the same operations in the same order."""
        acc = self.bias
        for c, j, t in self._taps:
            acc = acc + t * z(c, j)
        return toc - acc

    def residuals(self, measurements: np.ndarray) -> dict[str, np.ndarray]:
        """``{"residual", "ready"}`` of one run ``(N, 6)`` (rows in sample order, no gaps):
        what the stream gives sample by sample (a non-finite row restarts the delay line)."""
        m = np.asarray(measurements, float)
        n, L = len(m), self.lags
        Z = (m[:, COLUMNS] - self.mean) / self.std
        good = np.all(np.isfinite(m[:, (*COLUMNS, TOC)]), axis=1)
        k = np.arange(n)
        last_bad = np.maximum.accumulate(np.where(good, -1, k))
        ready = good & (k - last_bad >= L)  # L consecutive good samples ending at k
        Zp = np.vstack([np.zeros((L - 1, Z.shape[1])), np.where(good[:, None], Z, 0.0)])
        r = self.fir(m[:, TOC], lambda c, j: Zp[L - 1 - j:L - 1 - j + n, c])
        return {"residual": np.where(ready, r, np.nan), "ready": ready}

    def to_dict(self) -> dict[str, Any]:
        core = {"lags": self.lags, "mean": self.mean.tolist(), "std": self.std.tolist(),
                "theta": self.theta.tolist(), "bias": self.bias}
        return jsonable({"format": FORMAT, "format_version": FORMAT_VERSION,
                         "predictors": list(PREDICTORS), "output": "toc", "units": "K",
                         **core, "coefficients_sha256": _sha(core), "extra": self.metadata})

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")
        return path


class TocParityStream:
    """The parity residual of one run or turbine, one measurement row at a time."""

    def __init__(self, model: TocParityModel) -> None:
        self.model = model
        # per predictor its delay line, newest first, and its coefficients in the same order
        self._z: list[deque[float]] = [deque(maxlen=model.lags) for _ in PREDICTORS]
        self._theta = [row.tolist() for row in model.theta]
        self._ms = list(zip(model.mean.tolist(), model.std.tolist(), strict=True))

    def reset(self) -> None:
        """Empty the delay line (a gap, a restart, a rejected sample)."""
        for d in self._z:
            d.clear()

    def push(self, values: list[float]) -> float:
        """Feed one row (av, ff, qoc, toc, pocc, pccb); the residual [K], NaN until ready.
        :meth:`TocParityModel.fir` on floats: the same operations in the same order."""
        toc = float(values[TOC])
        row = [float(values[i]) for i in COLUMNS]
        if not (math.isfinite(toc) and all(math.isfinite(x) for x in row)):
            self.reset()
            return math.nan
        for d, x, (a, s) in zip(self._z, row, self._ms, strict=True):
            d.appendleft((x - a) / s)
        if len(self._z[0]) < self.model.lags:
            return math.nan
        acc = self.model.bias
        for th, d in zip(self._theta, self._z, strict=True):
            for t, x in zip(th, d, strict=True):
                acc = acc + t * x
        return toc - acc


class TocParityBatch:
    """The parity residual of ``n`` turbines at once (the fleet): row i equals what a
    :class:`TocParityStream` fed turbine i's rows returns."""

    def __init__(self, model: TocParityModel, n: int) -> None:
        self.model, self.n = model, int(n)
        self._z = np.zeros((model.lags, len(PREDICTORS), self.n))  # [j, c, i], newest j = 0
        self._fill = np.zeros(self.n, np.int64)

    def reset(self, mask: np.ndarray) -> None:
        self._fill[np.asarray(mask, bool)] = 0

    def push(self, good: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows ``good`` (finite, accepted) enter their delay lines, the others keep theirs;
        ``(residual (n,), ready (n,))``, NaN where not ready."""
        mo = self.model
        v = np.asarray(values, float)
        g = np.asarray(good, bool) & np.all(np.isfinite(v[:, (*COLUMNS, TOC)]), axis=1)
        self._fill[np.asarray(good, bool) & ~g] = 0
        z = ((v[:, COLUMNS] - mo.mean) / mo.std).T  # (c, i)
        shifted = np.concatenate([z[None], self._z[:-1]])
        self._z = np.where(g[None, None, :], shifted, self._z)
        self._fill = np.where(g, np.minimum(self._fill + 1, mo.lags), self._fill)
        ready = g & (self._fill >= mo.lags)
        if not ready.any():
            return np.full(self.n, np.nan), ready
        Z = self._z
        r = mo.fir(v[:, TOC], lambda c, j: Z[j, c])
        return np.where(ready, r, np.nan), ready


def _sha(core: dict[str, Any]) -> str:
    text = json.dumps(core, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def load_toc_parity(path: str | Path | None = None) -> TocParityModel:
    """Load and validate ``models/toc_parity.json`` (a directory: the file inside it)."""
    p, d = read_model_doc(path, models_dir() / TOC_PARITY_FILE, "toc parity model", FORMAT,
                          FORMAT_VERSION)
    if d.get("predictors") != list(PREDICTORS):
        raise ModelFileError(p, f"predicts toc from {d.get('predictors')}, expected "
                                f"{list(PREDICTORS)}")
    try:
        core = {k: d[k] for k in ("lags", "mean", "std", "theta", "bias")}
    except KeyError as exc:
        raise ModelFileError(p, f"lacks required key {exc.args[0]!r}") from exc
    if _sha(core) != d.get("coefficients_sha256"):
        raise ModelFileError(p, "coefficients were edited after training: their SHA-256 "
                                "does not match coefficients_sha256")
    try:
        return TocParityModel(core["lags"], np.asarray(core["mean"], float),
                              np.asarray(core["std"], float), np.asarray(core["theta"], float),
                              float(core["bias"]), dict(d.get("extra") or {}), p)
    except (TypeError, ValueError) as exc:
        raise ModelFileError(p, str(exc)) from exc
