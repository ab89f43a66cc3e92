"""``gt-fdi fleet``: run a fleet live, one FDI process per site and the fleet simulator.

Starts :data:`gt_fdi.fleet_graph.FLEET_GRAPH`'s plan, the processes ``ros2 launch
gt_fdi_bringup fleet.launch.py fleet:=FILE`` starts, each in its own process group with a log
in the output folder; runs until Ctrl-C (or SIGTERM), ``--seconds`` or a process exits, then
stops them all.
``--print`` prints the command lines instead. ``--sites``, ``--no-simulator`` and ``--no-fdi``
run part of a fleet, e.g. the simulator on one host and the sites' FDI on others
(docs/fleet.md).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from gt_fdi.ament import AmentLookupError
from gt_fdi.fleet_graph import FLEET_GRAPH
from gt_fdi.graph import GraphArgumentError, NodeLaunch
from gt_fdi.launch import Graph, node_command, stop_requests


def register(sub) -> None:
    p = sub.add_parser("fleet", help="run a fleet live: K site FDI processes + the simulator",
                       description=__doc__.split("\n\n")[0])
    p.add_argument("--fleet", required=True, help="fleet file (TOML; format in docs/fleet.md)")
    p.add_argument("--sites", default="", help="comma-separated sites to run (default: all)")
    p.add_argument("--no-simulator", action="store_true", help="FDI processes only")
    p.add_argument("--no-fdi", action="store_true", help="the simulator only")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulator rate factor (default 1 = 12.5 Hz per turbine)")
    p.add_argument("--sim-time", action="store_true",
                   help="the simulator publishes /clock and the FDI nodes follow it")
    p.add_argument("--models", default="", help="model directory (default: shipped models)")
    p.add_argument("--params-file", default="", help="parameter file for every process")
    p.add_argument("--seconds", type=float, default=0.0,
                   help="stop after this many seconds (default: run until Ctrl-C)")
    p.add_argument("--out", help="log folder (default runs/fleet-<time>)")
    p.add_argument("--print", action="store_true", dest="print_only",
                   help="print the command lines and exit")
    p.set_defaults(func=main)


def launch_values(args) -> dict[str, str]:
    """The launch arguments these options stand for (as ``ros2 launch`` would get them)."""
    return {"fleet": str(Path(args.fleet).resolve()), "sites": args.sites,
            "simulator": "false" if args.no_simulator else "true",
            "fdi": "false" if args.no_fdi else "true", "speed": repr(float(args.speed)),
            "use_sim_time": "true" if args.sim_time else "false",
            "model_dir": str(Path(args.models).resolve()) if args.models else "",
            "params_file": str(Path(args.params_file).resolve()) if args.params_file else ""}


def _start(g: Graph, n: NodeLaunch):
    s = n.spec
    return g.start(s.name, s.package, s.executable, n.parameters, n.params_files, n.namespace)


def main(args) -> int:
    try:
        plan = FLEET_GRAPH.plan(launch_values(args))
    except (GraphArgumentError, OSError, ValueError) as exc:
        print(f"gt-fdi fleet: {exc}")
        return 2
    if not plan:
        print("gt-fdi fleet: nothing to start (--no-simulator and --no-fdi)")
        return 2
    if args.print_only:
        try:
            for n in plan:
                s = n.spec
                print(" ".join(node_command(s.name, s.package, s.executable, n.parameters,
                                            n.params_files, n.namespace)))
        except AmentLookupError as exc:
            print(f"gt-fdi fleet: {exc}")
            return 2
        return 0
    root = Path(os.environ.get("GT_FDI_ROOT", "."))
    out = Path(args.out or root / "runs" / time.strftime("fleet-%Y%m%d-%H%M%S"))
    try:
        with Graph("", log_dir=out) as g, stop_requests() as stop:
            for n in plan:
                _start(g, n)
                print(f"started {'/' + n.namespace if n.namespace else ''}/{n.spec.name}")
            print(f"logs in {out}; Ctrl-C stops the fleet")
            deadline = time.monotonic() + args.seconds if args.seconds > 0 else None
            while not stop.is_set() and all(p.alive() for p in g.procs.values()):
                if deadline is not None and time.monotonic() >= deadline:
                    break
                time.sleep(0.2)
            dead = [p for p in g.procs.values() if not p.alive()]
            g.stop()
    except AmentLookupError as exc:
        print(f"gt-fdi fleet: {exc}")
        return 2
    for p in dead:
        print(f"gt-fdi fleet: {p.name} exited with {p.popen.returncode}:\n{p.tail()}")
    return 1 if dead else 0
