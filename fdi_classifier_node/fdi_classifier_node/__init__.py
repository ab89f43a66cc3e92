"""fdi_classifier_node: thin ROS 2 adapter over the gt_fdi core."""
