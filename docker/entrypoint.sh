#!/bin/bash
# Source ROS and the workspace, then run the command (e.g. ros2 run kite_control controller).
set -e
source /opt/ros/kilted/setup.bash
source /ws/install/setup.bash
exec "$@"
