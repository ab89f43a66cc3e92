"""bench_fleet's probe reads a site array's stamp and turbine count from its serialized bytes
(``cdr_head``): the same values the deserialized message holds, for every padding of the
frame_id and for each array type the probe takes raw."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from gt_fdi_msgs.msg import FaultIsolationArray, FaultTruthArray, GasTurbineMeasurementArray
from rclpy.serialization import serialize_message

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench"))
from bench_fleet import cdr_head  # noqa: E402


@pytest.mark.parametrize("cls", [GasTurbineMeasurementArray, FaultIsolationArray,
                                 FaultTruthArray])
@pytest.mark.parametrize("frame", ["", "a", "ab", "abc", "site_a", "north_west7"])
@pytest.mark.parametrize("n", [0, 1, 3])
def test_cdr_head_reads_the_stamp_and_the_number_of_ids(cls, frame, n):
    m = cls()
    m.header.stamp.sec, m.header.stamp.nanosec = 1_765_000_123, 987_654_321
    m.header.frame_id = frame
    m.ids = [f"t{i:02d}" for i in range(n)]
    m.sample = list(range(n))
    assert cdr_head(serialize_message(m)) == (1_765_000_123_987_654_321, n)


def test_cdr_head_refuses_what_is_not_a_cdr_message():
    with pytest.raises(ValueError, match="not a CDR message"):
        cdr_head(b"\x00\x07" + bytes(30))
    with pytest.raises(ValueError, match="not a CDR message"):
        cdr_head(b"\x00\x01")
