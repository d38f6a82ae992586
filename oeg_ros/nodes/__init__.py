"""ROS 2 nodes of oeg_ros: thin wrappers that convert messages and call the core."""
