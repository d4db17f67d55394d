"""The ROS 2 bridge: the stack's topics as a ROS 2 node on rmw_zenoh's wire format (issue 26)."""
