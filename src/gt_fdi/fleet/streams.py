"""The per-turbine streaming parts of the residual generator, vectorised over N turbines.

Each class holds the state of N independent single-turbine objects and advances only the
turbines of a boolean ``mask`` per call, with the arithmetic of its single-turbine original:

* :class:`BatchedOrder` -- :class:`gt_fdi.ingest.SampleOrder` (verdicts and counts);
* :class:`MaskedBank` -- :class:`gt_fdi.ident.bank.PredictorBank` (the fused NNARX bank, two
  matrix products for all turbines);
* :class:`MaskedStream` -- :class:`gt_fdi.ident.predictor.StreamingPredictor` (the fuel path);
* :class:`BatchedRule` -- :class:`gt_fdi.detect.Detector` (k of the last n samples);
* :class:`BatchedSequential` -- :class:`gt_fdi.sequential.SequentialDetector` (whitening,
  CUSUM / MEWMA / chi2, latch).

Element-wise steps are the same floating-point operations in the same order as the single
classes, so they agree bit for bit. The predictor products are matrix-matrix products here and
matrix-vector products in the single classes: BLAS may sum them in another order, so the
predictions agree to rounding (a few ulp), not necessarily bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gt_fdi.detect import DetectionRule
from gt_fdi.ident.bank import BankLayout
from gt_fdi.ident.predictor import NNARXPredictor, check_mode
from gt_fdi.ident.regressors import regressor_layout
from gt_fdi.ingest import RESTART_BACK
from gt_fdi.sequential import DetectorConfig, Whitening, _sq_sum

__all__ = ["FIRST", "NEXT", "GAP", "RESTART", "DUPLICATE", "LATE", "VERDICTS", "BatchedOrder",
           "MaskedBank", "MaskedStream", "BatchedRule", "BatchedSequential"]

FIRST, NEXT, GAP, RESTART, DUPLICATE, LATE = range(6)
VERDICTS = ("first", "next", "gap", "restart", "duplicate", "late")


class BatchedOrder:
    """N sample-order policies: ``check(k, mask) -> (N,) verdict codes`` (:data:`VERDICTS`)."""

    def __init__(self, n: int, restart_back: int = RESTART_BACK) -> None:
        self.restart_back = int(restart_back)
        self.last = np.zeros(n, np.int64)
        self.has_last = np.zeros(n, bool)
        self.jump = np.zeros(n, np.int64)
        self.steady = False  #: the last check saw every turbine's next sample
        self.counts = {k: np.zeros(n, np.int64) for k in
                       ("duplicates", "late", "gaps", "restarts", "skipped_samples")}

    def clear(self, mask: np.ndarray) -> None:
        self.has_last[mask] = False

    def check(self, k: np.ndarray, mask: np.ndarray) -> np.ndarray:
        last, has = self.last, self.has_last
        self.steady = bool(mask.all() and has.all() and (k == last + 1).all())
        if self.steady:  # every turbine's next sample: nothing to count
            self.jump[:] = 0
            self.last[:] = k
            return np.full(k.shape, NEXT, np.int8)
        v = np.full(k.shape, NEXT, np.int8)
        v[~has] = FIRST
        gap = has & (k > last + 1)
        dup = has & (k == last)
        back = has & (k < last)
        restart = back & ((k == 0) | (k < last - self.restart_back))
        v[gap], v[dup], v[restart] = GAP, DUPLICATE, RESTART
        v[back & ~restart] = LATE
        c = self.counts
        gm = gap & mask
        self.jump[mask] = 0
        self.jump[gm] = (k - last - 1)[gm]
        c["gaps"] += gm
        c["skipped_samples"] += np.where(gm, self.jump, 0)
        c["duplicates"] += dup & mask
        c["late"] += back & ~restart & mask
        c["restarts"] += restart & mask
        keep = mask & (v != DUPLICATE) & (v != LATE)
        self.last[keep] = k[keep]
        self.has_last |= keep
        return v


class MaskedBank:
    """The fused predictor bank for N turbines, each advanced only when masked in.

    ``push(mask, U (N, n_in), Y (N, n_out)) -> (Yhat (N, n_out), ready (N,))``; rows outside
    ``mask`` are untouched, NaN and not ready.
    """

    def __init__(self, predictors: Sequence[NNARXPredictor], n: int, mode: str) -> None:
        self.mode = check_mode(mode)
        self._lay = lay = BankLayout(predictors, None)
        self.warmup = lay.warmup
        self.n_in, self.n_out = lay.n_in, lay.n_out
        self._hist = np.full((n, lay.n_in + lay.n_out, lay.L), np.nan)
        self.count = np.zeros(n, np.int64)

    def reset(self, mask: np.ndarray) -> None:
        self._hist[mask] = np.nan
        self.count[mask] = 0

    def push(self, mask: np.ndarray, U: np.ndarray, Y: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        lay = self._lay
        n = len(self.count)
        every = bool(mask.all())
        if not every:
            out = np.full((n, lay.n_out), np.nan)
            rdy = np.zeros(n, bool)
        sel = slice(None) if every else np.flatnonzero(mask)
        H = self._hist[sel]
        H[:, :, 1:] = H[:, :, :-1]
        H[:, : lay.n_in, 0] = U[sel]
        cnt = self.count[sel]
        ready = cnt >= self.warmup
        X = (H.reshape(H.shape[0], -1)[:, lay.idx] - lay.mu) / lay.sd
        if lay.has_hidden:
            Yn = lay.b2 + np.tanh(X @ lay.W1T + lay.b1) @ lay.W2T
        else:
            Yn = np.broadcast_to(lay.b2, (H.shape[0], lay.n_out)).copy()
        if lay.LinT is not None:
            Yn = Yn + X @ lay.LinT
        Ymeas = (Y[sel] - lay.y_mean) / lay.y_std
        yrow = slice(lay.n_in, lay.n_in + lay.n_out)
        if self.mode == "free_run":
            H[:, yrow, 0] = np.where(ready[:, None], Yn, Ymeas)
        else:
            H[:, yrow, 0] = Ymeas
        if not every:  # H is a copy of the masked rows (else a view: written in place)
            self._hist[sel] = H
        self.count[sel] = cnt + 1
        yh = Yn * lay.y_std + lay.y_mean
        yh[~ready] = np.nan
        if every:
            return yh, ready
        out[sel], rdy[sel] = yh, ready
        return out, rdy


class MaskedStream:
    """One-step or free-run streaming predictor of one output for N turbines."""

    def __init__(self, predictor: NNARXPredictor, n: int, mode: str = "one_step") -> None:
        self.mode = check_mode(mode)
        o = predictor.orders
        self.warmup = predictor._warmup(None)
        self._L = o.max_lag + 1
        cols, lags = regressor_layout(o)
        self._idx = cols * self._L + lags
        mu, sd = predictor.normaliser.regressor_stats(o)
        is_y = cols == 0
        self._mu, self._sd = np.where(is_y, 0.0, mu), np.where(is_y, 1.0, sd)
        nz = predictor.normaliser
        self._y_mean, self._y_std = nz.y_mean, nz.y_std
        k = predictor.kernel()
        self._W1T, self._b1, self._w2, self._b2, self._lin = (np.ascontiguousarray(k.W1.T), k.b1,
                                                              k.w2, k.b2, k.lin)
        self._has_hidden = k.W1.shape[0] > 0
        self._has_lin = bool(np.any(k.lin != 0.0))
        self._hist = np.full((n, 1 + o.n_inputs, self._L), np.nan)
        self.count = np.zeros(n, np.int64)

    def reset(self, mask: np.ndarray) -> None:
        self._hist[mask] = np.nan
        self.count[mask] = 0

    def push(self, mask: np.ndarray, U: np.ndarray, y: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.count)
        every = bool(mask.all())
        sel = slice(None) if every else np.flatnonzero(mask)
        H = self._hist[sel]
        H[:, :, 1:] = H[:, :, :-1]
        H[:, 1:, 0] = U[sel]
        cnt = self.count[sel]
        ready = cnt >= self.warmup
        X = (H.reshape(H.shape[0], -1)[:, self._idx] - self._mu) / self._sd
        yn = np.full(H.shape[0], float(self._b2))
        if self._has_lin:
            yn = yn + X @ self._lin
        if self._has_hidden:
            yn = yn + np.tanh(X @ self._W1T + self._b1) @ self._w2
        yn = np.where(ready, yn, np.nan)
        ymeas = (y[sel] - self._y_mean) / self._y_std
        H[:, 0, 0] = np.where(ready, yn, ymeas) if self.mode == "free_run" else ymeas
        if not every:  # H is a copy of the masked rows (else a view: written in place)
            self._hist[sel] = H
        self.count[sel] = cnt + 1
        yh = np.where(ready, yn * self._y_std + self._y_mean, np.nan)
        if every:
            return yh, ready
        out, rdy = np.full(n, np.nan), np.zeros(n, bool)
        out[sel], rdy[sel] = yh, ready
        return out, rdy


class BatchedRule:
    """N windows of the paper's k-of-n rule (:class:`gt_fdi.detect.Detector`)."""

    def __init__(self, rule: DetectionRule, n: int) -> None:
        self.rule = rule
        self._win = np.zeros((n, rule.n), bool)
        self._pos = np.zeros(n, np.int64)

    def reset(self, mask: np.ndarray) -> None:
        self._win[mask] = False
        self._pos[mask] = 0

    def push(self, mask: np.ndarray, alarm: np.ndarray) -> np.ndarray:
        """Ready samples of the masked turbines; returns the decision (N,)."""
        idx = np.flatnonzero(mask)
        self._win[idx, self._pos[idx]] = alarm[idx]
        self._pos[idx] = (self._pos[idx] + 1) % self.rule.n
        return mask & (self._win.sum(axis=1) >= self.rule.k)


class BatchedSequential:
    """N sequential detectors sharing one whitening, configuration and threshold."""

    def __init__(self, whitening: Whitening, config: DetectorConfig, threshold: float,
                 n: int) -> None:
        self.whitening, self.config = whitening, config
        self.threshold = float(threshold)
        m, p = whitening.width, whitening.order
        self.width, self._p = m, p
        self._scale = config.scales(m)
        self._vk = config.var_allowance
        self._vscale = config.scales(m, "var_scale")
        self._hist = np.zeros((n, m, p))
        self._filled = np.zeros(n, np.int64)
        self._g = np.zeros((n, 2, m))
        self._gv = np.zeros((n, m))
        self._z = np.zeros((n, m))
        self._latched = np.zeros(n, bool)
        self._below = np.zeros(n, np.int64)
        self._was_ready = np.zeros(n, bool)
        self.restarts = np.zeros(n, np.int64)

    def set_threshold(self, h: float) -> None:
        self.threshold = float(h)

    def reset(self, mask: np.ndarray) -> None:
        """Statistic to zero, latch cleared, AR history empty (``_was_ready`` kept)."""
        self._latched[mask] = False
        self._below[mask] = 0
        self._filled[mask] = 0
        self._g[mask] = 0.0
        self._gv[mask] = 0.0
        self._z[mask] = 0.0

    def push(self, mask: np.ndarray, R: np.ndarray, ready: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Advance the masked turbines: ``(statistic, detected, restarted)``, each (N,)."""
        n = len(self._filled)
        stat, det, restarted = np.full(n, np.nan), np.zeros(n, bool), np.zeros(n, bool)
        ok = mask & ready & np.isfinite(R).all(axis=1)
        bad = mask & ~ok
        if bad.any():
            restarted = bad & self._was_ready
            self.restarts += restarted
            self._was_ready[bad] = False
            self.reset(bad)
        if not ok.any():
            return stat, det, restarted
        self._was_ready |= ok
        w, p = self.whitening, self._p
        every = bool(ok.all())  # the usual sample: views of the state, no gathers
        idx = slice(None) if every else np.flatnonzero(ok)
        e = (R[idx] - w.mu) / w.sigma
        hist = self._hist[idx]
        filling = self._filled[idx] < p
        some_filling = bool(filling.any())
        run = ~filling if some_filling else slice(None)
        if not some_filling or not filling.all():
            acc = e[run]
            h = hist[run]
            for j in range(p):
                acc = acc - w.ar[:, j] * h[:, :, j]
            x = acc / w.innov
            v = x[:, 0:1] * w.W[:, 0]
            for j in range(1, w.width):
                v = v + x[:, j:j + 1] * w.W[:, j]
            ir = run if every else idx[run]
            s = self._update(ir, v)
            stat[ir] = s
            det[ir] = self._latch(ir, s)
        if p:
            hist[:, :, 1:] = hist[:, :, :-1]
            hist[:, :, 0] = e
            if not every:
                self._hist[idx] = hist
        if some_filling:
            self._filled[np.flatnonzero(ok)[filling]] += 1
        return stat, det, restarted

    def _update(self, ir: np.ndarray, v: np.ndarray) -> np.ndarray:
        c = self.config
        v = np.clip(v, -c.clip, c.clip)
        if c.family == "chi2":
            return _sq_sum(v)
        if c.family == "cusum":
            g = self._g[ir]
            g[:, 0] = np.maximum(0.0, g[:, 0] + (v - c.drift))
            g[:, 1] = np.maximum(0.0, g[:, 1] + ((-v) - c.drift))
            self._g[ir] = g
            stat = (g / self._scale).max(axis=(1, 2))
            if self._vk is not None:  # variance side: q = max(0, q + (v*v - k))
                q = np.maximum(0.0, self._gv[ir] + (v * v - self._vk))
                self._gv[ir] = q
                stat = np.maximum(stat, (q / self._vscale).max(axis=1))
            return stat
        z = (1.0 - c.lam) * self._z[ir] + c.lam * v
        self._z[ir] = z
        return _sq_sum(z) * ((2.0 - c.lam) / c.lam)

    def _latch(self, ir: np.ndarray, s: np.ndarray) -> np.ndarray:
        c, h = self.config, self.threshold
        lat, below = self._latched[ir], self._below[ir]
        below = np.where(lat, np.where(s < c.clear_ratio * h, below + 1, 0), below)
        clear = lat & (below >= c.clear_samples)
        lat = np.where(clear, False, lat)
        below = np.where(clear, 0, below)
        rise = ~self._latched[ir] & (s > h)
        lat = lat | rise
        below = np.where(rise, 0, below)
        self._latched[ir], self._below[ir] = lat, below
        return lat
