# Source this file to use the project's ROS environment in a shell:
#   source scripts/env.sh
# It puts .venv/bin first on PATH (the nodes' `#!/usr/bin/env python3` then runs the venv's
# Python, which sees Debian's rospy) and this repository on ROS_PACKAGE_PATH, so that
# `rosrun agv_docking <node>.py` and `roslaunch agv_docking <file>.launch` find it, and the
# action messages setup.sh generates into devel/ on PYTHONPATH and CMAKE_PREFIX_PATH.
_agv_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="$_agv_root/.venv/bin:$PATH"
case ":${ROS_PACKAGE_PATH:-}:" in
  *":$_agv_root:"*) ;;
  *) export ROS_PACKAGE_PATH="$_agv_root${ROS_PACKAGE_PATH:+:$ROS_PACKAGE_PATH}" ;;
esac
# the generated action messages (scripts/gen_actions.py): their Python, their .msg files for
# rosmsg (a catkin devel space), and the actionlib_msgs manifest Debian lacks
case ":${ROS_PACKAGE_PATH}:" in
  *":$_agv_root/devel/share:"*) ;;
  *) export ROS_PACKAGE_PATH="$ROS_PACKAGE_PATH:$_agv_root/devel/share" ;;
esac
case ":${PYTHONPATH:-}:" in
  *":$_agv_root/devel/lib/python3/dist-packages:"*) ;;
  *) export PYTHONPATH="$_agv_root/devel/lib/python3/dist-packages${PYTHONPATH:+:$PYTHONPATH}" ;;
esac
case ":${CMAKE_PREFIX_PATH:-}:" in
  *":$_agv_root/devel:"*) ;;
  *) export CMAKE_PREFIX_PATH="$_agv_root/devel${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
esac
export ROS_MASTER_URI="${ROS_MASTER_URI:-http://localhost:11311}"
unset _agv_root
