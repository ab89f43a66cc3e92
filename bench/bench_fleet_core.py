"""Fleet core cost: µs per turbine-sample of the vectorised FleetMonitor against the
ReferenceFleetMonitor (one single-turbine generator and isolator per turbine), at N = 1, 100
and 1000 turbines, on the same simulated fleet stream in the same run.

The stream is the first ``--samples`` samples of every turbine of a fleet file (default the
shipped 1000-turbine fleet, one turbine in ten faulty; the first ``--skip`` samples fill the
delay lines and are not timed). Both monitors are pushed the same sample one after the other
(alternating, so the machine's load hits both alike); the figures are medians over samples of
the per-push wall time divided by N, and their ratio. The reference at N = 1000 is timed on
``--ref-samples`` samples only (it is ~100x slower). Also: the FleetSimulator's cost per
turbine-sample (block-wise refills included) against one turbine's ``Simulator.run`` over the
same samples, and memory per turbine (tracemalloc: what the monitor and the simulator hold).
Target: FleetMonitor ≤ 15 µs per turbine-sample at N = 1000.

Usage: ``python bench/bench_fleet_core.py [--fleet FILE] [--samples 900] [--skip 300]
[--ref-samples 60] [--json bench/results/fleet_core.json]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
import tracemalloc
from pathlib import Path

import numpy as np

from gt_fdi.fleet.isolator_model import load_isolator_model
from gt_fdi.fleet.monitor import FleetMonitor, ReferenceFleetMonitor
from gt_fdi.fleet.simulator import FleetSimulator
from gt_fdi.fleet.spec import load_fleet
from gt_fdi.fleet.status import NO_DATA, OK
from gt_fdi.plant.runner import Simulator
from gt_fdi.scheme import load_scheme

TARGET_US = 15.0


def simulate_stream(turbines, samples: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """``(values (T, N, 8), present (T, N))`` and the simulator's cost figures."""
    t0 = time.perf_counter()
    sim = FleetSimulator(turbines)
    build = time.perf_counter() - t0
    n = len(turbines)
    V = np.empty((samples, n, 8))
    P = np.empty((samples, n), bool)
    t0 = time.perf_counter()
    for t in range(samples):
        s = sim.step()
        V[t], P[t] = s.values, s.present
    step = time.perf_counter() - t0
    one = Simulator(turbines[0].scenario)
    t0 = time.perf_counter()
    one.run(samples)
    single = time.perf_counter() - t0
    return V, P, {"turbines": n, "samples": samples,
                  "fleet_us_per_turbine_sample": step / (samples * n) * 1e6,
                  "single_run_us_per_sample": single / samples * 1e6,
                  "ratio_fleet_to_single_run": (step / (samples * n)) / (single / samples),
                  "build_s": build}


def memory_per_turbine(turbines, scheme, model, V: np.ndarray) -> dict:
    """Bytes held per turbine by the FleetMonitor (after 10 pushes) and the FleetSimulator
    (after its first block), from tracemalloc."""
    n = len(turbines)
    ids = [t.id for t in turbines]
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    mon = FleetMonitor(scheme, model, ids)
    for t in range(10):
        mon.push(t, V[t])
    m_mon = tracemalloc.get_traced_memory()[0] - base
    base = tracemalloc.get_traced_memory()[0]
    sim = FleetSimulator(turbines)
    sim.step()
    m_sim = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    del mon, sim
    return {"monitor_bytes_per_turbine": m_mon / n, "simulator_bytes_per_turbine": m_sim / n,
            "scenario_samples": int(turbines[0].scenario.duration)}


def time_monitors(scheme, model, ids, V, P, skip: int, ref_samples: int | None) -> dict:
    """Medians of µs per turbine-sample of both monitors on the same samples."""
    n = len(ids)
    fast, ref = FleetMonitor(scheme, model, ids), ReferenceFleetMonitor(scheme, model, ids)
    t_fast, t_ref = [], []
    T = len(V)
    last_ref = T if ref_samples is None else min(T, skip + ref_samples)
    states = []
    for t in range(T):
        t0 = time.perf_counter()
        _, dec, st = fast.push(t, V[t], P[t])
        dt = time.perf_counter() - t0
        if t >= skip:
            t_fast.append(dt)
            states.append(st)
        if t < last_ref:
            t0 = time.perf_counter()
            _, d0, st0 = ref.push(t, V[t], P[t])
            dt = time.perf_counter() - t0
            if t >= skip:
                t_ref.append(dt)
            if not np.array_equal(st0, st) or not np.array_equal(d0.fault, dec.fault):
                raise AssertionError(f"monitors disagree at sample {t}")
    S = np.array(states)
    fast_us = statistics.median(t_fast) / n * 1e6
    ref_us = statistics.median(t_ref) / n * 1e6
    return {"turbines": n, "samples_timed": len(t_fast), "reference_samples_timed": len(t_ref),
            "fleet_monitor_us_per_turbine_sample": fast_us,
            "reference_us_per_turbine_sample": ref_us, "ratio_reference_to_fleet": ref_us / fast_us,
            "share_ok": float(np.mean(S == OK)), "share_no_data": float(np.mean(S == NO_DATA)),
            "share_not_ok": float(np.mean((S != OK) & (S != NO_DATA)))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fleet", default="fleets/fleet_1000.toml")
    ap.add_argument("--samples", type=int, default=900)
    ap.add_argument("--skip", type=int, default=300)
    ap.add_argument("--ref-samples", type=int, default=60,
                    help="timed samples of the reference at the largest N")
    ap.add_argument("--sizes", default="1,100,1000")
    ap.add_argument("--json", default="", help="write the figures to this file")
    a = ap.parse_args(argv)
    turbines = load_fleet(a.fleet).turbines
    sizes = [int(x) for x in a.sizes.split(",")]
    if max(sizes) > len(turbines):
        raise SystemExit(f"the fleet has {len(turbines)} turbines, fewer than {max(sizes)}")
    turbines = turbines[: max(sizes)]
    scheme = load_scheme("models", detector="sequential")
    model = load_isolator_model(None, "default")
    print(f"simulating {len(turbines)} turbines x {a.samples} samples ...", flush=True)
    V, P, sim = simulate_stream(turbines, a.samples)
    print(f"simulator: {sim['fleet_us_per_turbine_sample']:.1f} µs per turbine-sample "
          f"(one turbine's Simulator.run: {sim['single_run_us_per_sample']:.1f} µs per sample, "
          f"ratio {sim['ratio_fleet_to_single_run']:.2f})")
    out = {"fleet": a.fleet, "detector": "sequential", "isolator": "default",
           "target_us": TARGET_US, "simulator": sim, "monitor": []}
    for n in sizes:
        r = time_monitors(scheme, model, [t.id for t in turbines[:n]], V[:, :n], P[:, :n],
                          a.skip, a.ref_samples if n == max(sizes) else None)
        out["monitor"].append(r)
        print(f"N = {n:5d}: FleetMonitor {r['fleet_monitor_us_per_turbine_sample']:8.2f} µs, "
              f"reference {r['reference_us_per_turbine_sample']:8.2f} µs per turbine-sample "
              f"(ratio {r['ratio_reference_to_fleet']:.1f}, medians of "
              f"{r['samples_timed']} / {r['reference_samples_timed']} samples; "
              f"{100 * r['share_not_ok']:.2f} % of turbine-samples not ok)", flush=True)
    mem = memory_per_turbine(turbines, scheme, model, V)
    out["memory"] = mem
    print(f"memory per turbine: monitor {mem['monitor_bytes_per_turbine'] / 1024:.1f} KiB, "
          f"simulator {mem['simulator_bytes_per_turbine'] / 1024:.1f} KiB "
          f"({mem['scenario_samples']}-sample scenarios)")
    big = out["monitor"][-1]["fleet_monitor_us_per_turbine_sample"]
    print(f"target ≤ {TARGET_US:g} µs per turbine-sample at N = {max(sizes)}: "
          f"{'met' if big <= TARGET_US else 'NOT met'} ({big:.2f} µs)")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1) + "\n")
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
