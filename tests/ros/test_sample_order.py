"""Sample order and overload at the FDI nodes: repeated samples are ignored, late ones dropped,
both counted on /diagnostics; messages lost in an overflowing queue are counted and WARNed."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from gt_fdi_msgs.msg import FaultIsolation, GasTurbineMeasurement, Residuals
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi.plant import simulate
from gt_fdi.scenario import Scenario, builtin_dir, load_scenario

QOS = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def _measurements(n: int) -> list[GasTurbineMeasurement]:
    d = load_scenario(builtin_dir() / "fault_free.toml").to_dict()
    d["duration"] = n
    run = simulate(Scenario.from_dict(d)).measurements
    return [GasTurbineMeasurement(sample=k, av=v[0], ff=v[1], qoc=v[2], toc=v[3], pocc=v[4],
                                  pccb=v[5]) for k, v in enumerate(run)]


def _last_status(ros, diag: list, name: str, pred) -> dict:
    """Spin until a status of ``name`` satisfies ``pred(values)``; return its values."""
    found: dict = {}

    def check() -> bool:
        for s in reversed(diag):
            if s.name.endswith(name):
                v = {kv.key: kv.value for kv in s.values}
                if pred(v):
                    found.update(v, _level=s.level, _message=s.message)
                    return True
        return False

    assert ros.spin_until(check, timeout=10), [s.message for s in diag if name in s.name][-3:]
    return found


def _io(ros, out_type, out_topic, in_type, in_topic):
    io = ros.node("io")
    out, diag = [], []
    io.create_subscription(out_type, out_topic, out.append, QOS)
    io.create_subscription(DiagnosticArray, "/diagnostics", lambda a: diag.extend(a.status), 50)
    return out, diag, io.create_publisher(in_type, in_topic, QOS)


def test_residual_node_every_sample_three_times_gives_twenty_outputs(ros):
    out, diag, pub = _io(ros, Residuals, "fdi/residuals", GasTurbineMeasurement,
                         "gt/measurements")
    node = ros.add(FdiResidualNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    msgs = _measurements(20)
    for m in msgs:
        for _ in range(3):
            pub.publish(m)
    pub.publish(msgs[15])  # late: older than the last sample (19)
    assert ros.spin_until(lambda: len(out) >= 20, timeout=20)
    ros.spin_for(0.5)  # nothing more must come
    assert [m.sample for m in out] == list(range(20))
    warm = node.scheme.warmup
    assert [m.ready for m in out] == [k >= warm for k in range(20)]
    v = _last_status(ros, diag, "fdi_residual_node", lambda v: v.get("late") == "1")
    assert (v["duplicates"], v["late"], v["gaps"], v["processed"]) == ("40", "1", "0", "20")


def test_classifier_node_every_sample_three_times_gives_twenty_outputs(ros):
    out, diag, pub = _io(ros, FaultIsolation, "fdi/fault", Residuals, "fdi/residuals")
    ros.add(FdiClassifierNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    big = [-500.0, 8.0, 30000.0, 30000.0]
    for k in range(20):
        m = Residuals(sample=k, residual=big, ready=True, fault_detected=k >= 5,
                      ff_residual=0.0, ff_ready=True,  # the default isolator takes ff
                      toc_parity_residual=0.0, toc_parity_ready=True)  # and the parity too
        for _ in range(3):
            pub.publish(m)
    pub.publish(Residuals(sample=200, residual=big, ready=True))  # a forward jump: a gap
    pub.publish(Residuals(sample=0, residual=big, ready=True))  # far back: a restart
    assert ros.spin_until(lambda: len(out) >= 22, timeout=20)
    ros.spin_for(0.5)
    assert [m.sample for m in out] == [*range(20), 200, 0]
    assert [m.fault for m in out[:5]] == [FaultIsolation.NONE] * 5
    assert all(m.detected for m in out[5:20])
    v = _last_status(ros, diag, "fdi_classifier_node", lambda v: v.get("restarts") == "1")
    assert (v["duplicates"], v["late"], v["gaps"], v["processed"]) == ("40", "0", "1", "22")


def test_residual_node_counts_and_warns_about_messages_lost_in_a_full_queue(ros):
    out, diag, pub = _io(ros, Residuals, "fdi/residuals", GasTurbineMeasurement,
                         "gt/measurements")
    ros.add(FdiResidualNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    msgs = _measurements(1200)
    for m in msgs[:10]:
        pub.publish(m)
    assert ros.spin_until(lambda: len(out) >= 10, timeout=20)
    for m in msgs[10:]:  # the node is not spun: its keep_last queue (200) overflows
        pub.publish(m)
    assert ros.spin_until(lambda: out[-1].sample == 1199, timeout=30)
    got = [m.sample for m in out]
    lost = len(msgs) - len(got)
    assert lost > 0 and got == sorted(got)
    v = _last_status(ros, diag, "fdi_residual_node", lambda v: int(v.get("received", 0))
                     == len(got))
    assert int(v["lost"]) == lost, v
    warned = [s for s in diag if s.name.endswith("fdi_residual_node")
              and s.level == DiagnosticStatus.WARN and "lost" in s.message]
    assert warned, [s.message for s in diag]
    assert f"lost {lost} input message(s)" in warned[0].message
    assert np.isfinite(float(v["input_rate_hz"])) and int(v["queue_depth"]) == 200


def test_classifier_node_without_the_parity_channel_says_so_after_its_fill(ros):
    """Residuals whose toc parity channel is not ready (a residual node without its model):
    the default isolator, which takes that channel, publishes NONE; the node counts every
    such sample and WARNs once the channel has been missing longer than its delay line
    takes to fill."""
    from fdi_classifier_node.node import PARITY_FILL

    out, diag, pub = _io(ros, FaultIsolation, "fdi/fault", Residuals, "fdi/residuals")
    ros.add(FdiClassifierNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    n = PARITY_FILL + 20
    for k in range(n):
        pub.publish(Residuals(sample=k, residual=[-500.0, 8.0, 30000.0, 30000.0], ready=True,
                              fault_detected=True, ff_ready=True, ff_residual=0.0,
                              toc_parity_ready=False, toc_parity_residual=float("nan")))
        if k % 50 == 49:
            assert ros.spin_until(lambda k=k: len(out) >= k + 1, timeout=20)
    assert ros.spin_until(lambda: len(out) >= n, timeout=20)
    assert all(m.fault == FaultIsolation.NONE for m in out)
    v = _last_status(ros, diag, "fdi_classifier_node", lambda v: v.get("no_parity") == str(n))
    assert v["_level"] == DiagnosticStatus.WARN and "toc_parity_ready" in v["last_problem"]
    assert v["no_fuel_path"] == "0"


def test_classifier_node_without_the_fuel_path_channel_says_so(ros):
    """Residuals whose fuel-path channel is not ready (a residual node without its model):
    the default isolator, which takes that channel, publishes NONE and WARNs why."""
    out, diag, pub = _io(ros, FaultIsolation, "fdi/fault", Residuals, "fdi/residuals")
    ros.add(FdiClassifierNode(context=ros.context, namespace=ros.ns))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    for k in range(10):
        pub.publish(Residuals(sample=k, residual=[-500.0, 8.0, 30000.0, 30000.0], ready=True,
                              fault_detected=True, ff_ready=False, ff_residual=float("nan")))
    assert ros.spin_until(lambda: len(out) >= 10, timeout=20)
    assert all(m.fault == FaultIsolation.NONE and not m.detected for m in out)
    v = _last_status(ros, diag, "fdi_classifier_node", lambda v: v.get("no_fuel_path") == "10")
    assert v["_level"] == DiagnosticStatus.WARN and "ff_ready is false" in v["last_problem"]
