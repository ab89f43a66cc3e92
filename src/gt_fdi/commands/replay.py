"""``gt-fdi replay BAG``: play a recorded bag back into the graph.

Translates the options into ``--ros-args`` parameters of the ``gt_fdi_ros replay`` executable
(resolved through the ament index as ``ros2 run`` would) and replaces this process with it, so
signals, output and the exit status are the node's. This module never imports rclpy.
"""

from __future__ import annotations

import argparse
import os
import sys

from gt_fdi.launch import exec_installed, ros_value


def ros_param(name: str, value: object) -> list[str]:
    """``-p name:=value`` with the value written as YAML (JSON strings/lists are valid YAML,
    so paths that look like numbers or booleans stay strings; floats keep a decimal point)."""
    return ["-p", f"{name}:={ros_value(value)}"]


def ros_args(args: argparse.Namespace) -> list[str]:
    """The ``--ros-args ...`` list for the replay node."""
    out = ["--ros-args"]
    out += ros_param("bag", os.path.abspath(args.bag))
    out += ros_param("rate", float(args.rate))
    out += ros_param("start", float(args.start))
    if args.end is not None:
        out += ros_param("end", float(args.end))
    if args.topics:
        out += ros_param("topics", list(args.topics))
    if args.remap:
        out += ros_param("remap", list(args.remap))
    if args.no_clock:
        out += ros_param("clock", False)
    if args.loop:
        out += ros_param("loop", True)
    if args.allow_partial:
        out += ros_param("allow_partial", True)
    if args.wait_for_subscribers is not None:
        out += ros_param("wait_for_subscribers", int(args.wait_for_subscribers))
    if args.namespace:
        out += ["-r", f"__ns:={args.namespace}"]
    return out


def run(args: argparse.Namespace) -> int:
    if args.rate < 0:
        print("gt-fdi replay: --rate must be >= 0 (0 = as fast as possible, lossless)",
              file=sys.stderr)
        return 2
    if not os.path.exists(args.bag):
        print(f"gt-fdi replay: {args.bag}: no such bag file or directory", file=sys.stderr)
        return 2
    return exec_installed("gt-fdi replay", "gt_fdi_ros", "replay", ros_args(args),
                          args.print_command)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``replay`` parser."""
    p = subparsers.add_parser(
        "replay",
        help="play a recorded bag (.mcap or rosbag2 directory) back into the graph",
        description="Publish the messages of a ROS 2 MCAP bag with their recorded timing and "
        "QoS, and /clock from the bag's log times (for use_sim_time nodes). The bag is "
        "validated first: a damaged file or an unknown message type is refused before "
        "anything is published. Exit status: 0 done, 1 failed while playing, 2 refused.",
    )
    p.add_argument("bag", help="bag file (.mcap) or rosbag2 bag directory")
    p.add_argument("--rate", type=float, default=1.0,
                   help="rate factor (0.5 = half speed, 10 = ten times); 0 = as fast as "
                   "possible without loss (default 1)")
    p.add_argument("--start", type=float, default=0.0,
                   help="start offset from the first message [s]")
    p.add_argument("--end", type=float, default=None, help="end offset from the first message [s]")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these topics")
    p.add_argument("--remap", nargs="+", metavar="FROM:=TO", help="publish a recorded topic "
                   "under another name")
    p.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    p.add_argument("--loop", action="store_true", help="start again at the end")
    p.add_argument("--allow-partial", action="store_true",
                   help="replay the intact part of a truncated or damaged bag")
    p.add_argument("--wait-for-subscribers", type=int, metavar="N", default=None,
                   help="subscribers each topic needs before playing (default: 1 at rate 0)")
    p.add_argument("--namespace", help="namespace of the replay node (relative remap targets)")
    p.add_argument("--print-command", action="store_true",
                   help="print the node command line instead of running it")
    p.set_defaults(func=run)
