#!/bin/bash
# roslaunch env-loader for the machines of launch/machines.launch (the Raspberry Pi and the
# laptop): roslaunch runs `env_loader.sh roslaunch -c ...` over ssh on a remote machine, so this
# script must set up the ROS environment there and then exec its arguments.
# It sources the workspace this file belongs to (devel/ or install/ setup.bash), or the one named
# by DIFFBOT_WS, and keeps ROS_IP / ROS_HOSTNAME if the remote login sets them (~/.bashrc or
# /etc/environment on the Pi; see docs/hardware.md, "Two machines").
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ws="${DIFFBOT_WS:-$(cd "$here/../../.." && pwd)}"
for setup in "$ws/devel/setup.bash" "$ws/install/setup.bash" "$ws/setup.bash"; do
  if [ -f "$setup" ]; then
    # shellcheck disable=SC1090
    source "$setup"
    break
  fi
done
if [ -z "$ROS_DISTRO$ROS_PACKAGE_PATH" ]; then
  echo "env_loader.sh: no devel/ or install/ setup.bash under $ws (set DIFFBOT_WS)" >&2
  exit 1
fi
exec "$@"
