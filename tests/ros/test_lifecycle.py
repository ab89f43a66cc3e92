"""Lifecycle FDI nodes: with ``auto_activate:=false`` a manager drives configure (models
load, publishers exist), activate (subscription opens, data flows) and deactivate; a failed
configure is reported with its reason on /diagnostics and the node stays unconfigured."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from gt_fdi_msgs.msg import GasTurbineMeasurement, Residuals
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fdi_classifier_node.node import FdiClassifierNode
from fdi_residual_node.node import FdiResidualNode
from gt_fdi_ros.diagnostics import SUBSCRIBERS_KEY

QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE)
MANAGED = [Parameter("auto_activate", value=False)]


def _send(ros, pub, out, first: int, n: int = 10) -> None:
    for k in range(first, first + n):
        pub.publish(GasTurbineMeasurement(sample=k, av=1.1, ff=0.4, qoc=4700.0, toc=640.0,
                                          pocc=1.2e6, pccb=1.15e6))
    ros.spin_for(1.0)


def test_transitions_open_and_close_the_data_path(ros):
    io = ros.node("io")
    out = []
    io.create_subscription(Residuals, "fdi/residuals", out.append, QOS)
    pub = io.create_publisher(GasTurbineMeasurement, "gt/measurements", QOS)
    node = ros.add(FdiResidualNode(context=ros.context, namespace=ros.ns,
                                   parameter_overrides=MANAGED))
    ros.spin_for(0.5)
    assert node.state == "unconfigured" and node.scheme is None
    assert pub.get_subscription_count() == 0 and io.count_publishers("fdi/residuals") == 0

    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
    assert node.state == "inactive" and node.scheme is not None
    assert ros.spin_until(lambda: io.count_publishers("fdi/residuals") == 1)
    assert pub.get_subscription_count() == 0, "no subscription before activate"
    key = SUBSCRIBERS_KEY.format(topic=f"{ros.ns}/fdi/residuals")  # the output's own count
    assert ros.spin_until(lambda: node.diag.collect()[2].get(key) == 1)

    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1)
    _send(ros, pub, out, 0)
    assert ros.spin_until(lambda: len(out) == 10) and [m.sample for m in out] == list(range(10))

    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    assert ros.spin_until(lambda: pub.get_subscription_count() == 0)
    _send(ros, pub, out, 10)
    assert len(out) == 10, "nothing is processed while inactive"
    assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
    assert ros.spin_until(lambda: pub.get_subscription_count() == 1)
    _send(ros, pub, out, 20)
    assert ros.spin_until(lambda: len(out) == 20)
    assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
    assert node.state == "unconfigured" and node.scheme is None
    assert key not in node.diag.collect()[2], "a destroyed publisher is no longer reported"


def test_lifecycle_services_drive_the_classifier(ros):
    io = ros.node("manager")
    node = ros.add(FdiClassifierNode(context=ros.context, namespace=ros.ns,
                                     parameter_overrides=MANAGED))
    change = io.create_client(ChangeState, "fdi_classifier_node/change_state")
    get = io.create_client(GetState, "fdi_classifier_node/get_state")
    assert ros.spin_until(lambda: change.service_is_ready() and get.service_is_ready(), 20)

    def call(client, request):
        future = client.call_async(request)
        assert ros.spin_until(future.done, timeout=20)
        return future.result()

    assert call(get, GetState.Request()).current_state.label == "unconfigured"
    for transition, label in ((Transition.TRANSITION_CONFIGURE, "inactive"),
                              (Transition.TRANSITION_ACTIVATE, "active")):
        assert call(change, ChangeState.Request(transition=Transition(id=transition))).success
        assert call(get, GetState.Request()).current_state.label == label
    assert node.state == "active" and io.count_subscribers("fdi/residuals") == 1


def test_failed_configure_is_reported_with_the_reason(ros, tmp_path):
    io = ros.node("io")
    diag = []
    io.create_subscription(DiagnosticArray, "/diagnostics", lambda a: diag.extend(a.status), 50)
    node = ros.add(FdiResidualNode(context=ros.context, namespace=ros.ns, parameter_overrides=[
        *MANAGED, Parameter("model_dir", value=str(tmp_path))]))
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert node.state == "unconfigured"

    def reported():
        return [s for s in diag if s.name.endswith(f"{ros.ns}/fdi_residual_node")
                and s.level == s.ERROR]

    assert ros.spin_until(lambda: reported(), timeout=10)
    msg = reported()[-1].message
    assert msg.startswith("configure failed:") and str(tmp_path / "residual_bank.json") in msg
