"""slam_offline end to end (as a subprocess, without a master): bag and CARMEN inputs.

Checks the files it writes: the map loads back with map_server semantics, the trajectory CSV
has one row per filter update, the PNG is a PNG; and that bad input is a clear error.
"""
import os
import subprocess
import sys

import numpy as np
import pytest

from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.slam.offline import read_trajectory_csv

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "..", "scripts", "slam_offline")
SHARED = os.environ.get("DIFFBOT_SHARED_DATA", os.path.join(HERE, "..", "..", "..", "..", "shared", "data"))
BAG = os.path.join(SHARED, "bags", "test_replay_crash.bag")
ACES = os.path.join(SHARED, "carmen", "aces-corrected.log.gz")
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable


def _run(*args):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([p for p in sys.path if p.endswith("/src")] + [env.get("PYTHONPATH", "")])
    return subprocess.run([PYTHON, TOOL, *args], capture_output=True, text=True, timeout=300, env=env)


@pytest.mark.skipif(not os.path.exists(BAG), reason="shared regression bag not present")
def test_bag_to_map_trajectory_and_plot(tmp_path):
    out = str(tmp_path / "crash")
    result = _run(BAG, "-o", out, "--no-progress")
    assert result.returncode == 0, result.stderr
    grid = load_map(out + ".yaml")
    assert grid.info.resolution == pytest.approx(0.05)
    assert grid.data.shape == (4000, 4000)            # gmapping's default bounds
    free = np.mean(grid.data == 0)
    assert 0.0001 <= free <= 0.01                      # upstream's check on this bag
    assert np.sum(grid.data == 100) > 50
    stamps, poses = read_trajectory_csv(out + ".csv")
    assert len(stamps) == 1                            # the robot stands still: one update
    np.testing.assert_allclose(poses[0], [0, 0, 0], atol=0.05)
    with open(out + ".png", "rb") as png:
        assert png.read(8) == b"\x89PNG\r\n\x1a\n"
    assert "updates" in result.stderr


@pytest.mark.skipif(not os.path.exists(ACES), reason="shared CARMEN data not present")
def test_carmen_log_with_params(tmp_path):
    out = str(tmp_path / "aces")
    result = _run(ACES, "-o", out, "--max-scans", "12", "-p", "particles=5", "-p", "maxUrange=10",
                  "-p", "maxRange=49.9", "--plot", "none", "--no-progress")
    assert result.returncode == 0, result.stderr
    stamps, poses = read_trajectory_csv(out + ".csv")
    assert 5 <= len(stamps) <= 12 and np.all(np.diff(stamps) > 0)
    assert not os.path.exists(out + ".png")
    assert (load_map(out + ".yaml").data == 100).sum() > 100


def test_bad_input_is_a_clear_error(tmp_path):
    missing = _run(str(tmp_path / "nothing.bag"), "-o", str(tmp_path / "m"), "--no-progress")
    assert missing.returncode == 1 and "cannot read bag" in missing.stderr
    bad = _run(str(tmp_path / "nothing.bag"), "-p", "particles=zero", "--no-progress")
    assert bad.returncode == 2 and "particles" in bad.stderr
