"""Run gt-fdi nodes as a process: init rclpy, spin, shut down cleanly, refuse to start clearly.

rclpy's own signal handlers (installed by ``rclpy.init``) turn SIGINT and SIGTERM into a
shutdown of the context, which ends the spin; the runner then destroys the nodes and exits 0.
Python's own SIGINT handler is replaced by one that does nothing: it would raise
KeyboardInterrupt wherever the main thread is, half-way through a callback (a recorder
between writing a chunk and indexing it), instead of between callbacks.
A node that cannot start prints one line, ``<executable>: refusing to start: <reason>``, and
the process exits with status 2 (no traceback). SIGUSR1 prints every thread's Python stack to
stderr and the node goes on (to see where a process that does not stop is waiting). A node
started by :class:`gt_fdi.launch.Graph` gets SIGTERM (a clean stop) when its launcher dies.

Once the nodes are built, everything allocated so far (Python, rclpy, numpy, torch, the models:
a few hundred thousand objects) is moved out of the garbage collector's reach
(:func:`gc.freeze`): a full collection then only walks what the node allocated since, instead
of stopping the executor for a good part of a second (docs/fleet.md, "Where the latency
goes").
"""

from __future__ import annotations

import ctypes
import faulthandler
import gc
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos_overriding_options import InvalidQosOverridesError

from gt_fdi.launch import PARENT_ENV
from gt_fdi_ros.params import StartupError

#: Errors raised while a node is built that mean "this configuration cannot start".
STARTUP_ERRORS = (StartupError, ValueError, OSError, InvalidParameterTypeException,
                  InvalidParameterValueException, InvalidQosOverridesError)


def _program(args: Sequence[str] | None) -> str:
    argv = list(args) if args else sys.argv
    return Path(argv[0]).name if argv and argv[0] else "gt_fdi"


PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _stop_with_launcher() -> bool:
    """When started by a :class:`gt_fdi.launch.Graph`, have the kernel send SIGTERM when the
    launcher dies (prctl PR_SET_PDEATHSIG, Linux). False if the launcher is already gone."""
    launcher = os.environ.get(PARENT_ENV, "")
    if not launcher.isdigit() or not sys.platform.startswith("linux"):
        return True
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM),
                                                0, 0, 0)
    except (OSError, AttributeError):
        return True  # no prctl: the launcher's own stop is the only one
    return os.getppid() == int(launcher)


#: how long a simulator that has published its last sample waits before it shuts its process
#: down (``exit_on_end``), so that nodes sharing the process (the one-process graph) still
#: handle that sample; steady time, as /clock stops with the simulator
END_LINGER_S = 1.0


def shutdown_after_last_sample(node: Node) -> None:
    """Shut ``node``'s context down :data:`END_LINGER_S` seconds from now."""
    from rclpy.clock import Clock, ClockType

    def shutdown() -> None:
        timer.cancel()
        node.context.try_shutdown()

    timer = node.create_timer(END_LINGER_S, shutdown, clock=Clock(clock_type=ClockType.STEADY_TIME))


def run_nodes(factories: Sequence[Callable[[], Node]], args: list[str] | None = None) -> int:
    """Build the nodes of ``factories`` in one process and spin them in one executor.

    Returns 0 after a clean shutdown, 2 when a node refused to start (one line on stderr).
    A stop signal ends with status 0 and no traceback at any message rate: an error raised by
    a callback that raced the shutdown (e.g. a publish on the just-invalidated context) is part
    of stopping, and further signals are ignored while the nodes clean up (a recorder finishes
    its file).
    """
    if hasattr(signal, "SIGUSR1"):
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    if not _stop_with_launcher():
        print(f"{_program(args)}: its launcher has already exited; not starting",
              file=sys.stderr, flush=True)
        return 0
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _stop_between_callbacks)
    rclpy.init(args=args if args is not None else sys.argv)
    executor = SingleThreadedExecutor()
    nodes: list[Node] = []
    started = False
    try:
        for factory in factories:
            nodes.append(factory())
            executor.add_node(nodes[-1])
        started = True
        freeze_startup_objects()
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except STARTUP_ERRORS as exc:
        if started and not rclpy.ok():
            return 0  # raised while stopping
        if started:
            raise
        print(f"{_program(args)}: refusing to start: {exc}", file=sys.stderr, flush=True)
        return 2
    except Exception:
        if rclpy.ok():
            raise
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        try:
            for node in nodes:
                node.destroy_node()
            executor.shutdown()
        finally:
            rclpy.try_shutdown()
    return 0


def _stop_between_callbacks(signum: int, frame: object) -> None:
    """Python's part of SIGINT: nothing (rclpy's handler shuts the context down)."""


def freeze_startup_objects() -> None:
    """Collect once, then exempt every object alive now from later collections."""
    gc.collect()
    gc.freeze()


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run the one node ``factory`` builds until SIGINT/SIGTERM (see :func:`run_nodes`)."""
    return run_nodes([factory], args)
