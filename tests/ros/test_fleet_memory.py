"""fleet_fdi_node's Python heap stays flat while it runs: after a warm-up, a second stretch of
samples leaves no more traced memory behind than the first (every output listened to, the
housekeeping timers run, faults start and are isolated on the way), so nothing the node keeps
grows with the samples it has seen. A per-sample list or an unbounded cache fails this.
rclpy's own allocations (message conversions, its caches) are left out: the project's code is
what is checked."""

from __future__ import annotations

import gc
import sys
import tracemalloc

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from gt_fdi_msgs.msg import FaultIsolationArray, FleetStatus, ResidualsArray
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from gt_fdi.fleet.simulator import FleetSimulator
from gt_fdi.fleet.spec import load_fleet
from gt_fdi.paths import project_root
from gt_fleet.convert import measurement_array

sys.path.insert(0, str(project_root() / "bench"))
from bench_fleet_node import TimedFleetFdiNode  # noqa: E402  (one period of its timers)

QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
SITE = "plant"
N, WARM, STRETCH = 16, 400, 400
FLEET = f"""name = "memory"
seed = 21
[[sites]]
name = "{SITE}"
turbines = {N}
id_prefix = "m"
duration = {WARM + 2 * STRETCH}
profile = "mixed"
[sites.faults]
fraction = 0.5
inception = [80, 200]
ramp = [0, 100]
"""
OUTPUTS = [(ResidualsArray, "fdi/residual_array"), (FaultIsolationArray, "fdi/fault_array"),
           (FleetStatus, "fleet/status"), (DiagnosticArray, "/diagnostics")]


def test_fleet_node_heap_does_not_grow_with_the_samples(ros, tmp_path):
    path = tmp_path / "fleet.toml"
    path.write_text(FLEET)
    site = load_fleet(path).site(SITE)
    ids = list(site.ids)
    sim = FleetSimulator(site.turbines)
    steps = [sim.step() for _ in range(WARM + 2 * STRETCH)]
    msgs = [measurement_array(ids, np.full(N, s.sample), s.values) for s in steps]
    assert int(max(s.fault.max() for s in steps)) > 0  # faults start on the way
    got = {t: 0 for _, t in OUTPUTS}
    sink = ros.node("sink")
    for msg_type, topic in OUTPUTS:
        sink.create_subscription(msg_type, f"{SITE}/{topic}" if topic[0] != "/" else topic,
                                 lambda _m, t=topic: got.__setitem__(t, got[t] + 1), QOS)
    node = ros.add(TimedFleetFdiNode(context=ros.context, namespace=f"{ros.ns}/{SITE}",
                                parameter_overrides=[Parameter("fleet", value=str(path))]))
    assert ros.spin_until(lambda: all(node.count_subscribers(t) >= 1 for _, t in OUTPUTS))

    def feed(start: int, stop: int) -> None:
        for k in range(start, stop):
            node._on_measurements(msgs[k], {"received_timestamp": 0,
                                            "publication_sequence_number": k + 1})
            if k % 12 == 0:  # one period of the timers per second of samples
                node.timer_period()
            for _ in range(3):
                ros.executor.spin_once(timeout_sec=0)

    def snapshot(fed: int) -> tracemalloc.Snapshot:
        """What is held once every output so far is delivered (no message waits anywhere),
        without what rclpy allocated itself (its message conversions and caches)."""
        assert ros.spin_until(lambda: min(got["fdi/fault_array"], got["fdi/residual_array"])
                              >= fed, timeout=20)
        ros.spin_for(0.2)
        gc.collect()
        return tracemalloc.take_snapshot().filter_traces(
            [tracemalloc.Filter(False, "*/rclpy/*"),
             tracemalloc.Filter(False, tracemalloc.__file__)])

    def grown(a: tracemalloc.Snapshot, b: tracemalloc.Snapshot) -> int:
        return sum(d.size_diff for d in b.compare_to(a, "filename"))

    feed(0, WARM)
    tracemalloc.start()
    try:
        base = snapshot(WARM)
        feed(WARM, WARM + STRETCH)
        mid = snapshot(WARM + STRETCH)
        feed(WARM + STRETCH, WARM + 2 * STRETCH)
        end = snapshot(WARM + 2 * STRETCH)
    finally:
        tracemalloc.stop()
    first, second = grown(base, mid), grown(mid, end)
    assert got["fleet/status"] > 0 and got["/diagnostics"] > 0
    states = node.tally.state
    assert np.any(states != states[0]), "no turbine left the healthy state: no episode ran"
    # a leak of one small object per sample would be over 10 kB; the first stretch holds the
    # episodes' state
    assert second < 2_000, f"heap grew by {second} bytes over {STRETCH} samples (first: {first})"
