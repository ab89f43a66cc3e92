"""Ament index lookups done the way ``ros2 run`` does them, without importing ROS.

A package is installed in a prefix when ``<prefix>/share/ament_index/resource_index/packages/
<pkg>`` exists; its executables are the executable files in ``<prefix>/lib/<pkg>/``. Prefixes
come from ``AMENT_PREFIX_PATH`` (first match wins).
"""

from __future__ import annotations

import os
from pathlib import Path

#: The project's ROS packages and the executables each must install.
PACKAGES: dict[str, tuple[str, ...]] = {
    "gt_fdi_msgs": (),
    "gt_fdi_ros": ("doctor_probe", "record", "replay"),
    "gt_sim_node": ("gt_sim_node",),
    "fdi_residual_node": ("fdi_residual_node",),
    "fdi_classifier_node": ("fdi_classifier_node",),
    "gt_fleet": ("fleet_fdi_node", "fleet_sim_node"),
    "gt_fdi_bringup": ("graph",),
}


class AmentLookupError(LookupError):
    """A package or executable cannot be found in the ament index."""


def prefixes(env: dict[str, str] | None = None) -> list[Path]:
    raw = (env if env is not None else os.environ).get("AMENT_PREFIX_PATH", "")
    return [Path(p) for p in raw.split(os.pathsep) if p]


def package_prefix(pkg: str, env: dict[str, str] | None = None) -> Path:
    """Return the prefix that holds ``pkg``, or raise :class:`AmentLookupError`."""
    pre = prefixes(env)
    if not pre:
        raise AmentLookupError("AMENT_PREFIX_PATH is empty or unset (enter the environment: "
                               "./gt run ... or eval \"$(./gt env)\")")
    for p in pre:
        if (p / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file():
            return p
    raise AmentLookupError(f"package '{pkg}' not found in AMENT_PREFIX_PATH="
                           f"{os.pathsep.join(map(str, pre))}")


def resolve_executable(pkg: str, exe: str, env: dict[str, str] | None = None) -> Path:
    """Return ``<prefix>/lib/<pkg>/<exe>`` as ``ros2 run pkg exe`` would find it."""
    path = package_prefix(pkg, env) / "lib" / pkg / exe
    if not path.is_file():
        raise AmentLookupError(f"executable '{exe}' of package '{pkg}' not found at {path}")
    if not os.access(path, os.X_OK):
        raise AmentLookupError(f"{path} exists but is not executable")
    return path
