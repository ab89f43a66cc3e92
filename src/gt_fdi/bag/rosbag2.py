"""rosbag2 bag metadata (Jazzy, version 9): ``metadata.yaml`` and the MCAP ``rosbag2`` record.

The same document (without the ``rosbag2_bagfile_information`` wrapper) is stored in the MCAP
file as a Metadata record named ``rosbag2`` under the key ``serialized_metadata``; rosbag2's
MCAP plugin reads the metadata version from it, which tells it how to decode the channels'
``offered_qos_profiles`` (names in version 9, integers before).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from gt_fdi.bag.qos import parse_qos_yaml

__all__ = ["METADATA_VERSION", "TopicRecord", "bag_metadata", "dump_metadata_yaml"]

METADATA_VERSION = 9
ROS_DISTRO = "jazzy"


@dataclass
class TopicRecord:
    """What the metadata says about one topic."""

    name: str
    type_name: str
    message_count: int
    qos_yaml: str = "[]"
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    extra: dict[str, Any] = field(default_factory=dict)


def bag_metadata(
    *,
    file_names: Sequence[str],
    topics: Sequence[TopicRecord],
    start_ns: int,
    end_ns: int,
    message_count: int,
    compression: str = "",
) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping for one bag made of ``file_names``.

    ``compression`` is rosbag2's *file/message* compression, always empty here: MCAP chunk
    compression is a storage detail that rosbag2 does not list.
    """
    duration = max(0, end_ns - start_ns) if message_count else 0
    start = start_ns if message_count else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": message_count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type_name,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": _qos_list(t.qos_yaml),
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": compression,
        "compression_mode": "",
        "relative_file_paths": list(file_names),
        "files": [
            {
                "path": name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": message_count,
            }
            for name in file_names
        ],
        "custom_data": {},
        "ros_distro": ROS_DISTRO,
    }


def _qos_list(text: str) -> list[dict[str, Any]]:
    try:
        return parse_qos_yaml(text)
    except ValueError:
        return []


def dump_metadata_yaml(info: dict[str, Any], *, wrapped: bool = True) -> str:
    """YAML text of a metadata mapping (``wrapped``: under ``rosbag2_bagfile_information``)."""
    import yaml

    doc = {"rosbag2_bagfile_information": info} if wrapped else info
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, width=1000)
