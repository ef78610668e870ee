# Put the project's venv and built ROS 2 workspace into the current shell.
#   source scripts/activate.sh
# Works from any directory; safe to source more than once.
_push_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
if [ ! -x "$_push_root/.venv/bin/python" ]; then
    echo "activate.sh: no venv at $_push_root/.venv; run 'make setup' first" >&2
    return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
. "$_push_root/.venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
case ":${CMAKE_PREFIX_PATH:-}:" in
    *":$VIRTUAL_ENV:"*) ;;
    *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
esac
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export PUSH_ROOT="$_push_root"
if [ -f "$_push_root/ros2_ws/install/local_setup.bash" ] && [ -n "${BASH_VERSION:-}" ]; then
    # shellcheck disable=SC1091
    . "$_push_root/ros2_ws/install/local_setup.bash"
elif [ -f "$_push_root/ros2_ws/install/local_setup.sh" ]; then
    COLCON_CURRENT_PREFIX="$_push_root/ros2_ws/install" . "$_push_root/ros2_ws/install/local_setup.sh"
fi
# The TEST-ONLY interface packages of the graph tests' stand-ins, when built
# (tests/interfaces/README.md; never on the cell).
if [ -f "$_push_root/tests/interfaces/install/local_setup.bash" ] && [ -n "${BASH_VERSION:-}" ]; then
    # shellcheck disable=SC1091
    . "$_push_root/tests/interfaces/install/local_setup.bash"
fi
# The node and tool executables (ros2_ws/install/<pkg>/lib/<pkg>/<exe>, what `ros2 run`
# runs) by name: segmentation_node, push_experiment, record_synthetic_scenes, ...
for _push_lib in "$_push_root"/ros2_ws/install/*/lib/*/; do
    _push_pkg="$(basename "$_push_lib")"
    [ "$_push_pkg" = python3.11 ] && continue
    case ":$PATH:" in
        *":${_push_lib%/}:"*) ;;
        *) PATH="${_push_lib%/}:$PATH" ;;
    esac
done
export PATH
unset _push_root _push_lib _push_pkg
