"""``colcon test`` over the ROS packages, as a ROS user runs it: every package runs tests,
each Python package a flake8 lint test and gt_fdi_msgs a lint of its definitions, and all pass."""

from __future__ import annotations

import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {"msgs": "gt_fdi_msgs", "gt_fdi_ros": "gt_fdi_ros", "gt_sim_node": "gt_sim_node",
            "fdi_residual_node": "fdi_residual_node",
            "fdi_classifier_node": "fdi_classifier_node", "gt_fleet": "gt_fleet",
            "gt_fdi_bringup": "gt_fdi_bringup"}


@pytest.mark.slow
def test_colcon_test_runs_and_passes_every_package(tmp_path):
    results = tmp_path / "results"
    r = subprocess.run(
        ["colcon", "--log-base", str(tmp_path / "log"), "test", "--merge-install",
         "--base-paths", *(str(ROOT / d) for d in PACKAGES), "--build-base", str(ROOT / "build"),
         "--install-base", str(ROOT / "install"), "--test-result-base", str(results),
         "--return-code-on-test-failure", "--event-handlers", "console_direct-",
         "--pytest-args", "-p", "no:cacheprovider"],
        cwd=tmp_path, capture_output=True, text=True, timeout=540, env=dict(os.environ))
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    for pkg in PACKAGES.values():
        if pkg == "gt_fdi_msgs":
            xml = sorted(results.glob(f"{pkg}/Testing/*/Test.xml"))
            assert xml, f"{pkg}: no ctest results"
            tests = ET.parse(xml[-1]).getroot().iter("Test")
            assert [t.get("Status") for t in tests if t.get("Status")] == ["passed"], pkg
            continue
        suite = ET.parse(results / pkg / "pytest.xml").getroot()
        cases = {c.get("name") for c in suite.iter("testcase")}
        assert "test_flake8" in cases and len(cases) >= 2, (pkg, cases)
        assert all(not list(c) for c in suite.iter("testcase")), pkg
