"""Record/replay throughput through ROS against the plain ``mcap`` package without ROS.

- record: a publisher node and the ``RecorderNode`` share one executor (one thread, own
  context); the contract data messages (already serialised) are published in bursts of 50 and
  the executor spins until the recorder has written each burst (no loss: its subscriptions
  keep 100). Figure: messages/s from the first publish to the last write, closing excluded.
  Reference: ``mcap.writer.Writer`` writing the same bytes, zstd chunks, no ROS.
- replay: ``ReplayNode`` at rate 0 (lossless: reliable keep_all publishers, waits on
  back-pressure) into a raw reliable subscription in the same executor (own playback thread);
  messages/s from the first to the last message received, after checking none was lost.
  Reference: ``mcap.reader`` iterating the same file, no ROS.

Medians of ``--repeats`` runs. Run inside the environment:

    ./gt run python bench/bench_bag_ros.py [--messages 4000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path

import rclpy
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message

from gt_fdi.bag import BagWriter, resolve_definition
from gt_fdi_ros.common import DATA_QOS
from gt_fdi_ros.record import RecorderNode
from gt_fdi_ros.replay import ReplayNode

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "ros"))
from msg_samples import samples  # noqa: E402

TOPICS = ("gt/measurements", "gt/fault_truth", "fdi/residuals", "fdi/fault")
BURST = 50


def payloads(n: int) -> list[tuple[int, bytes]]:
    """(topic index, CDR bytes) for ``n`` messages cycling over the four data topics."""
    out = []
    for k in range(n):
        msg = samples()[k % 4]
        msg.sample = k
        out.append((k % 4, serialize_message(msg)))
    return out


class World:
    """One context + executor + namespace."""

    def __init__(self) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, args=[])
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ns = "/bench" + uuid.uuid4().hex[:8]
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.ex.add_node(node)
        return node

    def spin_until(self, pred, timeout: float = 30.0) -> bool:
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                return False
            self.ex.spin_once(timeout_sec=0.001)
        return True

    def close(self) -> None:
        for n in self.nodes:
            self.ex.remove_node(n)
            n.destroy_node()
        self.ex.shutdown()
        rclpy.try_shutdown(context=self.ctx)


def classes():
    return [type(m) for m in samples()]


def record_ros(msgs: list[tuple[int, bytes]], out: Path) -> float:
    w = World()
    try:
        talker = w.add(rclpy.create_node("talker", context=w.ctx, namespace=w.ns))
        pubs = [talker.create_publisher(c, t, DATA_QOS) for c, t in zip(classes(), TOPICS,
                                                                        strict=True)]
        rec = w.add(RecorderNode(context=w.ctx, namespace=w.ns, parameter_overrides=[
            Parameter("output", value=str(out)), Parameter("overwrite", value=True),
            Parameter("topics", value=list(TOPICS)),
            Parameter("discovery_interval", value=0.1)]))
        assert w.spin_until(lambda: len(rec.subs) == 4 and all(
            p.get_subscription_count() for p in pubs)), "recorder did not subscribe"
        w.ex.spin_once(timeout_sec=0.2)
        total = lambda: sum(rec.counts.values())  # noqa: E731
        t0 = time.perf_counter()
        for i in range(0, len(msgs), BURST):
            for k, data in msgs[i : i + BURST]:
                pubs[k].publish(data)
            sent = min(i + BURST, len(msgs))
            assert w.spin_until(lambda s=sent: total() >= s), f"lost: {total()} of {sent}"
        dt = time.perf_counter() - t0
        rec.close()
        return len(msgs) / dt
    finally:
        w.close()


def record_plain(msgs: list[tuple[int, bytes]], out: Path) -> float:
    t0 = time.perf_counter()
    with out.open("wb") as f:
        writer = Writer(f, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="bench")
        ids = []
        for c, t in zip(classes(), TOPICS, strict=True):
            name = f"{c.__module__.split('.')[0]}/msg/{c.__name__}"
            sid = writer.register_schema(name, "ros2msg", resolve_definition(name).encode())
            ids.append(writer.register_channel("/" + t, "cdr", sid))
        for k, data in msgs:
            now = time.time_ns()
            writer.add_message(ids[k], now, data, now)
        writer.finish()
    return len(msgs) / (time.perf_counter() - t0)


def make_bag(msgs: list[tuple[int, bytes]], out: Path) -> None:
    with BagWriter(out, overwrite=True) as w:
        for c, t in zip(classes(), TOPICS, strict=True):
            w.add_topic("/bench/" + t, f"{c.__module__.split('.')[0]}/msg/{c.__name__}")
        for i, (k, data) in enumerate(msgs):
            w.write("/bench/" + TOPICS[k], data, 10**18 + i * 20_000_000)


def replay_ros(bag: Path, n: int) -> float:
    w = World()
    try:
        listener = w.add(rclpy.create_node("listener", context=w.ctx, namespace=w.ns))
        stamps: list[float] = []
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=n,
                         reliability=ReliabilityPolicy.RELIABLE)
        for c, t in zip(classes(), TOPICS, strict=True):
            listener.create_subscription(c, "/bench/" + t,
                                         lambda _m: stamps.append(time.perf_counter()), qos,
                                         raw=True)
        rep = w.add(ReplayNode(context=w.ctx, namespace=w.ns, parameter_overrides=[
            Parameter("bag", value=str(bag)), Parameter("rate", value=0.0),
            Parameter("clock", value=False)]))
        w.spin_until(lambda: len(stamps) >= n or rep.done.is_set(), timeout=120.0)
        w.spin_until(lambda: len(stamps) >= n, timeout=2.0)  # the last in-flight ones
        assert len(stamps) == n, f"replay lost messages: {len(stamps)} of {n}"
        return (n - 1) / (stamps[-1] - stamps[0])
    finally:
        w.close()


def replay_plain(bag: Path, n: int) -> float:
    t0 = time.perf_counter()
    with bag.open("rb") as f:
        count = sum(1 for _ in make_reader(f).iter_messages())
    assert count == n
    return n / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=4000)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    msgs = payloads(a.messages)
    res: dict[str, list[float]] = {k: [] for k in ("rec_ros", "rec_plain", "rep_ros",
                                                   "rep_plain")}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        make_bag(msgs, d / "replay.mcap")
        for _ in range(a.repeats):
            res["rec_ros"].append(record_ros(msgs, d / "rec.mcap"))
            res["rec_plain"].append(record_plain(msgs, d / "plain.mcap"))
            res["rep_ros"].append(replay_ros(d / "replay.mcap", len(msgs)))
            res["rep_plain"].append(replay_plain(d / "replay.mcap", len(msgs)))
    med = {k: statistics.median(v) for k, v in res.items()}
    print(f"{a.messages} messages (4 contract types, CDR), median of {a.repeats}")
    print(f"record  via RecorderNode (1 executor) {med['rec_ros']:>11,.0f} msg/s")
    print(f"        plain mcap writer, no ROS     {med['rec_plain']:>11,.0f} msg/s   "
          f"ratio {med['rec_ros'] / med['rec_plain']:.3f}")
    print(f"replay  ReplayNode rate 0, lossless   {med['rep_ros']:>11,.0f} msg/s")
    print(f"        plain mcap reader, no ROS     {med['rep_plain']:>11,.0f} msg/s   "
          f"ratio {med['rep_ros'] / med['rep_plain']:.3f}")


if __name__ == "__main__":
    main()
