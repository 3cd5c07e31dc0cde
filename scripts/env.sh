# Source me: the shell environment every diffbot command runs in (after scripts/setup.sh).
# ROS 1 runs on Debian's /usr/bin/python3, so the interpreter first on PATH must be that one
# (or the project's venv, made from it); other Pythons (pyenv, conda) are taken off PATH.
_DIFFBOT_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="$_DIFFBOT_ROOT/.venv/bin:/usr/local/sbin:/usr/sbin:/usr/bin:/sbin:/bin"
unset PYTHONHOME PYENV_VERSION
set +u
# shellcheck disable=SC1091
source "$_DIFFBOT_ROOT/devel/setup.bash"
export ROS_HOME="${ROS_HOME:-$_DIFFBOT_ROOT/build/ros_home}"
export PYTHONDONTWRITEBYTECODE=1
