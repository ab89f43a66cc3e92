"""Shared pytest fixtures.

ROS isolation (docs/design.md): the session picks its own ``ROS_DOMAIN_ID`` (unless the caller set
one), so two test runs on one machine don't see each other; every test gets its own rclpy
``Context`` and executor (fixture ``ros``) and a unique topic namespace. Processes started by a
test (fixture ``procs``) run in their own process group and are stopped by group, even when the
test fails.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def worker_domain(base: int, worker: str) -> int:
    """The ``ROS_DOMAIN_ID`` of pytest-xdist worker ``worker`` ("gw0", "gw1", ...) of a session
    that picked ``base``: the next domains after it, wrapping inside 1..101."""
    return 1 + (base - 1 + int(worker.removeprefix("gw"))) % 101


if "ROS_DOMAIN_ID" not in os.environ:
    # 1..101: inside every RMW's valid range; random so parallel runs rarely collide.
    os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 101))
    os.environ["GT_FDI_TEST_DOMAIN_BASE"] = os.environ["ROS_DOMAIN_ID"]
if os.environ.get("GT_FDI_TEST_DOMAIN_BASE") and os.environ.get("PYTEST_XDIST_WORKER"):
    # a worker inherits the session's pick (and its marker): tests running at the same time on
    # two workers never see each other's nodes
    os.environ["ROS_DOMAIN_ID"] = str(worker_domain(int(os.environ["GT_FDI_TEST_DOMAIN_BASE"]),
                                                    os.environ["PYTEST_XDIST_WORKER"]))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


class RosHarness:
    """One test's ROS world: context, executor, nodes, unique namespace."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.ns = "/t" + uuid.uuid4().hex[:10]
        self.nodes = []

    def node(self, name: str, **kwargs):
        """Create a plain node in this context, inside the test's namespace."""
        kwargs.setdefault("namespace", self.ns)
        n = self.rclpy.create_node(name, context=self.context, **kwargs)
        return self.add(n)

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def output_matches(self, node) -> OutputMatches:
        """Have ``node`` read ``/diagnostics`` for the nodes' matched-subscription counts."""
        return OutputMatches(node, self.ns)

    def spin_until(self, predicate, timeout: float = 10.0, step: float = 0.01) -> bool:
        """Spin the executor until ``predicate()`` is true or ``timeout`` seconds pass."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=step)
        return bool(predicate())

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        # last created first: a node under test goes before the listeners created ahead of it
        # (a listener destroyed while a fast publisher still has samples for it was seen to
        # hang once in the middleware's node destruction)
        for n in reversed(self.nodes):
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        self.rclpy.try_shutdown(context=self.context)


class OutputMatches:
    """What each node's ``/diagnostics`` status last said of its outputs' matched
    subscriptions (``gt_fdi_ros.diagnostics.matched_outputs``): ``self(node, topic)``, both
    relative to the test's namespace, is 0 until that node reports the topic."""

    def __init__(self, node, ns: str) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from gt_fdi_ros.diagnostics import matched_outputs

        self.ns = ns
        self.statuses: dict[str, dict[str, int]] = {}  # node -> topic -> matched
        node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: self.statuses.update(
            {st.name: matched_outputs(st) for st in m.status}), 50)

    def __call__(self, node: str, topic: str) -> int:
        return self.statuses.get(f"{self.ns}/{node}", {}).get(f"{self.ns}/{topic}", 0)


@pytest.fixture
def ros():
    try:
        h = RosHarness()
    except ImportError as exc:  # pragma: no cover - environment problem, say how to fix
        pytest.fail(f"rclpy is not importable ({exc}); run the tests with ./gt test")
    try:
        yield h
    finally:
        h.close()


class Procs:
    """Start processes in their own process group; stop them all at teardown."""

    def __init__(self) -> None:
        self.items: list[subprocess.Popen] = []

    def start(self, argv, **kwargs) -> subprocess.Popen:
        kwargs.setdefault("stdout", subprocess.PIPE)
        kwargs.setdefault("stderr", subprocess.PIPE)
        kwargs.setdefault("text", True)
        p = subprocess.Popen([str(a) for a in argv], start_new_session=True, **kwargs)
        self.items.append(p)
        return p

    @staticmethod
    def stop(p: subprocess.Popen, sig=signal.SIGINT, timeout: float = 10.0) -> int:
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
                p.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
            except ProcessLookupError:
                pass
        return p.returncode

    def close(self) -> None:
        for p in self.items:
            self.stop(p)
            for f in (p.stdout, p.stderr):
                if f:
                    f.close()


@pytest.fixture
def procs():
    ps = Procs()
    try:
        yield ps
    finally:
        ps.close()


@pytest.fixture
def python():
    return sys.executable
