"""The shipped fleet Foxglove layout (docs/foxglove/fleet-layout.json) fits the fleet graph:
every panel in the tree is configured, and every message path names a topic the fleet nodes
publish for a site of the demo fleet, a field of that topic's message, and an index inside
the site's turbines."""

from __future__ import annotations

import json
import re
from pathlib import Path

from gt_fdi_msgs.msg import (
    FaultIsolationArray,
    FaultTruthArray,
    FleetStatus,
    GasTurbineMeasurementArray,
    ResidualsArray,
)
from gt_fleet.fleet_param import fleet_path

from gt_fdi.fleet.spec import load_fleet
from gt_fleet import fdi_node, sim_node

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove" / "fleet-layout.json"
PATH = re.compile(r"^/(\w+)/([\w/]+?)(?:\.(\w+)(?:\[(\d+)\])?)?$")
TOPICS = {sim_node.MEASUREMENT_ARRAY: GasTurbineMeasurementArray,
          sim_node.TRUTH_ARRAY: FaultTruthArray, fdi_node.RESIDUAL_ARRAY: ResidualsArray,
          fdi_node.FAULT_ARRAY: FaultIsolationArray, fdi_node.STATUS: FleetStatus}


def panels(node) -> list[str]:  # noqa: ANN001 - a layout tree node: str or split dict
    if isinstance(node, str):
        return [node]
    return panels(node["first"]) + panels(node["second"])


def test_fleet_layout_panels_are_configured_and_paths_resolve() -> None:
    doc = json.loads(LAYOUT.read_text())
    config = doc["configById"]
    assert sorted(panels(doc["layout"])) == sorted(config)
    paths = [p["value"] for panel in config.values() for p in panel.get("paths", [])]
    paths += [panel["topicPath"] for panel in config.values() if "topicPath" in panel]
    assert len(paths) >= 12
    sites = {s.name: s for s in load_fleet(fleet_path("")).sites}
    for path in paths:
        m = PATH.match(path)
        assert m, path
        site, topic, field, index = m.groups()
        assert site in sites, f"{path}: no site {site} in the demo fleet"
        assert topic in TOPICS, f"{path}: the fleet nodes publish no {topic}"
        if field is None:
            continue
        types = TOPICS[topic].get_fields_and_field_types()
        assert field in types, f"{path}: {TOPICS[topic].__name__} has no field {field}"
        if index is not None:
            assert types[field].startswith("sequence<"), path
            assert int(index) < len(sites[site].turbines), f"{path}: beyond the site's turbines"
