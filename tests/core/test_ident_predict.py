"""Offline, streaming and fused-bank prediction (gt_fdi.ident.predictor, bank)."""

import numpy as np
import pytest
import torch

from gt_fdi import OUTPUTS
from gt_fdi.ident import (
    PAPER_ORDERS,
    ARXPredictor,
    BatchedPredictorBank,
    MLPPredictor,
    NNARXOrders,
    Normaliser,
    PredictorBank,
    fit_arx,
    fit_mlp,
)
from gt_fdi.ident.synthetic import SYNTHETIC_ORDERS, simulate_system

torch.set_num_threads(1)
ATOL = 1e-12  # gemv vs gemm summation order; everything else is bit-identical


def _random_mlp(orders, h, seed, name="y"):
    rng = np.random.default_rng(seed)
    p = orders.n_regressors
    nz = Normaliser(
        y_mean=float(rng.normal(500, 100)), y_std=float(rng.uniform(1, 20)),
        u_mean=tuple(rng.normal(0, 3, orders.n_inputs)),
        u_std=tuple(rng.uniform(0.5, 2, orders.n_inputs)),
    )
    W1 = rng.normal(0, 0.5, (h, p))
    W1[:, : orders.ny] *= 0.3  # keep the free-run recursion stable
    return MLPPredictor(orders, nz, W1, rng.normal(0, 0.5, h), rng.normal(0, 0.4, h),
                        float(rng.normal()), name=name)


def _random_arx(orders, seed, name="y"):
    rng = np.random.default_rng(seed)
    nz = Normaliser(3.0, 2.0, tuple(rng.normal(0, 1, orders.n_inputs)),
                    tuple(rng.uniform(0.5, 2, orders.n_inputs)))
    theta = rng.normal(0, 0.3, orders.n_regressors)
    theta[: orders.ny] = 0.4 / max(orders.ny, 1)
    return ARXPredictor(orders, nz, theta, 0.1, name=name)


def _data(n, n_out, seed, pred=None):
    rng = np.random.default_rng(seed)
    u = rng.normal(0, 2, (n, 2))
    y = rng.normal(500, 10, (n, n_out))
    return u, y


def _naive(pred, u, y, mode, warmup):
    """Reference implementation straight from Eq. 2, with the torch MLP for f."""
    o, nz = pred.orders, pred.normaliser
    N = len(y)
    out = np.full(N, np.nan)
    used = np.array(y, dtype=float)
    for k in range(warmup, N):
        phi = [used[k - i] for i in range(1, o.ny + 1)]
        for j, (n, d) in enumerate(zip(o.nu, o.delay, strict=True)):
            phi += [u[k - d - i, j] for i in range(n)]
        phi = np.array(phi)
        mu, sd = nz.regressor_stats(o)
        x = (phi - mu) / sd
        if isinstance(pred, MLPPredictor):
            from gt_fdi.ident import MLP
            m = MLP(o.n_regressors, pred.n_hidden)
            m.set_flat(torch.from_numpy(pred.flat_params()))
            yn = float(m(torch.from_numpy(x)[None, :])[0])
        else:
            yn = float(pred.theta @ x + pred.c)
        out[k] = yn * nz.y_std + nz.y_mean
        if mode == "free_run":
            used[k] = out[k]
    return out


ORDER_CASES = [
    NNARXOrders(3, (3, 4)),
    NNARXOrders(2, (3, 5), delay=(0, 2)),
    NNARXOrders(1, (0, 2), delay=(1, 0)),
    NNARXOrders(0, (2, 3)),
]


@pytest.mark.parametrize("orders", ORDER_CASES, ids=str)
@pytest.mark.parametrize("kind", ["mlp", "arx"])
@pytest.mark.parametrize("mode", ["one_step", "free_run"])
def test_offline_prediction_matches_reference_and_streaming(orders, kind, mode):
    pred = _random_mlp(orders, 5, 1) if kind == "mlp" else _random_arx(orders, 1)
    u, y = _data(60, 1, 2)
    y = y[:, 0]
    for warmup in (None, orders.max_lag + 3):
        W = orders.max_lag if warmup is None else warmup
        off = pred.predict(u, y, mode, warmup=warmup)
        ref = _naive(pred, u, y, mode, W)
        np.testing.assert_allclose(off, ref, rtol=0, atol=1e-9 * 500)
        assert np.all(np.isnan(off[:W])) and np.all(np.isfinite(off[W:]))
        s = pred.streamer(mode, warmup=warmup)
        got, ready = zip(*(s.push(u[k], y[k]) for k in range(len(y))), strict=True)
        np.testing.assert_allclose(np.array(got), off, rtol=0, atol=ATOL * 500)
        assert list(ready) == [k >= W for k in range(len(y))]


def test_free_run_ignores_measurements_after_warmup_and_one_step_uses_them():
    pred = _random_mlp(PAPER_ORDERS["qoc"], 6, 3)
    u, y = _data(50, 1, 4)
    y = y[:, 0]
    y2 = y.copy()
    y2[20] += 50.0
    fr, fr2 = pred.predict(u, y, "free_run"), pred.predict(u, y2, "free_run")
    np.testing.assert_array_equal(fr, fr2)
    os_, os2 = pred.predict(u, y, "one_step"), pred.predict(u, y2, "one_step")
    changed = np.flatnonzero(~np.isclose(os_, os2, rtol=0, atol=0, equal_nan=True))
    assert list(changed) == [21, 22, 23]  # ny = 3 taps see the perturbed sample
    s = pred.streamer("free_run")
    out = [s.push(u[k], y[k] if k < s.warmup else None)[0] for k in range(50)]
    np.testing.assert_allclose(out, fr, rtol=0, atol=ATOL * 500)


def test_streaming_reset_restarts_the_delay_lines():
    pred = _random_mlp(SYNTHETIC_ORDERS, 4, 5)
    u, y = _data(40, 1, 6)
    y = y[:, 0]
    s = pred.streamer("one_step")
    for k in range(25):
        s.push(u[k], y[k])
    s.reset()
    got = [s.push(u[k], y[k]) for k in range(25, 40)]
    np.testing.assert_allclose([g[0] for g in got], pred.predict(u[25:], y[25:]),
                               rtol=0, atol=ATOL * 500)
    assert [g[1] for g in got] == [k >= pred.orders.max_lag for k in range(15)]


def test_trained_predictor_streams_like_offline_on_multiple_runs():
    runs = [simulate_system(300, s) for s in (1, 2)]
    u = [r[0] for r in runs]
    y = [r[1] for r in runs]
    mlp, _ = fit_mlp(u, y, SYNTHETIC_ORDERS, 5, config=None)
    arx = fit_arx(u, y, SYNTHETIC_ORDERS)
    for pred in (mlp, arx):
        for mode in ("one_step", "free_run"):
            off = pred.predict(u, y, mode)
            assert isinstance(off, list) and len(off) == 2
            s = pred.streamer(mode)
            for ur, yr, o in zip(u, y, off, strict=True):
                s.reset()
                got = [s.push(ur[k], yr[k])[0] for k in range(len(yr))]
                np.testing.assert_allclose(got, o, rtol=0, atol=1e-12)


def _paper_bank(with_arx=False):
    preds = [_random_mlp(PAPER_ORDERS[n], h, i, name=n)
             for i, (n, h) in enumerate(zip(OUTPUTS, (6, 7, 7, 6), strict=True))]
    if with_arx:
        preds[3] = _random_arx(PAPER_ORDERS["pccb"], 9, name="pccb")
    return preds


@pytest.mark.parametrize("mode", ["one_step", "free_run"])
@pytest.mark.parametrize("with_arx", [False, True])
def test_bank_equals_per_predictor_evaluation(mode, with_arx):
    preds = _paper_bank(with_arx)
    bank = PredictorBank(preds, mode)
    assert bank.names == OUTPUTS
    assert bank.warmup == max(p.orders.max_lag for p in preds) == 5
    u, Y = _data(80, 4, 7)
    streams = [p.streamer(mode, warmup=bank.warmup) for p in preds]
    for k in range(80):
        yh, ready = bank.push(u[k], Y[k])
        ref = [s.push(u[k], Y[k, i]) for i, s in enumerate(streams)]
        assert ready == (k >= bank.warmup) and all(r[1] == ready for r in ref)
        np.testing.assert_allclose(yh, [r[0] for r in ref], rtol=0, atol=ATOL * 500)
    for i, p in enumerate(preds):
        off = p.predict(u, Y[:, i], mode, warmup=bank.warmup)
        s = PredictorBank(preds, mode)
        got = np.array([s.push(u[k], Y[k])[0] for k in range(80)])
        np.testing.assert_allclose(got[:, i], off, rtol=0, atol=ATOL * 500)


@pytest.mark.parametrize("mode", ["one_step", "free_run"])
def test_batched_bank_equals_per_stream_banks_with_resets(mode):
    preds = _paper_bank(with_arx=True)
    B, N = 5, 60
    batched = BatchedPredictorBank(preds, B, mode)
    singles = [PredictorBank(preds, mode) for _ in range(B)]
    data = [_data(N, 4, 100 + b) for b in range(B)]
    resets = {20: [2], 33: [0, 4]}
    for k in range(N):
        if k in resets:
            batched.reset(resets[k])
            for b in resets[k]:
                singles[b].reset()
        U = np.stack([d[0][k] for d in data])
        Y = np.stack([d[1][k] for d in data])
        if mode == "free_run":
            Y[batched.count >= batched.warmup] = np.nan  # ignored once ready
        yh, ready = batched.push(U, Y)
        for b in range(B):
            ys, rs = singles[b].push(U[b], Y[b])
            assert ready[b] == rs
            np.testing.assert_allclose(yh[b], ys, rtol=0, atol=ATOL * 500)
    assert list(batched.count) == [27, 60, 40, 60, 27]


def test_bank_rejects_mismatched_inputs_and_short_warmup():
    a = _random_mlp(NNARXOrders(2, (1, 1)), 3, 0)
    b = _random_mlp(NNARXOrders(2, (1,)), 3, 1)
    with pytest.raises(ValueError, match="same inputs"):
        PredictorBank([a, b])
    with pytest.raises(ValueError, match="warmup"):
        PredictorBank([a], warmup=1)
    with pytest.raises(ValueError, match="mode"):
        PredictorBank([a], mode="parallel")


def test_missing_measurement_is_rejected_before_it_corrupts_the_delay_lines():
    preds = _paper_bank()
    u, Y = _data(30, 4, 8)
    bank, ref = PredictorBank(preds, "free_run"), PredictorBank(preds, "free_run")
    s, s_ref = preds[0].streamer("one_step"), preds[0].streamer("one_step")
    for k in range(30):
        if k in (2, 12):
            with pytest.raises(ValueError, match="None"):
                s.push(u[k], None)
        if k == 2:
            with pytest.raises(ValueError, match="None"):
                bank.push(u[k], None)
        a, b = bank.push(u[k], Y[k] if k < 5 else None), ref.push(u[k], Y[k])
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(s.push(u[k], Y[k, 0])[0], s_ref.push(u[k], Y[k, 0])[0])
