"""Bag I/O throughput: gt_fdi.bag against the plain ``mcap`` package on the same CDR payloads.

Writes N messages on four topics (payload sizes like the project's messages), then reads them
back in log-time order. Prints messages/s (median of a few repeats) and our/plain ratios.
Our reader's figure includes opening the bag, which validates every chunk (CRC, framing).

    PYTHONPATH=src python bench/bench_bag.py [--messages 100000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from gt_fdi.bag import BagReader, BagWriter, available_compressions

TOPICS = {  # topic: (type, payload bytes)
    "gt/measurements": ("gt_fdi_msgs/msg/GasTurbineMeasurement", 88),
    "gt/fault_truth": ("gt_fdi_msgs/msg/FaultTruth", 48),
    "fdi/residuals": ("gt_fdi_msgs/msg/Residuals", 128),
    "fdi/fault": ("gt_fdi_msgs/msg/FaultIsolation", 96),
}
DEFINITION = "float64 x\n"  # schema text does not affect throughput


def payloads(n: int) -> list[tuple[str, bytes, int]]:
    names = list(TOPICS)
    out = []
    for i in range(n):
        topic = names[i % len(names)]
        size = TOPICS[topic][1]
        out.append((topic, b"\x00\x01\x00\x00" + i.to_bytes(8, "little") * (size // 8), i * 20_000))
    return out


def write_ours(path: Path, msgs: list[tuple[str, bytes, int]], compression: str) -> None:
    with BagWriter(path, compression=compression, overwrite=True) as writer:
        for topic, (type_name, _) in TOPICS.items():
            writer.add_topic(topic, type_name, DEFINITION)
        write = writer.write
        for topic, data, t in msgs:
            write(topic, data, t)


def write_plain(path: Path, msgs: list[tuple[str, bytes, int]], compression: str) -> None:
    kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE}[compression]
    with path.open("wb") as f:
        writer = Writer(f, compression=kind)
        writer.start(profile="ros2", library="bench")
        ids = {}
        for topic, (type_name, _) in TOPICS.items():
            sid = writer.register_schema(type_name, "ros2msg", DEFINITION.encode())
            ids[topic] = writer.register_channel(topic, "cdr", sid,
                                                 {"offered_qos_profiles": "[]"})
        seq = dict.fromkeys(ids, 0)
        add = writer.add_message
        for topic, data, t in msgs:
            add(ids[topic], t, data, t, seq[topic])
            seq[topic] += 1
        writer.finish()


def read_ours(path: Path) -> int:
    with BagReader(path) as reader:
        return sum(1 for _ in reader.messages())


def read_plain(path: Path) -> int:
    with path.open("rb") as f:
        return sum(1 for _ in make_reader(f).iter_messages(log_time_order=True))


def median_rate(fn: Callable[[], object], n: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return n / statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    n, reps = args.messages, args.repeats
    msgs = payloads(n)
    print(f"{n} messages on {len(TOPICS)} topics, median of {reps} repeats (messages/s)")
    print(f"{'compression':<12}{'op':<7}{'gt_fdi.bag':>14}{'plain mcap':>14}{'ratio':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        ours, plain = Path(tmp) / "ours.mcap", Path(tmp) / "plain.mcap"
        for compression in available_compressions():
            w_ours = median_rate(lambda c=compression: write_ours(ours, msgs, c), n, reps)
            plain.unlink(missing_ok=True)
            w_plain = median_rate(lambda c=compression: write_plain(plain, msgs, c), n, reps)
            assert read_ours(ours) == read_plain(plain) == n
            r_ours = median_rate(lambda: read_ours(ours), n, reps)
            r_plain = median_rate(lambda: read_plain(plain), n, reps)
            for op, a, b in (("write", w_ours, w_plain), ("read", r_ours, r_plain)):
                print(f"{compression:<12}{op:<7}{a:>14,.0f}{b:>14,.0f}{a / b:>8.2f}")
            print(f"{'':<12}{'size':<7}{ours.stat().st_size:>14,}{plain.stat().st_size:>14,}")


if __name__ == "__main__":
    main()
