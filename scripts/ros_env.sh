# Environment for the ROS 2 Kilted wheels in .venv (sourced by env.sh and scripts/setup.sh).
ROOT="${ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
VENV="$ROOT/.venv"
export VIRTUAL_ENV="$VENV"
export PATH="$VENV/bin:$ROOT/bin:$PATH"
_site="$VENV/lib/python3.11/site-packages"
# The wheels' .pth hook re-executes Python with these set; setting them here saves the re-exec
# and gives processes started by other means (colcon, subprocess) the same libraries.
_libs="$VENV/lib"
for d in "$_site"/ros_*.libs; do [ -d "$d" ] && _libs="$_libs:$d"; done
export LD_LIBRARY_PATH="$_libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# DDS traffic stays on this machine unless the operator widens it (see README, real hardware).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _site _libs d
