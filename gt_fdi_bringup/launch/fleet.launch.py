"""Launch a fleet: one FDI process per site (namespace ``/<site>``) and the fleet simulator.

    ros2 launch gt_fdi_bringup fleet.launch.py fleet:=/path/fleets/demo.toml
    ros2 launch gt_fdi_bringup fleet.launch.py fleet:=/path/big.toml sites:=north,south \\
        simulator:=false

The processes, the arguments and their defaults come from
:data:`gt_fdi.fleet_graph.FLEET_GRAPH`, the same description ``gt-fdi fleet`` starts
(docs/fleet.md).
"""

from gt_fdi.fleet_graph import FLEET_GRAPH


def _nodes(context):
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    values = {a.name: LaunchConfiguration(a.name).perform(context)
              for a in FLEET_GRAPH.arguments}
    return [Node(package=n.spec.package, executable=n.spec.executable, name=n.spec.name,
                 namespace=n.namespace, parameters=[*n.params_files, n.parameters],
                 output="screen", emulate_tty=True)
            for n in FLEET_GRAPH.plan(values)]


def generate_launch_description():
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    args = [DeclareLaunchArgument(a.name, default_value=a.default, description=a.description,
                                  choices=list(a.choices) or None)
            for a in FLEET_GRAPH.arguments]
    return LaunchDescription([*args, OpaqueFunction(function=_nodes)])
