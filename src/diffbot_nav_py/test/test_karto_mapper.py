"""KartoSlam end to end on synthetic drives, and slam_offline --slam karto."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from diffbot_nav_py.evaluation import map_precision_recall, rmse
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.slam.karto import KartoConfig, KartoSlam
from diffbot_nav_py.slam.offline import read_trajectory_csv
from diffbot_nav_py.slam.scan import Scan, laser_geometry
from diffbot_nav_py.slam.synthetic import loop_trajectory, noisy_odometry, room_world, simulate_scans

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, "..", "scripts", "slam_offline")
SHARED = os.environ.get("DIFFBOT_SHARED_DATA", os.path.join(HERE, "..", "..", "..", "..", "shared", "data"))
ACES = os.path.join(SHARED, "carmen", "aces-corrected.log.gz")
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
LIDAR = laser_geometry((0.0, 0.0, 0.3), (0, 0, 0, 1), -math.pi, 2 * math.pi / 360, 360)


def drive(config, truth, odom, geometry, max_range, rng):
    ranges = simulate_scans(room_world(), truth, geometry.angles, max_range, (geometry.x, geometry.y), 0.01, rng)
    slam = KartoSlam(config)
    for k in range(len(truth)):
        slam.process(Scan.from_geometry(geometry, ranges[k], 0.1 * k), odom[k], 0.1, max_range)
    stamps, poses = slam.trajectory()
    idx = np.round(stamps / 0.1).astype(int)
    err = rmse(np.hypot(*(poses[:, :2] - truth[idx, :2]).T))
    odom_err = rmse(np.hypot(*(odom[idx, :2] - truth[idx, :2]).T))
    return slam, err, odom_err


def test_room_loop_lidar_beats_odometry_and_maps_the_room():
    rng = np.random.default_rng(4)
    truth = loop_trajectory(step=0.05, turn_step=0.1)
    odom = noisy_odometry(truth, 0.05, 0.05, rng, drift=0.03)
    slam, err, odom_err = drive(KartoConfig(correlation_search_space_resolution=0.02), truth, odom, LIDAR, 6.0, rng)
    world = room_world()
    result = slam.occupancy_map()
    score = map_precision_recall(result.data == 100, result.info, world.occupied, world.info, 2.0,
                                 observed=result.data >= 0)
    assert odom_err > 0.5
    # the same drive gives 0.067-0.105 m from run to run (not the seed: the library is not
    # bit-reproducible across processes, cause not yet found; docs/slam.md, limits): the bound
    # leaves room for that spread and still asks for a tenth of the odometry's error
    assert err < 0.15
    assert score.precision > 0.9 and score.recall > 0.9
    assert len(slam.graph.edges) >= slam.updates - 1


def test_gating_and_bad_odometry():
    slam = KartoSlam(KartoConfig(minimum_travel_distance=0.5, minimum_travel_heading=1.0))
    scan = Scan(LIDAR.angles, np.full(360, 2.0))
    assert slam.process(scan, [0, 0, 0], 0.1, 6.0)          # the first scan is a node
    assert not slam.process(scan, [0.3, 0, 0], 0.1, 6.0)     # not far enough
    assert slam.process(scan, [0.6, 0, 0], 0.1, 6.0)
    with pytest.raises(ValueError):
        slam.process(scan, [np.nan, 0, 0], 0.1, 6.0)
    assert slam.updates == 2
    assert np.all(np.isfinite(slam.map_to_odom()))


@pytest.mark.skipif(not os.path.exists(ACES), reason="shared CARMEN data not present")
def test_slam_offline_karto_on_a_carmen_log(tmp_path):
    out = str(tmp_path / "aces")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([p for p in sys.path if p.endswith("/src")] + [env.get("PYTHONPATH", "")])
    result = subprocess.run([PYTHON, TOOL, ACES, "-o", out, "--slam", "karto", "--max-scans", "40",
                             "-p", "range_threshold=10", "--plot", "none", "--no-progress"],
                            capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr
    stamps, poses = read_trajectory_csv(out + ".csv")
    assert 3 <= len(stamps) <= 40 and np.all(np.diff(stamps) > 0)
    assert (load_map(out + ".yaml").data == 100).sum() > 100
    assert "loop closures" in result.stderr
