"""Launch a fleet: one FDI process per site (namespace ``/<site>``) and the fleet simulator.

    ros2 launch gt_fdi_bringup fleet.launch.py fleet:=/path/fleets/demo.toml
    ros2 launch gt_fdi_bringup fleet.launch.py fleet:=/path/big.toml sites:=north,south \\
        simulator:=false

The processes, the arguments and their defaults come from
:data:`gt_fdi.fleet_graph.FLEET_GRAPH`, the same description ``gt-fdi fleet`` starts
(docs/fleet.md).
"""

from gt_fdi_bringup.launch_description import describe

from gt_fdi.fleet_graph import FLEET_GRAPH


def generate_launch_description():
    return describe(FLEET_GRAPH)
