"""A launcher killed without stopping its nodes leaves none behind: each node started by
gt_fdi.launch.Graph gets SIGTERM from the kernel when its launcher dies, and stops cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the parent-death signal is Linux's")

LAUNCHER = textwrap.dedent("""
    import sys, time
    from gt_fdi.launch import Graph
    g = Graph("/orphans", log_dir=sys.argv[1])
    p = g.start("fdi_residual_node", "fdi_residual_node", "fdi_residual_node")
    print(p.popen.pid, flush=True)
    time.sleep(600)
""")


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_a_killed_launchers_node_stops(tmp_path):
    launcher = subprocess.Popen([sys.executable, "-c", LAUNCHER, str(tmp_path)],
                                stdout=subprocess.PIPE, text=True)
    node = int(launcher.stdout.readline())
    log = tmp_path / "fdi_residual_node.log"
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and "residual scheme:" not in (
                log.read_text(errors="replace") if log.exists() else ""):
            time.sleep(0.1)
        assert _alive(node), log.read_text(errors="replace")
        launcher.kill()  # SIGKILL: the launcher's own stop never runs
        launcher.wait(timeout=10)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and _alive(node):
            time.sleep(0.1)
        assert not _alive(node), "the node outlived its launcher"
        assert "Traceback" not in log.read_text(errors="replace")
    finally:
        if _alive(node):
            os.kill(node, signal.SIGKILL)
        if launcher.poll() is None:
            launcher.kill()
