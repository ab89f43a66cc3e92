"""Health reporting on ``/diagnostics`` for every gt-fdi node.

diagnostic_updater is not available as a wheel, so :class:`Diagnostics` publishes
``diagnostic_msgs/DiagnosticArray`` itself, about once a second, from a status callback. Other
parts of a node add their own key/values with :meth:`Diagnostics.add_values`; bad inputs and
incompatible QoS on the node's topics are counted here and raise the level to WARN.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSPolicyKind

#: Wall-clock timers: housekeeping must tick even under use_sim_time before /clock starts.
STEADY = Clock(clock_type=ClockType.STEADY_TIME)

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

Status = tuple[int, str, dict[str, Any]]


class Diagnostics:
    """Publish one ``DiagnosticStatus`` on ``/diagnostics`` about once per ``period`` seconds.

    ``status()`` returns ``(level, message, {key: value})``. Problems reported with
    :meth:`problem` are logged at once and shown (with their count) in the next status;
    incompatible-QoS events (:meth:`incompatible_qos`) keep the status at WARN or worse.
    """

    def __init__(self, node: Node, status: Callable[[], Status], *, hardware_id: str = "",
                 period: float = 1.0) -> None:
        self._node = node
        self._status = status
        self._hardware_id = hardware_id
        self._sources: list[Callable[[], dict[str, Any]]] = []
        self._statuses: Callable[[], list[DiagnosticStatus]] | None = None
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._timer = node.create_timer(period, self.publish, clock=STEADY)
        self.last_problem = ""
        self.problems = 0
        self.qos_incompatible: dict[str, str] = {}

    def add_values(self, source: Callable[[], dict[str, Any]]) -> None:
        """Add ``source()``'s key/values to every status from now on."""
        self._sources.append(source)

    def add_statuses(self, source: Callable[[], list[DiagnosticStatus]]) -> None:
        """Publish ``source()``'s statuses (e.g. one per monitored turbine) after the node's
        own in every array from now on."""
        self._statuses = source

    def problem(self, text: str) -> None:
        """Log a problem with an input (bad message, bad parameter) and count it."""
        self.problems += 1
        self.last_problem = text
        self._node.get_logger().warning(text, throttle_duration_sec=1.0)

    def incompatible_qos(self, topic: str, role: str) -> Callable[[Any], None]:
        """An event callback for ``role`` (publisher/subscription) on ``topic``: logs the
        incompatible policy and reports it on every status from then on."""
        topic = self._node.resolve_topic_name(topic)

        def on_event(event: Any) -> None:
            try:
                policy = QoSPolicyKind(int(event.last_policy_kind)).name.lower()
            except ValueError:
                policy = str(event.last_policy_kind)
            peer = "publisher" if role == "subscription" else "subscription"
            text = (f"{role} on {topic} is incompatible with a {peer} in policy {policy} "
                    f"({event.total_count} so far); see qos_overrides in docs/interfaces.md")
            self.qos_incompatible[f"{topic} {role}"] = f"{policy} ({event.total_count})"
            self._node.get_logger().error(text)
            self.publish()

        return on_event

    def collect(self) -> Status:
        """The status to publish now: the node's own, plus problems, QoS and added values."""
        try:
            level, message, values = self._status()
            for source in self._sources:
                values = dict(values, **source())
        except Exception as exc:  # a status bug must not kill the node
            level, message, values = ERROR, f"status failed: {exc}", {}
        if self.problems:
            values = dict(values, problems=self.problems, last_problem=self.last_problem)
        if self.qos_incompatible:
            values = dict(values, incompatible_qos="; ".join(
                f"{k}: {v}" for k, v in sorted(self.qos_incompatible.items())))
            if level < WARN:
                level, message = WARN, "incompatible QoS: " + ", ".join(self.qos_incompatible)
        return level, message, values

    def publish(self) -> None:
        level, message, values = self.collect()
        st = DiagnosticStatus(
            level=level,
            name=self._node.get_fully_qualified_name(),
            message=message,
            hardware_id=self._hardware_id,
            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
        )
        arr = DiagnosticArray(status=[st])
        if self._statuses is not None:
            try:
                arr.status.extend(self._statuses())
            except Exception as exc:  # a status bug must not kill the node
                st.level, st.message = ERROR, f"component statuses failed: {exc}"
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(arr)
