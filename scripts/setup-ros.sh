#!/usr/bin/env bash
# Sets up the ROS 1 side: Debian's ROS packages (scripts/ros-packages.txt; installed with
# apt-get when missing and this runs as root) and .venv-ros, a venv of the system python3
# (where rospy lives) with --system-site-packages, holding eclipse-zenoh 1.10.2, pytest (with
# pytest-timeout and pytest-xdist) and the bridges package. Idempotent; used by the ROS demo
# and the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
SYS_PY=/usr/bin/python3
if ! "$SYS_PY" -c "import rospy, actionlib, rosbag, tf2_ros, move_base_msgs" 2>/dev/null \
   || ! command -v rosmaster >/dev/null; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup-ros: ROS 1 packages missing; run as root or: apt-get install $(tr '\n' ' ' < scripts/ros-packages.txt)" >&2
    exit 1
  fi
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(cat scripts/ros-packages.txt) >/dev/null
fi
if [ ! -x .venv-ros/bin/python ]; then
  "$SYS_PY" -m venv --system-site-packages .venv-ros
fi
.venv-ros/bin/python -m pip install -q eclipse-zenoh==1.10.2 pytest==8.3.4 pytest-timeout==2.4.0 \
  pytest-xdist==3.8.0 -e bridges
