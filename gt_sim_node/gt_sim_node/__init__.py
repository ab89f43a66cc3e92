"""Gas turbine simulator node: a thin ROS 2 adapter over :mod:`gt_fdi.plant`."""
