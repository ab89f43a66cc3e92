"""The package's own files: the launch files describe the core's graphs (single turbine, fleet)
and the parameter file has a ``ros__parameters`` section for every node of the single-turbine
graph (that each key is a parameter the node declares is checked with the nodes themselves, in
the project's tests/ros)."""

import importlib.util
from pathlib import Path

import yaml

from gt_fdi.fleet_graph import FLEET_GRAPH
from gt_fdi.graph import GRAPH

HERE = Path(__file__).resolve().parents[1]


def _launch_module(name: str):
    spec = importlib.util.spec_from_file_location(name.replace(".", "_"), HERE / "launch" / name)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_launch_file_uses_the_core_graph_description():
    assert _launch_module("gt_fdi.launch.py").GRAPH is GRAPH


def test_fleet_launch_file_uses_the_core_fleet_graph():
    assert _launch_module("fleet.launch.py").FLEET_GRAPH is FLEET_GRAPH


def test_parameter_file_has_one_section_per_node():
    doc = yaml.safe_load((HERE / "config" / "gt_fdi.yaml").read_text())
    assert sorted(doc) == sorted(f"/**/{n.name}" for n in GRAPH.nodes)
    assert all("ros__parameters" in section for section in doc.values())
