"""``gt-fdi replay`` of a recorded run through the live FDI graph (both nodes as processes) at
a rate within the nodes' sustainable rate loses nothing: one decision per recorded measurement,
in order, and no loss reported by either node."""

from __future__ import annotations

import sys
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from gt_fdi_msgs.msg import FaultIsolation
from rclpy.qos import QoSProfile, ReliabilityPolicy

from gt_fdi import ament
from gt_fdi.bag import BagReader
from gt_fdi.paths import project_root

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
BAG = project_root() / "bags" / "f1_compressor_contamination.mcap"
RECORDED = "/gt_fdi/gt/measurements"
#: replay rate factor: 187.5 measurements/s, below the lossless soak speed (docs/robustness.md)
RATE = 15.0


def test_replay_through_the_live_graph_loses_nothing(ros, procs):
    with BagReader(BAG) as r:
        n = sum(1 for _ in r.messages([RECORDED]))
    node = ros.node("sink")
    got, diag = [], {}
    node.create_subscription(FaultIsolation, "fdi/fault", got.append, QOS)
    node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda a: diag.update({s.name: {kv.key: kv.value for kv in s.values} for s in a.status
                               if s.name.startswith(ros.ns)}), 100)
    ns = ["--ros-args", "-r", f"__ns:={ros.ns}", "-p", "use_sim_time:=true"]
    for pkg in ("fdi_classifier_node", "fdi_residual_node"):
        procs.start([ament.resolve_executable(pkg, pkg), *ns])
    matched = ros.output_matches(node)  # each publisher's own count (its status)
    # the replay waits for its own subscriber; the FDI outputs must have matched theirs too
    assert ros.spin_until(lambda: matched("fdi_residual_node", "fdi/residuals") >= 1
                          and matched("fdi_classifier_node", "fdi/fault") >= 1
                          and node.count_subscribers("gt/measurements") >= 1, timeout=90), diag
    gt_fdi = Path(sys.executable).parent / "gt-fdi"
    rep = procs.start([gt_fdi, "replay", BAG, "--rate", str(RATE), "--topics", RECORDED,
                       "--remap", f"{RECORDED}:={ros.ns}/gt/measurements",
                       "--wait-for-subscribers", "1"])
    assert ros.spin_until(lambda: len(got) >= n or rep.poll() not in (None, 0), timeout=120)
    assert rep.wait(timeout=30) == 0, rep.stderr.read()
    assert [m.sample for m in got] == list(range(n))
    res, cls = f"{ros.ns}/fdi_residual_node", f"{ros.ns}/fdi_classifier_node"
    assert ros.spin_until(lambda: diag.get(cls, {}).get("received") == str(n), timeout=10)
    for name in (res, cls):
        assert diag[name]["lost"] == "0" and diag[name]["gaps"] == "0", diag[name]
