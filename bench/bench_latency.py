"""End-to-end latency: a measurement's publication to the matching ``fdi/fault`` message.

Four set-ups, each fed the same simulated f1 measurements at ``--rate`` Hz:

* in-process, FDI:    publisher -> fdi_residual_node -> fdi_classifier_node -> sink, one executor
* in-process, floor:  publisher -> relay -> relay -> sink (bare rclpy hops, same message types)
* processes, FDI:     the installed node executables as separate processes
* processes, floor:   two relay processes (bench/relay_hop.py)

Latency = receive time of ``fdi/fault`` for sample k minus publish time of measurement k, both
taken in this process (one monotonic clock). Reports p50 and p99 and the ratio to the floor.

Usage: ./gt run python bench/bench_latency.py [--messages N] [--rate HZ]
Target (issue 5): p99 within 2 x the floor of two bare hops.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import rclpy
from gt_fdi_msgs.msg import FaultIsolation, GasTurbineMeasurement
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi import ament
from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario

sys.path.insert(0, str(Path(__file__).parent))
from relay_hop import make_relay  # noqa: E402

QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
HERE = Path(__file__).parent


def measurements(n: int) -> list[GasTurbineMeasurement]:
    run = simulate(load_scenario(builtin_dir() / "f1_nominal.toml"))
    return [GasTurbineMeasurement(sample=k, av=r[0], ff=r[1], qoc=r[2], toc=r[3], pocc=r[4],
                                  pccb=r[5]) for k, r in enumerate(run.measurements[:n])]


def measure(msgs, rate: float, setup) -> np.ndarray:
    """Publish ``msgs`` at ``rate`` and return per-message latency [s]."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    ex = SingleThreadedExecutor(context=ctx)
    ns = "/lat_" + uuid.uuid4().hex[:8]
    procs: list[subprocess.Popen] = []
    try:
        node = rclpy.create_node("bench", context=ctx, namespace=ns)
        ex.add_node(node)
        sent, got = {}, {}
        node.create_subscription(FaultIsolation, "fdi/fault",
                                 lambda m: got.setdefault(m.sample, time.monotonic()), QOS)
        pub = node.create_publisher(GasTurbineMeasurement, "gt/measurements", QOS)
        procs = setup(ctx, ex, ns) or []
        first = msgs[0]  # warm the path with a valid measurement until it answers
        probe = GasTurbineMeasurement(sample=10**9, av=first.av, ff=first.ff, qoc=first.qoc,
                                      toc=first.toc, pocc=first.pocc, pccb=first.pccb)
        deadline = time.monotonic() + 60
        while 10**9 not in got and time.monotonic() < deadline:
            pub.publish(probe)
            t_end = time.monotonic() + 0.2
            while time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.01)
        if 10**9 not in got:
            raise RuntimeError("the graph did not answer within 60 s")
        period = 1.0 / rate
        t_next = time.monotonic()
        for m in msgs:
            while time.monotonic() < t_next:
                ex.spin_once(timeout_sec=max(0.0, t_next - time.monotonic()))
            sent[m.sample] = time.monotonic()
            pub.publish(m)
            t_next += period
        deadline = time.monotonic() + 5
        while len([k for k in sent if k in got]) < len(sent) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.01)
        lat = np.array([got[k] - sent[k] for k in sent if k in got])
        if len(lat) < len(sent):
            print(f"    ({len(sent) - len(lat)} of {len(sent)} messages not answered)")
        return lat
    finally:
        for p in procs:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        ex.shutdown()
        rclpy.try_shutdown(context=ctx)


def fdi_in_process(ctx, ex, ns):
    for cls in (FdiClassifierNode, FdiResidualNode):
        ex.add_node(cls(context=ctx, namespace=ns))


def floor_in_process(ctx, ex, ns):
    ex.add_node(make_relay("measurements", ctx, ns))
    ex.add_node(make_relay("residuals", ctx, ns))


def _spawn(argv):
    return subprocess.Popen([str(a) for a in argv], env=os.environ, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def fdi_processes(ctx, ex, ns):
    return [_spawn([ament.resolve_executable(p, p), "--ros-args", "-r", f"__ns:={ns}"])
            for p in ("fdi_classifier_node", "fdi_residual_node")]


def floor_processes(ctx, ex, ns):
    return [_spawn([sys.executable, HERE / "relay_hop.py", hop, ns])
            for hop in ("residuals", "measurements")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--messages", type=int, default=1000)
    ap.add_argument("--rate", type=float, default=100.0, help="publish rate [Hz]")
    a = ap.parse_args()
    msgs = measurements(a.messages)
    rows = []
    for name, fdi, floor in (("in one process", fdi_in_process, floor_in_process),
                             ("across processes", fdi_processes, floor_processes)):
        res = {}
        for kind, setup in (("floor", floor), ("fdi", fdi), ("floor2", floor), ("fdi2", fdi)):
            res[kind] = measure(msgs, a.rate, setup) * 1e3
        f = np.concatenate([res["floor"], res["floor2"]])
        d = np.concatenate([res["fdi"], res["fdi2"]])
        rows.append((name, np.percentile(f, 50), np.percentile(f, 99), np.percentile(d, 50),
                     np.percentile(d, 99)))
    print(f"{a.messages} messages at {a.rate:g} Hz per pass, two passes each, alternated; ms")
    print(f"{'':18} {'floor p50':>9} {'floor p99':>9} {'FDI p50':>9} {'FDI p99':>9} "
          f"{'p99 ratio':>9}")
    for name, fp50, fp99, dp50, dp99 in rows:
        print(f"{name:18} {fp50:9.3f} {fp99:9.3f} {dp50:9.3f} {dp99:9.3f} {dp99 / fp99:9.2f}")
    print("target: FDI p99 <= 2 x floor p99")


if __name__ == "__main__":
    main()
