"""Fused evaluation of a bank of NNARX predictors (one per output; the paper's Fig. 3).

Layout
------
All predictors share the inputs; each has its own output delay line and orders. The bank
keeps one history array ``H`` (rows: the ``n_in`` inputs in physical units, then the
``n_out`` output lines in each predictor's normalised units; column = lag 0..L-1). Per
sample it

1. shifts ``H`` one lag and writes ``u(k)`` into column 0,
2. gathers every predictor's regressor with one fancy-index into a concatenated vector
   ``phi`` (length ``P = sum p_i``) and normalises it entry-wise,
3. evaluates all hidden layers as one matrix-vector product with a *block-diagonal*
   ``W1`` (``sum h_i`` x ``P``), one ``tanh``, and one product with the block-structured
   output matrix (``n_out`` x ``sum h_i``), plus a linear term for ARX predictors,
4. writes the measured (one-step) or predicted (free-run) normalised outputs into column 0
   of the output lines.

The block-diagonal layout was measured faster than a zero-padded batched ``matmul``
(``(n_out, h_max, p_max)``) for single-sample streaming (see ``bench/bench_lm_vs_adam.py``):
at these sizes (``sum h <= 60``, ``P <= 50``) the cost is call overhead, and one dense
``gemv`` beats a stacked matmul. For ``B`` streams the same layout becomes two ``gemm``.

All predictors use a common warm-up (the largest ``max_lag``, or more): the bank is
``ready`` when every delay line is full, and in free-run mode feedback starts for all
outputs at that sample. Per-predictor evaluation with the same ``warmup`` is identical.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gt_fdi.ident.predictor import NNARXPredictor, check_mode
from gt_fdi.ident.regressors import regressor_layout

__all__ = ["PredictorBank", "BatchedPredictorBank"]


class BankLayout:
    """Shared layout of a fused bank: delay-line lengths, normalisation and weights of its
    predictors (used by the single, batched and fleet banks)."""
    def __init__(self, predictors: Sequence[NNARXPredictor], warmup: int | None) -> None:
        if not predictors:
            raise ValueError("a bank needs at least one predictor")
        n_in = predictors[0].orders.n_inputs
        if any(p.orders.n_inputs != n_in for p in predictors):
            raise ValueError("all predictors of a bank must have the same inputs")
        self.predictors = list(predictors)
        self.names = tuple(p.name for p in predictors)
        self.n_in = n_in
        self.n_out = len(predictors)
        max_lag = max(p.orders.max_lag for p in predictors)
        self.warmup = max_lag if warmup is None else int(warmup)
        if self.warmup < max_lag:
            raise ValueError(f"warmup {self.warmup} is shorter than the max lag {max_lag}")
        self.L = max_lag + 1
        idx, mu, sd = [], [], []
        kernels = [p.kernel() for p in predictors]
        P = sum(p.orders.n_regressors for p in predictors)
        Htot = sum(k.W1.shape[0] for k in kernels)
        W1 = np.zeros((Htot, P))
        W2 = np.zeros((self.n_out, Htot))
        Lin = np.zeros((self.n_out, P))
        b1 = np.zeros(Htot)
        b2 = np.zeros(self.n_out)
        r0 = c0 = 0
        for i, (p, k) in enumerate(zip(predictors, kernels, strict=True)):
            cols, lags = regressor_layout(p.orders)
            rows = np.where(cols == 0, n_in + i, cols - 1)
            idx.append(rows * self.L + lags)
            m, s = p.normaliser.regressor_stats(p.orders)
            mu.append(np.where(cols == 0, 0.0, m))
            sd.append(np.where(cols == 0, 1.0, s))
            h, pi = k.W1.shape[0], p.orders.n_regressors
            W1[r0 : r0 + h, c0 : c0 + pi] = k.W1
            b1[r0 : r0 + h] = k.b1
            W2[i, r0 : r0 + h] = k.w2
            Lin[i, c0 : c0 + pi] = k.lin
            b2[i] = k.b2
            r0 += h
            c0 += pi
        self.idx = np.concatenate(idx)
        self.mu = np.concatenate(mu)
        self.sd = np.concatenate(sd)
        self.W1, self.b1, self.W2, self.b2 = W1, b1, W2, b2
        self.W1T, self.W2T = np.ascontiguousarray(W1.T), np.ascontiguousarray(W2.T)
        self.has_hidden = Htot > 0
        self.Lin = Lin if np.any(Lin != 0.0) else None
        self.LinT = None if self.Lin is None else np.ascontiguousarray(Lin.T)
        self.y_mean = np.array([p.normaliser.y_mean for p in predictors])
        self.y_std = np.array([p.normaliser.y_std for p in predictors])


class PredictorBank:
    """Fused streaming evaluation of several predictors for one turbine.

    ``push(u(k), y(k)) -> (yhat(k) (n_out,), ready)``; outputs in the predictors' order
    (use ``gt_fdi.OUTPUTS`` order for the residual node). ``yhat`` is ``nan`` while not
    ready. In free-run mode ``y`` is ignored once ready (may be ``None``).
    """

    def __init__(self, predictors: Sequence[NNARXPredictor], mode: str = "one_step", *,
                 warmup: int | None = None) -> None:
        self.mode = check_mode(mode)
        self._lay = lay = BankLayout(predictors, warmup)
        self.names = lay.names
        self.warmup = lay.warmup
        self._hist = np.full((lay.n_in + lay.n_out, lay.L), np.nan)
        self._yrow = slice(lay.n_in, lay.n_in + lay.n_out)
        self.count = 0

    @property
    def n_outputs(self) -> int:
        return self._lay.n_out

    @property
    def ready(self) -> bool:
        return self.count >= self.warmup

    def reset(self) -> None:
        """Forget the delay lines (after a gap or at the start of a new run)."""
        self._hist.fill(np.nan)
        self.count = 0

    def push(self, u: Sequence[float] | np.ndarray,
             y: Sequence[float] | np.ndarray | None) -> tuple[np.ndarray, bool]:
        lay, H = self._lay, self._hist
        ready = self.count >= self.warmup
        if y is None and not (ready and self.mode == "free_run"):
            raise ValueError("y may be None only in free-run mode once the bank is ready")
        H[:, 1:] = H[:, :-1]
        H[: lay.n_in, 0] = u
        if ready:
            x = (H.ravel()[lay.idx] - lay.mu) / lay.sd
            yn = lay.b2 + lay.W2 @ np.tanh(lay.W1 @ x + lay.b1) if lay.has_hidden else lay.b2
            if lay.Lin is not None:
                yn = yn + lay.Lin @ x
        if ready and self.mode == "free_run":
            H[self._yrow, 0] = yn
        else:
            H[self._yrow, 0] = (np.asarray(y, dtype=np.float64) - lay.y_mean) / lay.y_std
        self.count += 1
        if not ready:
            return np.full(lay.n_out, np.nan), False
        return yn * lay.y_std + lay.y_mean, True


class BatchedPredictorBank:
    """The fused bank for ``n_streams`` independent turbines evaluated together.

    ``push(U (B, n_in), Y (B, n_out)) -> (Yhat (B, n_out), ready (B,))``. Each stream has
    its own sample count and can be reset on its own (e.g. after a gap); rows that are not
    ready are ``nan``. In free-run mode ``Y`` entries of ready streams are ignored (may be
    ``nan``); ``Y=None`` is allowed once every stream is ready.
    """

    def __init__(self, predictors: Sequence[NNARXPredictor], n_streams: int,
                 mode: str = "one_step", *, warmup: int | None = None) -> None:
        if n_streams < 1:
            raise ValueError("n_streams must be >= 1")
        self.mode = check_mode(mode)
        self._lay = lay = BankLayout(predictors, warmup)
        self.names = lay.names
        self.warmup = lay.warmup
        self.n_streams = n_streams
        self._hist = np.full((n_streams, lay.n_in + lay.n_out, lay.L), np.nan)
        self._flat = self._hist.reshape(n_streams, -1)
        self._yrow = slice(lay.n_in, lay.n_in + lay.n_out)
        self.count = np.zeros(n_streams, dtype=np.int64)

    @property
    def n_outputs(self) -> int:
        return self._lay.n_out

    def reset(self, streams: int | Sequence[int] | np.ndarray | None = None) -> None:
        """Reset all streams, or the given stream indices / boolean mask."""
        if streams is None:
            self._hist.fill(np.nan)
            self.count[:] = 0
        else:
            self._hist[streams] = np.nan
            self.count[streams] = 0

    def push(self, U: np.ndarray,
             Y: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        lay, H = self._lay, self._hist
        U = np.asarray(U, dtype=np.float64)
        if U.shape != (self.n_streams, lay.n_in):
            raise ValueError(f"U has shape {U.shape}, expected {(self.n_streams, lay.n_in)}")
        H[:, :, 1:] = H[:, :, :-1]
        H[:, : lay.n_in, 0] = U
        ready = self.count >= self.warmup
        X = (self._flat[:, lay.idx] - lay.mu) / lay.sd
        if lay.has_hidden:
            Yn = np.tanh(X @ lay.W1T + lay.b1) @ lay.W2T + lay.b2
        else:
            Yn = np.broadcast_to(lay.b2, (self.n_streams, lay.n_out)).copy()
        if lay.LinT is not None:
            Yn += X @ lay.LinT
        if Y is None:
            if self.mode != "free_run" or not ready.all():
                raise ValueError("Y may be None only in free-run mode with all streams ready")
            Ymeas = Yn
        else:
            Ymeas = (np.asarray(Y, dtype=np.float64) - lay.y_mean) / lay.y_std
        if self.mode == "free_run":
            H[:, self._yrow, 0] = np.where(ready[:, None], Yn, Ymeas)
        else:
            H[:, self._yrow, 0] = Ymeas
        self.count += 1
        out = Yn * lay.y_std + lay.y_mean
        out[~ready] = np.nan
        return out, ready
