"""An exception that interrupts the writer mid-operation (Ctrl-C in a script, an error inside
the mcap library) never yields a bag whose summary disagrees with its data.

The interruption is raised at every line the writer and the mcap library execute while one
message completes a chunk, in turn (``sys.settrace``). After it the bag must close and read
back strictly, holding exactly the messages whose ``write`` returned, in order (the one whose
``write`` was interrupted may be there too, in its place), then those written after it.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from gt_fdi.bag import BagReader, BagWriter

#: the code an interruption may land in: the mcap library's writer and our writer's internals
LIBRARY = ("mcap/writer.py", "mcap/_chunk_builder.py", "mcap/data_stream.py",
           "mcap/records.py")
OURS = ("_commit", "_flush_chunk")


class Interruption(Exception):
    """Stands for KeyboardInterrupt (a real one would stop pytest)."""


class InterruptAt:
    """A tracer raising :class:`Interruption` at the ``at``-th line run in the code above."""

    def __init__(self, at: int) -> None:
        self.at, self.seen, self.fired = at, 0, False

    def __call__(self, frame, event, arg):  # noqa: ANN001, ANN204 - sys.settrace protocol
        code = frame.f_code
        if not (code.co_filename.endswith(LIBRARY)
                or (code.co_filename.endswith("gt_fdi/bag/writer.py")
                    and code.co_name in OURS)):
            return None
        if event == "line":
            self.seen += 1
            if self.seen == self.at:
                self.fired = True
                raise Interruption
        return self


def value(data: bytes) -> int:
    return int.from_bytes(data, "little")


def uint_bag(path: Path, compression: str, n: int) -> BagWriter:
    """A writer on ``/n`` (chunks of 4 messages) that has written 0..n-1."""
    writer = BagWriter(path, compression=compression, flush_every_messages=4)
    writer.add_topic("/n", "std_msgs/msg/UInt32", "uint32 data\n")
    for i in range(n):
        writer.write("/n", i.to_bytes(4, "little"), 1_000 + i)
    return writer


def interrupted(at: int, call: Callable[[], object]) -> bool:
    """Run ``call()`` interrupted at the ``at``-th traced line; whether that line was reached."""
    tracer = InterruptAt(at)
    sys.settrace(tracer)
    try:
        call()
    except Interruption:
        pass
    finally:
        sys.settrace(None)
    return tracer.fired


def interrupted_bag(path: Path, at: int, compression: str,
                    after: int) -> tuple[bool, list[int], list[int]]:
    """Write 0..5, then 6, 7 (which completes the second chunk of 4) and 8 under the tracer,
    then ``after`` more messages; close. Returns whether it fired, the values whose ``write``
    returned and the same with the interrupted one in its place."""
    accepted = list(range(6))
    writer = uint_bag(path, compression, 6)
    tracer = InterruptAt(at)
    sys.settrace(tracer)
    try:
        for i in (6, 7, 8):
            writer.write("/n", i.to_bytes(4, "little"), 1_000 + i)
            accepted.append(i)
    except Interruption:
        interrupted = i
    finally:
        sys.settrace(None)
    with_it = [*accepted, interrupted] if tracer.fired else accepted
    for i in range(20, 20 + after):
        writer.write("/n", i.to_bytes(4, "little"), 1_000 + i)
        accepted.append(i)
        with_it.append(i)
    writer.close()
    return tracer.fired, accepted, with_it


@pytest.mark.parametrize(("compression", "after"), [("none", 0), ("zstd", 5)],
                         ids=["close-at-once", "write-on"])
def test_interrupted_write_leaves_a_complete_valid_bag(tmp_path: Path, compression: str,
                                                       after: int) -> None:
    fired_at = 0
    for at in range(1, 2000):
        path = tmp_path / f"at{at}.mcap"
        fired, accepted, with_it = interrupted_bag(path, at, compression, after)
        if not fired:
            break
        fired_at += 1
        with BagReader(path) as reader:  # strict: summary and data must agree
            got = [value(m.data) for m in reader.messages()]
            count = reader.topic("/n").message_count
        assert got in (accepted, with_it), f"interrupted at line {at}"
        assert count == len(got), f"interrupted at line {at}"
        path.unlink()
    assert fired_at > 50  # it landed at each of the many lines a chunk's completion runs


def test_interrupted_close_can_be_repeated(tmp_path: Path) -> None:
    fired_at = 0
    for at in range(1, 2000):
        path = tmp_path / f"close{at}.mcap"
        writer = uint_bag(path, "zstd", 10)
        if not interrupted(at, writer.close):
            break
        fired_at += 1
        writer.close()  # the interrupted close is finished
        with BagReader(path) as reader:
            assert [value(m.data) for m in reader.messages()] == list(range(10)), at
        path.unlink()
    assert fired_at > 50


def test_interrupted_add_topic_can_be_repeated(tmp_path: Path) -> None:
    fired_at = 0
    for at in range(1, 2000):
        path = tmp_path / f"topic{at}.mcap"
        writer = uint_bag(path, "none", 6)
        if not interrupted(at, lambda w=writer: w.add_topic("/s", "std_msgs/msg/String",
                                                             "string data\n")):
            break
        fired_at += 1
        writer.add_topic("/s", "std_msgs/msg/String", "string data\n")
        writer.write("/s", b"\x00\x01\x00\x00\x01\x00\x00\x00\x00", 2_000)
        writer.write("/n", (6).to_bytes(4, "little"), 2_001)
        writer.close()
        with BagReader(path) as reader:
            assert [value(m.data) for m in reader.messages(topics=["/n"])] == list(range(7)), at
            assert reader.topic("/s").type_name == "std_msgs/msg/String", at
            assert reader.topic("/s").message_count == 1, at
        path.unlink()
    assert fired_at > 50


def test_bags_command_rejects_an_unreadable_recording(tmp_path: Path) -> None:
    """``gt-fdi bags`` records a run again when its bag does not read back (it used to stop
    with the reader's error)."""
    from gt_fdi.commands.bags import check_complete

    path = tmp_path / "cut.mcap"
    with BagWriter(path, compression="none", flush_every_messages=2) as writer:
        writer.add_topic("/n", "std_msgs/msg/UInt32", "uint32 data\n")
        for i in range(10):
            writer.write("/n", i.to_bytes(4, "little"), 1_000 + i)
    path.write_bytes(path.read_bytes()[:-40])  # footer gone
    outcome = check_complete(path, 10)
    assert not outcome.ok
    assert outcome.reason.startswith("the bag does not read back: ")
    assert "truncated" in outcome.reason


def test_close_while_two_threads_write(tmp_path: Path) -> None:
    """Writes racing close from other threads: every write that returned is in the bag, every
    later one raises BagWriteError, and the bag reads back strictly."""
    import threading

    from gt_fdi.bag import BagWriteError

    path = tmp_path / "race.mcap"
    writer = BagWriter(path, compression="zstd", flush_every_messages=7)
    accepted: dict[str, list[int]] = {"/a": [], "/b": []}
    refused: dict[str, str] = {}
    for topic in accepted:
        writer.add_topic(topic, "std_msgs/msg/UInt32", "uint32 data\n")
    halfway = threading.Barrier(3)

    def produce(topic: str) -> None:
        for i in range(100_000):
            if i == 500:
                halfway.wait()
            try:
                writer.write(topic, i.to_bytes(4, "little"), 1_000 + i)
            except BagWriteError as exc:
                refused[topic] = str(exc)
                return
            accepted[topic].append(i)

    threads = [threading.Thread(target=produce, args=(t,)) for t in accepted]
    for t in threads:
        t.start()
    halfway.wait()
    writer.close()
    for t in threads:
        t.join()
    assert set(refused) == {"/a", "/b"} and all("closed" in r for r in refused.values())
    with BagReader(path) as reader:
        for topic, values in accepted.items():
            assert [value(m.data) for m in reader.messages(topics=[topic])] == values
            assert reader.topic(topic).message_count == len(values) >= 500
