"""The gt-fdi node graph as plain data, shared by every way of starting it.

``ros2 launch gt_fdi_bringup gt_fdi.launch.py`` (a launch_ros file), ``gt-fdi demo`` and the
project's process launcher (:mod:`gt_fdi.launch`) all read :data:`GRAPH`: the same nodes, the
same launch arguments and the same parameter file (``config/gt_fdi.yaml`` of the
``gt_fdi_bringup`` package), so they start the same graph. No ROS import here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from gt_fdi import ament
from gt_fdi.paths import project_root

BRINGUP = "gt_fdi_bringup"
CONFIG = "config/gt_fdi.yaml"


class GraphArgumentError(ValueError):
    """A launch argument has a value the graph cannot use."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: what ``ros2 run`` starts, under which node name.

    ``simulator``: started only with ``simulator:=true``. ``clock_source``: the node publishes
    ``/clock`` itself, so it never runs with ``use_sim_time``.
    """

    package: str
    executable: str
    name: str
    simulator: bool = False
    clock_source: bool = False


@dataclass(frozen=True)
class Argument:
    name: str
    default: str
    description: str
    choices: tuple[str, ...] = ()


@dataclass(frozen=True)
class NodeLaunch:
    """A node as started: namespace, parameter files (in order), then single parameters."""

    spec: NodeSpec
    namespace: str
    params_files: tuple[str, ...]
    parameters: dict[str, object] = field(default_factory=dict)


def resolve_arguments(arguments: tuple[Argument, ...],
                      values: Mapping[str, str] | None) -> dict[str, str]:
    """Launch argument ``values`` over the ``arguments``' defaults, each checked: an unknown
    name or a value outside an argument's choices raises :class:`GraphArgumentError`."""
    args = {a.name: a.default for a in arguments}
    unknown = set(values or {}) - set(args)
    if unknown:
        raise GraphArgumentError(f"unknown launch argument(s) {', '.join(sorted(unknown))}; "
                                 f"known: {', '.join(args)}")
    args.update(values or {})
    for a in arguments:
        if a.choices and args[a.name] not in a.choices:
            raise GraphArgumentError(f"launch argument {a.name} must be one of "
                                     f"{', '.join(a.choices)}; got {args[a.name]!r}")
    return args


def shipped_params_file(env: Mapping[str, str] | None = None) -> Path:
    """The graph YAML: installed in ``share/gt_fdi_bringup`` (as ``ros2 launch`` finds it),
    else the checkout's copy."""
    try:
        path = ament.package_prefix(BRINGUP, dict(env) if env is not None else None)
        return path / "share" / BRINGUP / CONFIG
    except ament.AmentLookupError:
        return project_root() / BRINGUP / CONFIG


@dataclass(frozen=True)
class Graph:
    nodes: tuple[NodeSpec, ...]
    arguments: tuple[Argument, ...]

    def defaults(self) -> dict[str, str]:
        return {a.name: a.default for a in self.arguments}

    def plan(self, values: Mapping[str, str] | None = None,
             env: Mapping[str, str] | None = None) -> list[NodeLaunch]:
        """The nodes to start for launch argument ``values`` (strings, as launch gives them;
        missing ones take their defaults), in start order."""
        args = resolve_arguments(self.arguments, values)
        try:
            speed = float(args["speed"]) if args["speed"] else None
        except ValueError:
            raise GraphArgumentError(f"launch argument speed must be a number; got "
                                     f"{args['speed']!r}") from None
        sim_time = args["use_sim_time"] == "true"
        files = (args["params_file"] or str(shipped_params_file(env)),)
        out = []
        for spec in self.nodes:
            if spec.simulator and args["simulator"] != "true":
                continue
            params: dict[str, object] = {}
            if spec.clock_source:
                if speed is not None:
                    params["speed"] = speed
                if args["scenario"]:
                    params["scenario"] = args["scenario"]
                if sim_time:
                    params["publish_clock"] = True  # the graph's clock, even at speed 1
            else:
                params["use_sim_time"] = sim_time
            out.append(NodeLaunch(spec, args["namespace"], files, params))
        return out


#: The gt-fdi graph. Start order: the FDI nodes first, the simulator last.
GRAPH = Graph(
    nodes=(
        NodeSpec("fdi_classifier_node", "fdi_classifier_node", "fdi_classifier_node"),
        NodeSpec("fdi_residual_node", "fdi_residual_node", "fdi_residual_node"),
        NodeSpec("gt_sim_node", "gt_sim_node", "gt_sim_node", simulator=True,
                 clock_source=True),
    ),
    arguments=(
        Argument("namespace", "", "namespace of every node and topic (e.g. turbine_7)"),
        Argument("use_sim_time", "false", "FDI nodes follow /clock (the simulator or a bag "
                 "replay publishes it)", ("true", "false")),
        Argument("params_file", "", "graph parameter file; empty = the shipped "
                 "config/gt_fdi.yaml"),
        Argument("simulator", "true", "start gt_sim_node (false on a real plant, where a "
                 "driver publishes gt/measurements)", ("true", "false")),
        Argument("scenario", "", "scenario file for the simulator; empty = as in the "
                 "parameter file"),
        Argument("speed", "", "simulator rate factor (1 = 12.5 Hz; > 1 publishes /clock); "
                 "empty = as in the parameter file"),
    ),
)
