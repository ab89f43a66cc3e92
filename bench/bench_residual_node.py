"""Per-message processing cost of fdi_residual_node (and fdi_classifier_node) against a bare
rclpy relay node, and the sustainable message rate that follows.

Both run in the same executor fed by the same publisher with the same messages (a simulated f1
run; for the classifier, its residuals from the shipped scheme): the relay receives each message
and publishes one filled with constants (the ROS floor of one message in, one out); the node
does the real work (fused bank, band, detector; symptoms, classifier, vote). Cost per message =
wall time of the whole exchange / messages, median over repeats, alternating the two so load
drifts hit both; beside it the CPU time of the process over the same exchange (all its threads,
the middleware's included), which time spent waiting for a core on a shared machine does not
inflate. Sustainable rate = 1 / cost: the most messages per second one node keeps up
with when it has a core to itself (with the publisher and the sink in the same process, so a
lower bound of what the node alone does).

Usage: ./gt run python bench/bench_residual_node.py [--messages N] [--repeats R]
       [--node residual|classifier|both] [--publish]
``--publish`` writes the figures to bench/results/node_rate.json and regenerates their block in
docs/robustness.md.
Target (issue 4): residual node <= 1.5 x the relay.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from gt_fdi_msgs.msg import FaultIsolation, GasTurbineMeasurement, Residuals
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario
from gt_fdi.scheme import load_scheme, residuals_for_run

sys.path.insert(0, str(Path(__file__).parent))
from relay_hop import make_relay  # noqa: E402

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


#: node -> (input type, input topic, output type, output topic, relay hop, node class)
NODES = {
    "residual": (GasTurbineMeasurement, "gt/measurements", Residuals, "fdi/residuals",
                 "measurements", FdiResidualNode),
    "classifier": (Residuals, "fdi/residuals", FaultIsolation, "fdi/fault", "residuals",
                   FdiClassifierNode),
}


def one_pass(kind: str, node: str, msgs: list, ns: str) -> tuple[float, float]:
    """(wall, process CPU) seconds per message of one pass."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    ex = SingleThreadedExecutor(context=ctx)
    try:
        src = rclpy.create_node("source", context=ctx, namespace=ns)
        sink = rclpy.create_node("sink", context=ctx, namespace=ns)
        in_type, in_topic, out_type, out_topic, hop, cls = NODES[node]
        got = []
        sink.create_subscription(out_type, out_topic, lambda m: got.append(m.sample), QOS)
        pub = src.create_publisher(in_type, in_topic, QOS)
        dut = (make_relay(hop, ctx, ns) if kind == "relay" else cls(context=ctx, namespace=ns))
        for n in (src, sink, dut):
            ex.add_node(n)
        while pub.get_subscription_count() < 1 or dut.count_subscribers(out_topic) < 1:
            ex.spin_once(timeout_sec=0.05)
        t0, c0 = time.perf_counter(), time.process_time()
        for i, m in enumerate(msgs):
            pub.publish(m)
            if i % 20 == 19:  # keep the queues short: spin while publishing
                while len(got) < i - 40:
                    ex.spin_once(timeout_sec=0.01)
        while len(got) < len(msgs):
            ex.spin_once(timeout_sec=0.01)
        return ((time.perf_counter() - t0) / len(msgs),
                (time.process_time() - c0) / len(msgs))
    finally:
        ex.shutdown()
        rclpy.try_shutdown(context=ctx)


def residual_messages(run, n: int) -> list[Residuals]:
    r = residuals_for_run(load_scheme(), run.measurements[:n], fuel=True)
    ff = r["fuel_residual"]  # the default isolator's fifth channel
    return [Residuals(sample=k, residual=[float(x) for x in r["residual"][k]],
                      fault_detected=bool(r["detected"][k]), ready=bool(r["ready"][k]),
                      ff_residual=float(ff[k]), ff_ready=bool(np.isfinite(ff[k])))
            for k in range(len(r["ready"]))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--messages", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--node", choices=("residual", "classifier", "both"), default="both")
    ap.add_argument("--publish", action="store_true",
                    help="write bench/results/node_rate.json and the block in the docs")
    a = ap.parse_args()
    result = {"command": "./gt run python bench/bench_residual_node.py " + " ".join(sys.argv[1:]),
              "messages": a.messages, "repeats": a.repeats, "nodes": {}}
    run = simulate(load_scenario(builtin_dir() / "f1_nominal.toml"))
    inputs = {"residual": [GasTurbineMeasurement(sample=k, av=row[0], ff=row[1], qoc=row[2],
                                                 toc=row[3], pocc=row[4], pccb=row[5])
                           for k, row in enumerate(run.measurements[: a.messages])]}
    nodes = ("residual", "classifier") if a.node == "both" else (a.node,)
    if "classifier" in nodes:
        inputs["classifier"] = residual_messages(run, a.messages)
    for node in nodes:
        msgs = inputs[node]
        times = {"relay": [], node: []}
        cpu = {"relay": [], node: []}
        for r in range(a.repeats):
            for kind in ("relay", node) if r % 2 == 0 else (node, "relay"):
                wall, c = one_pass(kind, node, msgs, f"/bench{r}{kind}")
                times[kind].append(wall)
                cpu[kind].append(c)
        med = {k: statistics.median(v) * 1e6 for k, v in times.items()}
        mcpu = {k: statistics.median(v) * 1e6 for k, v in cpu.items()}
        print(f"fdi_{node}_node: messages per pass {len(msgs)}, repeats {a.repeats} (median)")
        print(f"  bare relay node       {med['relay']:8.1f} us/message")
        print(f"  fdi_{node}_node {' ' * (11 - len(node))}{med[node]:8.1f} us/message")
        print(f"  ratio node/relay      {med[node] / med['relay']:8.2f}"
              + ("   (target <= 1.5)" if node == "residual" else ""))
        print(f"  CPU time              {mcpu[node]:8.1f} us/message (relay "
              f"{mcpu['relay']:.1f}), ratio {mcpu[node] / mcpu['relay']:.2f}")
        print(f"  sustainable rate      {1e6 / med[node]:8.0f} messages/s "
              f"(= {1e6 / med[node] / 12.5:.0f}x real time; relay {1e6 / med['relay']:.0f}/s)")
        result["nodes"][node] = {"us_per_message": med[node], "relay_us_per_message":
                                 med["relay"], "ratio": med[node] / med["relay"],
                                 "rate_hz": 1e6 / med[node], "cpu_us_per_message": mcpu[node],
                                 "relay_cpu_us_per_message": mcpu["relay"],
                                 "cpu_ratio": mcpu[node] / mcpu["relay"]}
    if a.publish:
        from doc_blocks import publish  # noqa: PLC0415 - bench/ is on sys.path already

        publish("node-rate", result)
        print("published to bench/results/node_rate.json and docs/robustness.md")


if __name__ == "__main__":
    main()
