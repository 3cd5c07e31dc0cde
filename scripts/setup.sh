#!/usr/bin/env bash
# One-time (idempotent) set-up of a fresh Debian bookworm machine for diffbot:
#   1. Debian packages by name (ROS 1 comes from Debian itself; no ROS apt repository),
#   2. a virtual environment from /usr/bin/python3 --system-site-packages for PyPI-only packages,
#   3. catkin_make of the workspace.
# Each step is skipped when it is already done, so a second run takes seconds.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

# roslaunch resolves 'localhost'; a bare chroot or container without /etc/hosts cannot
if ! getent hosts localhost >/dev/null; then
  echo "[setup] 'localhost' does not resolve (no /etc/hosts entry?): ROS cannot start; add '127.0.0.1 localhost'"
  exit 1
fi

# Debian packages, one name per line in scripts/packages.d/*.txt ('#' starts a comment):
# one file per subsystem, so each adds what it needs without touching the others.
mapfile -t DEB_PACKAGES < <(cat scripts/packages.d/*.txt | sed 's/#.*//' | tr -s ' \t' '\n' | sed '/^$/d' | sort -u)
missing=()
for p in "${DEB_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  # another apt or dpkg (unattended-upgrades, a second set-up) may hold the locks: wait for it
  # (DPkg::Lock::Timeout for dpkg's lock; the package lists' lock by retrying) up to 10 minutes
  APT=($SUDO apt-get -o DPkg::Lock::Timeout=600)
  for attempt in $(seq 1 60); do
    if { "${APT[@]}" update -qq && \
         "${APT[@]}" install -y -qq --no-install-recommends "${missing[@]}"; } >"$ROOT/apt.log" 2>&1; then
      break
    fi
    if grep -q "Could not get lock\|Unable to lock\|is another process using it" "$ROOT/apt.log" && [ "$attempt" -lt 60 ]; then
      echo "[setup] apt is busy (another process holds its lock); waiting 10 s (attempt $attempt of 60)"
      sleep 10
      continue
    fi
    tail -30 "$ROOT/apt.log"; echo "[setup] apt-get failed (full log: apt.log)"; exit 1
  done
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
