"""The operator console: plain modules (frames, commands, parameters, set-point relay, service calls, live
state, auth, health) and its web server.

Nothing here imports rclpy; the ROS shell is kite_control.nodes.console_node.
"""
