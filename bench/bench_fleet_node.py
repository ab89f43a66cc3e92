"""Cost per turbine-sample of fleet_fdi_node against the single-turbine FDI nodes, in one
executor, and the share of it spent outside the fleet monitor (the ROS side).

Three variants handle the same simulated turbines (a generated site, one in four faulty):

* ``single``: per turbine, fdi_residual_node + fdi_classifier_node fed that turbine's
  GasTurbineMeasurement messages (the graph before fleets; cost per turbine-sample does not
  depend on the number of turbines, so ``--single`` of them are run);
* ``fleet``: one fleet_fdi_node fed one GasTurbineMeasurementArray per sample for the site's
  N turbines; a sink takes its residual and fault arrays;
* ``monitor``: FleetMonitor.push alone on the same arrays (no ROS): what the node costs at
  least; the difference to ``fleet`` is the ROS side (publishing, taking and converting the
  messages in and out, in the source and sink too, and the node's own accounting).

Cost = wall time of a pass / (samples x turbines), median over repeats, alternating variants so
load drifts hit all. On a shared host wall time also counts other processes' turns, so the
fleet variant also states CPU times per turbine-sample: ``cpu`` (this process, every thread:
source, node, sink, middleware) and ``node`` (the FDI node's measurement callback alone:
reading, the monitor, accounting, building and publishing its arrays), and ``timers`` (one
period of the node's housekeeping timers -- every turbine's ``/diagnostics`` status and one
``fleet/status`` -- spread over the samples of a second at ``--rate``; the pass runs faster than
real time, so its own timer calls do not show that share). Prints a table and, with
``--json PATH``, writes the figures.

Usage: ./gt run python bench/bench_fleet_node.py [--turbines 10,100,250] [--samples 300]
       [--repeats 3] [--single 3] [--rate 12.5] [--json bench/results/fleet_node.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from gt_fdi_msgs.msg import (
    FaultIsolation,
    FaultIsolationArray,
    GasTurbineMeasurement,
    GasTurbineMeasurementArray,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi.fleet.isolator_model import load_isolator_model
from gt_fdi.fleet.monitor import FleetMonitor
from gt_fdi.fleet.simulator import FleetSimulator
from gt_fdi.fleet.spec import load_fleet
from gt_fdi.scheme import load_scheme
from gt_fleet.convert import FIELDS, measurement_array
from gt_fleet.fdi_node import FleetFdiNode

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
SITE = "bench"
FLEET = """name = "bench"
seed = 5
[[sites]]
name = "bench"
turbines = {n}
id_prefix = "b"
duration = {samples}
profile = "mixed"
[sites.faults]
fraction = 0.25
inception = [40, 100]
ramp = [0, 100]
"""


def site_data(n: int, samples: int, folder: Path):
    """The fleet file and its site's ids, samples (T, n) and values (T, n, 8)."""
    path = folder / f"bench_{n}.toml"
    path.write_text(FLEET.format(n=n, samples=samples))
    site = load_fleet(path).site(SITE)
    sim = FleetSimulator(site.turbines)
    steps = [sim.step() for _ in range(samples)]
    values = np.stack([s.values for s in steps])
    return path, list(site.ids), values


def _spin(ctx, nodes, work):
    ex = SingleThreadedExecutor(context=ctx)
    try:
        for node in nodes:
            ex.add_node(node)
        return work(ex)
    finally:
        ex.shutdown()
        for node in nodes:
            node.destroy_node()


class TimedFleetFdiNode(FleetFdiNode):
    """fleet_fdi_node summing the CPU time (thread time) of its measurement callback."""

    cpu = 0.0

    def _on_measurements(self, msg, info) -> None:
        t0 = time.thread_time()
        super()._on_measurements(msg, info)
        self.cpu += time.thread_time() - t0

    def timer_period(self) -> float:
        """CPU time of one period of the housekeeping timers: every array of turbine
        statuses (the first with the node's own) and one ``fleet/status``."""
        t0 = time.thread_time()
        for _ in range(len(self.diag._chunks)):
            self.diag._tick()
        self._publish_status()
        return time.thread_time() - t0


def fleet_pass(path: Path, ids: list[str], values: np.ndarray, ns: str) -> dict[str, float]:
    """Seconds per turbine-sample: wall, this process's CPU, the node's callback CPU; and
    the CPU seconds of one period of the node's timers (median of 5)."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    try:
        src = rclpy.create_node("source", context=ctx, namespace=ns)
        got = []
        src.create_subscription(FaultIsolationArray, f"{SITE}/fdi/fault_array",
                                lambda m: got.append(1), QOS)
        pub = src.create_publisher(GasTurbineMeasurementArray, f"{SITE}/gt/measurement_array",
                                   QOS)
        dut = TimedFleetFdiNode(context=ctx, namespace=f"{ns}/{SITE}",
                           parameter_overrides=[Parameter("fleet", value=str(path))])
        msgs = []
        for k in range(len(values)):
            m = measurement_array(ids, np.full(len(ids), k), values[k])
            m.header.frame_id = SITE
            msgs.append(m)

        def work(ex) -> dict[str, float]:
            while pub.get_subscription_count() < 1 or dut.count_subscribers(
                    "fdi/fault_array") < 1:
                ex.spin_once(timeout_sec=0.05)
            dut.cpu = 0.0
            t0, c0 = time.perf_counter(), time.process_time()
            for i, m in enumerate(msgs):
                pub.publish(m)
                while len(got) < i - 20:
                    ex.spin_once(timeout_sec=0.01)
            while len(got) < len(msgs):
                ex.spin_once(timeout_sec=0.01)
            per = len(msgs) * len(ids)
            out = {"fleet": (time.perf_counter() - t0) / per,
                   "cpu": (time.process_time() - c0) / per, "node": dut.cpu / per}
            out["timers"] = statistics.median(dut.timer_period() for _ in range(5))
            return out

        return _spin(ctx, [src, dut], work)
    finally:
        rclpy.try_shutdown(context=ctx)


def single_pass(values: np.ndarray, n: int, ns: str) -> float:
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    try:
        src = rclpy.create_node("source", context=ctx, namespace=ns)
        got = [0]
        nodes, pubs = [src], []
        for i in range(n):
            tns = f"{ns}/t{i}"
            nodes += [FdiResidualNode(context=ctx, namespace=tns),
                      FdiClassifierNode(context=ctx, namespace=tns)]
            src.create_subscription(FaultIsolation, f"{tns}/fdi/fault",
                                    lambda m: got.__setitem__(0, got[0] + 1), QOS)
            pubs.append(src.create_publisher(GasTurbineMeasurement, f"{tns}/gt/measurements",
                                             QOS))
        msgs = [[GasTurbineMeasurement(sample=k, **{f: float(x) for f, x in zip(
            FIELDS, values[k, i], strict=True)}) for i in range(n)] for k in range(len(values))]

        def work(ex) -> float:
            while any(p.get_subscription_count() < 1 for p in pubs) or any(
                    nd.count_subscribers("fdi/fault") < 1 for nd in nodes[2::2]):
                ex.spin_once(timeout_sec=0.05)
            t0 = time.perf_counter()
            for k, row in enumerate(msgs):
                for p, m in zip(pubs, row, strict=True):
                    p.publish(m)
                while got[0] < (k - 20) * n:
                    ex.spin_once(timeout_sec=0.01)
            while got[0] < len(msgs) * n:
                ex.spin_once(timeout_sec=0.01)
            return (time.perf_counter() - t0) / (len(msgs) * n)

        return _spin(ctx, nodes, work)
    finally:
        rclpy.try_shutdown(context=ctx)


def monitor_pass(ids: list[str], values: np.ndarray) -> float:
    mon = FleetMonitor(load_scheme(detector="sequential"), load_isolator_model(), ids)
    present = np.ones(len(ids), bool)
    t0 = time.perf_counter()
    for k in range(len(values)):
        mon.push(np.full(len(ids), k), values[k], present)
    return (time.perf_counter() - t0) / (len(values) * len(ids))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--turbines", default="10,100,250", help="site sizes, comma-separated")
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--single", type=int, default=3, help="turbines of the single-node variant")
    ap.add_argument("--rate", type=float, default=12.5,
                    help="samples per second the timers' period is spread over")
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    a = ap.parse_args()
    sizes = [int(x) for x in a.turbines.split(",")]
    tmp = Path(f"/tmp/bench_fleet_node_{time.time_ns()}")
    tmp.mkdir()
    result = {"command": "./gt run python bench/bench_fleet_node.py " + " ".join(sys.argv[1:]),
              "samples": a.samples, "repeats": a.repeats, "single_turbines": a.single,
              "rate": a.rate,
              "sizes": {}}
    data = {n: site_data(n, a.samples, tmp) for n in sorted(set(sizes + [a.single]))}
    single = []
    times = {n: {k: [] for k in ("fleet", "cpu", "node", "timers", "monitor")} for n in sizes}
    for r in range(a.repeats):
        order = ["single", *sizes] if r % 2 == 0 else [*sizes[::-1], "single"]
        for what in order:
            if what == "single":
                single.append(single_pass(data[a.single][2][:, :a.single], a.single,
                                          f"/bs{r}"))
                continue
            path, ids, values = data[what]
            for k, v in fleet_pass(path, ids, values, f"/bf{r}_{what}").items():
                times[what][k].append(v)
            times[what]["monitor"].append(monitor_pass(ids, values))
    base = statistics.median(single) * 1e6
    print(f"samples per pass {a.samples}, repeats {a.repeats} (medians), us per turbine-sample")
    print(f"  single-turbine nodes ({a.single} turbines, residual + classifier): {base:8.1f}")
    result["single_us"] = base
    print(f"  CPU: cpu = this process (all threads), node = the FDI node's measurement callback, "
          f"timers = its timers' period over {a.rate:g} samples")
    for n in sizes:
        med = {k: statistics.median(v) * 1e6 for k, v in times[n].items()}
        fleet, mon = med["fleet"], med["monitor"]
        timers = med["timers"] / (a.rate * n)
        print(f"  N = {n:4d}: fleet_fdi_node {fleet:8.1f}   FleetMonitor alone {mon:8.1f}   "
              f"ROS side {fleet - mon:6.1f}   single/fleet {base / fleet:6.1f}x")
        print(f"          CPU: cpu {med['cpu']:8.1f}   node {med['node']:6.1f}   timers "
              f"{timers:5.2f} ({med['timers'] / 1e3:.2f} ms a period)   node + timers "
              f"{med['node'] + timers:6.1f}")
        result["sizes"][str(n)] = {"fleet_us": fleet, "monitor_us": mon,
                                   "ros_side_us": fleet - mon, "speedup": base / fleet,
                                   "cpu_us": med["cpu"], "node_cpu_us": med["node"],
                                   "timers_cpu_us": timers,
                                   "timer_period_ms": med["timers"] / 1e3,
                                   "node_and_timers_cpu_us": med["node"] + timers}
    if a.json:
        a.json.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
