"""The launch description of a graph description of the core (``gt_fdi.graph.GRAPH``,
``gt_fdi.fleet_graph.FLEET_GRAPH``): its arguments declared with their defaults and choices,
and its planned nodes, started as ``ros2 run`` would with the planned namespace and
parameters. Both launch files of this package are this function applied to their graph."""

from __future__ import annotations


def _nodes(context, graph):
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in graph.arguments}
    return [Node(package=n.spec.package, executable=n.spec.executable, name=n.spec.name,
                 namespace=n.namespace, parameters=[*n.params_files, n.parameters],
                 output="screen", emulate_tty=True)
            for n in graph.plan(values)]


def describe(graph):
    """``LaunchDescription``: one ``DeclareLaunchArgument`` per argument, then the nodes."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction

    args = [DeclareLaunchArgument(a.name, default_value=a.default, description=a.description,
                                  choices=list(a.choices) or None)
            for a in graph.arguments]
    return LaunchDescription([*args, OpaqueFunction(function=_nodes, args=[graph])])
