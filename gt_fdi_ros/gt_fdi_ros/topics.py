"""Contract topic names and the QoS of the data topics (reasons: docs/interfaces.md).

Data topics default to reliable, keep_last 200, volatile. Every data publisher and subscription
is made through :func:`data_publisher` / :func:`data_subscription`, so it accepts the standard
``qos_overrides./<topic>.<publisher|subscription>.<history|depth|reliability>`` parameters and
reports incompatible-QoS events on ``/diagnostics``. :class:`TopicDiscovery` finds the topics
a tool (``record``, ``foxglove_bridge``) was asked for as their publishers appear.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Container, Iterable, Iterator
from contextlib import contextmanager
from typing import Any

from rclpy.event_handler import (
    PublisherEventCallbacks,
    SubscriptionEventCallbacks,
    UnsupportedEventTypeError,
)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

from gt_fdi.ingest import IngestMonitor
from gt_fdi_ros.diagnostics import Diagnostics
from gt_fdi_ros.params import StartupError

# Contract topics (relative names, so a graph can be pushed into a namespace).
MEASUREMENTS = "gt/measurements"
FAULT_TRUTH = "gt/fault_truth"
RESIDUALS = "fdi/residuals"
FAULT = "fdi/fault"
#: What ``record`` and ``foxglove_bridge`` take by default: every contract topic and
#: /diagnostics. Fault truth before measurements: a simulator that waits for measurement
#: subscribers then finds the truth subscription already in place.
TOOL_TOPICS = [FAULT_TRUTH, MEASUREMENTS, RESIDUALS, FAULT, "/diagnostics"]

#: Data topics: reliable (every sample counts: one residual per measurement, one decision per
#: residual), keep_last 200 = 16 s at 12.5 Hz, the margin for bursts of a faster-than-real-time
#: simulator and for the pauses of a busy Python executor.
DATA_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: The clock of the middleware's receive timestamps (system time, ns), for the input monitor.
now_ns = time.time_ns

#: What the overridable policies accept (``qos_overrides./<topic>.<role>.<policy>``).
QOS_OVERRIDES_ALLOWED = ("reliability reliable|best_effort, history keep_last|keep_all, "
                         "depth an integer >= 1")


def data_qos() -> QoSProfile:
    """A fresh copy of :data:`DATA_QOS` (rclpy applies QoS overrides to the profile it is
    given, so each endpoint needs its own)."""
    q = DATA_QOS
    return QoSProfile(history=q.history, depth=q.depth, reliability=q.reliability,
                      durability=q.durability)


def data_publisher(node: Node, msg_type: Any, topic: str, diag: Diagnostics, *,
                   lifecycle: bool = False) -> Any:
    """A publisher of ``msg_type`` on ``topic`` with :data:`DATA_QOS`, overridable by
    parameters; a lifecycle publisher (publishes only while active) when ``lifecycle``. Its
    matched subscriptions are reported on ``/diagnostics`` (``subscribers <topic>``)."""
    create = node.create_lifecycle_publisher if lifecycle else node.create_publisher
    events = PublisherEventCallbacks(incompatible_qos=diag.incompatible_qos(topic, "publisher"))
    with _overrides(topic, "publisher"):
        pub = create(msg_type, topic, data_qos(), event_callbacks=events,
                     qos_overriding_options=QoSOverridingOptions.with_default_policies())
    diag.add_output(pub)
    return pub


def data_subscription(node: Node, msg_type: Any, topic: str, callback: Callable[..., None],
                      diag: Diagnostics, monitor: IngestMonitor | None = None) -> Any:
    """A subscription to ``topic`` with :data:`DATA_QOS`, overridable by parameters.

    With ``monitor``, the middleware's lost-message events (where the RMW supports them) are
    counted by it and its queue depth is the subscription's actual one; ``callback(msg, info)``
    then receives the message info (receive time, publication sequence number) to pass on.
    """
    def make(with_lost: bool) -> Any:
        events = SubscriptionEventCallbacks(
            incompatible_qos=diag.incompatible_qos(topic, "subscription"),
            message_lost=(lambda ev: monitor.lost_event(ev.total_count_change))
            if with_lost else None)
        with _overrides(topic, "subscription"):
            return node.create_subscription(
                msg_type, topic, callback, data_qos(), event_callbacks=events,
                qos_overriding_options=QoSOverridingOptions.with_default_policies())

    if monitor is None:
        return make(False)
    try:
        sub = make(True)
    except UnsupportedEventTypeError:
        node.get_logger().info(f"{topic}: no lost-message events from this middleware; loss "
                               "is inferred from sample and sequence jumps")
        sub = make(False)
    monitor.depth = int(sub.qos_profile.depth) or monitor.depth
    return sub


@contextmanager
def _overrides(topic: str, role: str) -> Iterator[None]:
    """Turn a bad ``qos_overrides`` value into a :class:`StartupError` naming it."""
    try:
        yield
    except (RuntimeError, ParameterException) as exc:
        raise StartupError(f"invalid qos_overrides for the {role} on {topic}: {exc}; allowed: "
                           f"{QOS_OVERRIDES_ALLOWED}") from None


def topic_names_check(v: list[str]) -> str | None:
    """A ``Param`` check for a list of topic names (none may be blank)."""
    return None if v and all(str(t).strip() for t in v) else "topics must list topic names"


class TopicDiscovery:
    """The wanted topics of a tool that subscribes to whatever type is offered on them.

    ``names`` are resolved in the node's namespace (duplicates dropped). :meth:`poll` returns
    the wanted topics not in ``taken`` (those the tool subscribed to) that have a publisher
    now, as ``(topic, type name, publisher infos)``. A topic the tool cannot take (e.g. its
    type is not installed) is :meth:`refuse` d: it is not returned again, so not reported at
    every poll, until another type is offered on it.
    """

    def __init__(self, node: Node, names: Iterable[str]) -> None:
        self.node = node
        self.wanted = list(dict.fromkeys(node.resolve_topic_name(t) for t in names))
        self._refused: dict[str, str] = {}  # topic -> the type name refused

    def poll(self, taken: Container[str]) -> list[tuple[str, str, list[Any]]]:
        if not self.missing(taken):
            return []  # everything found: no more graph queries
        types = dict(self.node.get_topic_names_and_types())
        out = []
        for topic in self.missing(taken):
            if topic not in types:
                continue
            infos = self.node.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # only subscribers so far: wait until someone offers the topic
            type_name = infos[0].topic_type
            if self._refused.get(topic) != type_name:
                out.append((topic, type_name, infos))
        return out

    def refuse(self, topic: str, type_name: str) -> None:
        self._refused[topic] = type_name

    def missing(self, taken: Container[str]) -> list[str]:
        """Wanted topics not in ``taken``, in the order asked for."""
        return [t for t in self.wanted if t not in taken]
