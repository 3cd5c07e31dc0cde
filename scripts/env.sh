# Source me: the shell environment every diffbot command runs in (after scripts/setup.sh).
# ROS 1 runs on Debian's /usr/bin/python3, so the interpreter first on PATH must be that one
# (or the project's venv, made from it); other Pythons (pyenv, conda) are taken off PATH.
_DIFFBOT_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PATH="$_DIFFBOT_ROOT/.venv/bin:/usr/local/sbin:/usr/sbin:/usr/bin:/sbin:/bin"
unset PYTHONHOME PYENV_VERSION
set +u
# shellcheck disable=SC1091
source "$_DIFFBOT_ROOT/devel/setup.bash"
# devel/setup.bash put the packages (diffbot_base, diffbot_nav_py) on PYTHONPATH; add the one
# module outside them that scripts share: the synthetic amcl scenes of the tests, which the
# benchmarks (bench/bench_amcl.py, bench/bench_global_search.py) time (pytest.ini adds it for pytest).
case ":${PYTHONPATH:-}:" in
  *":$_DIFFBOT_ROOT/src/diffbot_nav_py/test:"*) ;;
  *) export PYTHONPATH="${PYTHONPATH:+$PYTHONPATH:}$_DIFFBOT_ROOT/src/diffbot_nav_py/test" ;;
esac
export ROS_HOME="${ROS_HOME:-$_DIFFBOT_ROOT/build/ros_home}"
export PYTHONDONTWRITEBYTECODE=1
# The shared real data (bags, CARMEN logs): ../shared/data beside the repository, as on the
# development machines; a clone elsewhere finds /work/shared/data, or set DIFFBOT_SHARED_DATA.
if [ -z "${DIFFBOT_SHARED_DATA:-}" ]; then
  for _d in "$_DIFFBOT_ROOT/../shared/data" /work/shared/data; do
    if [ -d "$_d" ]; then export DIFFBOT_SHARED_DATA="$(cd "$_d" && pwd)"; break; fi
  done
fi
export DIFFBOT_SHARED_DATA="${DIFFBOT_SHARED_DATA:-$_DIFFBOT_ROOT/../shared/data}"
