"""SIGUSR1 makes a node print every thread's Python stack and go on (gt_fdi_ros.runner): how
to see where a process that does not stop is waiting."""

from __future__ import annotations

import os
import signal
import uuid

import pytest

from gt_fdi.launch import Graph

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGUSR1"), reason="no SIGUSR1 here")


def test_sigusr1_prints_the_stacks_and_the_node_goes_on(tmp_path):
    with Graph("/usr1" + uuid.uuid4().hex[:8], log_dir=tmp_path) as g:
        g.start("fdi_residual_node", "fdi_residual_node", "fdi_residual_node")
        assert g.wait_for_output("fdi_residual_node", ["residual scheme:"], 120), \
            g.procs["fdi_residual_node"].tail()
        pid = g.procs["fdi_residual_node"].popen.pid
        os.kill(pid, signal.SIGUSR1)
        assert g.wait_for_output("fdi_residual_node", ["in run_nodes"], 30), \
            g.procs["fdi_residual_node"].tail()
        assert g.procs["fdi_residual_node"].popen.poll() is None, "the node goes on"
        os.kill(pid, signal.SIGINT)
        assert g.wait("fdi_residual_node", 30) == 0
    log = g.procs["fdi_residual_node"].log.read_text(errors="replace")
    assert "Current thread" in log and "Traceback" not in log
