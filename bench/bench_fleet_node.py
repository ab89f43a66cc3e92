"""Cost per turbine-sample of fleet_fdi_node against the single-turbine FDI nodes, in one
executor, and the share of it spent outside the fleet monitor (the ROS side).

Three variants handle the same simulated turbines (a generated site, one in four faulty):

* ``single``: per turbine, fdi_residual_node + fdi_classifier_node fed that turbine's
  GasTurbineMeasurement messages (the graph before fleets; cost per turbine-sample does not
  depend on the number of turbines, so ``--single`` of them are run);
* ``fleet``: one fleet_fdi_node fed one GasTurbineMeasurementArray per sample for the site's
  N turbines; a sink takes its fault arrays and ``/diagnostics`` (nobody takes the residual
  arrays and ``fleet/status``, as in bench_fleet.py's graph: the node skips building those);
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

``--against DIR`` instead compares this checkout's fleet_fdi_node with the one of another
checkout ``DIR`` (e.g. ``git worktree add DIR main``; its ``src``, ``gt_fleet``, ``gt_fdi_ros`` and
node packages go first on the path): one worker process each, the node in-process without
transport (callbacks called directly, discovery off), fed the same samples alternately, one
sample at a time, so load drifts hit both alike; CPU time (thread time) of the measurement
callback per turbine-sample and of a timers' period, medians, and the median of the per-sample
ratios. ``--listen all`` (default): a sink in the worker takes every output of the node;
``--listen fault``: only the fault arrays and ``/diagnostics``, as in the fleet pass.

Usage: ./gt run python bench/bench_fleet_node.py [--turbines 10,100,250] [--samples 300]
       [--repeats 3] [--single 3] [--rate 12.5] [--json bench/results/fleet_node.json]
       ./gt run python bench/bench_fleet_node.py --against DIR [--listen all|fault]
       [--turbines 250] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from gt_fdi_msgs.msg import (
    FaultIsolation,
    FaultIsolationArray,
    FleetStatus,
    GasTurbineMeasurement,
    GasTurbineMeasurementArray,
    ResidualsArray,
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
from gt_fdi_ros.topics import now_ns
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
        src.create_subscription(DiagnosticArray, "/diagnostics", lambda m: None, QOS)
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


#: what the sink of ``--against`` subscribes to: ``all`` the node's outputs, or ``fault`` as the
#: fleet pass above and bench_fleet.py's graph (fault arrays; /diagnostics for the timers)
LISTEN = {"all": [(ResidualsArray, "fdi/residual_array"), (FaultIsolationArray, "fdi/fault_array"),
                  (FleetStatus, "fleet/status"), (DiagnosticArray, "/diagnostics")],
          "fault": [(FaultIsolationArray, "fdi/fault_array"), (DiagnosticArray, "/diagnostics")]}


def worker(n: int, samples: int, folder: Path, listen: str) -> None:
    """``--worker``: one node in-process, driven over stdin: ``s`` feeds it the next sample,
    ``t`` runs one period of its timers; each answers the CPU seconds it took."""
    path, ids, values = site_data(n, samples, folder)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    ns = f"/bw{os.getpid()}/{SITE}"
    node = TimedFleetFdiNode(context=ctx, namespace=ns,
                             parameter_overrides=[Parameter("fleet", value=str(path))])
    sink = rclpy.create_node("sink", context=ctx, namespace=ns)
    for msg_type, topic in LISTEN[listen]:
        sink.create_subscription(msg_type, topic, lambda m: None, QOS)
    while sum(node.count_subscribers(t) for _, t in LISTEN[listen]) < len(LISTEN[listen]):
        time.sleep(0.05)
    msgs = [measurement_array(ids, np.full(n, k), values[k]) for k in range(samples)]
    print("ready", flush=True)
    k = 0
    for line in sys.stdin:
        if line.startswith("s"):
            t0 = time.thread_time()
            node._on_measurements(msgs[k], {"received_timestamp": now_ns(),
                                            "publication_sequence_number": k + 1})
            cpu = time.thread_time() - t0
            k += 1
        else:
            cpu = node.timer_period()
        print(cpu, flush=True)
    node.destroy_node()
    sink.destroy_node()
    rclpy.try_shutdown(context=ctx)


def against(other: Path, n: int, samples: int, rate: float, folder: Path, listen: str
            ) -> dict:
    """This checkout's node against ``other``'s, alternating sample by sample."""
    other = other.resolve()
    if not (other / "gt_fleet" / "gt_fleet" / "fdi_node.py").is_file():
        raise SystemExit(f"--against {other}: not a gt-fdi checkout (no gt_fleet/gt_fleet)")
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="OFF")
    first = [str(other / d) for d in ("src", "gt_fleet", "gt_fdi_ros", "fdi_residual_node",
                                      "fdi_classifier_node")]
    envs = {"this": env, "other": dict(env, PYTHONPATH=os.pathsep.join(
        [*first, env.get("PYTHONPATH", "")]))}
    argv = [sys.executable, __file__, "--worker", str(n), "--samples", str(samples),
            "--folder", str(folder), "--listen", listen]
    procs = {k: subprocess.Popen(argv, env=e, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 stderr=subprocess.DEVNULL, text=True)
             for k, e in envs.items()}
    try:
        for p in procs.values():
            if p.stdout.readline().strip() != "ready":
                raise SystemExit(f"a worker failed to start (exit {p.wait()})")

        def ask(what: str, count: int) -> dict[str, list[float]]:
            got = {k: [] for k in procs}
            for i in range(count):
                for k in (list(procs) if i % 2 == 0 else list(procs)[::-1]):
                    procs[k].stdin.write(what + "\n")
                    procs[k].stdin.flush()
                    got[k].append(float(procs[k].stdout.readline()))
            return got

        cb, tm = ask("s", samples), ask("t", 11)
    finally:
        for p in procs.values():
            p.stdin.close()
            p.wait(timeout=60)
    out = {"turbines": n, "samples": samples, "rate": rate, "other": str(other),
           "listen": listen}
    for k in procs:
        out[k] = {"callback_us": statistics.median(cb[k]) / n * 1e6,
                  "timer_period_ms": statistics.median(tm[k]) * 1e3}
        out[k]["node_and_timers_us"] = (out[k]["callback_us"]
                                        + out[k]["timer_period_ms"] * 1e3 / (rate * n))
    out["callback_ratio"] = statistics.median(a / b for a, b in zip(
        cb["this"], cb["other"], strict=True))
    out["timer_ratio"] = statistics.median(a / b for a, b in zip(
        tm["this"], tm["other"], strict=True))
    out["node_and_timers_ratio"] = (out["this"]["node_and_timers_us"]
                                    / out["other"]["node_and_timers_us"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--turbines", default="10,100,250", help="site sizes, comma-separated")
    ap.add_argument("--samples", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--single", type=int, default=3, help="turbines of the single-node variant")
    ap.add_argument("--rate", type=float, default=12.5,
                    help="samples per second the timers' period is spread over")
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    ap.add_argument("--against", type=Path, metavar="DIR",
                    help="compare with the node of the checkout DIR instead (see above)")
    ap.add_argument("--listen", choices=sorted(LISTEN), default="all",
                    help="--against: the node's outputs a sink subscribes to (all, or fault "
                    "arrays and /diagnostics only)")
    ap.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        return worker(a.worker, a.samples, a.folder, a.listen)
    sizes = [int(x) for x in a.turbines.split(",")]
    tmp = Path(f"/tmp/bench_fleet_node_{time.time_ns()}")
    tmp.mkdir()
    if a.against is not None:
        return compare(a, sizes, tmp)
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


def compare(a: argparse.Namespace, sizes: list[int], tmp: Path) -> None:
    """``--against``: print (and with ``--json`` write) the paired comparison."""
    result = {"command": "./gt run python bench/bench_fleet_node.py " + " ".join(sys.argv[1:]),
              "sizes": {}}
    print(f"this checkout against {a.against} (sink on {a.listen}): CPU per turbine-sample of "
          f"the measurement callback, ms per timers' period, both at {a.rate:g} samples/s "
          f"(medians)")
    for n in sizes:
        r = against(a.against, n, a.samples, a.rate, tmp, a.listen)
        result["sizes"][str(n)] = r
        t, o = r["this"], r["other"]
        print(f"  N = {n:4d}: callback {t['callback_us']:6.2f} vs {o['callback_us']:6.2f} us "
              f"(x{r['callback_ratio']:.2f})   timers {t['timer_period_ms']:6.2f} vs "
              f"{o['timer_period_ms']:6.2f} ms (x{r['timer_ratio']:.2f})   node + timers "
              f"{t['node_and_timers_us']:6.2f} vs {o['node_and_timers_us']:6.2f} us "
              f"(x{r['node_and_timers_ratio']:.2f})")
    if a.json:
        a.json.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
