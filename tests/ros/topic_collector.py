"""Write every message of one topic to a JSON-lines file (a test helper run as a process).

    python topic_collector.py TOPIC PKG/msg/TYPE OUT.jsonl FIELD[,FIELD...] [--count N]
        [--await-subscribers N]

Prints ``publisher matched`` once the topic has a publisher, writes one line per message with
the named fields (arrays as lists), flushed at once, and exits 0 after ``--count`` messages or
on SIGINT. Reliable QoS with a deep history, as the nodes publish. With
``--await-subscribers N`` it also reads ``/diagnostics`` and prints ``publisher has matched N
subscription(s)`` once a node's status counts at least N matched subscriptions on the topic (its
``subscribers <topic>`` key): the publisher's own side of the matches, which a source must wait
for, since what the publisher sends before a match is lost to that subscriber.
"""

from __future__ import annotations

import argparse
import importlib
import json
import signal
import sys


def _plain(v):
    if isinstance(v, (str, bool, int, float)) or v is None:
        return v
    try:
        return [_plain(x) for x in v]
    except TypeError:
        return str(v)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("topic")
    ap.add_argument("type")
    ap.add_argument("out")
    ap.add_argument("fields")
    ap.add_argument("--count", type=int, default=0)
    ap.add_argument("--await-subscribers", type=int, default=0)
    a = ap.parse_args()

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from gt_fdi_ros.diagnostics import matched_outputs

    pkg, _, name = a.type.split("/")
    cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
    fields = a.fields.split(",")
    rclpy.init()
    node = rclpy.create_node("topic_collector")
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    got = [0]
    with open(a.out, "w") as fh:
        def on_msg(m) -> None:
            fh.write(json.dumps({f: _plain(getattr(m, f)) for f in fields}) + "\n")
            fh.flush()
            got[0] += 1

        node.create_subscription(cls, a.topic, on_msg,
                                 QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE))
        topic = node.resolve_topic_name(a.topic)
        reported = [False]

        def on_status(msg) -> None:
            if not reported[0] and any(matched_outputs(st).get(topic, 0) >= a.await_subscribers
                                       for st in msg.status):
                print(f"publisher has matched {a.await_subscribers} subscription(s)", flush=True)
                reported[0] = True

        if a.await_subscribers:
            node.create_subscription(DiagnosticArray, "/diagnostics", on_status, 50)
        said = False
        while not stop and not (a.count and got[0] >= a.count):
            rclpy.spin_once(node, timeout_sec=0.05)
            if not said and node.count_publishers(a.topic):
                print(f"publisher matched on {topic}", flush=True)
                said = True
    print(f"received {got[0]} messages", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
