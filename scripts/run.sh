#!/usr/bin/env bash
# The README's run command: set-up (idempotent), then the main job — the thesis's chapter-4
# experiments on the simulated robot (docs/experiments.md), leaving report/README.md behind.
# Extra arguments go to thesis_experiments (e.g. --only mapping).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
bash scripts/setup.sh
# shellcheck disable=SC1091
source scripts/env.sh
exec rosrun diffbot_nav_py thesis_experiments "$@"
