"""Every executable stops cleanly on SIGINT and SIGTERM at its fastest setting: exit status 0,
no traceback, and the recorder's bag complete (summary written, every message readable)."""

from __future__ import annotations

import os
import re
import signal
import time
import uuid

import pytest

from gt_fdi.bag import BagReader
from gt_fdi.launch import Graph
from gt_fdi.paths import project_root


def _stop(g: Graph, name: str, sig: int) -> tuple[int | None, str]:
    os.killpg(g.procs[name].popen.pid, sig)
    rc = g.wait(name, 30)
    return rc, g.procs[name].log.read_text(errors="replace")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_graph_under_full_load_stops_cleanly(tmp_path, sig):
    ns = "/stop" + uuid.uuid4().hex[:8]
    bag = tmp_path / "run.mcap"
    with Graph(ns, log_dir=tmp_path) as g:
        g.start("record", "gt_fdi_ros", "record", {"output": str(bag)})
        g.start("fdi_classifier_node", "fdi_classifier_node", "fdi_classifier_node")
        g.start("fdi_residual_node", "fdi_residual_node", "fdi_residual_node")
        assert g.wait_for_output("record", [f"subscribed to {ns}/fdi/residuals",
                                            f"subscribed to {ns}/fdi/fault"], 120), \
            g.procs["record"].tail()
        # the simulator at its fastest (1000x: 12,500 samples/s asked) floods the graph
        g.start("gt_sim_node", "gt_sim_node", "gt_sim_node", {"speed": 1000.0})
        assert g.wait_for_output("record", ["subscribed to " + ns + "/gt/measurements"], 30)
        time.sleep(3.0)
        results = {}
        # each FDI node and the recorder is stopped while the flood goes on, the plant last
        for name in ("fdi_residual_node", "fdi_classifier_node", "record", "gt_sim_node"):
            results[name] = _stop(g, name, sig)
    for name, (rc, log) in results.items():
        assert rc == 0, f"{name} exited with {rc}:\n{log[-2000:]}"
        assert "Traceback" not in log, f"{name}:\n{log[-3000:]}"
    wrote = re.search(r"wrote (\d+) messages", results["record"][1])
    assert wrote, results["record"][1][-2000:]
    with BagReader(bag) as r:  # strict: a missing summary or a torn chunk raises
        n = sum(1 for _ in r.messages())
    assert n == int(wrote.group(1)) and n > 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_replay_as_fast_as_possible_stops_cleanly(tmp_path, sig):
    bag = project_root() / "bags" / "fault_free.mcap"
    with Graph("/stop" + uuid.uuid4().hex[:8], log_dir=tmp_path) as g:
        g.start("replay", "gt_fdi_ros", "replay", {"bag": str(bag), "rate": 0.0, "loop": True,
                                                   "wait_for_subscribers": 0})
        time.sleep(4.0)
        assert g.procs["replay"].alive(), g.procs["replay"].tail()
        rc, log = _stop(g, "replay", sig)
    assert rc == 0, log[-2000:]
    assert "Traceback" not in log, log[-3000:]


BUSY_NODE = '''
import sys, time
from rclpy.node import Node
from gt_fdi_ros.runner import run_node

class Busy(Node):
    def __init__(self):
        super().__init__("busy")
        self.timer = self.create_timer(0.05, self.tick)

    def tick(self):
        self.timer.cancel()
        print("callback started", flush=True)
        t0, spins = time.monotonic(), 0
        while time.monotonic() - t0 < 1.5:  # pure Python work, as a recorder writing a chunk
            spins += 1
        print("callback finished", flush=True)

    def destroy_node(self):
        print("node destroyed", flush=True)
        super().destroy_node()

sys.exit(run_node(Busy))
'''


def test_sigint_lets_the_running_callback_finish(procs, tmp_path):
    """SIGINT stops the spin between callbacks: it never raises KeyboardInterrupt inside one
    (a recorder interrupted half-way through a chunk would write a summary that contradicts
    its data)."""
    import sys

    script = tmp_path / "busy.py"
    script.write_text(BUSY_NODE)
    p = procs.start([sys.executable, "-u", str(script)])
    assert p.stdout.readline().strip() == "callback started", p.stderr.read()
    os.killpg(p.pid, signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    assert out.splitlines() == ["callback finished", "node destroyed"], (out, err)
