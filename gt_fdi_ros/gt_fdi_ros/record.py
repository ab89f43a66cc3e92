"""record: write ROS 2 topics to an MCAP bag (rosbag2-compatible) with the gt_fdi.bag core.

``ros2 run gt_fdi_ros record --ros-args -p output:=runs/f1.mcap``. Messages are received
serialised (``raw=True``, never deserialised) and written with the node clock's ``now()`` at
receive as log time, as rosbag2 does (so with ``use_sim_time`` log times follow ``/clock``);
publish time is the DDS source timestamp (wall clock; the log time under ``use_sim_time``).
Under ``use_sim_time`` messages that arrive before the first ``/clock`` have no log time:
they are dropped and counted on ``/diagnostics``.
Topics are looked up in the graph at start and again every ``discovery_interval`` s until
all are found, so a publisher that starts later is picked up; a topic whose type cannot be
recorded is reported once (again only if another type appears on it). QoS choices:
:mod:`gt_fdi.bag.replay_plan`.
The recorder's subscription seeing a publisher does not mean that publisher has matched it
yet, and on these volatile topics what it publishes before then is lost. So the recorder reads
the ``subscribers <topic>`` counts of the project's nodes' ``/diagnostics`` statuses. When every
publisher of a recorded topic reports at least as many matched subscriptions as the recorder
sees on it, N, it logs "<topic> reaches its subscribers (P publisher(s), each matched to at
least N)", again each time N grows (a subscriber the recorder discovers later).
``gt_fdi.launch.run_recorded`` waits for the lines that count every subscriber it expects
before it starts the simulator. With ``expect_messages`` set to the run's number of samples,
the recorder logs "<topic>: <n> messages recorded" when a topic has them all; ``run_recorded``
waits for those lines, not a fixed time, before it stops the recorder, so outputs that lag
behind the plant (a node starved of CPU) still end up in the bag.
A timer flushes the pending chunk every ``flush_interval`` s: a killed recorder leaves a file
that reads up to its last flush. A write error (disk full, I/O error) is logged, reported on
``/diagnostics`` as ERROR (waiting, at most ``diagnostics.FINAL_ACK_TIMEOUT_S``, for its
subscribers to acknowledge that last status), and the node exits non-zero, keeping what was
already written.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node

from gt_fdi.bag import BagWriteError, BagWriter, DefinitionNotFoundError
from gt_fdi.bag.replay_plan import default_output, recording_qos
from gt_fdi_ros.bag_convert import message_class, qos_dict, rclpy_qos
from gt_fdi_ros.diagnostics import ERROR, OK, STEADY, WARN, Diagnostics, matched_outputs
from gt_fdi_ros.params import Param, declare_parameters
from gt_fdi_ros.runner import run_node
from gt_fdi_ros.topics import TOOL_TOPICS, TopicDiscovery, topic_names_check

PARAMS = {
    "topics": Param(TOOL_TOPICS, "topics to record; relative names are resolved in the "
                    "node's namespace", read_only=True, check=topic_names_check),
    "output": Param("", "bag file (.mcap) or, with directory, bag folder; empty = "
                    "runs/<timestamp>.mcap", read_only=True),
    "directory": Param(False, "write a rosbag2 directory (metadata.yaml + <name>_0.mcap)",
                       read_only=True),
    "overwrite": Param(False, "replace an existing output", read_only=True),
    "compression": Param("zstd", "chunk compression", choices=("zstd", "lz4", "none"),
                         read_only=True),
    "flush_interval": Param(1.0, "write the pending chunk at least this often [s]", 0.05,
                            3600.0, read_only=True),
    "discovery_interval": Param(0.5, "look for new topics this often [s]", 0.05, 60.0,
                                read_only=True),
    "expect_messages": Param(0, "log '<topic>: <n> messages recorded' once a recorded topic "
                             "has this many; 0 = never", 0, 10**9, read_only=True),
}


class RecorderNode(Node):
    """Record ``topics`` to ``output``; see the module doc."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("record", **kwargs)
        self.p = declare_parameters(self, PARAMS)
        self.exit_code = 0
        self.error = ""
        self.counts: dict[str, int] = {}
        self.before_clock = 0
        self.subs: dict[str, Any] = {}
        self.reached: dict[str, int] = {}  # topic -> the subscribers last logged as reached
        self._matched: dict[str, dict[str, int]] = {}  # topic -> node -> its matched count
        self._rec_clock = self.get_clock()
        self.topics = TopicDiscovery(self, self.p["topics"])
        self.diag = Diagnostics(self, self._status, hardware_id="gt_fdi record")
        out = Path(self.p["output"] or default_output(self.p["directory"]))
        self.writer: BagWriter | None = None
        try:
            if not self.p["output"]:
                out.parent.mkdir(parents=True, exist_ok=True)
            self.writer = BagWriter(out, compression=self.p["compression"],
                                    flush_interval_s=self.p["flush_interval"],
                                    rosbag2_dir=self.p["directory"],
                                    overwrite=self.p["overwrite"])
        except (BagWriteError, OSError) as exc:
            self.error = f"cannot record: {exc}"  # run_node prints it and exits with 2
            self.diag.publish()
            raise OSError(self.error) from exc
        self.get_logger().info(f"recording {', '.join(self.topics.wanted)} to "
                               f"{self.writer.bag_path}")
        self.create_timer(self.p["flush_interval"], self._flush, clock=STEADY)
        self.create_timer(self.p["discovery_interval"], self._discover, clock=STEADY)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_status, 50)
        self._discover()

    def _on_status(self, msg: DiagnosticArray) -> None:
        """Note each node's matched-subscription counts; log a recorded topic when it reaches
        more subscribers than last logged (see the module doc)."""
        seen = set()
        for st in msg.status:
            for topic, n in matched_outputs(st).items():
                if topic in self.subs:
                    self._matched.setdefault(topic, {})[st.name] = n
                    seen.add(topic)
        for topic in seen:
            counts = self._matched[topic]
            need, pubs = self.count_subscribers(topic), self.count_publishers(topic)
            if pubs and need > self.reached.get(topic, 0) and \
                    sum(n >= need for n in counts.values()) >= pubs:
                self.reached[topic] = need
                self.get_logger().info(f"{topic} reaches its subscribers ({pubs} publisher(s), "
                                       f"each matched to at least {need})")

    def _discover(self) -> None:
        if self.writer is None or self.writer.closed:
            return
        for topic, type_name, infos in self.topics.poll(self.subs):
            try:
                cls = message_class(type_name)
                offered = [qos_dict(i.qos_profile) for i in infos]
                self.writer.add_topic(topic, type_name, qos_profiles_yaml=offered,
                                      type_description_hash=str(infos[0].topic_type_hash))
            except (ValueError, DefinitionNotFoundError) as exc:
                self.topics.refuse(topic, type_name)
                self.diag.problem(f"cannot record {topic} ({type_name}): {exc}")
                continue
            except BagWriteError as exc:
                self._fail(exc)
                return
            if len({i.topic_type for i in infos}) > 1:
                self.diag.problem(f"{topic} has publishers of several types; recording "
                                  f"{type_name} only")
            qos = rclpy_qos(recording_qos(offered))
            self.counts[topic] = 0
            self.subs[topic] = self.create_subscription(
                cls, topic, functools.partial(self._on_message, topic), qos, raw=True)
            self.get_logger().info(f"subscribed to {topic} ({type_name})")

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        if self.writer is None or self.writer.closed:
            return
        now = self._rec_clock.now().nanoseconds
        if now == 0 and self._rec_clock.ros_time_is_active:
            self.before_clock += 1  # use_sim_time and no /clock yet: there is no log time
            return
        sent = None if self._rec_clock.ros_time_is_active else info.get("source_timestamp")
        try:
            self.writer.write(topic, data, now, sent or now)
        except BagWriteError as exc:
            self._fail(exc)
            return
        self.counts[topic] += 1
        if self.counts[topic] == self.p["expect_messages"]:
            self.get_logger().info(f"{topic}: {self.counts[topic]} messages recorded")

    @property
    def complete(self) -> set[str]:
        """The topics that hold ``expect_messages`` messages (none when it is 0)."""
        n = self.p["expect_messages"]
        return {t for t, c in self.counts.items() if n and c >= n}

    def _flush(self) -> None:
        if self.writer is not None and not self.writer.closed:
            try:
                self.writer.flush()
            except BagWriteError as exc:
                self._fail(exc)

    def _fail(self, exc: Exception) -> None:
        self.error, self.exit_code = f"recording stopped: {exc}", 1
        self.get_logger().error(self.error)
        self.diag.publish_final()  # the ERROR status reaches /diagnostics before the exit
        self.context.try_shutdown()

    def _status(self) -> tuple[int, str, dict[str, Any]]:
        values: dict[str, Any] = {f"messages {t}": n for t, n in self.counts.items()}
        if self.before_clock:
            values["dropped before the first /clock"] = self.before_clock
        missing = self.topics.missing(self.subs)
        if missing:
            values["waiting for"] = ", ".join(missing)
        if self.writer is None or self.error:
            return ERROR, self.error, values
        values.update(output=str(self.writer.bag_path), written=self.writer.message_count,
                      flushed=self.writer.flushed_message_count)
        level = WARN if missing and not self.subs else OK
        return level, (f"recording {len(self.subs)}/{len(self.topics.wanted)} topics, "
                       f"{self.writer.message_count} messages"), values

    def close(self) -> None:
        """Flush and close the bag (summary written); safe to call twice."""
        w = self.writer
        if w is None or w.closed:
            return
        try:
            w.close()
            self._say(f"wrote {w.message_count} messages to {w.bag_path}: "
                      + ", ".join(f"{t} {n}" for t, n in self.counts.items()))
        except BagWriteError as exc:
            self.exit_code = 1
            self._say(f"closing {w.bag_path} failed: {exc}", error=True)

    def _say(self, text: str, error: bool = False) -> None:
        if self.context.ok():  # after shutdown /rosout is gone: print instead
            (self.get_logger().error if error else self.get_logger().info)(text)
        else:
            print(f"[record] {text}", file=sys.stderr if error else sys.stdout, flush=True)

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    nodes: list[RecorderNode] = []

    def factory() -> RecorderNode:
        nodes.append(RecorderNode())
        return nodes[-1]

    status = run_node(factory, args)
    return status or (nodes[0].exit_code if nodes else 0)


if __name__ == "__main__":
    raise SystemExit(main())
