#!/usr/bin/env bash
# The README's run command: set-up (idempotent), then the main job.
# Until the simulated robot exists the main job is the odometry demo: roscore, the base stack
# and a scripted wheel-speed input (a 1 m square), with odom logged against the exact arc.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
# shellcheck disable=SC1091
source scripts/env.sh
exec roslaunch diffbot_bringup odometry_demo.launch
