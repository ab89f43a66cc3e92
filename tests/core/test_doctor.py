"""``gt-fdi doctor`` reports each check on one line and fails without crashing."""

from __future__ import annotations

import os
import subprocess
import sys

from gt_fdi import ament
from gt_fdi.commands import doctor


def _doctor(env):
    return subprocess.run([sys.executable, "-m", "gt_fdi.cli", "doctor"], env=env,
                          capture_output=True, text=True, timeout=120)


def test_wrong_ament_prefix_path_is_reported_not_crashed(tmp_path):
    env = dict(os.environ, AMENT_PREFIX_PATH=str(tmp_path / "nowhere"))
    r = _doctor(env)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr + r.stdout
    lines = r.stdout.strip().splitlines()
    assert all(line.startswith(("OK ", "FAIL")) for line in lines[:-1])
    assert any(line.startswith("FAIL") and "ament package gt_fdi_msgs" in line for line in lines)
    assert any("cannot run the ROS checks" in line for line in lines)
    assert lines[-1].endswith("failed") and not lines[-1].startswith("0 ok")


def test_empty_ament_prefix_path_says_how_to_fix():
    checks = doctor.run_checks(dict(os.environ, AMENT_PREFIX_PATH=""))
    fails = [d for ok, n, d in checks if not ok and n.startswith("ament package")]
    assert fails and all("AMENT_PREFIX_PATH is empty" in d for d in fails)


def test_executable_lookup_like_ros2_run(tmp_path):
    pre = tmp_path / "prefix"
    (pre / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (pre / "share/ament_index/resource_index/packages/demo_pkg").write_text("")
    (pre / "lib/demo_pkg").mkdir(parents=True)
    exe = pre / "lib/demo_pkg/tool"
    exe.write_text("#!/bin/sh\n")
    env = {"AMENT_PREFIX_PATH": f"{tmp_path / 'empty'}{os.pathsep}{pre}"}
    try:
        ament.resolve_executable("demo_pkg", "tool", env)
        raise AssertionError("a non-executable file must not resolve")
    except ament.AmentLookupError as exc:
        assert "not executable" in str(exc)
    exe.chmod(0o755)
    assert ament.resolve_executable("demo_pkg", "tool", env) == exe


def test_healthy_environment_passes_every_check():
    r = _doctor(dict(os.environ))
    assert r.returncode == 0, r.stdout + r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[-1].endswith(" 0 failed")
    names = " ".join(lines)
    for pkg, exes in ament.PACKAGES.items():
        assert f"ament package {pkg}" in names
        for exe in exes:
            assert f"executable {pkg}/{exe}" in names
    assert "dds round trip" in names and "rmw implementation" in names
