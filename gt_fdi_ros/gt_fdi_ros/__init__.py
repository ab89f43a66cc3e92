"""ROS 2 glue shared by the gt-fdi nodes, and the record, replay and doctor_probe tools."""
