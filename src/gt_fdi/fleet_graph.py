"""The fleet graph as plain data: one fleet simulator and one FDI process per site.

``ros2 launch gt_fdi_bringup fleet.launch.py fleet:=fleets/demo.toml`` (a launch_ros file) and
``gt-fdi fleet --fleet fleets/demo.toml`` (the project's process launcher) both start
:data:`FLEET_GRAPH`'s plan: a site is a namespace (``/<site>/...``) and a process
(``fleet_fdi_node``), so K sites are K FDI processes; the simulator publishes every selected
site's measurement arrays from one process. ``sites`` selects sites, ``simulator`` and ``fdi``
select the sides, so one fleet can be split over hosts (docs/fleet.md). No ROS import here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from gt_fdi.graph import Argument, GraphArgumentError, NodeLaunch, NodeSpec, resolve_arguments

FLEET_PACKAGE = "gt_fleet"
SIM = NodeSpec(FLEET_PACKAGE, "fleet_sim_node", "fleet_sim_node", simulator=True,
               clock_source=True)
FDI = NodeSpec(FLEET_PACKAGE, "fleet_fdi_node", "fleet_fdi_node")


def fleet_site_names(path: str | Path) -> tuple[str, ...]:
    """The site names of a fleet file, in file order (:mod:`gt_fdi.fleet.spec` reads it)."""
    from gt_fdi.fleet.spec import load_fleet

    return tuple(s.name for s in load_fleet(path).sites)


def _flag(args: Mapping[str, str], name: str) -> bool:
    return args[name] == "true"


@dataclass(frozen=True)
class FleetGraph:
    arguments: tuple[Argument, ...]
    sim: NodeSpec = SIM
    fdi: NodeSpec = FDI

    def selected_sites(self, args: Mapping[str, str], names: Sequence[str]) -> list[str]:
        """The sites named by ``args["sites"]`` (comma-separated; empty = all), file order."""
        wanted = [s.strip() for s in args["sites"].split(",") if s.strip()]
        unknown = [s for s in wanted if s not in names]
        if unknown:
            raise GraphArgumentError(f"launch argument sites names unknown site(s) "
                                     f"{', '.join(unknown)}; the fleet file has "
                                     f"{', '.join(names)}")
        return [s for s in names if not wanted or s in wanted]

    def plan(self, values: Mapping[str, str] | None = None,
             site_names: Callable[[str], Sequence[str]] = fleet_site_names) -> list[NodeLaunch]:
        """The processes to start for launch argument ``values`` (strings, as launch gives
        them; missing ones take their defaults): one ``fleet_fdi_node`` per selected site in
        namespace ``/<site>``, then the simulator (root namespace) for the same sites."""
        args = resolve_arguments(self.arguments, values)
        if not args["fleet"]:
            raise GraphArgumentError("launch argument fleet (the fleet file) is required")
        try:
            speed = float(args["speed"])
        except ValueError:
            raise GraphArgumentError(f"launch argument speed must be a number; got "
                                     f"{args['speed']!r}") from None
        names = list(site_names(args["fleet"]))  # valid namespaces (the fleet file checks)
        sites = self.selected_sites(args, names)
        files = (args["params_file"],) if args["params_file"] else ()
        sim_time = _flag(args, "use_sim_time")
        out = []
        if _flag(args, "fdi"):
            for site in sites:
                params: dict[str, object] = {"fleet": args["fleet"], "site": site,
                                             "use_sim_time": sim_time}
                if args["model_dir"]:
                    params["model_dir"] = args["model_dir"]
                out.append(NodeLaunch(self.fdi, site, files, params))
        if _flag(args, "simulator"):
            params = {"fleet": args["fleet"], "sites": ",".join(sites), "speed": speed}
            if sim_time:
                params["publish_clock"] = True
            out.append(NodeLaunch(self.sim, "", files, params))
        return out


#: The fleet graph. Start order: the site FDI processes first, the simulator last.
FLEET_GRAPH = FleetGraph(arguments=(
    Argument("fleet", "", "fleet file (TOML, format in docs/fleet.md); required"),
    Argument("sites", "", "comma-separated sites to run here; empty = every site of the file"),
    Argument("simulator", "true", "start fleet_sim_node for the selected sites (false on a "
             "host that runs FDI only, or on real plants)", ("true", "false")),
    Argument("fdi", "true", "start one fleet_fdi_node per selected site (false on a host "
             "that only simulates)", ("true", "false")),
    Argument("speed", "1.0", "simulator rate factor (1 = 12.5 Hz per turbine)"),
    Argument("use_sim_time", "false", "FDI nodes follow /clock, which the simulator then "
             "publishes", ("true", "false")),
    Argument("model_dir", "", "model directory for the FDI nodes; empty = shipped models"),
    Argument("params_file", "", "parameter file given to every fleet process; empty = none"),
))
