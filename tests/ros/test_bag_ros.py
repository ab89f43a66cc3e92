"""The record and replay tools on a live graph: round trip read back by rosbags, a killed
recorder, replay into subscribers (order, /clock, selection, remapping), refusal of bad bags,
and write errors. Nodes run in the test's own context and namespace; processes are stopped by
process group (fixtures in tests/conftest.py)."""

from __future__ import annotations

import os
import resource
import signal
import sys
import time
import uuid
from pathlib import Path

import pytest

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from msg_samples import samples  # noqa: E402

pytestmark = pytest.mark.ros

DATA = ("gt/measurements", "gt/fault_truth", "fdi/residuals", "fdi/fault")


# ---------------------------------------------------------------------- helpers

def plain(obj):
    """A message (rclpy or rosbags) as nested dicts/lists of plain values, for comparison."""
    import dataclasses

    if hasattr(obj, "get_fields_and_field_types"):
        return {k: plain(getattr(obj, k)) for k in obj.get_fields_and_field_types()}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.name.startswith("__") and not f.name.isupper()}  # no constants
    if isinstance(obj, bytes | bytearray):
        return obj[0] if len(obj) == 1 else list(obj)
    if isinstance(obj, str | bool | int | float):
        return obj
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return plain(obj.tolist())
    if hasattr(obj, "__iter__"):
        return [plain(x) for x in obj]
    return obj


def sequence(rounds: int, marker: str) -> list[tuple[str, object]]:
    """``rounds`` rounds of one message per contract topic (+ /diagnostics), all distinct."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    out = []
    for k in range(rounds):
        m, t, r, f = samples()
        for msg in (m, t, r, f):
            msg.sample = 1000 + k
            msg.header.stamp.sec, msg.header.stamp.nanosec = 50 + k, 1000 * k
        m.toc += 0.5 * k
        r.residual[2] = -1.5 * k
        f.output[0] = k / rounds
        d = DiagnosticArray(status=[DiagnosticStatus(
            level=DiagnosticStatus.WARN, name=marker, message=f"round {k}",
            hardware_id="test", values=[KeyValue(key="k", value=str(k))])])
        d.header.stamp.sec = 50 + k
        out += [(DATA[0], m), (DATA[1], t), (DATA[2], r), (DATA[3], f), ("/diagnostics", d)]
    return out


def record_in_process(ros, bag: Path, rounds: int = 12, directory: bool = False,
                      compression: str = "zstd"):
    """Run RecorderNode in the test executor while a test node publishes ``sequence``; return
    the recorder and the published (absolute topic, message) list."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.parameter import Parameter

    from gt_fdi_ros.record import RecorderNode
    from gt_fdi_ros.topics import DATA_QOS

    marker = "test_" + uuid.uuid4().hex[:8]
    seq = sequence(rounds, marker)
    pub_node = ros.node("talker")
    pubs = {name: pub_node.create_publisher(type(msg), name, DATA_QOS) for name, msg in seq[:4]}
    pubs["/diagnostics"] = pub_node.create_publisher(DiagnosticArray, "/diagnostics", 50)
    rec = ros.add(RecorderNode(context=ros.context, namespace=ros.ns, parameter_overrides=[
        Parameter("output", value=str(bag)), Parameter("directory", value=directory),
        Parameter("compression", value=compression), Parameter("flush_interval", value=0.2),
        Parameter("discovery_interval", value=0.1)]))
    assert ros.spin_until(lambda: len(rec.subs) == 5 and all(
        p.get_subscription_count() >= 1 for p in pubs.values()), timeout=20.0), rec.subs
    for name, msg in seq:
        pubs[name].publish(msg)
        if name == "/diagnostics":
            ros.spin_for(0.02)
    absolute = [(n if n.startswith("/") else f"{ros.ns}/{n}", msg) for n, msg in seq]
    # ... and until the recorder's own ~1 Hz /diagnostics status is in the bag too.
    assert ros.spin_until(lambda: all(rec.counts.get(f"{ros.ns}/{n}") == rounds for n in DATA)
                          and rec.counts["/diagnostics"] > rounds, timeout=10.0), rec.counts
    ros.spin_for(0.2)
    rec.close()
    return rec, absolute, marker


def by_topic(items, marker):
    """(topic, message) pairs -> {topic: [plain message]}, keeping only our diagnostics."""
    out: dict[str, list] = {}
    for topic, msg in items:
        if topic == "/diagnostics" and msg.status[0].name != marker:
            continue
        out.setdefault(topic, []).append(plain(msg))
    return out


def executable(name: str) -> Path:
    from gt_fdi import ament

    return ament.resolve_executable("gt_fdi_ros", name)


def run_to_end(ros, p, timeout: float = 60.0) -> tuple[int, str]:
    """Spin while process ``p`` runs; return its exit status and stderr."""
    assert ros.spin_until(lambda: p.poll() is not None, timeout=timeout), "process hung"
    ros.spin_for(0.3)
    return p.returncode, p.stderr.read()


def listen(ros, node, topics_types, got):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE)  # what the lossless rule needs
    for topic, cls in topics_types.items():
        node.create_subscription(cls, topic, lambda m, t=topic: got.append((t, m)), qos)


# ---------------------------------------------------------------------- (a) round trip

def test_recorded_bag_reads_back_with_rosbags(ros, tmp_path):
    from rosbags.highlevel import AnyReader

    from gt_fdi.bag import BagReader

    bag = tmp_path / "roundtrip"
    t0 = time.time_ns()
    rec, published, marker = record_in_process(ros, bag, directory=True)
    t1 = time.time_ns()
    assert (bag / "metadata.yaml").is_file() and (bag / "roundtrip_0.mcap").is_file()

    got, stamps, own_status = [], [], []
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            got.append((conn.topic, msg))
            stamps.append(stamp)
            if conn.topic == "/diagnostics" and msg.status[0].name.endswith("/record"):
                own_status.append(msg.status[0])
    assert types[f"{ros.ns}/gt/measurements"] == "gt_fdi_msgs/msg/GasTurbineMeasurement"
    assert types["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert by_topic(got, marker) == by_topic(published, marker)  # every message, in order
    assert stamps == sorted(stamps) and t0 <= stamps[0] and stamps[-1] <= t1
    # The recorder's own /diagnostics (recorded too) counts the messages per topic.
    assert own_status and any(kv.key == f"messages {ros.ns}/gt/measurements"
                              for kv in own_status[-1].values)
    with BagReader(bag) as ours:  # offered QoS of the publishers is in the channel metadata
        qos = ours.topic(f"{ros.ns}/fdi/residuals").qos_profiles
        assert qos and qos[0]["reliability"] == "reliable" and qos[0]["durability"] == "volatile"


# ---------------------------------------------------------------------- (b) SIGKILL

def test_killed_recorder_leaves_bag_readable_to_last_flush(ros, procs, tmp_path):
    from gt_fdi_msgs.msg import GasTurbineMeasurement
    from rclpy.serialization import deserialize_message

    from gt_fdi.bag import BagReader, BagReadError
    from gt_fdi_ros.topics import DATA_QOS

    bag = tmp_path / "killed.mcap"
    p = procs.start([executable("record"), "--ros-args", "-r", f"__ns:={ros.ns}",
                     "-p", f"output:={bag}", "-p", "flush_interval:=0.5",
                     "-p", 'topics:=["gt/measurements"]', "-p", "discovery_interval:=0.1"])
    node = ros.node("talker")
    pub = node.create_publisher(GasTurbineMeasurement, "gt/measurements", DATA_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() >= 1 or p.poll() is not None,
                          timeout=30.0) and p.poll() is None, p.stderr.read()
    sent = 0
    for _ in range(60):  # phase 1, then > 2 flush intervals of silence: must all be on disk
        pub.publish(GasTurbineMeasurement(sample=sent))
        sent += 1
        ros.spin_for(0.02)
    before_quiet = sent
    ros.spin_for(1.5)
    deadline = time.monotonic() + 1.2  # phase 2: publish right up to the kill
    while time.monotonic() < deadline:
        pub.publish(GasTurbineMeasurement(sample=sent))
        sent += 1
        ros.spin_for(0.01)
    assert p.poll() is None
    procs.stop(p, signal.SIGKILL)

    with pytest.raises(BagReadError, match="truncated"):
        BagReader(bag)
    with BagReader(bag, allow_partial=True) as r:
        samples_read = [deserialize_message(m.data, GasTurbineMeasurement).sample
                        for m in r.messages()]
    assert samples_read == list(range(len(samples_read)))  # a gap-free prefix, in order
    assert before_quiet <= len(samples_read) <= sent


# ---------------------------------------------------------------------- (c) replay

def _types():
    from diagnostic_msgs.msg import DiagnosticArray
    from gt_fdi_msgs.msg import FaultIsolation, FaultTruth, GasTurbineMeasurement, Residuals

    return dict(zip(DATA, (GasTurbineMeasurement, FaultTruth, Residuals, FaultIsolation),
                    strict=True)) | {"/diagnostics": DiagnosticArray}


def test_replay_republishes_in_order_with_clock(ros, procs, tmp_path):
    from rosgraph_msgs.msg import Clock

    from gt_fdi.bag import BagReader

    bag = tmp_path / "run.mcap"
    _, published, marker = record_in_process(ros, bag)
    with BagReader(bag) as r:
        log_times = sorted(m.log_time_ns for m in r.messages())
    node = ros.node("listener")
    got, clocks = [], []
    listen(ros, node, {(t if t.startswith("/") else f"{ros.ns}/{t}"): c
                       for t, c in _types().items()}, got)
    node.create_subscription(Clock, "/clock",
                             lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec), 1000)
    p = procs.start([executable("replay"), "--ros-args", "-p", f"bag:={bag}",
                     "-p", "rate:=4.0", "-p", "wait_for_subscribers:=1"])
    rc, err = run_to_end(ros, p)
    assert rc == 0, err
    assert by_topic(got, marker) == by_topic(published, marker)
    assert clocks, "no /clock received"
    assert clocks == sorted(set(clocks)) and set(clocks) <= set(log_times)
    assert clocks[-1] == log_times[-1]


def test_replay_lossless_selection_and_remap(ros, procs, tmp_path):
    from rosgraph_msgs.msg import Clock

    bag = tmp_path / "run.mcap"
    _, published, marker = record_in_process(ros, bag, rounds=40, compression="lz4")
    node = ros.node("listener")
    types = _types()
    got, clocks = [], []
    listen(ros, node, {f"{ros.ns}/{t}": types[t] for t in DATA}, got)
    listen(ros, node, {f"{ros.ns}/replayed/measurements": types[DATA[0]]}, got)
    node.create_subscription(Clock, "/clock", clocks.append, 10)
    meas, resid = f"{ros.ns}/gt/measurements", f"{ros.ns}/fdi/residuals"
    p = procs.start([executable("replay"), "--ros-args", "-r", f"__ns:={ros.ns}",
                     "-p", f"bag:={bag}", "-p", "rate:=0.0", "-p", "clock:=false",
                     "-p", f'topics:=["{meas}", "{resid}"]',
                     "-p", f'remap:=["{meas}:=replayed/measurements"]'])
    rc, err = run_to_end(ros, p)
    assert rc == 0, err
    want = by_topic(published, marker)
    assert by_topic(got, marker) == {f"{ros.ns}/replayed/measurements": want[meas],
                                     resid: want[resid]}
    assert clocks == []


def test_replay_failing_mid_bag_reports_the_error_before_it_exits(ros, monkeypatch):
    """A read error after playback has started: the replay (as the executable, which shuts its
    context down at the end) publishes its ERROR status and waits for it to be acknowledged
    before it exits, so the status is not lost with the process."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from gt_fdi_msgs.msg import GasTurbineMeasurement
    from rclpy.parameter import Parameter

    from gt_fdi.bag import BagReader
    from gt_fdi.paths import project_root
    from gt_fdi_ros.replay import ReplayNode

    bag = project_root() / "bags" / "fault_free.mcap"
    with BagReader(bag) as r:
        (meas,) = [t.name for t in r.topics if t.name.endswith("/gt/measurements")]
    real = BagReader.messages

    def failing(self, *args, **kwargs):
        for i, m in enumerate(real(self, *args, **kwargs)):
            if i == 20:
                raise OSError("simulated read error")
            yield m

    monkeypatch.setattr(BagReader, "messages", failing)
    listener = ros.node("listener")
    statuses, got = [], []
    listener.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: statuses.extend(m.status), 50)
    # playback starts once the one replayed topic has this subscriber: the two are matched
    listener.create_subscription(GasTurbineMeasurement, "replayed", got.append, 50)
    ctx = rclpy.Context()  # its own context: the replay shuts it down when it ends
    rclpy.init(context=ctx, args=[])
    node = ReplayNode(context=ctx, namespace=ros.ns, exit_when_done=True, parameter_overrides=[
        Parameter("bag", value=str(bag)), Parameter("topics", value=[meas]),
        Parameter("remap", value=[f"{meas}:=replayed"]), Parameter("clock", value=False),
        Parameter("rate", value=4.0), Parameter("wait_for_subscribers", value=1)])
    try:
        assert node.done.wait(30) and node.state == "failed" and node.exit_code == 1
        want = "replay failed after 20 messages: simulated read error"
        assert ros.spin_until(lambda: any(st.name == f"{ros.ns}/replay"
                                          and st.level == DiagnosticStatus.ERROR
                                          and st.message == want for st in statuses),
                              timeout=10), [(st.name, st.level, st.message) for st in statuses]
        assert not ctx.ok()  # and then it shut its context down
    finally:
        node.stop()
        node.reader.close()
        rclpy.try_shutdown(context=ctx)


def test_gt_fdi_replay_builds_the_node_command(tmp_path):
    from gt_fdi.cli import main

    bag = tmp_path / "x.mcap"
    bag.write_bytes(b"")
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["replay", str(bag), "--rate", "2", "--start", "1.5", "--topics", "/a",
                     "--remap", "/a:=b", "--no-clock", "--print-command"]) == 0
    cmd = out.getvalue()
    assert "gt_fdi_ros/replay --ros-args" in cmd and "rate:=2.0" in cmd and "start:=1.5" in cmd
    assert 'topics:=["/a"]' in cmd and 'remap:=["/a:=b"]' in cmd and "clock:=false" in cmd


# ---------------------------------------------------------------------- (d) bad bags

def _good_bag(path: Path, type_name: str | None = None) -> Path:
    from gt_fdi_msgs.msg import GasTurbineMeasurement
    from rclpy.serialization import serialize_message

    from gt_fdi.bag import BagWriter

    with BagWriter(path, compression="none", flush_every_messages=10) as w:
        w.add_topic("/bad/gt/measurements", "gt_fdi_msgs/msg/GasTurbineMeasurement")
        if type_name:
            w.add_topic("/bad/thing", type_name, "float64 x\n")
        for k in range(30):
            m = GasTurbineMeasurement(sample=k)
            m.header.frame_id = f"MARKER{k:02d}"
            w.write("/bad/gt/measurements", serialize_message(m), 10**9 + k * 80_000_000)
            if type_name:
                w.write("/bad/thing", b"\x00\x01\x00\x00" + bytes(8), 10**9 + k * 80_000_000)
    return path


def _make_bad(kind: str, tmp_path: Path) -> tuple[Path, str]:
    if kind == "not_mcap":
        bad = tmp_path / "notes.mcap"
        bad.write_text("this is not a bag\n")
        return bad, "not an MCAP file"
    if kind == "unknown_type":
        return _good_bag(tmp_path / "odd.mcap", "nonexistent_msgs/msg/Thing"), \
            "/bad/thing: message type nonexistent_msgs/msg/Thing is not installed"
    data = bytearray(_good_bag(tmp_path / "good.mcap").read_bytes())
    bad = tmp_path / f"{kind}.mcap"
    if kind == "truncated":
        bad.write_bytes(data[: len(data) * 6 // 10])
        return bad, "truncated"
    at = data.index(b"MARKER15")  # inside the second (uncompressed) chunk
    data[at : at + 8] = b"XXXXXXXX"
    bad.write_bytes(data)
    return bad, "CRC mismatch"


@pytest.mark.parametrize("kind", ["truncated", "corrupt", "not_mcap", "unknown_type"])
def test_replay_refuses_bad_bags_and_publishes_nothing(ros, procs, tmp_path, kind):
    from gt_fdi_msgs.msg import GasTurbineMeasurement

    bad, reason = _make_bad(kind, tmp_path)
    node = ros.node("listener")
    got: list = []
    listen(ros, node, {"/bad/gt/measurements": GasTurbineMeasurement}, got)
    p = procs.start([executable("replay"), "--ros-args", "-p", f"bag:={bad}",
                     "-p", "wait_for_subscribers:=0"])
    rc, err = run_to_end(ros, p)
    assert rc == 2, err
    lines = [ln for ln in err.splitlines() if "refusing to start" in ln]
    assert len(lines) == 1 and str(bad) in lines[0] and reason in lines[0], err
    assert "Traceback" not in err
    assert got == []


def test_replay_allow_partial_plays_the_intact_chunks(ros, procs, tmp_path):
    from gt_fdi_msgs.msg import GasTurbineMeasurement

    bad, _ = _make_bad("truncated", tmp_path)
    node = ros.node("listener")
    got: list = []
    listen(ros, node, {"/bad/gt/measurements": GasTurbineMeasurement}, got)
    p = procs.start([executable("replay"), "--ros-args", "-p", f"bag:={bad}",
                     "-p", "allow_partial:=true", "-p", "rate:=0.0"])
    rc, err = run_to_end(ros, p)
    assert rc == 0, err
    samples_got = [m.sample for _, m in got]
    assert samples_got and samples_got == list(range(len(samples_got)))
    assert len(samples_got) % 10 == 0 and len(samples_got) < 30  # whole chunks only


def test_recorder_says_when_an_output_reaches_its_subscribers(ros, tmp_path):
    """The lines run_recorded waits for: a recorded topic 'reaches its subscribers' only once
    its publisher's own status counts as many matched subscriptions as the recorder sees, and
    again when that number grows."""
    from diagnostic_msgs.msg import DiagnosticArray
    from gt_fdi_msgs.msg import FaultIsolation
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from gt_fdi_ros.diagnostics import OK, Diagnostics
    from gt_fdi_ros.record import RecorderNode
    from gt_fdi_ros.topics import DATA_QOS, data_publisher

    talker = ros.node("talker")
    diag = Diagnostics(talker, lambda: (OK, "fine", {}), period=0.2)
    data_publisher(talker, FaultIsolation, "fdi/fault", diag)
    # a subscription the volatile publisher can never match (it asks for transient_local)
    blocker = ros.node("blocker")
    sub = blocker.create_subscription(FaultIsolation, "fdi/fault", lambda m: None, QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    rec = ros.add(RecorderNode(context=ros.context, namespace=ros.ns, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "r.mcap")), Parameter("topics", value=[
            "fdi/fault"]), Parameter("discovery_interval", value=0.1)]))
    topic = f"{ros.ns}/fdi/fault"
    seen = []
    ros.node("io").create_subscription(DiagnosticArray, "/diagnostics", lambda m: seen.extend(
        st.name for st in m.status if st.name == talker.get_fully_qualified_name()), 50)
    assert ros.spin_until(lambda: topic in rec.subs and rec.count_subscribers(topic) == 2
                          and len(seen) >= 5, timeout=20)
    assert rec.reached == {}, "one of the two subscriptions is not matched"
    blocker.destroy_subscription(sub)
    assert ros.spin_until(lambda: rec.reached == {topic: 1}, timeout=20)
    # a subscriber that comes later: the topic reaches it too, and the recorder says so again
    blocker.create_subscription(FaultIsolation, "fdi/fault", lambda m: None, DATA_QOS)
    assert ros.spin_until(lambda: rec.reached == {topic: 2}, timeout=20), rec.reached
    rec.close()


def test_recorder_says_when_a_topic_has_the_expected_messages(ros, tmp_path):
    """The line run_recorded waits for before it stops the recorder: "<topic>: <n> messages
    recorded", once the topic holds ``expect_messages`` messages and not one sooner."""
    from gt_fdi_msgs.msg import FaultIsolation
    from rclpy.parameter import Parameter

    from gt_fdi_ros.record import RecorderNode
    from gt_fdi_ros.topics import DATA_QOS

    pub = ros.node("talker").create_publisher(FaultIsolation, "fdi/fault", DATA_QOS)
    rec = ros.add(RecorderNode(context=ros.context, namespace=ros.ns, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "r.mcap")), Parameter("topics", value=[
            "fdi/fault"]), Parameter("discovery_interval", value=0.1),
        Parameter("expect_messages", value=5)]))
    topic = f"{ros.ns}/fdi/fault"
    assert ros.spin_until(lambda: topic in rec.subs and pub.get_subscription_count() == 1,
                          timeout=20)
    for k in range(4):
        pub.publish(FaultIsolation(sample=k))
    assert ros.spin_until(lambda: rec.counts[topic] == 4, timeout=10), rec.counts
    ros.spin_for(0.2)
    assert rec.complete == set(), "4 of 5 messages"
    pub.publish(FaultIsolation(sample=4))
    assert ros.spin_until(lambda: rec.complete == {topic}, timeout=10), rec.counts
    rec.close()


def test_recorder_parameters_are_documented():
    """bags/README.md lists every recorder parameter with its default."""
    from gt_fdi_ros.record import PARAMS

    text = (HERE.parents[1] / "bags" / "README.md").read_text()
    table = text.split("### Record")[1].split("| parameter |")[1].split("\n\n")[0]
    cells = [line.split("|") for line in table.splitlines()[2:]]
    rows = {c[1].strip(" `"): c[2].strip() for c in cells}
    assert set(rows) == set(PARAMS)
    for name in ("directory", "overwrite", "compression", "flush_interval",
                 "discovery_interval", "expect_messages"):
        default = PARAMS[name].default
        shown = str(default).lower() if isinstance(default, bool) else str(default)
        assert rows[name].startswith(f"`{shown}`"), (name, rows[name])


# ---------------------------------------------------------------------- (e) write errors

def test_record_refuses_unwritable_output(procs, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = blocker / "run.mcap"
    p = procs.start([executable("record"), "--ros-args", "-p", f"output:={out}"])
    p.wait(timeout=30)
    err = p.stderr.read()
    assert p.returncode == 2, err
    assert "cannot record" in err and str(out) in err and "Traceback" not in err


def test_record_reports_disk_full_and_keeps_what_it_wrote(ros, procs, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from gt_fdi_msgs.msg import GasTurbineMeasurement
    from rclpy.serialization import deserialize_message

    from gt_fdi.bag import BagReader
    from gt_fdi_ros.topics import DATA_QOS

    limit = 48 * 1024

    def small_disk() -> None:  # writes past `limit` bytes fail with EFBIG, like a full disk
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    bag = tmp_path / "full.mcap"
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path / "log"))
    p = procs.start([executable("record"), "--ros-args", "-r", f"__ns:={ros.ns}",
                     "-p", f"output:={bag}", "-p", "compression:=none",
                     "-p", "flush_interval:=0.1", "-p", 'topics:=["gt/measurements"]',
                     "-p", "discovery_interval:=0.1"], env=env, preexec_fn=small_disk)
    node = ros.node("talker")
    pub = node.create_publisher(GasTurbineMeasurement, "gt/measurements", DATA_QOS)
    statuses: list = []
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: statuses.extend(
        s for s in m.status if s.name.startswith(f"{ros.ns}/") and "record" in s.name), 50)
    # the recorder's /diagnostics must reach ours before it fails: on a loaded machine the
    # second topic's discovery can lag the first's, and a status sent unmatched is lost; one
    # received status (it publishes about once a second) shows the path is matched both ways
    assert ros.spin_until(lambda: p.poll() is not None or (
        pub.get_subscription_count() >= 1 and bool(statuses)),
        timeout=30.0) and p.poll() is None, p.stderr.read()
    k = 0
    deadline = time.monotonic() + 40.0
    while p.poll() is None and time.monotonic() < deadline:
        for _ in range(20):
            pub.publish(GasTurbineMeasurement(sample=k, toc=640.0 + k))
            k += 1
        ros.spin_for(0.02)
    rc, err = run_to_end(ros, p, timeout=10.0)
    assert rc == 1, err
    assert "recording stopped" in err and "write failed" in err, err
    errors = [st for st in statuses if st.level == DiagnosticStatus.ERROR]
    assert errors and "recording stopped" in errors[-1].message, \
        "no ERROR status on /diagnostics"
    assert bag.stat().st_size <= limit
    with BagReader(bag, allow_partial=True) as r:
        got = [deserialize_message(m.data, GasTurbineMeasurement).sample for m in r.messages()]
    assert got and got == list(range(len(got)))
