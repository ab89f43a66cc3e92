"""Launch the gt-fdi graph (ROS 2 Jazzy ``launch`` / ``launch_ros``).

    ros2 launch gt_fdi_bringup gt_fdi.launch.py
    ros2 launch gt_fdi_bringup gt_fdi.launch.py namespace:=turbine_7 simulator:=false
    ros2 launch gt_fdi_bringup gt_fdi.launch.py scenario:=/path/f3.toml speed:=10.0 \\
        use_sim_time:=true

The nodes, the arguments and the parameter file come from :data:`gt_fdi.graph.GRAPH`, the same
description ``gt-fdi demo`` starts; arguments and their defaults: docs/interfaces.md.
"""

from gt_fdi_bringup.launch_description import describe

from gt_fdi.graph import GRAPH


def generate_launch_description():
    return describe(GRAPH)
