"""Bags written by gt_fdi.bag read back identically with our reader, rosbags and mcap."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from gt_fdi.bag import BagReader, BagWriter, available_compressions, qos_profile, resolve_definition

SEP = "=" * 80
TIME_MSG = "int32 sec\nuint32 nanosec\n"
HEADER_MSG = "builtin_interfaces/Time stamp\nstring frame_id\n"
STRING_MSG = "string data\n"
RESIDUALS_MSG = (
    "# Residuals r = y - y_hat, order qoc, toc, pocc, pccb\n"
    "std_msgs/Header header\n"
    "uint64 sample  # index since the start of the run\n"
    "float64[4] residual\nfloat64[4] lower\nfloat64[4] upper\nbool[4] alarm\n"
    "bool fault_detected\nbool ready\n"
)
TOPICS = {
    "/chatter": "std_msgs/msg/String",
    "fdi/residuals": "gt_fdi_msgs/msg/Residuals",
    "/stamp": "std_msgs/msg/Header",
}


@pytest.fixture(scope="module")
def prefix(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("prefix")
    for name, text in {
        "builtin_interfaces/Time": TIME_MSG,
        "std_msgs/Header": HEADER_MSG,
        "std_msgs/String": STRING_MSG,
        "gt_fdi_msgs/Residuals": RESIDUALS_MSG,
    }.items():
        pkg, typ = name.split("/")
        path = root / "share" / pkg / "msg" / f"{typ}.msg"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


@pytest.fixture(scope="module")
def typestore():  # noqa: ANN201 - rosbags Typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(RESIDUALS_MSG, "gt_fdi_msgs/msg/Residuals"))
    return store


def make_messages(typestore, n: int = 120) -> list[tuple[str, bytes, int, int]]:  # noqa: ANN001
    """(topic, cdr, log_time_ns, publish_time_ns), interleaved topics, 12.5 Hz."""
    t = typestore.types
    out = []
    t0 = 1_700_000_000_000_000_000
    for k in range(n):
        log = t0 + k * 80_000_000
        stamp = t["builtin_interfaces/msg/Time"](sec=log // 10**9, nanosec=log % 10**9)
        header = t["std_msgs/msg/Header"](stamp=stamp, frame_id="gt")
        res = t["gt_fdi_msgs/msg/Residuals"](
            header=header, sample=k,
            residual=np.array([0.1 * k, -1.0, 2.5, 1e-9]),
            lower=np.full(4, -2.0), upper=np.full(4, 2.0),
            alarm=np.array([k % 2 == 0, False, True, k % 3 == 0]),
            fault_detected=k > 100, ready=k >= 5,
        )
        out.append(("fdi/residuals", typestore.serialize_cdr(res, "gt_fdi_msgs/msg/Residuals"),
                    log, log - 1000))
        if k % 3 == 0:
            s = t["std_msgs/msg/String"](data=f"sample {k} \u00b0C")
            out.append(("/chatter", typestore.serialize_cdr(s, "std_msgs/msg/String"), log + 1,
                        log + 1))
        if k % 4 == 0:
            out.append(("/stamp", typestore.serialize_cdr(header, "std_msgs/msg/Header"),
                        log + 2, log))
    return out


def write_bag(path: Path, prefix: Path, messages, **kwargs) -> BagWriter:  # noqa: ANN001
    with BagWriter(path, **kwargs) as writer:
        for topic, type_name in TOPICS.items():
            writer.add_topic(topic, type_name, resolve_definition(type_name, [prefix]),
                             qos_profile(depth=50) if topic == "fdi/residuals" else None)
        for topic, data, log, pub in messages:
            writer.write(topic, data, log, pub)
    return writer


@pytest.mark.parametrize("compression", available_compressions())
def test_round_trip_with_our_reader_and_mcap(
    tmp_path: Path, prefix: Path, typestore, compression: str  # noqa: ANN001
) -> None:
    messages = make_messages(typestore)
    path = tmp_path / "run.mcap"
    write_bag(path, prefix, messages, compression=compression, chunk_size=4096)

    with BagReader(path) as reader:
        assert reader.profile == "ros2"
        got = [(m.topic, m.data, m.log_time_ns, m.publish_time_ns) for m in reader.messages()]
        assert got == messages  # already in log-time order
        counts = {t.name: t.message_count for t in reader.topics}
        assert counts == {"fdi/residuals": 120, "/chatter": 40, "/stamp": 30}
        assert {t.name: t.type_name for t in reader.topics} == TOPICS
        residuals = reader.topic("fdi/residuals")
        assert residuals.definition.startswith(RESIDUALS_MSG + f"\n{SEP}\nMSG: std_msgs/Header\n")
        assert residuals.qos_profiles[0]["depth"] == 50
        seqs = [m.sequence for m in reader.messages(topics=["/stamp"])]
        assert seqs == list(range(30))

    # Independent reader: the mcap package, decoding CDR from the schema text alone.
    with path.open("rb") as f:
        mreader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = mreader.get_header()
        summary = mreader.get_summary()
        assert header.profile == "ros2"
        assert summary.statistics.message_count == len(messages)
        assert summary.statistics.chunk_count == len(summary.chunk_indexes) > 1
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for channel in summary.channels.values():
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert isinstance(qos, list)
        assert "rosbag2" in {i.name for i in summary.metadata_indexes}
        decoded = list(mreader.iter_decoded_messages(log_time_order=True))
    assert [(c.topic, m.data, m.log_time, m.publish_time) for _, c, m, _ in decoded] == messages
    res = [d for _, c, _, d in decoded if c.topic == "fdi/residuals"]
    assert res[7].sample == 7 and list(res[7].residual) == pytest.approx([0.7, -1.0, 2.5, 1e-9])
    assert list(res[6].alarm) == [True, False, True, True] and res[6].ready is True
    assert res[0].header.frame_id == "gt"


def test_rosbag2_directory_reads_with_rosbags(tmp_path: Path, prefix: Path, typestore) -> None:  # noqa: ANN001
    messages = make_messages(typestore, 60)
    bag = tmp_path / "fault_run"
    writer = write_bag(bag, prefix, messages, rosbag2_dir=True, flush_every_messages=16)
    assert writer.path == bag / "fault_run_0.mcap"

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["fault_run_0.mcap"]
    assert meta["message_count"] == len(messages)
    assert meta["starting_time"]["nanoseconds_since_epoch"] == messages[0][2]
    assert meta["duration"]["nanoseconds"] == messages[-1][2] - messages[0][2]
    topic_meta = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert topic_meta["fdi/residuals"]["message_count"] == 60
    assert topic_meta["fdi/residuals"]["topic_metadata"]["offered_qos_profiles"][0][
        "reliability"] == "reliable"

    # rosbags knows nothing about gt_fdi_msgs: it must build the type from our schema text.
    with AnyReader([bag]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        got = []
        for conn, stamp, raw in reader.messages():
            got.append((conn.topic, bytes(raw), stamp))
            if conn.topic == "fdi/residuals":
                msg = reader.deserialize(raw, conn.msgtype)
                assert msg.sample == (stamp - messages[0][2]) // 80_000_000
    assert got == [(t, d, log) for t, d, log, _ in messages]
    assert [m.data for m in BagReader(bag).messages()] == [d for _, d, _, _ in messages]


def test_filters_and_out_of_order_chunks_match_mcap(tmp_path: Path) -> None:
    path = tmp_path / "jitter.mcap"
    with BagWriter(path, compression="none", flush_every_messages=10) as writer:
        writer.add_topic("/a", "std_msgs/msg/String", STRING_MSG)
        writer.add_topic("/b", "std_msgs/msg/String", STRING_MSG)
        # Second chunk overlaps the first in time; equal stamps across topics.
        stamps = [*range(0, 100, 10), *range(5, 105, 10), *range(50, 60)]
        for i, t in enumerate(stamps):
            writer.write("/a" if i % 2 else "/b", i.to_bytes(4, "little"), t)
    with BagReader(path) as reader:
        ours = [(m.topic, m.data, m.log_time_ns) for m in reader.messages()]
        assert [t for _, _, t in ours] == sorted(stamps)
        window = [m.log_time_ns for m in reader.messages(start_ns=50, end_ns=60)]
        assert window == sorted(t for t in stamps if 50 <= t < 60)
        only_a = [m.topic for m in reader.messages(topics=["/a"])]
        assert only_a == ["/a"] * 15
        with pytest.raises(ValueError, match="/nope"):
            list(reader.messages(topics=["/nope"]))
    with path.open("rb") as f:
        theirs = [(c.topic, m.data, m.log_time)
                  for _, c, m in make_reader(f).iter_messages(log_time_order=True)]
    assert ours == theirs


def test_reads_rosbag2_style_file_from_another_writer(tmp_path: Path) -> None:
    """As rosbag2's plugin writes by default: no chunk CRC, no compression, schema and
    channel records inside chunks, no project metadata."""
    path = tmp_path / "foreign.mcap"
    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.NONE, enable_crcs=False, chunk_size=200)
        w.start(profile="ros2", library="libmcap 1.4.0")
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", STRING_MSG.encode())
        cid = w.register_channel("/talk", "cdr", sid, {"offered_qos_profiles": "- history: 1"})
        for i in range(50):
            w.add_message(cid, 100 + i, b"\x00\x01\x00\x00" + i.to_bytes(4, "little"), 99 + i, i)
        w.finish()
    with BagReader(path) as reader:
        (topic,) = reader.topics
        assert (topic.name, topic.type_name) == ("/talk", "std_msgs/msg/String")
        assert topic.message_count == 50
        got = list(reader.messages())
    assert [int.from_bytes(m.data[4:], "little") for m in got] == list(range(50))
    assert [(m.log_time_ns, m.publish_time_ns, m.sequence) for m in got[:2]] == [
        (100, 99, 0), (101, 100, 1)]


def test_split_bag_directory_is_merged_in_time_order(tmp_path: Path) -> None:
    bag = tmp_path / "split"
    bag.mkdir()
    for part, stamps in enumerate([[1, 3, 5], [2, 4, 6]]):
        with BagWriter(bag / f"split_{part}.mcap") as writer:
            writer.add_topic("/x", "std_msgs/msg/String", STRING_MSG)
            for t in stamps:
                writer.write("/x", bytes([t]), t)
    with BagReader(bag) as reader:
        assert reader.topic("/x").message_count == 6
        assert [m.data[0] for m in reader.messages()] == [1, 2, 3, 4, 5, 6]
        assert reader.time_range_ns() == (1, 6)


def test_writer_rejects_misuse(tmp_path: Path) -> None:
    path = tmp_path / "a.mcap"
    with BagWriter(path) as writer:
        assert writer.add_topic("/x", "std_msgs/msg/String", STRING_MSG) == 1
        assert writer.add_topic("/x", "std_msgs/String", STRING_MSG) == 1  # same topic again
        with pytest.raises(ValueError, match="already added with type"):
            writer.add_topic("/x", "std_msgs/msg/Header", HEADER_MSG)
        with pytest.raises(ValueError, match="another definition"):
            writer.add_topic("/y", "std_msgs/msg/String", "string other\n")
        with pytest.raises(ValueError, match="unknown topic"):
            writer.write("/z", b"", 0)
        with pytest.raises(ValueError, match="log_time_ns"):
            writer.write("/x", b"", -1)
    writer.close()  # idempotent
    assert [t.name for t in BagReader(path).topics] == ["/x"]
