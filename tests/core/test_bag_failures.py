"""Damaged, foreign and unwritable bags: clear errors, and partial recovery of what is intact."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

import gt_fdi
from gt_fdi.bag import BagReader, BagReadError, BagWriteError, BagWriter

SRC = str(Path(gt_fdi.__file__).resolve().parents[1])
UINT32_MSG = "uint32 data\n"


def payload(i: int) -> bytes:
    return b"\x00\x01\x00\x00" + i.to_bytes(4, "little")


def index_of(data: bytes) -> int:
    return int.from_bytes(data[4:8], "little")


def small_bag(path: Path, n: int = 100, compression: str = "none", every: int = 10) -> Path:
    with BagWriter(path, compression=compression, flush_every_messages=every) as writer:
        writer.add_topic("/n", "std_msgs/msg/UInt32", UINT32_MSG)
        for i in range(n):
            writer.write("/n", payload(i), 1_000 + i)
    return path


def chunk_offsets(path: Path) -> list[tuple[int, int]]:
    """(start offset, length) of each chunk record, from the independent mcap reader."""
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    return [(c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes]


def flip(path: Path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


# ------------------------------------------------------------------ damaged files


def test_truncated_file_strict_error_and_partial_prefix(tmp_path: Path) -> None:
    path = small_bag(tmp_path / "cut.mcap")
    cut_at = chunk_offsets(path)[6][0] + 20  # inside the 7th chunk
    path.write_bytes(path.read_bytes()[:cut_at])
    with pytest.raises(BagReadError) as info:
        BagReader(path)
    message = str(info.value)
    assert str(path) in message and "truncated" in message
    assert f"byte {cut_at - 20}" in message  # the chunk record that runs past the end
    assert "60 intact message(s)" in message
    with BagReader(path, allow_partial=True) as reader:
        assert [index_of(m.data) for m in reader.messages()] == list(range(60))
        assert reader.topic("/n").message_count == 60
        assert any("truncated" in p.reason for p in reader.problems)


def test_corrupt_chunk_crc_is_detected_and_skipped(tmp_path: Path) -> None:
    path = small_bag(tmp_path / "crc.mcap")
    start, length = chunk_offsets(path)[2]
    flip(path, start + length - 3)  # a byte of message data inside the 3rd chunk
    with pytest.raises(BagReadError) as info:
        BagReader(path)
    message = str(info.value)
    assert f"at byte {start}" in message and "CRC mismatch" in message and "corrupt" in message
    with BagReader(path, allow_partial=True) as reader:
        got = [index_of(m.data) for m in reader.messages()]
        (problem,) = reader.problems
    assert got == [i for i in range(100) if not 20 <= i < 30]
    assert problem.offset == start and "CRC" in problem.reason


def test_corrupt_compressed_chunk(tmp_path: Path) -> None:
    pytest.importorskip("zstandard")
    path = small_bag(tmp_path / "z.mcap", compression="zstd")
    start, length = chunk_offsets(path)[0]
    flip(path, start + length - 6)
    with pytest.raises(BagReadError, match=rf"at byte {start}: malformed Chunk record"):
        BagReader(path)
    with BagReader(path, allow_partial=True) as reader:
        assert [index_of(m.data) for m in reader.messages()] == list(range(10, 100))


def test_corrupt_summary_is_reported(tmp_path: Path) -> None:
    path = small_bag(tmp_path / "sum.mcap")
    with path.open("rb") as f:
        f.seek(-8 - 29 + 9, os.SEEK_END)
        summary_start = int.from_bytes(f.read(8), "little")
    flip(path, summary_start + 12)
    with pytest.raises(BagReadError, match="summary CRC mismatch"):
        BagReader(path)
    # The data section is intact, so a partial read still has everything.
    with BagReader(path, allow_partial=True) as reader:
        assert len(list(reader.messages())) == 100


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"", "the file is empty"),
        (b"rosbag2 sqlite3 or anything else", "not an MCAP file"),
    ],
)
def test_not_mcap(tmp_path: Path, content: bytes, expected: str) -> None:
    path = tmp_path / "x.mcap"
    path.write_bytes(content)
    for partial in (False, True):
        with pytest.raises(BagReadError, match=expected) as info:
            BagReader(path, allow_partial=partial)
        assert str(path) in str(info.value)
    with pytest.raises(BagReadError, match="no such bag"):
        BagReader(tmp_path / "absent.mcap")


def foreign_file(path: Path, schema_id: int | None, encoding: str = "cdr",
                 schema_encoding: str = "ros2msg") -> Path:
    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start(profile="ros2")
        sid = w.register_schema("std_msgs/msg/UInt32", schema_encoding, UINT32_MSG.encode())
        good = w.register_channel("/good", "cdr", sid)
        bad = w.register_channel("/bad", encoding, sid if schema_id is None else schema_id)
        for i in range(5):
            w.add_message(good, i, payload(i), i)
            w.add_message(bad, i, payload(i), i)
        w.finish()
    return path


@pytest.mark.parametrize(
    ("schema_id", "encoding", "schema_encoding", "expected"),
    [
        (7, "cdr", "ros2msg", "refers to schema id 7, which is not in the file"),
        (0, "cdr", "ros2msg", "no schema"),
        (None, "json", "ros2msg", "message encoding is 'json', expected 'cdr'"),
        (None, "cdr", "jsonschema", "has encoding 'jsonschema', expected 'ros2msg'"),
    ],
)
def test_unusable_channels(tmp_path: Path, schema_id, encoding, schema_encoding,  # noqa: ANN001
                           expected: str) -> None:
    path = foreign_file(tmp_path / "f.mcap", schema_id, encoding, schema_encoding)
    with pytest.raises(BagReadError) as info:
        BagReader(path)
    message = str(info.value)
    assert expected in message and str(path) in message
    if schema_encoding != "ros2msg":
        assert "'/good'" in message  # both channels share the unusable schema
        return
    assert "'/bad'" in message
    with BagReader(path, allow_partial=True) as reader:
        assert [t.name for t in reader.topics] == ["/good"]
        assert {m.topic for m in reader.messages()} == {"/good"}
        assert [p.topic for p in reader.problems] == ["/bad"]


# ------------------------------------------------------------------ crashes and write errors

KILL_CHILD = textwrap.dedent(
    """
    import sys, time
    from gt_fdi.bag import BagWriter
    w = BagWriter(sys.argv[1], compression="zstd", flush_every_messages=50,
                  flush_interval_s=None, chunk_size=1 << 30)
    w.add_topic("/n", "std_msgs/msg/UInt32", "uint32 data\\n")
    i, told, stop = 0, False, time.monotonic() + 60
    while time.monotonic() < stop:
        w.write("/n", b"\\x00\\x01\\x00\\x00" + i.to_bytes(4, "little") + bytes(200), 10**9 + i)
        i += 1
        if not told and w.flushed_message_count >= 1000:
            print(w.flushed_message_count, flush=True)
            told = True
    """
)


def test_sigkill_mid_write_leaves_all_complete_chunks(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    env = {**os.environ, "PYTHONPATH": SRC}
    proc = subprocess.Popen([sys.executable, "-c", KILL_CHILD, str(path)], env=env,
                            stdout=subprocess.PIPE, text=True, start_new_session=True)
    try:
        flushed_before = int(proc.stdout.readline())
        time.sleep(0.05)  # keep writing for a while, then kill at an arbitrary point
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    with pytest.raises(BagReadError, match="truncated"):
        BagReader(path)
    with BagReader(path, allow_partial=True) as reader:
        got = [index_of(m.data) for m in reader.messages()]
    assert len(got) >= flushed_before and len(got) % 50 == 0  # whole chunks only
    assert got == list(range(len(got)))


CHANGED_CHILD = textwrap.dedent(
    """
    import json, os, sys
    from gt_fdi.bag import BagReader, BagReadError
    path, how = sys.argv[1], sys.argv[2]
    out = {"read": 0}
    with BagReader(path) as reader:
        try:
            for m in reader.messages():
                out["read"] += 1
                if out["read"] == 120:  # a later chunk's bytes change under the reader
                    size = os.path.getsize(path)
                    if how == "truncate":  # to its first page: the next chunk is past it
                        os.truncate(path, 4096)
                    else:
                        with open(path, "r+b") as f:
                            f.seek(size // 2)
                            f.write(bytes(range(256)) * 8)
        except BagReadError as err:
            out["error"] = str(err)
    print(json.dumps(out))
    """
)


@pytest.mark.parametrize("how", ["truncate", "overwrite"])
def test_a_bag_changed_while_it_is_read_raises_instead_of_killing_the_process(
        tmp_path: Path, how: str) -> None:
    # run in a child: reading a memory-mapped page past a file's new end is SIGBUS, which
    # would take pytest down with it
    path = small_bag(tmp_path / "changing.mcap", n=2000, every=50)
    env = {**os.environ, "PYTHONPATH": SRC}
    proc = subprocess.run([sys.executable, "-c", CHANGED_CHILD, str(path), how], env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    out = json.loads(proc.stdout)
    assert 120 <= out["read"] < 2000
    assert out["error"].startswith(f"{path}: the file changed after it was opened: the chunk "
                                   "at offset ")
    assert out["error"].endswith("(cut short)") == (how == "truncate")


DISK_FULL_CHILD = textwrap.dedent(
    """
    import json, resource, signal, sys
    from gt_fdi.bag import BagWriter, BagWriteError
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # get EFBIG instead of being killed
    w = BagWriter(sys.argv[1], compression="none", chunk_size=4096, flush_interval_s=None)
    w.add_topic("/n", "std_msgs/msg/UInt32", "uint32 data\\n")
    resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), int(sys.argv[2])))
    out = {}
    try:
        for i in range(100000):
            w.write("/n", b"\\x00\\x01\\x00\\x00" + i.to_bytes(4, "little") + bytes(200), i)
    except BagWriteError as err:
        out["error"], out["flushed"] = str(err), w.flushed_message_count
        try:
            w.write("/n", b"", 0)
        except BagWriteError as again:
            out["again"] = str(again)
        w.close()
    print(json.dumps(out))
    """
)


@pytest.mark.parametrize("limit", [46_800, 50_000])  # two cut points
def test_disk_full_raises_and_keeps_a_readable_file(tmp_path: Path, limit: int) -> None:
    path = tmp_path / "full.mcap"
    env = {**os.environ, "PYTHONPATH": SRC}
    done = subprocess.run([sys.executable, "-c", DISK_FULL_CHILD, str(path), str(limit)],
                          env=env, capture_output=True, text=True, timeout=60, check=True)
    out = json.loads(done.stdout)
    assert str(path) in out["error"] and "write failed" in out["error"]
    assert os.strerror(27) in out["error"]  # EFBIG: "File too large"
    assert "failed earlier" in out["again"]
    assert path.stat().st_size <= limit
    flushed = out["flushed"]
    assert flushed > 0
    assert "allow_partial=True" in out["error"]
    with BagReader(path, allow_partial=True) as reader:
        got = [index_of(m.data) for m in reader.messages()]
        problems = [p.reason for p in reader.problems]
    assert got == list(range(flushed))
    # nothing but the missing footer: no half-written record left behind
    assert problems == [p for p in problems if "without a footer" in p] and problems


def test_unwritable_paths_raise_bag_write_error(tmp_path: Path) -> None:
    blocker = tmp_path / "plain_file"
    blocker.write_text("x")
    with pytest.raises(BagWriteError, match="cannot create bag file") as info:
        BagWriter(blocker / "run.mcap")
    assert str(blocker / "run.mcap") in str(info.value)
    with pytest.raises(BagWriteError, match="cannot create bag file"):
        BagWriter(tmp_path / "no" / "such" / "dir" / "run.mcap")
    with pytest.raises(BagWriteError, match="cannot create bag directory"):
        BagWriter(blocker / "bagdir", rosbag2_dir=True)
    existing = small_bag(tmp_path / "old.mcap")
    before = existing.read_bytes()
    with pytest.raises(BagWriteError, match="file exists"):
        BagWriter(existing)
    assert existing.read_bytes() == before  # not clobbered
    writer = BagWriter(tmp_path / "closed.mcap")
    writer.close()
    with pytest.raises(BagWriteError, match="closed"):
        writer.add_topic("/n", "std_msgs/msg/UInt32", UINT32_MSG)


def test_time_based_flush_makes_data_durable_without_close(tmp_path: Path) -> None:
    path = tmp_path / "live.mcap"
    writer = BagWriter(path, flush_interval_s=0.0)  # every write completes a chunk
    writer.add_topic("/n", "std_msgs/msg/UInt32", UINT32_MSG)
    for i in range(3):
        writer.write("/n", payload(i), i)
    assert writer.flushed_message_count == 3
    with BagReader(path, allow_partial=True) as reader:  # read while still open
        assert [index_of(m.data) for m in reader.messages()] == [0, 1, 2]
    writer.close()
    assert BagReader(path).message_count == 3


def _split_dir(root: Path, types: tuple[str, str] = ("std_msgs/msg/UInt32",) * 2) -> Path:
    """A rosbag2-style directory of two files without metadata.yaml, one topic ``/n``."""
    bag = root / "split"
    bag.mkdir()
    for part, type_name in enumerate(types):
        with BagWriter(bag / f"split_{part}.mcap") as writer:
            writer.add_topic("/n", type_name, UINT32_MSG)
            writer.write("/n", payload(part), 1_000 + part)
    return bag


def _metadata(bag: Path, **info) -> None:
    import yaml

    base = {"storage_identifier": "mcap", "relative_file_paths": ["split_0.mcap"]}
    (bag / "metadata.yaml").write_text(yaml.safe_dump(
        {"rosbag2_bagfile_information": {**base, **info}}))


def test_bag_directory_errors_name_the_file_and_the_reason(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(BagReadError, match="holds no metadata.yaml and no .mcap file"):
        BagReader(empty)
    bag = _split_dir(tmp_path)
    meta = bag / "metadata.yaml"
    _metadata(bag, storage_identifier="sqlite3")
    with pytest.raises(BagReadError, match=rf"{meta}: storage 'sqlite3' is not supported"):
        BagReader(bag)
    _metadata(bag, compression_mode="FILE")
    with pytest.raises(BagReadError, match="rosbag2 'FILE' compression is not supported"):
        BagReader(bag)
    meta.write_text("rosbag2_bagfile_information: {storage_identifier: mcap}\n")
    with pytest.raises(BagReadError, match=rf"{meta}: not a readable rosbag2 metadata file"):
        BagReader(bag)
    _metadata(bag, relative_file_paths=["split_0.mcap", "split_9.mcap"])
    with pytest.raises(BagReadError, match="split_9.mcap: listed in metadata.yaml but missing"):
        BagReader(bag)
    with BagReader(bag, allow_partial=True) as reader:  # the listed file that is there
        assert reader.message_count == 1
        assert [str(p) for p in reader.problems] == [
            f"{bag / 'split_9.mcap'}: listed in metadata.yaml but missing"]


def test_a_topic_with_two_types_across_the_files_is_refused_and_released(
        tmp_path: Path) -> None:
    bag = _split_dir(tmp_path, ("std_msgs/msg/UInt32", "std_msgs/msg/Int32"))
    open_before = len(os.listdir("/proc/self/fd"))
    with pytest.raises(BagReadError, match=r"split_1.mcap: topic '/n' has type "
                                           r"std_msgs/msg/Int32 here but std_msgs/msg/UInt32"
                       ) as refused:
        BagReader(bag)
    # both files closed, even while the error (and the reader in its traceback) is held
    assert refused.value and len(os.listdir("/proc/self/fd")) == open_before
