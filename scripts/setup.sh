#!/usr/bin/env bash
# One-time (idempotent) set-up of a fresh Debian bookworm machine for diffbot:
#   1. Debian packages by name (ROS 1 comes from Debian itself; no ROS apt repository),
#   2. a virtual environment from /usr/bin/python3 --system-site-packages for PyPI-only packages,
#   3. catkin_make of the workspace.
# Each step is skipped when it is already done, so a second run takes seconds.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

# Debian packages (build, ROS 1 runtime and test tools, numerics, firmware toolchain).
DEB_PACKAGES=(
  build-essential cmake git
  catkin python3-catkin-pkg python3-empy python3-rospkg
  python3-rospy python3-rosbag python3-roslaunch python3-rostest python3-rosunit python3-rosmaster
  python3-rosgraph python3-rosnode python3-rostopic python3-rosservice python3-rosparam python3-rosmsg
  rosout rosbash
  python3-tf2-ros python3-tf2-msgs python3-actionlib python3-actionlib-msgs
  python3-std-msgs python3-std-srvs python3-geometry-msgs python3-nav-msgs python3-sensor-msgs
  python3-visualization-msgs python3-diagnostic-msgs python3-map-msgs python3-move-base-msgs
  python3-rosgraph-msgs
  python3-numpy python3-scipy python3-yaml python3-serial python3-pil python3-matplotlib
  python3-pytest python3-venv
  librostest-dev
)
missing=()
for p in "${DEB_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
else
  echo "[setup] Debian packages: all present"
fi

# Virtual environment for PyPI-only packages; Debian's numpy/scipy/rospy stay in use.
VENV="$ROOT/.venv"
REQ="$ROOT/requirements.txt"
if [ ! -x "$VENV/bin/python" ]; then
  echo "[setup] creating $VENV from /usr/bin/python3 --system-site-packages"
  /usr/bin/python3 -m venv --system-site-packages "$VENV"
fi
if [ ! -f "$VENV/.req-stamp" ] || ! cmp -s "$REQ" "$VENV/.req-stamp"; then
  echo "[setup] pip install -r requirements.txt"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$REQ"
  cp "$REQ" "$VENV/.req-stamp"
else
  echo "[setup] virtual environment: up to date"
fi

# Build the catkin workspace (incremental after the first time).
echo "[setup] catkin_make"
# catkin must find /usr/bin/python3, not the interpreter first on PATH.
PATH="$VENV/bin:/usr/bin:/bin:/usr/sbin:/sbin" catkin_make --source . -DPYTHON_EXECUTABLE=/usr/bin/python3 \
  -DCATKIN_ENABLE_TESTING=ON >"$ROOT/build.log" 2>&1 || { tail -40 "$ROOT/build.log"; exit 1; }
echo "[setup] done (build log: build.log)"
