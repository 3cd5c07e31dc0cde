#!/usr/bin/env bash
# Headless RViz check (docs/simulation.md): open an RViz config under Xvfb against the running
# ROS master (e.g. sim.launch), wait, save a screenshot, print RViz's errors, clean up.
#   usage: rviz_screenshot.sh CONFIG.rviz OUT.png [SECONDS=15] [DISPLAY_NUMBER=97]
set -euo pipefail
config="$1"; out="$2"; wait_s="${3:-15}"; disp=":${4:-97}"
Xvfb "$disp" -screen 0 1280x900x24 >/dev/null 2>&1 &
xvfb_pid=$!
sleep 2
DISPLAY="$disp" rviz -d "$config" >"$out.log" 2>&1 &
rviz_pid=$!
trap 'kill $rviz_pid 2>/dev/null || true; sleep 1; kill $xvfb_pid 2>/dev/null || true' EXIT
sleep "$wait_s"
DISPLAY="$disp" import -window root "$out"
echo "screenshot: $out"
grep -i -E "error|fatal" "$out.log" || echo "no errors in $out.log"
