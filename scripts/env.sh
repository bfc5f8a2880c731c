# Source this after scripts/setup.sh: the environment the nodes, tools and tests run in.
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export VIRTUAL_ENV="${MERGE_VENV:-$ROOT/.venv}"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# install/setup.bash adds our packages and LD_LIBRARY_PATH for the generated typesupport libraries (no RPATH)
# shellcheck disable=SC1091
set +u; COLCON_TRACE= source "$ROOT/install/setup.bash" 2>/dev/null; set -u 2>/dev/null || true
# the tools' commands (merge_run, merge_check, merge_replay, merge_evaluate, ...: the console scripts of these
# packages' setup.py): ament_python installs them in lib/<package>, where `ros2 run` looks, not on PATH
for pkg in merge_launch merge_recorder merge_offline merge_report; do export PATH="$ROOT/install/$pkg/lib/$pkg:$PATH"; done
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# DDS on this machine only: shared memory and loopback UDP (config/fastdds_localhost.xml binds nothing else)
export FASTRTPS_DEFAULT_PROFILES_FILE="$ROOT/config/fastdds_localhost.xml"
export FASTDDS_DEFAULT_PROFILES_FILE="$FASTRTPS_DEFAULT_PROFILES_FILE"
unset ROS_AUTOMATIC_DISCOVERY_RANGE
export ROS_LOG_DIR="${ROS_LOG_DIR:-$ROOT/log/ros}"
export PYTHONDONTWRITEBYTECODE=1
export MERGE_CACHE_DIR="${MERGE_CACHE_DIR:-$ROOT/build/cache}"   # generated SUMO network
