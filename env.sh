# source env.sh: a shell in which the built packages import, the node executables run and `kite` works.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -f "$ROOT/ros2_ws/install/setup.bash" ]; then
  echo "env.sh: no build yet; run 'make build' first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$ROOT/scripts/ros_env.sh"
# colcon's setup script adds the built packages (PYTHONPATH, LD_LIBRARY_PATH, AMENT_PREFIX_PATH).
# It reads unset variables, so it runs without `set -u` (restored after, for scripts that use it).
case $- in *u*) _kite_nounset=1; set +u ;; *) _kite_nounset= ;; esac
# shellcheck disable=SC1091
COLCON_TRACE= source "$ROOT/ros2_ws/install/setup.bash"
[ -n "$_kite_nounset" ] && set -u
unset _kite_nounset
