"""The FDI graph end to end in one process: gt_sim_node -> fdi_residual_node ->
fdi_classifier_node, with the shipped models, for the fault-free run and f1-f4 at nominal size.
Also the three installed executables as separate processes, for one fault."""

from __future__ import annotations

import numpy as np
import pytest
from gt_fdi_msgs.msg import FaultIsolation, FaultTruth, Residuals
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi import FAULT_LABELS, UNKNOWN, ament
from gt_fdi.scenario import builtin_dir
from gt_sim_node.node import GtSimNode

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
#: the simulator's rate factor: 62.5 samples/s, well inside what the three nodes and the
#: collector handle in one executor thread on a shared core. At 25x (312/s) the graph ran
#: near that limit, a backlog beyond the nodes' default queue depth (200) dropped samples, and
#: a run could end short of its 2000 decisions; at 10x, one of five runs of the whole suite on
#: two workers failed one of these runs. The deep queues below (DEPTH) now hold such a
#: backlog; 5x keeps the runs short of the timeouts on a loaded machine.
SPEED = 5.0
#: queue depth of every data endpoint of the graph under test: the whole run (2000 samples)
#: fits, so a backlog on a loaded machine delays samples instead of dropping them, and the
#: tests can ask for every one. At the default 200, a run on a 2-core machine with other jobs
#: on both cores lost samples (1881 of 2000 with eight busy loops beside the test; 1495 and
#: 1895 in two suite runs beside isolator refits). The nodes' default depth is for real time.
DEPTH = 5000
#: the data endpoints of each node (topics relative to the test's namespace)
ENDPOINTS = {"gt_sim_node": (("gt/measurements", "publisher"), ("gt/fault_truth", "publisher")),
             "fdi_residual_node": (("gt/measurements", "subscription"),
                                   ("fdi/residuals", "publisher")),
             "fdi_classifier_node": (("fdi/residuals", "subscription"),
                                     ("fdi/fault", "publisher"))}
SCENARIOS = {0: "fault_free.toml", 1: "f1_nominal.toml", 2: "f2_nominal.toml",
             3: "f3_nominal.toml", 4: "f4_nominal.toml"}


def deep_queues(ns: str, node: str) -> dict[str, int]:
    """The QoS override parameters that give ``node``'s data endpoints :data:`DEPTH`."""
    return {f"qos_overrides.{ns}/{topic}.{role}.depth": DEPTH
            for topic, role in ENDPOINTS[node]}


def overrides(ns: str, node: str) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in deep_queues(ns, node).items()]


class Collector:
    def __init__(self, node) -> None:
        self.node = node
        self.res, self.iso, self.truth = [], [], []
        node.create_subscription(Residuals, "fdi/residuals", self.res.append, QOS)
        node.create_subscription(FaultIsolation, "fdi/fault", self.iso.append, QOS)
        node.create_subscription(FaultTruth, "gt/fault_truth", self.truth.append, QOS)


def _graph(ros, scenario: str):
    col = Collector(ros.node("collector"))
    kw = {"context": ros.context, "namespace": ros.ns}
    ros.add(FdiClassifierNode(**kw, parameter_overrides=overrides(ros.ns, "fdi_classifier_node")))
    ros.add(FdiResidualNode(**kw, parameter_overrides=overrides(ros.ns, "fdi_residual_node")))
    # start the plant only once every subscription downstream of it has matched (on a loaded
    # machine discovery lags, and a decision published before the collector matched is lost)
    probe = col.node
    assert ros.spin_until(lambda: probe.count_subscribers("fdi/residuals") >= 2
                          and probe.count_subscribers("fdi/fault") >= 1
                          and probe.count_publishers("fdi/fault") >= 1, timeout=60)
    sim = ros.add(GtSimNode(**kw, parameter_overrides=overrides(ros.ns, "gt_sim_node") + [
        Parameter("scenario", value=str(builtin_dir() / scenario)),
        Parameter("speed", value=SPEED), Parameter("wait_for_subscribers", value=1)]))
    assert sim.pub_meas.qos_profile.depth == DEPTH  # the overrides took effect
    n = sim.scenario.duration
    assert ros.spin_until(lambda: len(col.iso) >= n, timeout=240), (
        f"{len(col.res)} residuals, {len(col.iso)} decisions of {n}")
    return sim, col


def _summary(col):
    k = np.array([m.sample for m in col.res])
    det = np.array([m.fault_detected and m.ready for m in col.res])
    iso = np.array([m.fault for m in col.iso])
    return k, det, iso


@pytest.mark.parametrize("fault", [1, 2, 3, 4])
def test_each_fault_is_detected_and_isolated(ros, fault):
    sim, col = _graph(ros, SCENARIOS[fault])
    k0 = sim.scenario.fault.inception
    k, det, iso = _summary(col)
    assert k.tolist() == list(range(len(k))), "one residual message per measurement, in order"
    assert [m.sample for m in col.iso] == k.tolist(), "one decision per residual message"
    after = k >= k0
    tdr, far = det[after].mean(), det[~after].mean()
    assert tdr > far + 0.08 and far < 0.25, f"{FAULT_LABELS[fault]}: TDR {tdr:.2f}, FAR {far:.2f}"
    decided = after & det & (iso != UNKNOWN)
    share = np.mean(iso[decided] == fault)
    assert share > 0.7, (f"{FAULT_LABELS[fault]} isolated correctly on {share:.0%} of detected "
                         f"samples: {np.unique(iso[decided], return_counts=True)}")
    last = iso[decided][-200:]
    assert np.bincount(last, minlength=5).argmax() == fault, "class held at the end of the run"


def test_fault_free_run_stays_none_except_at_the_false_alarm_rate(ros):
    sim, col = _graph(ros, SCENARIOS[0])
    _, det, iso = _summary(col)
    far = det.mean()
    assert far < 0.25, f"false alarm rate {far:.3f}"  # 4 residuals at beta = 2: ~18 %
    assert np.mean(iso != FaultIsolation.NONE) <= far + 1e-9
    assert all(m.fault == 0 for m in col.truth)


def test_installed_executables_as_processes(ros, procs):
    node = ros.node("collector")
    col = Collector(node)
    ns = ["--ros-args", "-r", f"__ns:={ros.ns}"]

    def deep(pkg: str) -> list[str]:
        return [a for k, v in deep_queues(ros.ns, pkg).items() for a in ("-p", f"{k}:={v}")]

    matched = ros.output_matches(node)
    pkgs = ("fdi_classifier_node", "fdi_residual_node")
    fdi = [procs.start([ament.resolve_executable(pkg, pkg), *ns, *deep(pkg)]) for pkg in pkgs]

    # start the plant only once both FDI nodes are up and their outputs matched (they import
    # torch: slow). That this node sees their endpoints, or even receives their statuses, does
    # not mean their publishers have matched the subscriptions downstream: each node's status
    # reports its own count. Without it, fresh-clone runs lost the first 45 and then (with the
    # statuses received) the first 83 decisions.
    assert ros.spin_until(lambda: matched("fdi_residual_node", "fdi/residuals") >= 2
                          and matched("fdi_classifier_node", "fdi/fault") >= 1
                          and node.count_publishers("fdi/fault") >= 1, timeout=60), \
        ([p.stderr.read() for p in fdi if p.poll() is not None], matched.statuses)
    ros.spin_for(0.5)
    sim = procs.start([ament.resolve_executable("gt_sim_node", "gt_sim_node"), *ns,
                       *deep("gt_sim_node"), "-p",
                       f"scenario:={builtin_dir() / SCENARIOS[2]}", "-p", "speed:=8.0",
                       "-p", "wait_for_subscribers:=1", "-p", "exit_on_end:=true"])
    ros.spin_until(lambda: len(col.iso) >= 2000 or sim.poll() is not None, timeout=240)
    assert sim.wait(timeout=30) == 0, sim.stderr.read()
    ros.spin_until(lambda: len(col.iso) >= 2000, timeout=60)  # the last ones on their way
    assert [m.sample for m in col.iso] == list(range(2000)), (
        f"{len(col.iso)} of 2000 decisions arrived; residuals: {len(col.res)}, the first of "
        f"sample {col.res[0].sample if col.res else None}; statuses: {matched.statuses}")
    iso = np.array([m.fault for m in col.iso])
    det = np.array([m.detected for m in col.iso])
    decided = det & (iso != UNKNOWN)
    assert np.mean(iso[decided] == 2) > 0.7
    assert np.bincount(iso[decided][-200:], minlength=5).argmax() == 2
