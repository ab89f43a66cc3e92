"""The process launcher (gt_fdi.launch) refuses a planned node from another namespace before
anything starts, renders parameter values so ROS reads back their types, and, while it waits on
its processes, takes Ctrl-C and SIGTERM as a request to stop (no KeyboardInterrupt that could
land inside a Popen call)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from gt_fdi.graph import GRAPH
from gt_fdi.launch import Graph, Proc, reached_subscribers, ros_value, stop_requests


def test_a_node_planned_in_another_namespace_is_refused(tmp_path):
    node = GRAPH.plan({"namespace": "turbine_7"})[0]
    with Graph("/turbine_8", log_dir=tmp_path) as g:
        with pytest.raises(ValueError, match="planned in namespace 'turbine_7', this graph runs "
                                             "in '/turbine_8'"):
            g.launch(node)
        assert g.procs == {}  # nothing was started


def test_the_recorder_log_tells_how_many_subscribers_an_output_reaches():
    log = ("[INFO] [1.0] [ns.recorder]: subscribed to /ns/fdi/residuals (gt_fdi_msgs/msg/R)\n"
           "[INFO] [1.5] [ns.recorder]: /ns/fdi/residuals reaches its subscribers (1 "
           "publisher(s), each matched to at least 1)\n"
           "[INFO] [1.6] [ns.recorder]: /ns/fdi/fault reaches its subscribers (1 publisher(s), "
           "each matched to at least 1)\n"
           "[INFO] [2.0] [ns.recorder]: /ns/fdi/residuals reaches its subscribers (1 "
           "publisher(s), each matched to at least 2)\n")
    assert reached_subscribers(log, "/ns/fdi/residuals") == 2
    assert reached_subscribers(log, "/ns/fdi/fault") == 1
    assert reached_subscribers(log, "/ns/fdi/res") == 0  # a prefix is another topic
    assert reached_subscribers(log, "/other/fdi/fault") == 0


def test_parameter_values_keep_their_types():
    assert [ros_value(v) for v in (10.0, 3, True, "0123", ["a", "b"])] == \
        ["10.0", "3", "true", '"0123"', '["a", "b"]']


@pytest.fixture
def default_handlers():
    """Python's own handlers for SIGINT and SIGTERM, whatever this test process inherited (a
    shell's background job starts with SIGINT ignored)."""
    old = {signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler),
           signal.SIGTERM: signal.signal(signal.SIGTERM, signal.SIG_DFL)}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _until_set(stop) -> None:
    """The handler runs in this thread at its next instruction; give it up to 5 s."""
    for _ in range(500):
        if stop.is_set():
            return
        time.sleep(0.01)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signals_set_the_stop_event_and_the_handlers_come_back(sig, default_handlers):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    with stop_requests() as stop:
        os.kill(os.getpid(), sig)
        _until_set(stop)
        assert stop.signal == sig  # set, and nothing raised
    assert {s: signal.getsignal(s) for s in before} == before
    with pytest.raises(KeyboardInterrupt):  # Ctrl-C acts as before outside
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(5.0)


def test_a_launcher_started_ignoring_sigint_still_takes_it(default_handlers):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a shell's background job
    with stop_requests() as stop:
        os.kill(os.getpid(), signal.SIGINT)
        _until_set(stop)
        assert stop.signal == signal.SIGINT
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def test_outside_the_main_thread_the_signals_are_left_alone(default_handlers):
    seen = {}

    def body():
        with stop_requests() as stop:
            seen["handler"] = signal.getsignal(signal.SIGINT)
            seen["set"] = stop.is_set()

    t = threading.Thread(target=body)
    t.start()
    t.join()
    assert seen == {"handler": signal.default_int_handler, "set": False}


def test_wait_returns_on_a_stop_request_and_stop_ends_the_process(tmp_path, default_handlers):
    with Graph("", log_dir=tmp_path) as g:
        g.procs["sleeper"] = Proc("sleeper", subprocess.Popen(["sleep", "60"],
                                                              start_new_session=True),
                                  tmp_path / "sleeper.log")
        assert g.wait("sleeper", 0.2) is None  # still running after the timeout
        with stop_requests() as stop:
            threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT)).start()
            assert g.wait("sleeper", 3600, stop) is None  # back on the request
            assert stop.is_set() and g.procs["sleeper"].alive()
            g.stop()
        # SIGINT, or SIGTERM where the child was started ignoring SIGINT
        assert g.procs["sleeper"].popen.returncode in (-signal.SIGINT, -signal.SIGTERM)
        assert g.wait("sleeper", 1) == g.procs["sleeper"].popen.returncode


HANGS = """
import faulthandler, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
faulthandler.register(signal.SIGUSR1, all_threads=True)
def stuck_in_cleanup():
    while True:
        time.sleep(0.05)
print("ready", flush=True)
stuck_in_cleanup()
"""


@pytest.mark.skipif(not hasattr(signal, "SIGUSR1"), reason="no SIGUSR1 here")
def test_stop_dumps_the_stacks_of_a_process_that_ignores_sigint_and_sigterm(tmp_path):
    """A process that outlives SIGINT and SIGTERM is asked for its stacks (SIGUSR1) before
    SIGKILL, so its log shows where it hung."""
    g = Graph(log_dir=tmp_path)
    log = tmp_path / "stuck.log"
    with log.open("w") as fh:
        p = subprocess.Popen([sys.executable, "-c", HANGS], stdout=fh, stderr=subprocess.STDOUT,
                             start_new_session=True)
    g.procs["stuck"] = Proc("stuck", p, log)
    assert g.wait_for_output("stuck", ["ready"], 30), g.procs["stuck"].tail()
    g.stop(timeout=0.5)
    assert p.returncode == -signal.SIGKILL
    text = log.read_text()
    assert "Current thread" in text and "stuck_in_cleanup" in text
