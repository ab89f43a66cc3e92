"""replay: publish a ROS 2 MCAP bag again (ours or one from ``ros2 bag record -s mcap``).

``ros2 run gt_fdi_ros replay --ros-args -p bag:=bags/f1.mcap -p rate:=10.0``. The whole bag is
validated (:class:`gt_fdi.bag.BagReader`) and every selected topic's type imported before any
publisher exists, so a bad file or an unknown type is refused with one message and nothing is
published. Each message's serialised bytes go out unchanged on a publisher of the recorded
type, at the recorded log-time spacing divided by ``rate``, each preceded (when time moves on)
by ``/clock`` = its log time, so ``use_sim_time`` nodes follow the bag. ``rate`` 0 replays as
fast as possible without loss: replay waits for subscribers, publishes on reliable keep_all
publishers and, when a slow reliable subscriber pushes back (writer full), waits instead of
dropping (rule and limits: :func:`gt_fdi.bag.replay_plan.lossless_window`). Playback runs in
its own thread; the node exits when done (or loops), after all subscribers acknowledged.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from gt_fdi.bag import BagReader, BagReadError
from gt_fdi.bag.replay_plan import Pacer, lossless_window, parse_remaps, plan_replay
from gt_fdi_ros.bag_convert import message_class, rclpy_qos
from gt_fdi_ros.diagnostics import ERROR, OK, WARN, Diagnostics
from gt_fdi_ros.params import Param, declare_parameters
from gt_fdi_ros.runner import run_node

PARAMS = {
    "bag": Param("", "bag to replay: .mcap file or rosbag2 directory", read_only=True),
    "rate": Param(1.0, "rate factor (0.5 = half speed); 0 = as fast as possible, lossless",
                  0.0, 1000.0, read_only=True),
    "start": Param(0.0, "start offset from the bag's first message [s]", 0.0, 1e9,
                   read_only=True),
    "end": Param(-1.0, "end offset from the bag's first message [s]; -1 = to the end", -1.0,
                 1e9, read_only=True),
    "topics": Param([""], "recorded topics to replay; empty = all", read_only=True),
    "remap": Param([""], "'from:=to' entries; from = recorded topic, relative to = in the "
                   "node's namespace", read_only=True),
    "clock": Param(True, "publish /clock from the bag's log times", read_only=True),
    "loop": Param(False, "start again at the end", read_only=True),
    "allow_partial": Param(False, "replay the intact part of a damaged bag", read_only=True),
    "wait_for_subscribers": Param(-1, "subscribers each topic needs before playing; -1 = 1 "
                                  "at rate 0, else 0", -1, 1000, read_only=True),
    "wait_timeout": Param(10.0, "longest wait for subscribers [s]", 0.0, 3600.0,
                          read_only=True),
    "window": Param(0, "rate 0: wait for acknowledgements after this many messages; 0 = "
                    "only at the end", 0, 100000, read_only=True),
    "ack_timeout": Param(10.0, "longest wait for acknowledgements [s]", 0.1, 3600.0,
                         read_only=True),
}


def _entries(v: list[str]) -> list[str]:
    return [s.strip() for s in v if s.strip()]


class ReplayNode(Node):
    """Replay ``bag``; see the module doc. ``exit_when_done`` shuts the context down at the
    end (the executable); in-process users watch :attr:`done` instead."""

    def __init__(self, *, exit_when_done: bool = False, **kwargs: Any) -> None:
        super().__init__("replay", **kwargs)
        self.p = p = declare_parameters(self, PARAMS)
        self.exit_when_done, self.exit_code = exit_when_done, 0
        self.state, self.error, self.published = "waiting", "", 0
        self.done = threading.Event()
        if not p["bag"]:
            raise ValueError("no bag given: set the parameter bag (-p bag:=FILE)")
        try:
            self.reader = BagReader(p["bag"], allow_partial=p["allow_partial"])
        except BagReadError as exc:
            raise ValueError(f"cannot replay: {exc}") from None
        self.lossless = p["rate"] == 0
        try:
            self.plan = plan_replay(
                self.reader.topics, self.reader.time_range_ns(), select=_entries(p["topics"]),
                remaps=parse_remaps(_entries(p["remap"])), start_s=p["start"],
                end_s=None if p["end"] < 0 else p["end"], lossless=self.lossless,
                publish_clock=p["clock"], resolve=self.resolve_topic_name)
            classes = {}
            for t in self.plan.topics:
                try:
                    classes[t.source] = message_class(t.type_name)
                except ValueError as exc:
                    raise ValueError(f"topic {t.source}: {exc}") from None
        except ValueError as exc:
            self.reader.close()
            raise ValueError(f"cannot replay {p['bag']}: {exc}") from None
        for problem in self.reader.problems:
            self.get_logger().warning(f"allow_partial: skipping {problem}")
        for name in self.plan.dropped:
            self.get_logger().warning(f"not replaying the recorded {name}: replay publishes "
                                      "its own clock (clock:=false to replay it)")
        self.pubs = {t.source: self.create_publisher(classes[t.source], t.target,
                                                     rclpy_qos(t.qos))
                     for t in self.plan.topics}
        clock_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.clock_pub = self.create_publisher(Clock, "/clock", clock_qos) if p["clock"] else None
        self.total = sum(t.message_count for t in self.plan.topics)
        self.diag = Diagnostics(self, self._status, hardware_id="gt_fdi replay")
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, name="replay", daemon=True)
        self.thread.start()

    # ------------------------------------------------------------------ playback thread

    def _run(self) -> None:
        try:
            self._wait_for_subscribers()
            self.state = "playing"
            while not self._stop.is_set():
                self._play_once()
                if not self.p["loop"]:
                    break
            self._wait_acked(final=True)
            self.state = "stopped" if self._stop.is_set() else "done"
            self.get_logger().info(f"published {self.published} messages from "
                                   f"{self.p['bag']}")
        except Exception as exc:  # noqa: BLE001 - report and exit non-zero, never hang
            if self._stop.is_set() or not self.context.ok():
                self.state = "stopped"  # a publish or wait raced a stop signal
                return
            self.state, self.exit_code = "failed", 1
            self.error = f"replay failed after {self.published} messages: {exc}"
            self.get_logger().error(self.error)
            # the ERROR status now, acknowledged, before the executable shuts down
            self.diag.publish_final()
        finally:
            self.done.set()
            if self.exit_when_done and not self._stop.is_set():
                self.context.try_shutdown()

    def _wait_for_subscribers(self) -> None:
        need = self.p["wait_for_subscribers"]
        need = (1 if self.lossless else 0) if need < 0 else need
        if need == 0:
            return
        deadline = time.monotonic() + self.p["wait_timeout"]
        while not self._stop.is_set():
            short = [t.target for t in self.plan.topics
                     if self.pubs[t.source].get_subscription_count() < need]
            if not short:
                return
            if time.monotonic() >= deadline:
                self.diag.problem(f"starting without {need} subscriber(s) on "
                                  f"{', '.join(short)} after {self.p['wait_timeout']:g} s")
                return
            self._stop.wait(0.02)

    def _play_once(self) -> None:
        plan, pubs, clock = self.plan, self.pubs, self.clock_pub
        pacer = Pacer(self.p["rate"], plan.start_ns)
        window = lossless_window(self.p["window"], self.total) if self.p["window"] else 0
        in_flight, last = 0, -1
        for msg in self.reader.messages(plan.sources, plan.start_ns, plan.end_ns):
            delay = pacer.delay_s(msg.log_time_ns)
            if (delay > 0 and self._stop.wait(delay)) or self._stop.is_set():
                return
            if clock is not None and msg.log_time_ns > last:
                clock.publish(Clock(clock=Time(nanoseconds=msg.log_time_ns).to_msg()))
                last = msg.log_time_ns
            self._publish(pubs[msg.topic], msg.data)
            self.published += 1
            in_flight += 1
            if self.lossless and window and in_flight >= window:
                self._wait_acked()
                in_flight = 0

    def _publish(self, pub: Any, data: bytes) -> None:
        """Publish; at rate 0 a full keep_all writer (a slow reliable subscriber pushing back)
        is waited out, up to ``ack_timeout``, instead of dropping or failing."""
        deadline = None
        while True:
            try:
                pub.publish(data)
                return
            except RuntimeError:  # rclpy's RCLError: "cannot publish data"
                now = time.monotonic()
                deadline = deadline or now + self.p["ack_timeout"]
                if not self.lossless or now > deadline or self._stop.wait(0.002):
                    raise

    def _wait_acked(self, final: bool = False) -> None:
        timeout = Duration(seconds=self.p["ack_timeout"])
        for pub in [*self.pubs.values(), *([self.clock_pub] if self.clock_pub else [])]:
            if self._stop.is_set():
                return
            if not pub.wait_for_all_acked(timeout):
                when = " at the end" if final else ""
                self.diag.problem(f"{pub.topic_name}: subscribers did not acknowledge within "
                                  f"{self.p['ack_timeout']:g} s{when}")

    # ------------------------------------------------------------------ status / lifetime

    def _status(self) -> tuple[int, str, dict[str, Any]]:
        values = {"bag": self.p["bag"], "rate": self.p["rate"], "published": self.published,
                  "selected": self.total, "state": self.state}
        if self.state == "failed":
            return ERROR, self.error, values
        level = WARN if self.diag.problems else OK
        return level, f"{self.state}: {self.published} messages published", values

    def stop(self) -> None:
        """Stop playback and wait for the thread (safe to call twice)."""
        self._stop.set()
        if self.thread.is_alive() and self.thread is not threading.current_thread():
            self.thread.join(timeout=10.0)

    def destroy_node(self) -> None:
        if hasattr(self, "thread"):
            self.stop()
            self.reader.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    nodes: list[ReplayNode] = []

    def factory() -> ReplayNode:
        nodes.append(ReplayNode(exit_when_done=True))
        return nodes[-1]

    status = run_node(factory, args)
    return status or (nodes[0].exit_code if nodes else 0)


if __name__ == "__main__":
    raise SystemExit(main())
