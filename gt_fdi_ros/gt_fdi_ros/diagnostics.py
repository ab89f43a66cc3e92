"""Health reporting on ``/diagnostics`` for every gt-fdi node.

diagnostic_updater is not available as a wheel, so :class:`Diagnostics` publishes
``diagnostic_msgs/DiagnosticArray`` itself, about once a second, from a status callback. Other
parts of a node add their own key/values with :meth:`Diagnostics.add_values`, and statuses of
their components (a fleet node's turbines) with :meth:`Diagnostics.add_statuses`; bad inputs
and incompatible QoS on the node's topics are counted here and raise the level to WARN, and
each data output's matched subscriptions are reported (:meth:`Diagnostics.add_output`).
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

#: Component statuses per DiagnosticArray. Building and publishing those of a 250-turbine
#: site at once held a fleet FDI process for several of its sample callbacks once a second,
#: which delayed the sample that arrived meanwhile (docs/fleet.md, "Where the latency goes").
STATUSES_PER_ARRAY = 50


def listened(publisher: Any) -> bool:
    """Whether a subscription to ``publisher``'s topic is matched. The project's topics are
    volatile: a message published without one is received by nobody, not even by a later
    subscriber, so a node may skip building it."""
    return publisher.get_subscription_count() > 0


#: the status key of a data output's matched subscriptions (:meth:`Diagnostics.add_output`)
SUBSCRIBERS_KEY = "subscribers {topic}"


def matched_outputs(status: DiagnosticStatus) -> dict[str, int]:
    """The matched subscriptions a node's ``status`` reports per output topic
    (:meth:`Diagnostics.add_output`); empty for a status without them."""
    prefix = SUBSCRIBERS_KEY.format(topic="")
    out = {}
    for kv in status.values:
        if kv.key.startswith(prefix):
            try:
                out[kv.key[len(prefix):]] = int(kv.value)
            except ValueError:
                continue
    return out


#: longest wait for subscribers to acknowledge a node's last status before it exits
FINAL_ACK_TIMEOUT_S = 2.0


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
        self._statuses: Callable[[int, int], list[DiagnosticStatus]] | None = None
        self._chunks: list[tuple[int, int]] = [(0, 0)]  # component rows per array
        self._ticks = 0
        self._period = float(period)
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._timer = node.create_timer(period, self._tick, clock=STEADY)
        self.last_problem = ""
        self.problems = 0
        self.qos_incompatible: dict[str, str] = {}
        self._outputs: dict[str, Any] = {}

    def add_values(self, source: Callable[[], dict[str, Any]]) -> None:
        """Add ``source()``'s key/values to every status from now on."""
        self._sources.append(source)

    def add_statuses(self, source: Callable[[int, int], list[DiagnosticStatus]], count: int,
                     per_array: int = STATUSES_PER_ARRAY) -> None:
        """Publish the statuses of ``count`` components (e.g. one per monitored turbine) from
        now on, each once per period: ``source(start, stop)`` gives those of components
        ``start .. stop - 1``. Up to ``per_array`` of them go out after the node's own status
        in its array; more are split into arrays of at most ``per_array`` spread evenly over
        the period, so that no single publication holds the executor for all of them."""
        count, per_array = max(0, int(count)), max(1, int(per_array))
        self._statuses = source
        self._chunks = [(lo, min(lo + per_array, count))
                        for lo in range(0, count, per_array)] or [(0, 0)]
        self._ticks = 0
        self._node.destroy_timer(self._timer)
        self._timer = self._node.create_timer(self._period / len(self._chunks), self._tick,
                                              clock=STEADY)

    def listened(self) -> bool:
        """Whether a subscription to ``/diagnostics`` is matched (:func:`listened`)."""
        return listened(self._pub)

    def add_output(self, publisher: Any) -> None:
        """Report, on every status from now on, how many subscriptions ``publisher`` has
        matched (key ``subscribers <topic>``): the middleware's own count on the publishing
        side, so a reader knows this node's output reaches them, not only that they see it.
        A publisher made again for the same topic replaces the old one; a destroyed one is
        dropped."""
        self._outputs[publisher.topic_name] = publisher

    def _subscribers(self) -> dict[str, int]:
        out = {}
        for topic, pub in list(self._outputs.items()):
            try:
                out[SUBSCRIBERS_KEY.format(topic=topic)] = pub.get_subscription_count()
            except Exception:  # destroyed (lifecycle cleanup): no longer an output
                del self._outputs[topic]
        return out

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
            values = dict(values, **self._subscribers())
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

    def _components(self, j: int) -> tuple[list[DiagnosticStatus], str]:
        """The component statuses of array ``j``, or none and why they failed (a status bug
        must not kill the node)."""
        if self._statuses is None:
            return [], ""
        try:
            return list(self._statuses(*self._chunks[j])), ""
        except Exception as exc:
            return [], f"component statuses failed: {exc}"

    def _tick(self) -> None:
        j = self._ticks % len(self._chunks)
        self._ticks += 1
        if j == 0:
            self.publish()
            return
        statuses, failed = self._components(j)
        if failed:
            statuses = [DiagnosticStatus(level=ERROR, name=self._node.get_fully_qualified_name(),
                                         message=failed, hardware_id=self._hardware_id)]
        if statuses:
            self._send(DiagnosticArray(status=statuses))

    def publish(self) -> None:
        """Publish the node's status now, with the first array's component statuses."""
        level, message, values = self.collect()
        statuses, failed = self._components(0)
        if failed:
            level, message = ERROR, failed
        st = DiagnosticStatus(
            level=level,
            name=self._node.get_fully_qualified_name(),
            message=message,
            hardware_id=self._hardware_id,
            values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()],
        )
        self._send(DiagnosticArray(status=[st, *statuses]))

    def publish_final(self, timeout: float = FINAL_ACK_TIMEOUT_S) -> bool:
        """Publish the status and wait (at most ``timeout`` s) until every matched subscriber
        has acknowledged it: a node about to exit on an error calls this, so that its last
        ERROR status is not lost with the process. Returns whether all acknowledged."""
        from rclpy.duration import Duration

        self.publish()
        return bool(self._pub.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9))))

    def _send(self, arr: DiagnosticArray) -> None:
        arr.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(arr)
