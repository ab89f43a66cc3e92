"""``gt-fdi doctor``: check the environment, one line per check, non-zero exit on any failure.

The checks that need ROS (rclpy, the RMW, gt_fdi_msgs, a DDS round trip between two nodes) run
in the ``gt_fdi_ros doctor_probe`` executable, resolved through the ament index as ``ros2 run``
would, so this module never imports rclpy and still reports (instead of crashing) when the ROS
side is broken.
"""

from __future__ import annotations

import importlib.metadata as md
import os
import platform
import subprocess
import sys

from gt_fdi import ament

PROBE_TIMEOUT_S = 60.0


def _version(dist: str) -> str:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return ""


def run_checks(env: dict[str, str] | None = None) -> list[tuple[bool, str, str]]:
    """Return ``(ok, name, detail)`` for every check."""
    env = dict(os.environ if env is None else env)
    out: list[tuple[bool, str, str]] = []
    vi = sys.version_info
    out.append((vi[:2] in ((3, 11), (3, 12)), "python",
                f"{platform.python_implementation()} {platform.python_version()} "
                f"({sys.executable}); supported: 3.11, 3.12"))
    for dist in ("gt-fdi", "numpy", "torch", "mcap", "ros-rclpy"):
        v = _version(dist)
        out.append((bool(v), f"package {dist}", v or "not installed"))
    for pkg, exes in ament.PACKAGES.items():
        try:
            prefix = ament.package_prefix(pkg, env)
            out.append((True, f"ament package {pkg}", str(prefix)))
        except ament.AmentLookupError as exc:
            out.append((False, f"ament package {pkg}", str(exc)))
            continue
        for exe in exes:
            try:
                out.append((True, f"executable {pkg}/{exe}",
                            str(ament.resolve_executable(pkg, exe, env))))
            except ament.AmentLookupError as exc:
                out.append((False, f"executable {pkg}/{exe}", str(exc)))
    out.extend(_probe(env))
    return out


def _probe(env: dict[str, str]) -> list[tuple[bool, str, str]]:
    try:
        exe = ament.resolve_executable("gt_fdi_ros", "doctor_probe", env)
    except ament.AmentLookupError as exc:
        return [(False, "ros probe", f"cannot run the ROS checks: {exc}")]
    try:
        proc = subprocess.run([str(exe)], env=env, capture_output=True, text=True,
                              timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return [(False, "ros probe", f"{exe} did not finish within {PROBE_TIMEOUT_S:.0f} s")]
    except OSError as exc:
        return [(False, "ros probe", f"cannot start {exe}: {exc}")]
    results = []
    for line in proc.stdout.splitlines():
        status, _, rest = line.partition(" ")
        if status in ("OK", "FAIL"):
            name, _, detail = rest.partition(": ")
            results.append((status == "OK", name, detail))
    if proc.returncode != 0 and not any(not ok for ok, _, _ in results):
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        results.append((False, "ros probe", f"exit status {proc.returncode}: {tail}"))
    return results


def register(sub) -> None:
    p = sub.add_parser("doctor", help="check the environment (Python, packages, ROS, DDS)",
                       description=__doc__.splitlines()[0])
    p.set_defaults(func=main)


def main(args=None) -> int:
    checks = run_checks()
    width = max(len(name) for _, name, _ in checks)
    for ok, name, detail in checks:
        print(f"{'OK  ' if ok else 'FAIL'} {name:<{width}}  {detail}")
    failed = sum(1 for ok, _, _ in checks if not ok)
    print(f"{len(checks) - failed} ok, {failed} failed")
    return 1 if failed else 0
