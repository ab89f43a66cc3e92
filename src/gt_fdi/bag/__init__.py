"""Bag I/O core: ROS 2 MCAP bags (rosbag2-compatible) written and read as bytes, no ROS import.

The ROS recorder/replay nodes are thin adapters: they serialise with rclpy and hand CDR
bytes to :class:`BagWriter`, and publish the bytes and type names :class:`BagReader` yields.
"""

from gt_fdi.bag.errors import BagError, BagReadError, BagWriteError, DefinitionNotFoundError
from gt_fdi.bag.msgdef import ament_prefixes, assemble_definition, find_msg_file, resolve_definition
from gt_fdi.bag.qos import INFINITE, parse_qos_yaml, qos_profile, render_qos_yaml
from gt_fdi.bag.reader import BagMessage, BagProblem, BagReader, TopicInfo
from gt_fdi.bag.writer import BagWriter, available_compressions

__all__ = [
    "INFINITE",
    "BagError",
    "BagMessage",
    "BagProblem",
    "BagReadError",
    "BagReader",
    "BagWriteError",
    "BagWriter",
    "DefinitionNotFoundError",
    "TopicInfo",
    "ament_prefixes",
    "assemble_definition",
    "available_compressions",
    "find_msg_file",
    "parse_qos_yaml",
    "qos_profile",
    "render_qos_yaml",
    "resolve_definition",
]
