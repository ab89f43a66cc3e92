"""Fuel-path residual: the measured fuel flow ``ff`` against a predictor of it built from its
own past and the valve-angle history.

The four predictors of the residual bank all take ``ff`` as an input, so a fault upstream of
the fuel meter (f4, friction in the fuel actuator) looks healthy to them: given the fuel that
was actually delivered, the gas path behaves normally. This model watches the fuel path
itself. In the plant the valve angle ``av`` reaches ``ff`` only through the shaft: the valve
sets the turbine back pressure, the shaft speed answers, the PI governor turns the speed error
into a fuel demand and the actuator (a first-order lag, plus stiction and Coulomb friction
under f4) delivers it. The generator load, which moves the fuel most, is not measured, so the
predictor is one-step-ahead (series-parallel): ``ff_hat(k)`` from ``ff(k-1) .. ff(k-ny)`` and
``av(k-d) ..``. Healthy, the delivered fuel follows the governor smoothly; with friction it
sticks and then slips, which the one-step predictor cannot follow.

One core (:class:`FuelPathStream`, around :class:`gt_fdi.ident.StreamingPredictor`) serves both
the node (one sample at a time) and offline use (:meth:`FuelPathModel.residuals` pushes every
sample through a fresh stream), so the two agree sample by sample. A non-finite or impossible
value, or a gap in the sample index, empties the delay line; the residual is not ready until it
has refilled.

The model file ``models/fuel_path.json`` holds everything (weights included, a few KB) and is
validated on load (:func:`load_fuel_path`), raising :class:`gt_fdi.ident.ModelFileError` with
the file and the mismatch.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi.detect import ThresholdBand
from gt_fdi.ident import ModelFileError
from gt_fdi.ident.normalise import Normaliser
from gt_fdi.ident.predictor import ARXPredictor, MLPPredictor, NNARXPredictor
from gt_fdi.ident.regressors import NNARXOrders
from gt_fdi.modelfile import jsonable, read_model_doc
from gt_fdi.paths import models_dir

__all__ = ["FUEL_PATH_FILE", "FORMAT", "FORMAT_VERSION", "FuelPathModel", "FuelPathStream",
           "FuelStep", "load_fuel_path", "weights_sha256"]

FUEL_PATH_FILE = "fuel_path.json"
FORMAT = "gt_fdi.fuel_path"
FORMAT_VERSION = 1
INPUT_NAMES = ("av",)
OUTPUT = "ff"
#: physically possible values (SI units); outside them a sample is rejected
RANGE = {"av": (0.0, math.pi / 2), "ff": (0.0, 10.0)}
_KINDS: dict[str, type[NNARXPredictor]] = {"arx": ARXPredictor, "mlp": MLPPredictor}


@dataclass
class FuelStep:
    """One sample of the fuel-path residual (``residual`` NaN when not ready)."""

    residual: float
    alarm: bool
    ready: bool
    reason: str = ""  # "", "filling", "rejected: ..."


_AV_LO, _AV_HI = RANGE["av"]
_FF_LO, _FF_HI = RANGE["ff"]


def _why_bad(av: float, ff: float) -> str | None:
    if _AV_LO <= av <= _AV_HI and _FF_LO <= ff <= _FF_HI:  # NaN compares false
        return None
    for name, x in (("av", av), ("ff", ff)):
        lo, hi = RANGE[name]
        if not math.isfinite(x):
            return f"{name} is {x}"
        if not lo <= x <= hi:
            return f"{name} = {x:g} outside [{lo:g}, {hi:g}]"
    return None


class FuelPathStream:
    """Streaming fuel-path residual for one run: ``r(k) = ff(k) - ff_hat(k)`` and its alarm."""

    def __init__(self, model: FuelPathModel, beta: float | None = None) -> None:
        self.model = model
        self._pred = model.predictor.streamer("one_step")
        self.set_beta(model.beta if beta is None else beta)

    @property
    def warmup(self) -> int:
        return self._pred.warmup

    def set_beta(self, beta: float) -> None:
        self.band = self.model.band(beta).with_beta(beta)  # with_beta checks beta > 0
        self._lo, self._hi = float(self.band.lower[0]), float(self.band.upper[0])

    def reset(self) -> None:
        """Empty the delay line (a gap, a restart, a rejected sample)."""
        self._pred.reset()

    def push(self, av: float, ff: float) -> FuelStep:
        """Feed one sample's valve angle [rad] and measured fuel flow [kg/s]."""
        av, ff = float(av), float(ff)
        why = _why_bad(av, ff)
        if why:
            self.reset()
            return FuelStep(math.nan, False, False, f"rejected: {why}")
        ff_hat, ready = self._pred.push((av,), ff)
        if not ready:
            return FuelStep(math.nan, False, False, "filling")
        r = ff - ff_hat
        return FuelStep(r, not self._lo <= r <= self._hi, True)  # the band's own rule


@dataclass
class FuelPathModel:
    """A trained fuel-path predictor (input av, output ff) with its fault-free band.

    Attributes:
        predictor: ARX or NNARX MLP predictor of ``ff`` (inputs ``("av",)``), one-step mode.
        mu, sigma: mean and standard deviation of the fault-free residual [kg/s].
        beta: default band width (the paper's Eq. 3: mu +- beta*sigma).
        metadata: everything else the file records (selection, training, data).
        path: the file it was loaded from, if any.
    """

    predictor: NNARXPredictor
    mu: float
    sigma: float
    beta: float = 2.0
    metadata: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None

    def __post_init__(self) -> None:
        if tuple(self.predictor.input_names) != INPUT_NAMES or self.predictor.name != OUTPUT:
            raise ValueError(f"a fuel-path predictor maps {INPUT_NAMES} to {OUTPUT!r}, got "
                             f"{tuple(self.predictor.input_names)} -> {self.predictor.name!r}")
        if not (math.isfinite(self.mu) and math.isfinite(self.sigma) and self.sigma > 0):
            raise ValueError(f"need a finite mu and sigma > 0, got mu={self.mu}, "
                             f"sigma={self.sigma}")

    @property
    def warmup(self) -> int:
        return self.predictor.orders.max_lag

    def band(self, beta: float | None = None) -> ThresholdBand:
        """The band mu +- beta*sigma (one entry) at ``beta`` (default: the model's)."""
        return ThresholdBand(np.array([self.mu]), np.array([self.sigma]),
                             float(self.beta if beta is None else beta))

    def stream(self, beta: float | None = None) -> FuelPathStream:
        """A fresh streaming residual (empty delay line)."""
        return FuelPathStream(self, beta)

    def residuals(self, av: np.ndarray, ff: np.ndarray, *, samples: np.ndarray | None = None,
                  beta: float | None = None) -> dict[str, np.ndarray]:
        """Residuals of a whole run: every sample pushed through one fresh stream.

        ``samples`` (default ``0..N-1``): a forward jump or a step back empties the delay line,
        as a gap does in the node. Returns ``{"residual": (N,), "alarm": (N,) bool,
        "ready": (N,) bool}``, the residual NaN where not ready.
        """
        av = np.asarray(av, dtype=np.float64).reshape(-1)
        ff = np.asarray(ff, dtype=np.float64).reshape(-1)
        N = av.shape[0]
        if ff.shape != (N,):
            raise ValueError(f"av and ff must have the same length, got {N} and {ff.shape}")
        k = np.arange(N) if samples is None else np.asarray(samples, dtype=np.int64)
        if k.shape != (N,):
            raise ValueError(f"samples must be ({N},), got {k.shape}")
        st = self.stream(beta)
        R, A, rd = np.full(N, np.nan), np.zeros(N, bool), np.zeros(N, bool)
        for i in range(N):
            if i and k[i] != k[i - 1] + 1:
                st.reset()
            s = st.push(av[i], ff[i])
            R[i], A[i], rd[i] = s.residual, s.alarm, s.ready
        return {"residual": R, "alarm": A, "ready": rd}

    # -- file ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        p = self.predictor
        w = {k: np.asarray(v, float).reshape(-1).tolist() for k, v in p.weights().items()}
        core = {"kind": p.kind, "orders": p.orders.to_dict(), "n_hidden": p.n_hidden,
                "normalisation": p.normaliser.to_dict(), "weights": w}
        return jsonable({
            "format": FORMAT, "format_version": FORMAT_VERSION,
            "input_names": list(INPUT_NAMES), "output": OUTPUT, "mode": "one_step",
            "units": {"av": "rad", "ff": "kg/s", "residual": "kg/s"},
            **core,
            "weights_sha256": weights_sha256(core),
            "thresholds": {"mu": self.mu, "sigma": self.sigma},
            "beta_default": self.beta,
            "training": p.info,
            "extra": self.metadata,
        })

    def save(self, path: str | Path) -> Path:
        """Write the model file (JSON, weights inside)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")
        return path


def weights_sha256(core: Mapping[str, Any]) -> str:
    """SHA-256 of the model's defining entries (kind, orders, neurons, normalisation,
    weights) in canonical JSON: a hand edit of any of them is caught on load."""
    keys = ("kind", "orders", "n_hidden", "normalisation", "weights")
    text = json.dumps({k: core.get(k) for k in keys}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _need(d: Any, key: str, file: Path) -> Any:
    if not isinstance(d, Mapping) or key not in d:
        raise ModelFileError(file, f"lacks required key {key!r}")
    return d[key]


def load_fuel_path(path: str | Path | None = None) -> FuelPathModel:
    """Load and validate a fuel-path model (default ``models/fuel_path.json``; a directory
    means the file of that name inside it).

    Raises:
        ModelFileError: missing or unreadable file, wrong format, or weights, orders,
            normalisation or thresholds inconsistent with each other.
    """
    p, d = read_model_doc(path, models_dir() / FUEL_PATH_FILE, "fuel-path model", FORMAT,
                          FORMAT_VERSION)
    if list(_need(d, "input_names", p)) != list(INPUT_NAMES) or _need(d, "output", p) != OUTPUT:
        raise ModelFileError(p, f"maps {d['input_names']} -> {d['output']!r}, expected "
                                f"{list(INPUT_NAMES)} -> {OUTPUT!r}")
    if _need(d, "mode", p) != "one_step":
        raise ModelFileError(p, f"mode {d['mode']!r}: the fuel-path residual is one-step")
    kind = _need(d, "kind", p)
    if kind not in _KINDS:
        raise ModelFileError(p, f"unknown kind {kind!r}; expected one of {sorted(_KINDS)}")
    if weights_sha256(d) != _need(d, "weights_sha256", p):
        raise ModelFileError(p, "kind, orders, normalisation or weights were edited after "
                                "training: their SHA-256 does not match weights_sha256")
    try:
        orders = NNARXOrders.from_dict(_need(d, "orders", p))
        nz = Normaliser.from_dict(_need(d, "normalisation", p))
        n_hidden = int(_need(d, "n_hidden", p))
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(p, f"bad orders, normalisation or n_hidden ({exc})") from exc
    if orders.n_inputs != len(INPUT_NAMES) or nz.n_inputs != len(INPUT_NAMES):
        raise ModelFileError(p, f"orders/normalisation for {orders.n_inputs}/{nz.n_inputs} "
                                f"inputs, expected {len(INPUT_NAMES)}")
    if not all(math.isfinite(s) and s > 0 for s in (nz.y_std, *nz.u_std)):
        raise ModelFileError(p, "normalisation std must be finite and > 0")
    cls = _KINDS[kind]
    shapes = cls.weight_shapes(orders.n_regressors, n_hidden)
    declared = _need(d, "weights", p)
    if not isinstance(declared, Mapping) or set(declared) != set(shapes):
        names = sorted(declared) if isinstance(declared, Mapping) else declared
        raise ModelFileError(p, f"weights {names} do not match the {kind} kind "
                                f"{sorted(shapes)}")
    arrays = {}
    for k, shape in shapes.items():
        try:
            a = np.asarray(declared[k], dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ModelFileError(p, f"weight {k!r} is not numeric ({exc})") from exc
        if a.size != int(np.prod(shape)):
            raise ModelFileError(p, f"weight {k!r} has {a.size} values, orders and neurons "
                                    f"imply shape {shape}")
        if not np.all(np.isfinite(a)):
            raise ModelFileError(p, f"weight {k!r} contains non-finite values")
        arrays[k] = a.reshape(shape)
    thr = _need(d, "thresholds", p)
    try:
        mu, sigma = float(_need(thr, "mu", p)), float(_need(thr, "sigma", p))
    except (TypeError, ValueError) as exc:
        raise ModelFileError(p, f"thresholds must be numbers ({exc})") from exc
    beta = d.get("beta_default", 2.0)
    try:
        pred = cls(orders, nz, **arrays, name=OUTPUT, input_names=INPUT_NAMES,
                   default_mode="one_step", info=d.get("training") or {})
        return FuelPathModel(pred, mu, sigma, float(beta), dict(d.get("extra") or {}), p)
    except (TypeError, ValueError) as exc:
        raise ModelFileError(p, str(exc)) from exc


def main(argv: list[str] | None = None) -> int:
    """``python -m gt_fdi.fuel_path train [--out DIR] [--seed N]``: this model only, from the
    identification scenarios (``gt-fdi train`` writes it with everything else)."""
    import argparse

    from gt_fdi.dataset import generate, load_split_scenarios
    from gt_fdi.training import TrainConfig
    from gt_fdi.training.fuel_path import train_fuel_path

    ap = argparse.ArgumentParser(prog="python -m gt_fdi.fuel_path",
                                 description="the fuel-path residual model")
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="identify it and write fuel_path.json")
    t.add_argument("--out", default=None, help="model directory (default models/)")
    t.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    splits = {k: v for k, v in load_split_scenarios().items()
              if k in ("train", "validation", "threshold", "modesel")}
    data = generate(splits, purpose="training")
    train_fuel_path(data, TrainConfig.full(args.seed), args.out or models_dir(), progress=print)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
