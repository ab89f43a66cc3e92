"""Benchmark: Levenberg-Marquardt vs Adam for NNARX identification, and bank throughput.

Part 1 trains the same NNARX MLP (same normalised regressors, same Nguyen-Widrow start)
on a synthetic nonlinear system with full-batch Adam (learning rate picked from a small
grid on the first seed) and with the project's Levenberg-Marquardt trainer, and reports,
per seed and as medians: each optimiser's best validation MSE, Adam's wall time to its
best, LM's wall time to reach Adam's best, and the speed-up (target >= 5x).

Part 2 measures the cost per sample of the fused residual bank (the paper's four
predictors with Table 1/2 sizes): single-turbine streaming (fused block-diagonal vs a
padded batched-matmul layout vs four separate streaming predictors vs torch), and the
batched bank over 1,000 turbines.

Run:  ./gt run python bench/bench_lm_vs_adam.py [--quick] [--plant]
``--plant`` runs part 1 on the plant's Toc predictor and the shipped identification data.
Single-threaded BLAS by default (the machines are shared); ``--threads N`` to change.
"""

from __future__ import annotations

import argparse
import os
import sys
import time


def _parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller data, fewer seeds/epochs")
    ap.add_argument("--threads", type=int, default=1, help="BLAS / torch threads")
    ap.add_argument("--seeds", type=int, default=None, help="number of seeds")
    ap.add_argument("--plant", action="store_true",
                    help="part 1 on the plant's Toc predictor (paper orders, 7 neurons) trained "
                         "on the shipped identification runs, instead of the synthetic system")
    return ap.parse_args()


ARGS = _parse()
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = str(ARGS.threads)

import numpy as np  # noqa: E402
import torch  # noqa: E402

from gt_fdi import OUTPUTS  # noqa: E402
from gt_fdi.ident import (  # noqa: E402
    MLP,
    PAPER_HIDDEN,
    PAPER_ORDERS,
    BatchedPredictorBank,
    LMConfig,
    MLPPredictor,
    NNARXOrders,
    Normaliser,
    PredictorBank,
    build_regressors,
    levenberg_marquardt,
    mlp_forward_jacobian,
    nguyen_widrow_init,
)
from gt_fdi.ident.synthetic import simulate_system  # noqa: E402

torch.set_num_threads(ARGS.threads)
ORDERS = PAPER_ORDERS["toc"] if ARGS.plant else NNARXOrders(ny=2, nu=(3, 3))
HIDDEN = 7
_PLANT: list = []


def _plant_data():
    """Regressors of the Toc predictor on the shipped train/validation identification runs
    (the same data ``gt-fdi train`` uses), cut to the first 4000/2000 samples of each split."""
    from gt_fdi.dataset import generate

    if not _PLANT:
        ds = generate()
        split = {}
        for name, cap in (("train", 4000), ("validation", 2000)):
            m = np.concatenate([r.measurements for r in ds.runs(name)])[:cap]
            split[name] = (m[:, :2], m[:, 3])
        nz = Normaliser.fit(*split["train"])
        X, Y = build_regressors(nz.norm_u(split["train"][0]), nz.norm_y(split["train"][1]),
                                ORDERS)
        Xv, Yv = build_regressors(nz.norm_u(split["validation"][0]),
                                  nz.norm_y(split["validation"][1]), ORDERS)
        floor = 0.7**2 / nz.y_std**2  # thermocouple noise sigma 0.7 K (docs/plant.md)
        _PLANT.append(([torch.from_numpy(a) for a in (X, Y, Xv, Yv)], float(floor)))
    return _PLANT[0]


def _data(n_train: int, n_val: int, seed: int):
    if ARGS.plant:  # one data set; seeds vary only the initialisation
        return _plant_data()
    u, y = simulate_system(n_train, 1000 + seed, noise_std=0.05)
    uv, yv = simulate_system(n_val, 2000 + seed, noise_std=0.05)
    nz = Normaliser.fit(u, y)
    X, Y = build_regressors(nz.norm_u(u), nz.norm_y(y), ORDERS)
    Xv, Yv = build_regressors(nz.norm_u(uv), nz.norm_y(yv), ORDERS)
    return [torch.from_numpy(a) for a in (X, Y, Xv, Yv)], 0.05**2 / nz.y_std**2


def run_adam(X, Y, Xv, Yv, theta0, lr: float, epochs: int, eval_every: int = 5):
    """Full-batch Adam; returns (best val MSE, wall time to best, total time)."""
    net = MLP(X.shape[1], HIDDEN)
    net.set_flat(theta0)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    best, t_best = float("inf"), 0.0
    t0 = time.perf_counter()
    for ep in range(1, epochs + 1):
        opt.zero_grad(set_to_none=True)
        loss = torch.mean((net(X) - Y) ** 2)
        loss.backward()
        opt.step()
        if ep % eval_every == 0:
            with torch.no_grad():
                v = float(torch.mean((net(Xv) - Yv) ** 2))
            if v < best:
                best, t_best = v, time.perf_counter() - t0
    return best, t_best, time.perf_counter() - t0


def run_lm(X, Y, Xv, Yv, theta0, epochs: int):
    def fwd(th, jac):
        return mlp_forward_jacobian(th, X, HIDDEN, jacobian=jac)

    def val(th):
        yv, _ = mlp_forward_jacobian(th, Xv, HIDDEN, jacobian=False)
        return float(torch.mean((Yv - yv) ** 2))

    return levenberg_marquardt(fwd, Y, theta0, val, LMConfig(max_epochs=epochs, patience=None))


def bench_training(quick: bool, n_seeds: int) -> None:
    n_train, n_val = (2000, 1000) if quick else (4000, 2000)
    adam_epochs = 1500 if quick else 6000
    lm_epochs = 150
    system = ("plant Toc predictor, shipped identification runs" if ARGS.plant
              else "synthetic nonlinear NNARX, noise var 2.5e-3 physical")
    print(f"== Part 1: LM vs Adam  (system: {system}, orders ny={ORDERS.ny} "
          f"nu={ORDERS.nu} d={ORDERS.delay}, {HIDDEN} hidden, {n_train} train / {n_val} val "
          f"samples; MSEs below in normalised units)")
    (X, Y, Xv, Yv), _ = _data(n_train, n_val, 0)
    theta0 = nguyen_widrow_init(X.shape[1], HIDDEN, torch.Generator().manual_seed(0))
    grid = (3e-3, 1e-2, 3e-2, 1e-1)
    scores = {lr: run_adam(X, Y, Xv, Yv, theta0, lr, adam_epochs // 3)[0] for lr in grid}
    lr = min(scores, key=scores.get)
    print("Adam lr grid (seed 0, 1/3 of the epochs): "
          + ", ".join(f"{k:g}: {v:.3e}" for k, v in scores.items()) + f"  -> lr = {lr:g}")
    rows, floors = [], []
    for s in range(n_seeds):
        (X, Y, Xv, Yv), floor = _data(n_train, n_val, s)
        floors.append(floor)
        theta0 = nguyen_widrow_init(X.shape[1], HIDDEN, torch.Generator().manual_seed(s))
        a_best, a_t, a_tot = run_adam(X, Y, Xv, Yv, theta0, lr, adam_epochs)
        res = run_lm(X, Y, Xv, Yv, theta0, lm_epochs)
        hit = [i for i, v in enumerate(res.val_mse) if v <= a_best]
        t_lm = res.wall_time[hit[0]] if hit else float("nan")
        ep_lm = hit[0] if hit else -1
        rows.append((s, a_best, a_t, a_tot, res.best_val_mse, ep_lm, t_lm, res.wall_time[-1],
                     a_t / t_lm if hit else float("nan")))
    hdr = (f"{'seed':>4} {'Adam best':>10} {'Adam t_best':>11} {'Adam total':>10} "
           f"{'LM best':>10} {'LM ep@Adam':>10} {'LM t@Adam':>10} {'LM total':>9} "
           f"{'speed-up':>8}")
    print(hdr)
    for r in rows:
        print(f"{r[0]:>4} {r[1]:>10.3e} {r[2]:>10.2f}s {r[3]:>9.2f}s {r[4]:>10.3e} "
              f"{r[5]:>10d} {r[6]:>9.3f}s {r[7]:>8.2f}s {r[8]:>7.1f}x")
    med = np.nanmedian(np.array([r[1:] for r in rows], dtype=float), axis=0)
    print(f"{'med':>4} {med[0]:>10.3e} {med[1]:>10.2f}s {med[2]:>9.2f}s {med[3]:>10.3e} "
          f"{med[4]:>10.0f} {med[5]:>9.3f}s {med[6]:>8.2f}s {med[7]:>7.1f}x")
    print(f"Adam: {adam_epochs} full-batch epochs, lr {lr:g}; LM: {lm_epochs} epochs. "
          f"Median speed-up of LM to reach Adam's best: {med[7]:.1f}x (target >= 5x); "
          f"median best val MSE LM/Adam = {med[3] / med[0]:.3f}; noise floor (normalised) "
          f"{np.median(floors):.3e}")


def _paper_bank(seed: int = 0) -> list[MLPPredictor]:
    rng = np.random.default_rng(seed)
    preds = []
    for name in OUTPUTS:
        o, h = PAPER_ORDERS[name], PAPER_HIDDEN[name]
        nz = Normaliser(float(rng.normal(100, 10)), 5.0, (0.0, 0.0), (1.0, 1.0))
        W1 = rng.normal(0, 0.4, (h, o.n_regressors))
        W1[:, : o.ny] *= 0.3
        preds.append(MLPPredictor(o, nz, W1, rng.normal(0, 0.3, h), rng.normal(0, 0.3, h),
                                  0.0, name=name))
    return preds


class _PaddedBank:
    """Alternative layout for comparison: zero-padded (n_out, h_max, p_max) batched matmul."""

    def __init__(self, bank: PredictorBank, preds: list[MLPPredictor]) -> None:
        lay = bank._lay
        self.b = bank
        n, hm = len(preds), max(p.n_hidden for p in preds)
        pm = max(p.orders.n_regressors for p in preds)
        self.W1 = np.zeros((n, hm, pm))
        self.b1 = np.zeros((n, hm))
        self.w2 = np.zeros((n, hm))
        self.sel = np.zeros((n, pm), dtype=np.intp)
        self.mask = np.zeros((n, pm))
        c0 = 0
        for i, p in enumerate(preds):
            h, pi = p.n_hidden, p.orders.n_regressors
            self.W1[i, :h, :pi], self.b1[i, :h], self.w2[i, :h] = p.W1, p.b1, p.w2
            self.sel[i, :pi] = np.arange(c0, c0 + pi)
            self.mask[i, :pi] = 1.0
            c0 += pi
        self.lay = lay

    def eval(self, x: np.ndarray) -> np.ndarray:
        xp = x[self.sel] * self.mask  # (n, pm)
        z = np.matmul(self.W1, xp[:, :, None])[:, :, 0] + self.b1
        return np.einsum("ij,ij->i", np.tanh(z), self.w2) + self.lay.b2


def _time_per_call(fn, n: int, repeats: int = 5) -> float:
    """Best of ``repeats`` mean times per call (robust to other load on shared machines)."""
    fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def bench_bank(quick: bool) -> None:
    preds = _paper_bank()
    rng = np.random.default_rng(1)
    n = 3000 if quick else 20000
    U = rng.normal(0, 1, (n, 2))
    Yy = rng.normal(100, 5, (n, 4))
    sizes = ", ".join(f"{p.name} {p.n_hidden}h/{p.orders.n_regressors}p" for p in preds)
    print(f"\n== Part 2: residual bank cost per sample (paper sizes: {sizes})")
    for mode in ("one_step", "free_run"):
        bank = PredictorBank(preds, mode)
        streams = [p.streamer(mode, warmup=bank.warmup) for p in preds]

        def run_bank(bank=bank):
            bank.reset()
            for k in range(n):
                bank.push(U[k], Yy[k])

        def run_separate(streams=streams):
            for s in streams:
                s.reset()
            for k in range(n):
                for i, s in enumerate(streams):
                    s.push(U[k], Yy[k, i])

        t_bank = _time_per_call(run_bank, 1, repeats=3) / n
        t_sep = _time_per_call(run_separate, 1, repeats=3) / n
        print(f"[{mode:>8}] fused bank, 1 turbine: {t_bank * 1e6:7.1f} us/sample   "
              f"(4 separate StreamingPredictors: {t_sep * 1e6:7.1f} us/sample)")
    # kernel-only comparison of layouts at batch 1
    bank = PredictorBank(preds)
    lay = bank._lay
    x = rng.normal(0, 1, lay.idx.size)
    pad = _PaddedBank(bank, preds)
    np.testing.assert_allclose(pad.eval(x), lay.b2 + lay.W2 @ np.tanh(lay.W1 @ x + lay.b1),
                               rtol=0, atol=1e-12)
    reps = 20000 if not quick else 5000
    t_bd = _time_per_call(lambda: lay.W2 @ np.tanh(lay.W1 @ x + lay.b1) + lay.b2, reps)
    t_pad = _time_per_call(lambda: pad.eval(x), reps)
    W1t, b1t = torch.from_numpy(lay.W1), torch.from_numpy(lay.b1)
    W2t, b2t, xt = torch.from_numpy(lay.W2), torch.from_numpy(lay.b2), torch.from_numpy(x)

    def torch_eval():
        with torch.no_grad():
            return torch.addmv(b2t, W2t, torch.tanh(torch.addmv(b1t, W1t, xt)))

    t_torch = _time_per_call(torch_eval, reps)
    print(f"network kernel only, batch 1: block-diagonal numpy {t_bd * 1e6:.1f} us, "
          f"padded batched matmul {t_pad * 1e6:.1f} us, block-diagonal torch "
          f"{t_torch * 1e6:.1f} us")
    B = 1000
    steps = 300 if quick else 2000
    for mode in ("one_step", "free_run"):
        bb = BatchedPredictorBank(preds, B, mode)
        UB = rng.normal(0, 1, (steps, B, 2))
        YB = rng.normal(100, 5, (steps, B, 4))

        def run_batched(bb=bb, UB=UB, YB=YB):
            bb.reset()
            for k in range(steps):
                bb.push(UB[k], YB[k])

        t = _time_per_call(run_batched, 1, repeats=3) / steps
        print(f"[{mode:>8}] batched bank, {B} turbines: {t * 1e3:6.3f} ms/step = "
              f"{t / B * 1e6:6.3f} us per turbine-sample")
    print("(real-time budget at 12.5 Hz: 80,000 us per sample)")


def main() -> int:
    quick = ARGS.quick
    n_seeds = ARGS.seeds or (2 if quick else 5)
    print(f"torch {torch.__version__}, numpy {np.__version__}, threads {ARGS.threads}, "
          f"{'quick' if quick else 'full'} run")
    bench_training(quick, n_seeds)
    if not ARGS.plant:
        bench_bank(quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
