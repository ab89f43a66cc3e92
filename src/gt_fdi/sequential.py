"""Sequential change detection on the residual vector, with a latched decision.

The residuals of the free-run predictor bank are autocorrelated and correlated with each other,
so a plain band on each residual either alarms constantly or reacts late. The detector here
works in three stages, for a residual vector of any width m:

1. **Whitening** (:class:`Whitening`, fitted on fault-free validation residuals): each channel
   is standardised, e = (r - mu) / sigma, then prewhitened by its own AR(p) model,
   eps = e(k) - sum_j a_j e(k - j), scaled by the innovation standard deviation, and the
   channels are decorrelated with the inverse Cholesky factor of the innovations' covariance:
   v = W eps / s. On fault-free data v is close to white, zero-mean, unit covariance. Each
   component is then clipped to [-c, c] (``clip``): a single spike (the fuel-path residual
   jumps when the unmeasured load steps) adds at most c to a statistic, while a persistent
   change still accumulates.
2. **Statistic** (one of :data:`FAMILIES`):

   ``cusum``  per channel two-sided CUSUM, g+ = max(0, g+ + v - d), g- = max(0, g- - v - d)
              (allowance d in whitened sigmas); statistic max over channels and sides of
              g / s_i, s_i the channel's scale (``scale``: its fault-free tail quantile, so
              that a channel with heavier tails does not set the threshold for all);
              with ``var_allowance`` k also a variance CUSUM per channel,
              q = max(0, q + v*v - k), divided by its own scale (``var_scale``), in the same
              maximum: it sees a change of spread with no change of mean (the fuel-path
              residual under actuator friction sticks and slips about zero);
   ``mewma``  multivariate EWMA z = (1 - lam) z + lam v, statistic z'z (2 - lam) / lam;
   ``chi2``   the memoryless Mahalanobis statistic v'v (for comparison).

   The statistic never depends on the decision (no reset on alarm), so the decision at any
   threshold is a function of the statistic series (calibration uses that).
3. **Decision** (:class:`Latch`): ``fault_detected`` rises when the statistic exceeds the
   threshold h and stays up (latched) until the statistic has been below ``clear_ratio * h``
   for ``clear_samples`` consecutive samples (hysteresis).

A not-ready sample (delay lines filling, gap, rejected measurement) or a non-finite residual
resets the whole detector: the statistic restarts from zero, the latch clears, and the next
``ar_order`` ready samples only refill the AR history (statistic NaN, not detected). So a gap
never raises an alarm by itself.

:class:`SequentialDetector` is the streaming form (one sample per call, what the residual node
runs); :func:`detect_run` the batch form over a whole run. Both use the same arithmetic in the
same order and give bit-identical statistics and identical decisions (tested sample by sample).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from itertools import accumulate
from typing import Any

import numpy as np

__all__ = ["FAMILIES", "DetectorConfig", "Whitening", "Latch", "SequentialDetector",
           "DetectorStep", "statistic_run", "latch_run", "detect_run"]

#: statistic families
FAMILIES = ("cusum", "mewma", "chi2")


@dataclass(frozen=True)
class DetectorConfig:
    """Settings of the detector (everything but the fitted whitening and the threshold).

    Attributes:
        family: statistic, one of :data:`FAMILIES`.
        ar_order: order p of the per-channel AR prewhitening (0: none).
        drift: CUSUM allowance d [whitened sigmas].
        lam: MEWMA forgetting factor in (0, 1].
        clear_ratio: the latch clears once the statistic is below ``clear_ratio * h`` ...
        clear_samples: ... for this many consecutive samples.
        clip: whitened components are clipped to [-clip, clip] (robustness to spikes).
        scale: CUSUM only, per channel divisor of its two sides (fitted on fault-free data by
            :func:`gt_fdi.detector_model.fit_detector`; None = 1 for every channel).
        var_allowance: CUSUM only, allowance k of the variance CUSUM on v*v (None: no
            variance side; the clipped v*v is at most ``clip**2``).
        var_scale: per channel divisor of the variance CUSUM (fitted like ``scale``).
    """

    family: str = "cusum"
    ar_order: int = 2
    drift: float = 0.5
    lam: float = 0.05
    clear_ratio: float = 0.5
    clear_samples: int = 125
    clip: float = 4.0
    scale: tuple[float, ...] | None = None
    var_allowance: float | None = None
    var_scale: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"unknown detector family {self.family!r}; expected one of "
                             f"{FAMILIES}")
        if not 0 <= self.ar_order <= 10:
            raise ValueError(f"ar_order must be in 0..10, got {self.ar_order}")
        if not (np.isfinite(self.drift) and self.drift >= 0):
            raise ValueError(f"drift must be >= 0, got {self.drift}")
        if not 0 < self.lam <= 1:
            raise ValueError(f"lam must be in (0, 1], got {self.lam}")
        if not 0 < self.clear_ratio <= 1:
            raise ValueError(f"clear_ratio must be in (0, 1], got {self.clear_ratio}")
        if self.clear_samples < 1:
            raise ValueError(f"clear_samples must be >= 1, got {self.clear_samples}")
        if not self.clip > 0:
            raise ValueError(f"clip must be > 0, got {self.clip}")
        for name in ("scale", "var_scale"):
            v = getattr(self, name)
            if v is not None and not all(np.isfinite(x) and x > 0 for x in v):
                raise ValueError(f"{name} must be positive and finite, got {v}")
        if self.var_allowance is not None:
            if self.family != "cusum":
                raise ValueError(f"var_allowance is for the cusum family, not {self.family!r}")
            if not (np.isfinite(self.var_allowance) and self.var_allowance > 0):
                raise ValueError(f"var_allowance must be > 0, got {self.var_allowance}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("scale", "var_scale"):
            d[k] = None if d[k] is None else list(d[k])
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DetectorConfig:
        kw = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
        for k in ("scale", "var_scale"):
            if kw.get(k) is not None:
                kw[k] = tuple(float(x) for x in kw[k])
        return cls(**kw)

    def scales(self, m: int, name: str = "scale") -> np.ndarray:
        """``(m,)`` CUSUM channel scales (``name="var_scale"``: of the variance side)."""
        sc = getattr(self, name)
        if sc is None:
            return np.ones(m)
        if len(sc) != m:
            raise ValueError(f"{name} has {len(sc)} entries for {m} channels")
        return np.asarray(sc, float)


# ----------------------------------------------------------------------------- whitening


@dataclass(frozen=True)
class Whitening:
    """Fitted whitening of an m-channel residual vector (see the module docstring).

    Attributes:
        mu, sigma: ``(m,)`` fault-free mean and standard deviation per channel.
        ar: ``(m, p)`` AR coefficients, ``ar[i, j]`` multiplies e_i(k - 1 - j).
        innov: ``(m,)`` innovation standard deviation per channel.
        W: ``(m, m)`` lower-triangular inverse Cholesky factor of the innovations' covariance.
    """

    mu: np.ndarray
    sigma: np.ndarray
    ar: np.ndarray
    innov: np.ndarray
    W: np.ndarray

    @property
    def width(self) -> int:
        return int(self.mu.size)

    @property
    def order(self) -> int:
        return int(self.ar.shape[1])

    @classmethod
    def fit(cls, segments: list[np.ndarray], order: int) -> Whitening:
        """Fit on fault-free residual segments ``(n_i, m)`` (contiguous ready samples each)."""
        segs = [np.asarray(s, float) for s in segments if len(s) > order + 1]
        if not segs:
            raise ValueError("no fault-free residual segment longer than the AR order")
        allr = np.concatenate(segs)
        if not np.all(np.isfinite(allr)):
            raise ValueError("fault-free residual segments must be finite")
        mu, sigma = allr.mean(axis=0), allr.std(axis=0, ddof=1)
        if np.any(sigma <= 0):
            raise ValueError("a residual channel is constant on the fault-free data")
        m = mu.size
        E = [(s - mu) / sigma for s in segs]
        ar = np.zeros((m, order))
        for i in range(m):
            if order == 0:
                break
            X = np.concatenate([np.column_stack([e[order - 1 - j:len(e) - 1 - j, i]
                                                 for j in range(order)]) for e in E])
            y = np.concatenate([e[order:, i] for e in E])
            ar[i] = np.linalg.lstsq(X, y, rcond=None)[0]
        eps = np.concatenate([_prewhiten(e, ar) for e in E])
        innov = eps.std(axis=0, ddof=1)
        C = np.cov((eps / innov).T).reshape(m, m)
        W = np.linalg.inv(np.linalg.cholesky(C))
        return cls(mu, sigma, ar, innov, np.tril(W))

    def whiten(self, R: np.ndarray) -> np.ndarray:
        """Batch whitening of one contiguous segment ``(n, m)``: ``(n - p, m)`` rows, the
        first p samples only fill the AR history (same arithmetic as :meth:`step`)."""
        e = (np.asarray(R, float) - self.mu) / self.sigma
        x = _prewhiten(e, self.ar) / self.innov
        return _mix(x, self.W)

    def step(self, e: np.ndarray, hist: np.ndarray) -> np.ndarray:
        """One whitened vector from the standardised e(k) and ``hist[:, j]`` = e(k - 1 - j)."""
        acc = e
        for j in range(self.order):
            acc = acc - self.ar[:, j] * hist[:, j]
        x = acc / self.innov
        v = self.W[:, 0] * x[0]
        for j in range(1, self.width):
            v = v + self.W[:, j] * x[j]
        return v

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k).tolist() for k in ("mu", "sigma", "ar", "innov", "W")}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Whitening:
        mu, sigma, innov = (np.asarray(d[k], float).reshape(-1) for k in ("mu", "sigma",
                                                                         "innov"))
        m = mu.size
        ar = np.asarray(d["ar"], float).reshape(m, -1)
        W = np.asarray(d["W"], float)
        if sigma.shape != (m,) or innov.shape != (m,) or W.shape != (m, m):
            raise ValueError(f"whitening shapes differ: mu {mu.shape}, sigma {sigma.shape}, "
                             f"innov {innov.shape}, W {W.shape}")
        bad = [k for k, v in (("mu", mu), ("sigma", sigma), ("ar", ar), ("innov", innov),
                              ("W", W)) if not np.all(np.isfinite(v))]
        if bad or np.any(sigma <= 0) or np.any(innov <= 0):
            raise ValueError(f"whitening values must be finite with sigma, innov > 0 ({bad})")
        return cls(mu, sigma, ar, innov, W)


def _prewhiten(e: np.ndarray, ar: np.ndarray) -> np.ndarray:
    p = ar.shape[1]
    n = len(e)
    acc = e[p:]
    for j in range(p):
        acc = acc - ar[:, j] * e[p - 1 - j:n - 1 - j]
    return acc


def _mix(x: np.ndarray, W: np.ndarray) -> np.ndarray:
    v = x[:, 0:1] * W[:, 0]
    for j in range(1, W.shape[0]):
        v = v + x[:, j:j + 1] * W[:, j]
    return v


# ----------------------------------------------------------------------------- statistics


def _lindley(s: float, x: float) -> float:
    return max(0.0, s + x)


def _sq_sum(z: np.ndarray) -> np.ndarray:
    """Sum of squares over the last axis, in a fixed order (batch and streaming agree)."""
    s = z[..., 0] * z[..., 0]
    for j in range(1, z.shape[-1]):
        s = s + z[..., j] * z[..., j]
    return s


def cusum_channels(V: np.ndarray, drift: float) -> np.ndarray:
    """``(n, m)``: per channel the larger of its two CUSUM sides, from a zero state (``V``
    already clipped)."""
    n, m = V.shape
    out = np.zeros((n, m))
    for col in ((V - drift).T, ((-V) - drift).T):
        for i, x in enumerate(col):
            g = np.fromiter(accumulate(x.tolist(), _lindley, initial=0.0), float, n + 1)
            out[:, i] = np.maximum(out[:, i], g[1:])
    return out


def variance_channels(V: np.ndarray, k: float) -> np.ndarray:
    """``(n, m)``: per channel the variance CUSUM max(0, q + v*v - k) from a zero state."""
    n, m = V.shape
    out = np.zeros((n, m))
    for i, x in enumerate((V * V - k).T):
        out[:, i] = np.fromiter(accumulate(x.tolist(), _lindley, initial=0.0), float,
                                n + 1)[1:]
    return out


def statistic_run(V: np.ndarray, config: DetectorConfig) -> np.ndarray:
    """Statistic of one segment of whitened vectors ``(n, m)``, from a zero state."""
    V = np.clip(np.asarray(V, float), -config.clip, config.clip)
    n = len(V)
    if n == 0:
        return np.zeros(0)
    if config.family == "chi2":
        return _sq_sum(V)
    if config.family == "cusum":
        G = cusum_channels(V, config.drift)
        sc = config.scales(V.shape[1])
        out = np.zeros(n)
        for i in range(V.shape[1]):
            out = np.maximum(out, G[:, i] / sc[i])
        if config.var_allowance is not None:
            Q = variance_channels(V, config.var_allowance)
            vs = config.scales(V.shape[1], "var_scale")
            for i in range(V.shape[1]):
                out = np.maximum(out, Q[:, i] / vs[i])
        return out
    a, b = 1.0 - config.lam, config.lam
    Z = np.empty_like(V)
    for i in range(V.shape[1]):
        Z[:, i] = np.fromiter(accumulate(V[:, i].tolist(), lambda z, v: a * z + b * v,
                                         initial=0.0), float, n + 1)[1:]
    return _sq_sum(Z) * ((2.0 - config.lam) / config.lam)


# ----------------------------------------------------------------------------- decision


class Latch:
    """Latched decision with hysteresis (streaming): rises above ``h``, clears after
    ``clear_samples`` consecutive samples below ``clear_ratio * h``."""

    def __init__(self, config: DetectorConfig) -> None:
        self.ratio, self.hold = config.clear_ratio, config.clear_samples
        self.latched = False
        self.below = 0

    def reset(self) -> None:
        self.latched, self.below = False, 0

    def push(self, stat: float, h: float) -> bool:
        if self.latched:
            self.below = self.below + 1 if stat < self.ratio * h else 0
            if self.below >= self.hold:
                self.latched, self.below = False, 0
        elif stat > h:
            self.latched, self.below = True, 0
        return self.latched


def latch_run(stat: np.ndarray, h: float, config: DetectorConfig) -> np.ndarray:
    """Batch form of :class:`Latch` on one segment (from the cleared state); event-driven,
    so a threshold sweep costs little. Equal to pushing every sample (tested)."""
    s = np.asarray(stat, float)
    n = len(s)
    out = np.zeros(n, bool)
    with np.errstate(invalid="ignore"):
        up = np.flatnonzero(s > h)
        low = s < config.clear_ratio * h
    if not len(up):
        return out
    # length of the run of low samples ending at each index
    idx = np.arange(n)
    last_high = np.maximum.accumulate(np.where(low, -1, idx))
    ends = np.flatnonzero(idx - last_high == config.clear_samples)
    pos = 0
    while True:
        i = np.searchsorted(up, pos)
        if i == len(up):
            break
        start = int(up[i])
        j = np.searchsorted(ends, start, side="right")
        stop = int(ends[j]) if j < len(ends) else n
        out[start:stop] = True
        pos = stop + 1
    return out


def _segments(ok: np.ndarray) -> np.ndarray:
    """``(S, 2)`` [start, stop) of the true stretches of ``ok``."""
    f = np.concatenate([[False], ok, [False]])
    return np.flatnonzero(f[1:] != f[:-1]).reshape(-1, 2)


def detect_run(R: np.ndarray, ready: np.ndarray, whitening: Whitening, config: DetectorConfig,
               threshold: float | None = None) -> dict[str, np.ndarray]:
    """Batch detector over one run: ``{"statistic": (N,), "detected": (N,) bool}``
    (statistic NaN where not ready or filling; ``detected`` only with a ``threshold``)."""
    R = np.asarray(R, float)
    N = len(R)
    ok = np.asarray(ready, bool) & np.all(np.isfinite(R), axis=1)
    stat = np.full(N, np.nan)
    det = np.zeros(N, bool)
    p = whitening.order
    for a, b in _segments(ok):
        if b - a <= p:
            continue
        st = statistic_run(whitening.whiten(R[a:b]), config)
        stat[a + p:b] = st
        if threshold is not None:
            det[a + p:b] = latch_run(st, threshold, config)
    return {"statistic": stat, "detected": det}


# ----------------------------------------------------------------------------- streaming


@dataclass
class DetectorStep:
    statistic: float  #: NaN when not ready or filling the AR history
    detected: bool
    restarted: bool  #: this sample ended a run of not-ready samples (the detector restarted)


class SequentialDetector:
    """Streaming detector: :meth:`push` one residual vector with its readiness.

    The per-sample arithmetic runs on Python floats (a handful of channels: scalar loops are
    several times cheaper than small numpy operations), with the same operations in the same
    order as the batch form, so statistics stay bit-identical to :func:`detect_run`.
    """

    def __init__(self, whitening: Whitening, config: DetectorConfig, threshold: float) -> None:
        self.whitening, self.config = whitening, config
        self.threshold = float(threshold)
        self.latch = Latch(config)
        m, p = whitening.width, whitening.order
        self._m, self._p = m, p
        self._scale = config.scales(m)
        w = whitening
        self._mu, self._sigma = w.mu.tolist(), w.sigma.tolist()
        self._innov = w.innov.tolist()
        self._ar = [w.ar[:, j].tolist() for j in range(p)]  # _ar[j][i] multiplies e_i(k-1-j)
        # rows of W as (W[i, 0], [(j, W[i, j]) for j >= 1 with W[i, j] != 0]): an exact zero
        # term adds nothing (x is finite), so the lower-triangular W costs half the products
        self._rows = [(row[0], [(j, x) for j, x in enumerate(row) if j and x != 0.0])
                      for row in w.W.tolist()]
        self._sc = self._scale.tolist()
        self._vk = config.var_allowance
        self._vsc = config.scales(m, "var_scale").tolist()
        self._chan = range(m)
        self.restarts = 0  #: resets caused by a not-ready sample (after being ready)
        self.reset()
        self._was_ready = False

    def reset(self) -> None:
        """Statistic to zero, latch cleared, AR history empty."""
        self.latch.reset()
        self._filled = 0
        self._hist: list[list[float]] = []  # _hist[j] = e(k - 1 - j), newest first
        self._gp = [0.0] * self._m
        self._gm = [0.0] * self._m
        self._gv = [0.0] * self._m
        self._z = [0.0] * self._m

    @property
    def width(self) -> int:
        """Residual channels the detector takes."""
        return self._m

    def set_threshold(self, h: float) -> None:
        self.threshold = float(h)

    def push(self, residual: Sequence[float] | np.ndarray, ready: bool = True) -> DetectorStep:
        r = (residual if type(residual) is list
             else np.asarray(residual, float).reshape(-1).tolist())
        if len(r) != self._m:
            raise ValueError(f"detector expects {self._m} residuals, got {len(r)}")
        if not ready or not all(map(math.isfinite, r)):
            restarted = self._was_ready
            if restarted:
                self.restarts += 1
            self._was_ready = False
            self.reset()
            return DetectorStep(math.nan, False, restarted)
        self._was_ready = True
        mu, sd = self._mu, self._sigma
        e = [(r[i] - mu[i]) / sd[i] for i in self._chan]
        hist = self._hist
        if self._filled < self._p:
            hist.insert(0, e)
            self._filled += 1
            return DetectorStep(math.nan, False, False)
        v = self._whiten(e)
        if self._p:
            hist.insert(0, e)
            hist.pop()
        stat = self._update(v)
        return DetectorStep(stat, self.latch.push(stat, self.threshold), False)

    def _whiten(self, e: list[float]) -> list[float]:
        """:meth:`Whitening.step` on floats: the same operations in the same order."""
        x = []
        for i in self._chan:
            acc = e[i]
            for a, h in zip(self._ar, self._hist, strict=False):
                acc = acc - a[i] * h[i]
            x.append(acc / self._innov[i])
        v = []
        for w0, rest in self._rows:
            s = w0 * x[0]
            for j, w in rest:
                s = s + w * x[j]
            v.append(s)
        return v

    def _update(self, v: list[float]) -> float:
        c = self.config
        lo, hi = -c.clip, c.clip
        v = [lo if x < lo else hi if x > hi else x for x in v]
        if c.family == "chi2":
            return _sq_sum_floats(v)
        if c.family == "cusum":
            d, gp, gm, sc = c.drift, self._gp, self._gm, self._sc
            stat = -math.inf
            for i, x in enumerate(v):
                a = gp[i] + (x - d)
                b = gm[i] + ((-x) - d)
                gp[i] = a = a if a > 0.0 else 0.0
                gm[i] = b = b if b > 0.0 else 0.0
                stat = max(stat, a / sc[i], b / sc[i])
            if self._vk is not None:
                k, gv, vs = self._vk, self._gv, self._vsc
                for i, x in enumerate(v):
                    q = gv[i] + (x * x - k)
                    gv[i] = q = q if q > 0.0 else 0.0
                    stat = max(stat, q / vs[i])
            return stat
        a, b, z = 1.0 - c.lam, c.lam, self._z
        for i, x in enumerate(v):
            z[i] = a * z[i] + b * x
        return _sq_sum_floats(z) * ((2.0 - c.lam) / c.lam)


def _sq_sum_floats(z: list[float]) -> float:
    """:func:`_sq_sum` of one vector of floats (same order)."""
    s = z[0] * z[0]
    for x in z[1:]:
        s = s + x * x
    return s
