"""ROS 2 node shells: parameters, topics and timers wired to the plain-Python core."""
