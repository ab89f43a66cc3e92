"""Run gt-fdi nodes as a process: init rclpy, spin, shut down cleanly, refuse to start clearly.

rclpy's own signal handlers (installed by ``rclpy.init``) turn SIGINT and SIGTERM into a
shutdown of the context, which ends the spin; the runner then destroys the nodes and exits 0.
A node that cannot start prints one line, ``<executable>: refusing to start: <reason>``, and
the process exits with status 2 (no traceback).

Once the nodes are built, everything allocated so far (Python, rclpy, numpy, torch, the models:
a few hundred thousand objects) is moved out of the garbage collector's reach
(:func:`gc.freeze`): a full collection then only walks what the node allocated since, instead
of stopping the executor for a good part of a second (docs/fleet.md, "Where the latency
goes").
"""

from __future__ import annotations

import gc
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos_overriding_options import InvalidQosOverridesError

from gt_fdi_ros.params import StartupError

#: Errors raised while a node is built that mean "this configuration cannot start".
STARTUP_ERRORS = (StartupError, ValueError, OSError, InvalidParameterTypeException,
                  InvalidParameterValueException, InvalidQosOverridesError)


def _program(args: Sequence[str] | None) -> str:
    argv = list(args) if args else sys.argv
    return Path(argv[0]).name if argv and argv[0] else "gt_fdi"


def run_nodes(factories: Sequence[Callable[[], Node]], args: list[str] | None = None) -> int:
    """Build the nodes of ``factories`` in one process and spin them in one executor.

    Returns 0 after a clean shutdown, 2 when a node refused to start (one line on stderr).
    A stop signal ends with status 0 and no traceback at any message rate: an error raised by
    a callback that raced the shutdown (e.g. a publish on the just-invalidated context) is part
    of stopping, and further signals are ignored while the nodes clean up (a recorder finishes
    its file).
    """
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


def freeze_startup_objects() -> None:
    """Collect once, then exempt every object alive now from later collections."""
    gc.collect()
    gc.freeze()


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run the one node ``factory`` builds until SIGINT/SIGTERM (see :func:`run_nodes`)."""
    return run_nodes([factory], args)
