"""The test session's ROS domains: each pytest-xdist worker of ``./gt test`` on its own."""

from __future__ import annotations

import os

import pytest
from conftest import worker_domain


def test_workers_get_the_next_domains_inside_the_valid_range():
    assert [worker_domain(5, f"gw{i}") for i in range(3)] == [5, 6, 7]
    assert worker_domain(101, "gw0") == 101 and worker_domain(101, "gw1") == 1
    for base in range(1, 102):
        got = [worker_domain(base, f"gw{i}") for i in range(8)]
        assert len(set(got)) == 8 and all(1 <= d <= 101 for d in got), (base, got)


@pytest.mark.skipif(not os.environ.get("PYTEST_XDIST_WORKER")
                    or not os.environ.get("GT_FDI_TEST_DOMAIN_BASE"),
                    reason="not on a worker of a session that picked its domain")
def test_this_worker_runs_in_its_own_domain():
    assert int(os.environ["ROS_DOMAIN_ID"]) == worker_domain(
        int(os.environ["GT_FDI_TEST_DOMAIN_BASE"]), os.environ["PYTEST_XDIST_WORKER"])
