"""A minimal process launcher for the gt-fdi graph (ros2 launch is not available as a wheel).

Executables are resolved through the ament index exactly as ``ros2 run`` does; each process
runs in its own process group with its output in a log file, and :meth:`Graph.stop` ends them
with SIGINT, then SIGTERM, then SIGKILL, whatever happened before; a node also stops (SIGTERM)
when the launching process dies without stopping it (:data:`PARENT_ENV`). While a launcher
waits on its processes, Ctrl-C and SIGTERM only set a flag (:func:`stop_requests`): a
KeyboardInterrupt landing inside ``Popen.poll`` or ``Popen.wait`` just after they take the
Popen's wait lock leaves the lock taken, and that process then looks alive for good.
:meth:`Graph.launch` starts a node of :data:`gt_fdi.graph.GRAPH`'s plan with the same
parameter files and parameters the launch file gives it; :func:`run_recorded` runs one scenario
through a planned graph with a recorder (what ``gt-fdi demo`` and ``gt-fdi bags`` do).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from gt_fdi import SAMPLE_TIME, ament
from gt_fdi.graph import NodeLaunch

#: set by :meth:`Graph.start` to the launcher's pid: the node runner asks the kernel for SIGTERM
#: when that process dies (Linux), so a killed launcher leaves no node behind
PARENT_ENV = "GT_FDI_PARENT_PID"


def ros_value(v) -> str:
    """Render a parameter value for ``-p name:=value`` as YAML: JSON for strings, booleans and
    lists (so a path that looks like a number stays a string), ``repr`` for floats (they keep
    their decimal point and stay floats)."""
    return repr(v) if isinstance(v, float) else json.dumps(v)


def exec_installed(prog: str, pkg: str, exe: str, ros_args: list[str],
                   print_command: bool = False) -> int:
    """Replace this process with ``<prefix>/lib/<pkg>/<exe> ros_args`` (as ``ros2 run``), or
    print that command line; returns 2 with a message when the executable is not installed."""
    import sys

    try:
        path = ament.resolve_executable(pkg, exe)
    except ament.AmentLookupError as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    argv = [str(path), *ros_args]
    if print_command:
        print(" ".join(argv))
        return 0
    sys.stdout.flush()
    os.execv(str(path), argv)
    return 0  # pragma: no cover - execv does not return


def node_command(name: str, pkg: str, exe: str, params: dict | None = None,
                 params_files: tuple[str, ...] = (), namespace: str = "",
                 env: dict[str, str] | None = None) -> list[str]:
    """``ros2 run pkg exe`` as one command line: node ``name`` in ``namespace``, parameter
    files first, then ``params`` (later values win, as in a launch file)."""
    path = ament.resolve_executable(pkg, exe, env)
    ns = namespace.strip("/")
    argv = [str(path), "--ros-args", "-r", f"__node:={name}"]
    if ns:
        argv += ["-r", f"__ns:=/{ns}"]
    for f in params_files:
        argv += ["--params-file", str(f)]
    for k, v in (params or {}).items():
        argv += ["-p", f"{k}:={ros_value(v)}"]
    return argv


class StopRequest:
    """Set by SIGINT or SIGTERM inside :func:`stop_requests`: a plain attribute, because a
    signal handler must not take a lock (an ``Event.set`` that lands while the same thread is
    inside ``Event.wait`` would wait for itself)."""

    def __init__(self) -> None:
        self.signal: int | None = None  #: the signal that asked to stop

    def is_set(self) -> bool:
        return self.signal is not None


@contextmanager
def stop_requests() -> Iterator[StopRequest]:
    """A :class:`StopRequest` that SIGINT and SIGTERM set while inside, instead of raising
    KeyboardInterrupt or ending the process; the previous handlers come back on leaving. This
    holds even where the process was started ignoring SIGINT (a shell's background job), as
    for the nodes, whose rclpy handler takes it too. Outside the main thread (where Python
    cannot take signals) it is never set and the signals act as before."""
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def handler(sig: int, _frame) -> None:
        stop.signal = sig

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, previous in old.items():
            signal.signal(sig, previous)


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen
    log: Path

    def alive(self) -> bool:
        return self.popen.poll() is None

    def tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


class Graph:
    """Start node executables in a namespace; stop them all on exit (context manager)."""

    def __init__(self, namespace: str = "", log_dir: str | Path = ".",
                 env: dict[str, str] | None = None) -> None:
        self.namespace = namespace
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.env = dict(os.environ if env is None else env)
        self.procs: dict[str, Proc] = {}

    def start(self, name: str, pkg: str, exe: str, params: dict | None = None,
              params_files: tuple[str, ...] = (), namespace: str | None = None) -> Proc:
        """Start ``pkg``'s ``exe`` as node ``name``: parameter files first, then ``params``
        (later values win, as in a launch file). With a ``namespace`` other than this graph's,
        the process is known (and logged) as ``<namespace>.<name>``."""
        argv = node_command(name, pkg, exe, params, params_files,
                            self.namespace if namespace is None else namespace, self.env)
        key = name
        if namespace is not None and namespace.strip("/"):
            key = f"{namespace.strip('/').replace('/', '.')}.{name}"
        log = self.log_dir / f"{key}.log"
        with log.open("w") as fh:
            p = subprocess.Popen(argv, stdout=fh, stderr=subprocess.STDOUT,
                                 env={**self.env, PARENT_ENV: str(os.getpid())},
                                 start_new_session=True)
        self.procs[key] = Proc(key, p, log)
        return self.procs[key]

    def launch(self, node: NodeLaunch, extra: dict | None = None) -> Proc:
        """Start a planned graph node (``extra`` parameters go last); it must be planned in
        this graph's namespace."""
        if node.namespace.strip("/") != self.namespace.strip("/"):
            raise ValueError(f"{node.spec.name} is planned in namespace {node.namespace!r}, "
                             f"this graph runs in {self.namespace!r}")
        s = node.spec
        return self.start(s.name, s.package, s.executable, {**node.parameters, **(extra or {})},
                          node.params_files)

    def wait(self, name: str, timeout: float, stop: StopRequest | None = None
             ) -> int | None:
        """Wait for ``name`` to exit; None if it is still running after ``timeout`` s or when
        ``stop`` is set."""
        deadline, stop = time.monotonic() + timeout, stop or StopRequest()
        p = self.procs[name]
        while p.alive():
            if time.monotonic() >= deadline or stop.is_set():
                return None
            time.sleep(0.05)
        return p.popen.returncode

    def wait_for_output(self, name: str, texts: list[str], timeout: float,
                        needed: Sequence[str] = (), stop: StopRequest | None = None
                        ) -> bool:
        """Wait until the log of ``name`` contains every one of ``texts``; False after
        ``timeout`` s, when ``stop`` is set, or as soon as ``name`` or one of the ``needed``
        processes exits."""
        return self.wait_for_log(name, lambda log: all(t in log for t in texts), timeout,
                                 needed, stop)

    def wait_for_log(self, name: str, done: Callable[[str], bool], timeout: float,
                     needed: Sequence[str] = (), stop: StopRequest | None = None) -> bool:
        """Wait until ``done(log of name)``; otherwise as :meth:`wait_for_output`."""
        deadline, stop = time.monotonic() + timeout, stop or StopRequest()
        p = self.procs[name]
        watched = [p, *(self.procs[n] for n in needed)]
        while time.monotonic() < deadline and all(w.alive() for w in watched) and \
                not stop.is_set():
            if done(p.log.read_text(errors="replace") if p.log.exists() else ""):
                return True
            time.sleep(0.1)
        return False

    def dead(self) -> list[Proc]:
        return [p for p in self.procs.values() if not p.alive() and p.popen.returncode != 0]

    def stop(self, name: str | None = None, timeout: float = 10.0) -> None:
        """Stop ``name`` (default: every process, last started first): SIGINT, then SIGTERM,
        then SIGKILL, each after ``timeout`` s. A process still alive after SIGTERM is first
        sent SIGUSR1, on which the project's nodes print every thread's stack to their log
        (``gt_fdi_ros.runner``), so that the log shows where it hung."""
        names = [name] if name else list(reversed(self.procs))
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            live = [self.procs[n] for n in names if self.procs[n].alive()]
            if not live:
                return
            if sig == signal.SIGKILL and hasattr(signal, "SIGUSR1"):
                _dump_stacks(live)
            for p in live:
                try:
                    os.killpg(p.popen.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and any(p.alive() for p in live):
                time.sleep(0.05)

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _dump_stacks(live: list[Proc], wait: float = 1.0) -> None:
    """SIGUSR1 to each process of ``live`` (not its group), then ``wait`` s for the stacks to
    reach the logs."""
    for p in live:
        try:
            os.kill(p.popen.pid, signal.SIGUSR1)
        except ProcessLookupError:
            pass
    time.sleep(wait)


#: how long :func:`run_recorded` waits for the FDI outputs to reach their subscribers [s]
REACH_TIMEOUT_S = 30.0
#: the subscriptions each FDI output has in the recorded graph: the recorder's, and the
#: classifier's on the residuals
OUTPUT_SUBSCRIBERS = {"fdi/residuals": 2, "fdi/fault": 1}
#: how long :func:`run_recorded` waits, after the simulator's end, for the recorder to hold
#: every residual and decision [s]
DRAIN_TIMEOUT_S = 30.0


_REACHED = re.compile(r"(\S+) reaches its subscribers \(\d+ publisher\(s\), each matched to "
                      r"at least (\d+)\)")


def reached_subscribers(log: str, topic: str) -> int:
    """The most subscribers the recorder's ``log`` says ``topic`` reaches (0: none yet)."""
    return max((int(n) for t, n in _REACHED.findall(log) if t == topic), default=0)


@dataclass
class RecordedRun:
    """How :func:`run_recorded` went."""

    up: bool  #: the recorder heard both FDI nodes in time (else the simulator never started)
    #: both FDI outputs reported matching their subscriptions (:data:`OUTPUT_SUBSCRIBERS`, plus
    #: the extra ones) before the simulator started (when False, the bag may miss the first
    #: residuals or decisions)
    reached: bool
    #: the recorder held all ``duration`` residuals and decisions before it was stopped (when
    #: False, the bag misses the last of them)
    drained: bool
    sim_status: int | None  #: the simulator's exit status (None: not started or not finished)
    dead: list[Proc]  #: the other processes that exited with a non-zero status


def run_recorded(g: Graph, plan: Sequence[NodeLaunch], recorder: dict, *, duration: int,
                 speed: float, fdi_params: dict | None = None, sim_params: dict | None = None,
                 up_timeout: float = 90.0, reach_timeout: float = REACH_TIMEOUT_S,
                 drain_timeout: float = DRAIN_TIMEOUT_S, extra_subscribers: int = 0
                 ) -> RecordedRun:
    """Run one scenario (``duration`` samples at ``speed``) through the planned graph, recorded.

    Starts the recorder (``gt_fdi_ros record`` with ``recorder`` parameters, under
    ``use_sim_time``) and the planned FDI nodes (``fdi_params`` last), then, once the recorder
    is subscribed to both FDI outputs, the planned simulator (``exit_on_end``, then
    ``sim_params``). The simulator is not started when an FDI node or the recorder exits first
    or ``up_timeout`` s pass. Before it starts, the recorder has ``reach_timeout`` s more to
    report that both outputs reach their subscribers (``gt_fdi_ros.record``): as many as
    :data:`OUTPUT_SUBSCRIBERS` counts, plus ``extra_subscribers`` on each (processes started in
    ``g`` before that subscribe to them, e.g. a live viewer), so that nothing they publish is
    missed; past that the simulator starts anyway and the run says so (``reached``). Waits
    for the simulator (three times the run's wall time + 60 s); once it has finished cleanly,
    waits up to ``drain_timeout`` s for the recorder to hold all ``duration`` messages of both
    outputs (``expect_messages``; ``drained``), then stops every process, including those
    started in ``g`` before. On Ctrl-C or SIGTERM it stops them at once, then raises
    KeyboardInterrupt.
    """
    ns = g.namespace.strip("/")
    fdi = [n for n in plan if not n.spec.clock_source]
    sims = [n for n in plan if n.spec.clock_source]
    with stop_requests() as stop:
        g.start("recorder", "gt_fdi_ros", "record",
                {**recorder, "use_sim_time": True, "expect_messages": duration})
        for node in fdi:
            g.launch(node, fdi_params)
        want = {f"{'/' + ns if ns else ''}/{t}": n + extra_subscribers
                for t, n in OUTPUT_SUBSCRIBERS.items()}  # output -> its subscribers
        outputs = list(want)
        needed = [n.spec.name for n in fdi]
        up = g.wait_for_output("recorder", [f"subscribed to {t}" for t in outputs], up_timeout,
                               needed, stop)
        reached = up and g.wait_for_log(
            "recorder", lambda log: all(reached_subscribers(log, t) >= n
                                        for t, n in want.items()), reach_timeout, needed, stop)
        up = up and all(g.procs[n].alive() for n in ("recorder", *needed))  # none left meanwhile
        status, drained = None, False
        if up and not stop.is_set():
            for node in sims:
                g.launch(node, {"exit_on_end": True, **(sim_params or {})})
            if sims:
                status = g.wait(sims[0].spec.name, duration * SAMPLE_TIME / speed * 3 + 60,
                                stop)
            if status == 0 and not stop.is_set():  # the outputs may lag behind the plant
                drained = g.wait_for_output(
                    "recorder", [f"{t}: {duration} messages recorded" for t in outputs],
                    drain_timeout, needed, stop)
        dead = [p for p in g.dead() if p.name not in {n.spec.name for n in sims}]
        g.stop()
    if stop.is_set():  # Ctrl-C or SIGTERM: everything is stopped; the command says so
        raise KeyboardInterrupt
    return RecordedRun(up, reached, drained, status, dead)
