"""The calibrated sequential detector: whitening, threshold curve against a false-alarm budget.

A :class:`DetectorModel` is a fitted :class:`gt_fdi.sequential.Whitening` plus, per statistic
family, the **threshold curve**: false-alarm episodes per day of the latched decision against
the threshold h, measured on the long fault-free validation runs with the episode counting of
:func:`gt_fdi.metrics.operator_metrics`. A budget (``false_alarms_per_day``) maps to a threshold
by that curve, so a live budget change needs no data:

* where the validation runs hold at least :data:`MIN_INTERP` episodes at the budget, h is
  interpolated on the measured curve (log episodes, linear in h);
* below that (small budgets: 1 per day is half an episode in 12 h of validation time) the tail
  is extrapolated with the fitted exponential law log(rate) = a + b h, weighted least squares on
  the measured points with :data:`MIN_FIT` to :data:`MAX_FIT` episodes (the run length of a
  CUSUM or EWMA grows exponentially with its threshold).

The shipped models live in ``models/detector.json`` (:func:`save_detectors`,
:func:`load_detector`), one entry per residual source (``mlp``: the shipped bank; ``oracle``:
measurement minus the noise-free twins, the oracle reference through the same detector).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gt_fdi.modelfile import ModelFileError, read_json
from gt_fdi.sequential import (
    FAMILIES,
    DetectorConfig,
    SequentialDetector,
    Whitening,
    _segments,
    cusum_channels,
    detect_run,
    latch_run,
    variance_channels,
)

__all__ = ["DETECTOR_FILE", "DETECTOR_FORMAT", "DEFAULT_BUDGET", "BUDGET_RANGE",
           "ThresholdCurve", "DetectorModel", "fit_detector", "check_budget",
           "save_detectors", "load_detector", "load_detector_file"]

DETECTOR_FILE = "detector.json"
DETECTOR_FORMAT = "gt_fdi.detector/1"
#: default false-alarm budget [episodes per day]
DEFAULT_BUDGET = 1.0
#: budgets a node accepts [episodes per day]: one per 100 days to one per minute
BUDGET_RANGE = (0.01, 1440.0)
MIN_INTERP = 10  #: episodes needed on the validation runs to interpolate rather than extrapolate
MIN_FIT, MAX_FIT = 2, 200  #: episode counts of the points the tail law is fitted on
GRID = 160  #: thresholds on the measured curve


def check_budget(budget: Any) -> float:
    """The budget as a float, or ValueError naming the allowed range."""
    lo, hi = BUDGET_RANGE
    if isinstance(budget, bool) or not isinstance(budget, int | float) \
            or not np.isfinite(budget) or not lo <= budget <= hi:
        raise ValueError(f"false_alarms_per_day must be a number in [{lo:g}, {hi:g}] "
                         f"(episodes per day), got {budget!r}")
    return float(budget)


@dataclass(frozen=True)
class ThresholdCurve:
    """Measured episodes against threshold on ``hours`` of validation time, and the tail law."""

    threshold: np.ndarray  #: (G,) increasing
    episodes: np.ndarray  #: (G,) non-increasing episode counts
    hours: float
    a: float  #: tail law: log(episodes per day) = a + b * h
    b: float

    def threshold_for(self, budget: float) -> float:
        """Threshold h whose expected false-alarm episodes per day equal ``budget``."""
        target = check_budget(budget) * self.hours / 24.0
        h, e = self.threshold, self.episodes
        ok = e >= MIN_INTERP
        if ok.any() and target >= MIN_INTERP:
            # last grid point still at or above the target, then log-linear to the next one
            i = int(np.flatnonzero(e >= target)[-1]) if (e >= target).any() else 0
            if i + 1 < len(h) and e[i + 1] > 0 and e[i] > e[i + 1]:
                t = (np.log(e[i]) - np.log(target)) / (np.log(e[i]) - np.log(e[i + 1]))
                return float(h[i] + min(max(t, 0.0), 1.0) * (h[i + 1] - h[i]))
            return float(h[i])
        tail = (np.log(budget) - self.a) / self.b
        junction = float(h[np.flatnonzero(ok)[-1]]) if ok.any() else float(h[0])
        return float(max(tail, junction))

    def episodes_per_day(self, h: float) -> float:
        """Expected episodes per day at threshold ``h`` (tail law)."""
        return float(np.exp(self.a + self.b * h))

    def to_dict(self) -> dict[str, Any]:
        return {"threshold": [float(f"{x:.8g}") for x in self.threshold],
                "episodes": [int(x) for x in self.episodes], "hours": self.hours,
                "tail": {"a": self.a, "b": self.b, "law": "log(episodes per day) = a + b*h"}}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ThresholdCurve:
        h, e = np.asarray(d["threshold"], float), np.asarray(d["episodes"], float)
        a, b = float(d["tail"]["a"]), float(d["tail"]["b"])
        if h.shape != e.shape or h.ndim != 1 or len(h) < 2 or np.any(np.diff(h) <= 0):
            raise ValueError("threshold curve: thresholds must increase, one count each")
        if not (np.isfinite(a) and np.isfinite(b) and b < 0) or float(d["hours"]) <= 0:
            raise ValueError(f"threshold curve: tail law needs b < 0 and hours > 0, got "
                             f"b={b}, hours={d['hours']}")
        return cls(h, e, float(d["hours"]), a, b)

    @classmethod
    def measure(cls, stats: Sequence[np.ndarray], hours: float,
                config: DetectorConfig) -> ThresholdCurve:
        """Episodes of the latched decision on fault-free statistic series (NaN = not ready)
        over a grid of thresholds, and the fitted tail law."""
        from gt_fdi.metrics import operator_metrics

        pooled = np.concatenate([s[np.isfinite(s)] for s in stats])
        lo, hi = np.quantile(pooled, 0.5), float(pooled.max()) * 1.05
        grid = np.linspace(lo, hi, GRID)
        eps = np.zeros(GRID)
        for g, h in enumerate(grid):
            for s in stats:
                ok = np.isfinite(s)
                det = np.zeros(len(s), bool)
                for a, b in _segments(ok):
                    det[a:b] = latch_run(s[a:b], h, config)
                eps[g] += operator_metrics(det, None, ok)["false_alarm_episodes"]
        # below the peak the latch rarely clears (fewer, longer episodes): keep the falling
        # side, where a higher threshold never alarms more often
        peak = int(np.argmax(eps))
        grid, eps = grid[peak:], np.minimum.accumulate(eps[peak:])
        fit = (eps >= MIN_FIT) & (eps <= MAX_FIT)
        if fit.sum() < 3:
            raise ValueError(f"threshold curve: only {int(fit.sum())} thresholds with "
                             f"{MIN_FIT}-{MAX_FIT} episodes; need longer validation runs")
        y = np.log(eps[fit] * 24.0 / hours)
        w = np.sqrt(eps[fit])
        A = np.column_stack([np.ones(int(fit.sum())), grid[fit]])
        a, b = np.linalg.lstsq(A * w[:, None], y * w, rcond=None)[0]
        return cls(grid, eps, float(hours), float(a), float(b))


@dataclass
class DetectorModel:
    """A fitted detector for one residual source, every family's threshold curve."""

    whitening: Whitening
    configs: dict[str, DetectorConfig]
    curves: dict[str, ThresholdCurve]
    family: str  #: the default family
    channels: list[str] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)

    def config(self, family: str | None = None) -> DetectorConfig:
        return self.configs[family or self.family]

    def threshold(self, budget: float = DEFAULT_BUDGET, family: str | None = None) -> float:
        return self.curves[family or self.family].threshold_for(budget)

    def detector(self, budget: float = DEFAULT_BUDGET,
                 family: str | None = None) -> SequentialDetector:
        """A new streaming detector at ``budget`` (one per run or turbine)."""
        return SequentialDetector(self.whitening, self.config(family),
                                  self.threshold(budget, family))

    def run(self, R: np.ndarray, ready: np.ndarray, budget: float = DEFAULT_BUDGET,
            family: str | None = None) -> dict[str, np.ndarray]:
        """Batch detector over one run (equal to :meth:`detector` sample by sample)."""
        return detect_run(R, ready, self.whitening, self.config(family),
                          self.threshold(budget, family))

    def to_dict(self) -> dict[str, Any]:
        return {"channels": self.channels, "default_family": self.family,
                "whitening": self.whitening.to_dict(),
                "families": {f: {"config": self.configs[f].to_dict(),
                                 "curve": self.curves[f].to_dict()} for f in self.configs},
                **self.info}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DetectorModel:
        w = Whitening.from_dict(d["whitening"])
        fam = d["families"]
        configs = {f: DetectorConfig.from_dict(v["config"]) for f, v in fam.items()}
        curves = {f: ThresholdCurve.from_dict(v["curve"]) for f, v in fam.items()}
        if d["default_family"] not in configs:
            raise ValueError(f"default_family {d['default_family']!r} has no curve")
        for f, c in configs.items():
            if c.family != f or c.ar_order != w.order:
                raise ValueError(f"family {f!r}: config {c.family}/AR({c.ar_order}) does not "
                                 f"match the whitening AR({w.order})")
        info = {k: v for k, v in d.items() if k not in ("channels", "default_family",
                                                         "whitening", "families")}
        return cls(w, configs, curves, d["default_family"], list(d.get("channels", [])), info)


def fit_detector(runs: Sequence[tuple[np.ndarray, np.ndarray]], hours: float, *,
                 configs: dict[str, DetectorConfig] | None = None, family: str = "cusum",
                 channels: Sequence[str] = ()) -> DetectorModel:
    """Whitening and threshold curves from fault-free runs ``(R, ready)`` (validation)."""
    configs = configs or {f: DetectorConfig(family=f) for f in FAMILIES}
    orders = {c.ar_order for c in configs.values()}
    if len(orders) != 1:
        raise ValueError(f"every family must share one AR order, got {sorted(orders)}")
    segs = []
    for R, ready in runs:
        ok = np.asarray(ready, bool) & np.all(np.isfinite(R), axis=1)
        segs += [R[a:b] for a, b in _segments(ok)]
    w = Whitening.fit(segs, orders.pop())
    configs = {f: _with_scale(c, runs, w) for f, c in configs.items()}
    curves = {}
    for f, c in configs.items():
        stats = [detect_run(R, ready, w, c)["statistic"] for R, ready in runs]
        curves[f] = ThresholdCurve.measure(stats, hours, c)
    return DetectorModel(w, dict(configs), curves, family, list(channels))


#: quantile of each channel's fault-free CUSUM that becomes its scale
SCALE_QUANTILE = 0.9999


def _with_scale(c: DetectorConfig, runs: Sequence[tuple[np.ndarray, np.ndarray]],
                w: Whitening) -> DetectorConfig:
    """CUSUM: each channel's scale = the :data:`SCALE_QUANTILE` of its own fault-free
    statistic, so that every channel reaches a threshold about equally often (the variance
    side's ``var_scale`` likewise, when it has one)."""
    need_var = c.var_allowance is not None and c.var_scale is None
    if c.family != "cusum" or (c.scale is not None and not need_var):
        return c
    from dataclasses import replace

    G, Q = [], []
    for R, rd in runs:
        ok = np.asarray(rd, bool) & np.all(np.isfinite(R), axis=1)
        for a, b in _segments(ok):
            if b - a > w.order:
                V = np.clip(w.whiten(R[a:b]), -c.clip, c.clip)
                G.append(cusum_channels(V, c.drift))
                if need_var:
                    Q.append(variance_channels(V, c.var_allowance))
    kw = {}
    if c.scale is None:
        kw["scale"] = tuple(float(x) for x in
                            np.quantile(np.concatenate(G), SCALE_QUANTILE, axis=0))
    if need_var:
        kw["var_scale"] = tuple(float(x) for x in
                                np.quantile(np.concatenate(Q), SCALE_QUANTILE, axis=0))
    return replace(c, **kw)


# ----------------------------------------------------------------------------- files


def save_detectors(path: str | Path, models: dict[str, DetectorModel],
                   meta: dict[str, Any]) -> Path:
    """Write ``{source: DetectorModel}`` with metadata to ``path`` (JSON)."""
    p = Path(path)
    doc = {"format": DETECTOR_FORMAT, **meta,
           "sources": {k: m.to_dict() for k, m in models.items()}}
    p.write_text(json.dumps(doc, indent=1) + "\n")
    return p


def load_detector_file(path: str | Path) -> dict[str, Any]:
    """The JSON document of a detector file, its format checked."""
    p = Path(path)
    doc = read_json(p, "detector file not found (run 'gt-fdi train' or "
                       "'python -m gt_fdi.detector_calibration' to write it)",
                    "not valid JSON: {exc}")
    fmt = doc.get("format") if isinstance(doc, dict) else None
    if fmt != DETECTOR_FORMAT:
        raise ModelFileError(p, f"format {fmt!r}, expected {DETECTOR_FORMAT!r}")
    return doc


def load_detector(model_dir: str | Path, source: str = "mlp") -> DetectorModel:
    """The shipped detector of ``source`` (``mlp``, ``oracle``) from ``model_dir``."""
    p = Path(model_dir) / DETECTOR_FILE
    doc = load_detector_file(p)
    if source not in doc.get("sources", {}):
        raise ModelFileError(p, f"no detector for {source!r}; has {sorted(doc['sources'])}")
    try:
        return DetectorModel.from_dict(doc["sources"][source])
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(p, f"{source}: {exc}") from exc
