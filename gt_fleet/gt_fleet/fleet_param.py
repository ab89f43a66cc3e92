"""Parameters both fleet nodes share: the fleet file and site names."""

from __future__ import annotations

import re
from pathlib import Path

from gt_fdi.paths import project_root
from gt_fdi_ros.params import Param

#: the fleet an empty ``fleet`` parameter means
DEMO_FLEET = "fleets/demo.toml"
_SITE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def fleet_path(value: str) -> Path:
    """The fleet file a ``fleet`` value names (empty: the shipped demo fleet)."""
    return Path(value) if value else project_root() / DEMO_FLEET


def _fleet_ok(value: str) -> str | None:
    if value and not Path(value).is_file():
        return f"fleet file {value!r} does not exist"
    return None


def _site_ok(value: str) -> str | None:
    if value and not _SITE.match(value):
        return f"{value!r} is not a site name (a letter, then letters, digits or '_')"
    return None


def _sites_ok(value: str) -> str | None:
    for name in filter(None, (s.strip() for s in value.split(","))):
        why = _site_ok(name)
        if why:
            return why
    return None


def site_list(value: str) -> list[str]:
    """The site names of a comma-separated ``sites`` value (empty: none named)."""
    return [s.strip() for s in value.split(",") if s.strip()]


FLEET = Param("", "fleet file (TOML, fleets/README.md); empty = the shipped demo fleet",
              read_only=True, check=_fleet_ok, allowed="empty, or an existing file")
SITE_NAME = Param("", "site name", read_only=True, check=_site_ok,
                  allowed="empty, or a letter then letters, digits or '_'")
SITES = Param("", "sites to simulate, comma-separated; empty = every site of the fleet",
              read_only=True, check=_sites_ok,
              allowed="empty, or site names separated by commas")
