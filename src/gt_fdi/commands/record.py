"""``gt-fdi record``: record the contract topics (or others) to an MCAP bag.

Translates the options into ``--ros-args`` parameters of the ``gt_fdi_ros record`` executable
(resolved through the ament index as ``ros2 run`` would) and replaces this process with it;
stop it with Ctrl-C (SIGINT) or SIGTERM, which closes the bag properly. No rclpy import here.
"""

from __future__ import annotations

import argparse
import os
import sys

from gt_fdi.commands.replay import ros_param
from gt_fdi.launch import exec_installed


def ros_args(args: argparse.Namespace) -> list[str]:
    """The ``--ros-args ...`` list for the record node."""
    out = ["--ros-args"]
    if args.output:
        out += ros_param("output", os.path.abspath(args.output))
    if args.topics:
        out += ros_param("topics", list(args.topics))
    if args.directory:
        out += ros_param("directory", True)
    if args.overwrite:
        out += ros_param("overwrite", True)
    out += ros_param("compression", args.compression)
    out += ros_param("flush_interval", float(args.flush_interval))
    if args.use_sim_time:
        out += ros_param("use_sim_time", True)
    if args.namespace:
        out += ["-r", f"__ns:={args.namespace}"]
    return out


def run(args: argparse.Namespace) -> int:
    if args.flush_interval <= 0:
        print("gt-fdi record: --flush-interval must be > 0", file=sys.stderr)
        return 2
    return exec_installed("gt-fdi record", "gt_fdi_ros", "record", ros_args(args),
                          args.print_command)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``record`` parser."""
    p = subparsers.add_parser(
        "record",
        help="record topics to an MCAP bag (rosbag2-compatible) until Ctrl-C",
        description="Record the contract topics (gt/measurements, gt/fault_truth, "
        "fdi/residuals, fdi/fault, /diagnostics; relative names in --namespace) or the given "
        "ones. Topics that appear later are picked up. Exit status: 0 ok, 1 write error while "
        "recording (what was written is kept), 2 output cannot be created.",
    )
    p.add_argument("-o", "--output", help="bag file (.mcap), or folder with --directory "
                   "(default runs/<timestamp>.mcap)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="topics to record")
    p.add_argument("--directory", action="store_true",
                   help="write a rosbag2 directory (metadata.yaml + .mcap)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing output")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    p.add_argument("--flush-interval", type=float, default=1.0,
                   help="write the pending chunk at least this often [s] (default 1)")
    p.add_argument("--use-sim-time", action="store_true", help="log times from /clock")
    p.add_argument("--namespace", help="namespace the relative topic names are resolved in")
    p.add_argument("--print-command", action="store_true",
                   help="print the node command line instead of running it")
    p.set_defaults(func=run)
