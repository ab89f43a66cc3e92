"""The residual node's decision: the calibrated sequential detector by default (statistic and
threshold on every message, a live false-alarm budget, a restart after a gap reported on
/diagnostics) and the paper's band rule as the preset ``detector:=paper``."""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from gt_fdi_msgs.msg import GasTurbineMeasurement, Residuals
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_residual_node.node import FdiResidualNode
from gt_fdi.detector_model import load_detector
from gt_fdi.paths import models_dir
from gt_fdi.plant import simulate
from gt_fdi.scenario import builtin_dir, load_scenario

QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def _graph(ros, **params):
    io = ros.node("io")
    out, diag = [], []
    io.create_subscription(Residuals, "fdi/residuals", out.append, QOS)
    io.create_subscription(DiagnosticArray, "/diagnostics", lambda a: diag.extend(a.status), 50)
    pub = io.create_publisher(GasTurbineMeasurement, "gt/measurements", QOS)
    node = ros.add(FdiResidualNode(context=ros.context, namespace=ros.ns, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()]))
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1)
    return node, pub, out, diag


def _send(ros, pub, out, run, samples):
    """Publish in chunks the node takes without dropping (reliable, deep queues)."""
    n0 = len(out)
    for i, k in enumerate(samples):
        v = run[k]
        pub.publish(GasTurbineMeasurement(sample=k, av=v[0], ff=v[1], qoc=v[2], toc=v[3],
                                          pocc=v[4], pccb=v[5]))
        if i % 40 == 39:
            ros.spin_until(lambda i=i: len(out) >= n0 + i - 20, timeout=60)


def test_default_is_the_calibrated_detector_with_a_live_budget_and_gap_restart(ros):
    model = load_detector(models_dir(), "mlp")
    run = simulate(load_scenario(builtin_dir() / "fault_free.toml")).measurements[:260]
    node, pub, out, diag = _graph(ros)
    sent = [k for k in range(200) if not 100 <= k < 104]  # a gap of four samples
    _send(ros, pub, out, run, sent)
    assert ros.spin_until(lambda: len(out) >= len(sent), timeout=30)
    assert [m.sample for m in out] == sent
    assert {m.detector for m in out} == {model.family}
    assert {m.threshold for m in out} == {model.threshold(1.0)}
    assert all(m.false_alarms_per_day == 1.0 for m in out)
    ready = [m for m in out if m.ready]
    assert ready and all(not m.fault_detected for m in out)  # fault-free, gap included
    # statistic NaN while not ready; finite once every channel (the fuel path's and the toc
    # parity's longer delay lines included: the parity is ready from its L-th good sample) and
    # the AR history have refilled, after the start and after the gap
    assert all(math.isnan(m.statistic) for m in out if not m.ready)
    sch = node.scheme
    fill = (max(sch.fuel.warmup - sch.warmup, sch.parity.lags - 1 - sch.warmup, 0)
            + sch.sequential.whitening.order)
    assert sum(math.isfinite(m.statistic) for m in ready) == len(ready) - 2 * fill
    after_gap = [m for m in out if m.sample >= 104]
    assert not after_gap[0].ready  # delay lines refill: the detector restarted from zero
    ros.spin_until(lambda: any("detector restarted" in s.message for s in diag), timeout=5)
    st = [s for s in diag if "fdi_residual_node" in s.name]
    assert any("detector restarted 1 time(s)" in s.message for s in st)
    assert {kv.key: kv.value for kv in st[-1].values}["detector_restarts"] == "1"

    # a live budget change moves the threshold, no data needed; a bad one is refused
    res = node.set_parameters([Parameter("false_alarms_per_day", value=24.0)])
    assert res[0].successful
    for bad in (0.0, -2.0, 1e6):
        res = node.set_parameters([Parameter("false_alarms_per_day", value=bad)])
        assert not res[0].successful and "false_alarms_per_day" in res[0].reason
        assert "out of range" in res[0].reason or "must be" in res[0].reason
    n = len(out)
    _send(ros, pub, out, run, range(200, 260))
    assert ros.spin_until(lambda: len(out) >= n + 60, timeout=30)
    assert {m.threshold for m in out[n:]} == {model.threshold(24.0)}
    assert {m.false_alarms_per_day for m in out[n:]} == {24.0}
    assert model.threshold(24.0) < model.threshold(1.0)


def test_paper_preset_keeps_the_band_rule(ros):
    run = simulate(load_scenario(builtin_dir() / "f1_nominal.toml")).measurements[:400]
    node, pub, out, _ = _graph(ros, detector="paper")
    _send(ros, pub, out, run, range(len(run)))
    assert ros.spin_until(lambda: len(out) >= len(run), timeout=30)
    assert {m.detector for m in out} == {"paper"} and {m.threshold for m in out} == {2.0}
    assert all(math.isnan(m.false_alarms_per_day) for m in out)
    for m in out:
        if m.ready:
            assert m.fault_detected == any(m.alarm)
            z = np.max(np.abs((np.array(m.residual) - node.gen.band.mu) / node.gen.band.sigma))
            assert m.statistic == z
    assert any(m.fault_detected for m in out)  # the paper's rule alarms often
