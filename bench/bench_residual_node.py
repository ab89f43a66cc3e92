"""Per-message processing cost of fdi_residual_node against a bare rclpy relay node.

Both run in the same executor fed by the same publisher with the same recorded measurements
(a simulated f1 run): the relay receives each GasTurbineMeasurement and publishes a Residuals
message filled with constants (the ROS floor of one message in, one out); the residual node
does the real work (fused bank, band, detector). Cost per message = wall time of the whole
exchange / messages, median over repeats, alternating the two so load drifts hit both.

Usage: ./gt run python bench/bench_residual_node.py [--messages N] [--repeats R]
Target (issue 4): residual node <= 1.5 x the relay.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import rclpy
from gt_fdi_msgs.msg import GasTurbineMeasurement, Residuals
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_residual_node.node import FdiResidualNode
from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario

sys.path.insert(0, str(Path(__file__).parent))
from relay_hop import make_relay  # noqa: E402

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def one_pass(kind: str, msgs: list[GasTurbineMeasurement], ns: str) -> float:
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    ex = SingleThreadedExecutor(context=ctx)
    try:
        src = rclpy.create_node("source", context=ctx, namespace=ns)
        sink = rclpy.create_node("sink", context=ctx, namespace=ns)
        got = []
        sink.create_subscription(Residuals, "fdi/residuals", lambda m: got.append(m.sample),
                                 QOS)
        pub = src.create_publisher(GasTurbineMeasurement, "gt/measurements", QOS)
        dut = (make_relay("measurements", ctx, ns) if kind == "relay"
               else FdiResidualNode(context=ctx, namespace=ns))
        for n in (src, sink, dut):
            ex.add_node(n)
        while pub.get_subscription_count() < 1 or dut.count_subscribers("fdi/residuals") < 1:
            ex.spin_once(timeout_sec=0.05)
        t0 = time.perf_counter()
        for i, m in enumerate(msgs):
            pub.publish(m)
            if i % 20 == 19:  # keep the queues short: spin while publishing
                while len(got) < i - 40:
                    ex.spin_once(timeout_sec=0.01)
        while len(got) < len(msgs):
            ex.spin_once(timeout_sec=0.01)
        return (time.perf_counter() - t0) / len(msgs)
    finally:
        ex.shutdown()
        rclpy.try_shutdown(context=ctx)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--messages", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    run = simulate(load_scenario(builtin_dir() / "f1_nominal.toml"))
    msgs = []
    for k, row in enumerate(run.measurements[: a.messages]):
        m = GasTurbineMeasurement(sample=k, av=row[0], ff=row[1], qoc=row[2], toc=row[3],
                                  pocc=row[4], pccb=row[5])
        msgs.append(m)
    times = {"relay": [], "residual": []}
    for r in range(a.repeats):
        for kind in ("relay", "residual") if r % 2 == 0 else ("residual", "relay"):
            times[kind].append(one_pass(kind, msgs, f"/bench{r}{kind}"))
    med = {k: statistics.median(v) * 1e6 for k, v in times.items()}
    print(f"messages per pass {len(msgs)}, repeats {a.repeats} (median)")
    print(f"  bare relay node      {med['relay']:8.1f} us/message")
    print(f"  fdi_residual_node    {med['residual']:8.1f} us/message")
    print(f"  ratio residual/relay {med['residual'] / med['relay']:8.2f}   (target <= 1.5)")


if __name__ == "__main__":
    main()
