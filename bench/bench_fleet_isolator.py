"""Cost of the fleet isolator: BatchedIsolator against a loop over single isolators.

N turbines fed real residuals (the shipped scheme on simulated runs): a fraction
``in_episode`` of them a faulty run after its detection (inside an episode on every timed
sample), the others fault-free runs at their own offsets. Both variants get the same inputs;
rounds alternate the variants and the figures are medians over rounds, in µs per
turbine-sample, with the ratio loop / batched. Also the share of turbine-samples that took the
per-turbine Python step, and the isolator's memory per turbine (tracemalloc, after the timed
samples).

    ./gt run python bench/bench_fleet_isolator.py   # N = 1000, both kinds, 1 % and 10 %
    ./gt run python bench/bench_fleet_isolator.py --n 100 1000 --json bench/results/x.json
    ./gt run python bench/bench_fleet_isolator.py --kind default --against DIR

``--against DIR`` times the batched isolator of ``DIR`` (a models folder, e.g. one holding an
earlier ``isolator.json``) beside the shipped one instead, rounds alternating the two on the
same inputs: medians and the ratio shipped / against.

``isolator_cost()`` is the function other benches call (bench/bench_fleet_core.py).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np

from gt_fdi.fleet.isolator import BatchedIsolator
from gt_fdi.fleet.isolator_model import load_isolator_model
from gt_fdi.isolate.direction import BANK_CHANNELS, isolator_input
from gt_fdi.plant import simulate
from gt_fdi.scenario import FaultSpec, builtin_dir, load_scenario
from gt_fdi.scheme import load_scheme, residuals_for_run

sys.path.insert(0, str(Path(__file__).parent))
from alternate import alternating  # noqa: E402

WARMUP = 150  # untimed samples before the timed ones (filters settle, episodes start)


def _streams(length: int) -> tuple[dict, dict]:
    """Residual streams of one fault-free run and one f2 run detected early."""
    scheme = load_scheme(detector="sequential")
    base = replace(load_scenario(builtin_dir() / "f2_nominal.toml"), duration=length)
    free = residuals_for_run(scheme, simulate(replace(base, fault=FaultSpec(code=0),
                                                      seed=7001)))
    fault = residuals_for_run(scheme, simulate(replace(
        base, seed=7002, fault=FaultSpec(code=2, inception=60, ramp=40, size=3.0))))
    return free, fault


def fleet_inputs(n: int, samples: int, in_episode: float, seed: int = 0,
                 channels: int = BANK_CHANNELS) -> dict:
    """``(T, n, ...)`` arrays of sample, residual (of an isolator of ``channels`` residual
    channels, :func:`isolator_input`), detected, ready for the bench fleet."""
    T = WARMUP + samples
    free, fault = _streams(T + 200)
    for d in (free, fault):
        d["residual"], d["ready"] = isolator_input(channels, d["residual"], d["ready"],
                                                   d.get("fuel_residual"),
                                                   parity_residual=d.get("parity_residual"))
    first = int(np.argmax(fault["detected"]))
    if not fault["detected"].any() or first + T > len(fault["detected"]):
        raise RuntimeError("the faulty bench run is not detected early enough")
    rng = np.random.default_rng(seed)
    n_fault = int(round(in_episode * n))
    start = np.where(np.arange(n) < n_fault, first - 10, rng.integers(0, 200, n))
    t = np.arange(T)[:, None] + start[None, :]
    src = np.arange(n) < n_fault
    pick = {k: np.where(src[None, :, None] if fault[k].ndim == 2 else src[None, :],
                        fault[k][np.minimum(t, len(fault[k]) - 1)],
                        free[k][np.minimum(t, len(free[k]) - 1)])
            for k in ("residual", "detected", "ready")}
    pick["sample"] = np.broadcast_to(np.arange(T)[:, None], (T, n)).copy()
    return pick


def _batched(model, x: dict, n: int, T0: int) -> tuple[float, float]:
    iso = BatchedIsolator(model, n)
    for t in range(T0):
        iso.push_arrays(x["sample"][t], x["residual"][t], x["detected"][t], x["ready"][t])
    stepped = 0
    t0 = time.perf_counter()
    for t in range(T0, x["sample"].shape[0]):
        stepped += int((iso.active | x["detected"][t]).sum())
        iso.push_arrays(x["sample"][t], x["residual"][t], x["detected"][t], x["ready"][t])
    return time.perf_counter() - t0, stepped


def _loop(model, x: dict, n: int, T0: int) -> float:
    isos = [model.single() for _ in range(n)]
    S, R, D, rd = x["sample"], x["residual"], x["detected"], x["ready"]

    def push(t: int) -> None:
        for i, iso in enumerate(isos):
            r = bool(rd[t, i])
            iso.push(R[t, i], bool(D[t, i]) and r, r, sample=int(S[t, i]))

    for t in range(T0):
        push(t)
    t0 = time.perf_counter()
    for t in range(T0, S.shape[0]):
        push(t)
    return time.perf_counter() - t0


def isolator_memory(model, n: int, x: dict) -> float:
    """Bytes per turbine that a BatchedIsolator holds after the inputs ``x`` (tracemalloc)."""
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    iso = BatchedIsolator(model, n)
    for t in range(x["sample"].shape[0]):
        iso.push_arrays(x["sample"][t], x["residual"][t], x["detected"][t], x["ready"][t])
    used = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    return used / n


def isolator_cost(kind: str = "default", n: int = 1000, samples: int = 50,
                  in_episode: float = 0.01, rounds: int = 5, loop: bool = True) -> dict:
    """Medians over ``rounds`` of µs per turbine-sample: batched, the loop over single
    isolators (``loop=False``: batched only) and their ratio; plus the share of
    turbine-samples that took the per-turbine step and the memory per turbine."""
    model = load_isolator_model(None, kind)
    x = fleet_inputs(n, samples, in_episode,
                     channels=BANK_CHANNELS if model.direction is None
                     else model.direction.channels)
    per = float(n * samples)
    tb, tl, share = [], [], []
    for _ in range(rounds):
        dt, stepped = _batched(model, x, n, WARMUP)
        tb.append(dt / per * 1e6)
        share.append(stepped / per)
        if loop:
            tl.append(_loop(model, x, n, WARMUP) / per * 1e6)
    out = {"kind": kind, "n": n, "samples_timed": samples, "rounds": rounds,
           "in_episode_fraction": in_episode,
           "stepped_fraction": statistics.median(share),  # detected or inside an episode
           "batched_us_per_turbine_sample": statistics.median(tb),
           "bytes_per_turbine": isolator_memory(model, n, x)}
    if loop:
        out["loop_us_per_turbine_sample"] = statistics.median(tl)
        out["ratio_loop_over_batched"] = out["loop_us_per_turbine_sample"] / \
            out["batched_us_per_turbine_sample"]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1000])
    ap.add_argument("--kind", nargs="+", default=["default", "paper"])
    ap.add_argument("--samples", type=int, default=50, help="timed samples per round")
    ap.add_argument("--in-episode", type=float, nargs="+", default=[0.01, 0.1],
                    help="fractions of turbines inside an episode")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    ap.add_argument("--against", type=Path, help="a models folder whose batched isolator is "
                    "timed beside the shipped one, rounds alternating")
    a = ap.parse_args()
    if a.against:
        if a.json:
            ap.error("--against prints its figures and writes no JSON")
        return against(a)
    rows = []
    for kind, n, frac in ((k, n, f) for k in a.kind for n in a.n for f in a.in_episode):
        r = isolator_cost(kind, n, a.samples, frac, a.rounds)
        rows.append(r)
        print(f"{kind:7s} N={n:5d}, {100 * frac:g} % in episodes: batched "
              f"{r['batched_us_per_turbine_sample']:.2f} µs, "
              f"loop {r['loop_us_per_turbine_sample']:.2f} µs per turbine-sample "
              f"(x{r['ratio_loop_over_batched']:.1f}); detected or in an episode: "
              f"{100 * r['stepped_fraction']:.1f} % of turbine-samples; "
              f"{r['bytes_per_turbine'] / 1024:.1f} KiB per turbine "
              f"(medians of {r['rounds']} rounds of {r['samples_timed']} samples)")
    if a.json:
        a.json.parent.mkdir(parents=True, exist_ok=True)
        a.json.write_text(json.dumps({"isolator_cost": rows}, indent=1) + "\n")
    return 0


def against(a: argparse.Namespace) -> int:
    """The batched isolator of the shipped models and of ``a.against`` on the same inputs,
    alternating rounds so load drifts hit both."""
    for kind in a.kind:
        models = {"shipped": load_isolator_model(None, kind),
                  "against": load_isolator_model(a.against, kind)}
        channels = {m.direction.channels for m in models.values() if m.direction is not None}
        if len(channels) > 1:
            raise SystemExit(f"the two {kind} isolators take {sorted(channels)} channels: "
                             "not the same inputs")
        width = channels.pop() if channels else BANK_CHANNELS
        for n, frac in ((n, f) for n in a.n for f in a.in_episode):
            x = fleet_inputs(n, a.samples, frac, channels=width)
            t = alternating({name: lambda m=m: _batched(m, x, n, WARMUP)[0]
                             / (n * a.samples) * 1e6 for name, m in models.items()}, a.rounds)
            s, o = statistics.median(t["shipped"]), statistics.median(t["against"])
            print(f"{kind:7s} N={n:5d}, {100 * frac:g} % in episodes: batched shipped "
                  f"{s:.2f} µs, {a.against} {o:.2f} µs per turbine-sample; ratio shipped / "
                  f"against {s / o:.3f} (medians of {a.rounds} alternating rounds of "
                  f"{a.samples} samples)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
