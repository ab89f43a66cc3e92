"""Every gt_fdi_msgs type goes through DDS intact, in one process and between two."""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from msg_samples import same, samples  # noqa: E402


def _subscribe_all(ros, node):
    got = {}
    for m in samples():
        name = type(m).__name__
        node.create_subscription(type(m), name, lambda msg, n=name: got.setdefault(n, msg), 10)
    return got


def test_fault_constants_match_core():
    from gt_fdi_msgs.msg import FaultIsolation, FaultTruth

    import gt_fdi

    for cls in (FaultTruth, FaultIsolation):
        assert (cls.NONE, cls.COMPRESSOR_CONTAMINATION, cls.THERMOCOUPLE_DRIFT,
                cls.TURBINE_SEAL_DAMAGE, cls.FUEL_ACTUATOR_FRICTION, cls.UNKNOWN) == (
            gt_fdi.NONE, gt_fdi.COMPRESSOR_CONTAMINATION, gt_fdi.THERMOCOUPLE_DRIFT,
            gt_fdi.TURBINE_SEAL_DAMAGE, gt_fdi.FUEL_ACTUATOR_FRICTION, gt_fdi.UNKNOWN)


def test_every_type_in_one_process(ros):
    pub_node, sub_node = ros.node("pub"), ros.node("sub")
    got = _subscribe_all(ros, sub_node)
    pubs = [(pub_node.create_publisher(type(m), type(m).__name__, 10), m) for m in samples()]

    def publish_and_check():
        for p, m in pubs:
            p.publish(m)
        return len(got) == len(pubs)

    assert ros.spin_until(publish_and_check, timeout=15.0), f"received only {sorted(got)}"
    for m in samples():
        assert same(got[type(m).__name__], m), type(m).__name__


def test_every_type_between_two_processes(ros, procs, python):
    sub_node = ros.node("sub")
    got = _subscribe_all(ros, sub_node)
    env = dict(os.environ, PYTHONPATH=f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    p = procs.start([python, HERE / "pub_all.py", ros.ns], env=env)
    ok = ros.spin_until(lambda: len(got) == 4 or p.poll() is not None, timeout=30.0)
    assert p.poll() is None, f"publisher died: {p.stderr.read()}"
    assert ok and len(got) == 4, f"received only {sorted(got)}"
    for m in samples():
        assert same(got[type(m).__name__], m), type(m).__name__
    assert procs.stop(p) in (0, -2), "publisher did not shut down cleanly on SIGINT"
