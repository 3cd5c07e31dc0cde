"""SLAM on a real laser log (CARMEN, ACES building) with injected odometry noise.

The log's poses are GMapping's corrected trajectory (the reference). Odometry is derived from
successive reference poses and corrupted by 5 % of each step (seeded), which errs by about
0.17 m per 5 m of travel (median). Criterion: the relative pose error (RPE) of the SLAM
trajectory over 5 m segments — local consistency, what makes walls thin and single — must come
down to a few cells: median < 0.08 m and under half the odometry's; over 1 m segments, median
< 0.05 m. Medians, because ACES's central round hall is rotationally symmetric and a scan
matcher can slip there for a step or two (the tail is printed, not asserted). Across seeds the
SLAM medians are 0.05–0.07 m (5 m) and ~0.03 m (1 m); a matcher that does nothing leaves them at
the odometry's and fails.
"""
import os

import numpy as np
import pytest

from diffbot_nav_py.slam import GmappingConfig, GridSlam
from diffbot_nav_py.slam.carmen import CarmenFormatError, parse_flaser, read_carmen
from diffbot_nav_py.slam.offline import carmen_frames, relative_pose_errors, run

DATA = os.path.join(os.environ.get("DIFFBOT_SHARED_DATA", os.path.join(os.path.dirname(__file__), "..", "..", "..", "..", "shared", "data")), "carmen")
ACES = os.path.join(DATA, "aces-corrected.log.gz")


def test_parse_flaser_fields_and_errors():
    line = "FLASER 3 1.0 2.0 3.0 0.5 0.6 0.7 0.1 0.2 0.3 12.5 host 12.6"
    laser = parse_flaser(line)
    assert laser.ranges.tolist() == [1.0, 2.0, 3.0]
    assert laser.pose.tolist() == [0.5, 0.6, 0.7] and laser.odom.tolist() == [0.1, 0.2, 0.3]
    assert laser.stamp == 12.5
    np.testing.assert_allclose(laser.angles, [-np.pi / 2, 0.0, np.pi / 2])
    with pytest.raises(CarmenFormatError, match="line 7"):
        parse_flaser("FLASER 3 1.0 2.0", 7)


@pytest.mark.skipif(not os.path.exists(ACES), reason="shared CARMEN data not present")
def test_aces_slice_with_noisy_odometry_stays_consistent():
    lasers = read_carmen(ACES)
    assert len(lasers) == 440 and all(len(laser.ranges) == 180 for laser in lasers)
    lasers = lasers[:90]
    reference = np.array([laser.pose for laser in lasers])
    frames = carmen_frames(lasers, "pose", noise=0.05, seed=4, angles="gmapping", max_range=50.0)
    odom = np.array([f.odom for f in frames])
    cfg = GmappingConfig(particles=20, seed=2, maxRange=49.9, maxUrange=20.0,
                         xmin=-10, ymin=-10, xmax=10, ymax=10)
    slam = GridSlam(cfg)
    stats = run(slam, frames)
    assert stats.scans == 90 and stats.updates > 50
    stamps, poses = slam.trajectory()
    index = np.searchsorted([f.scan.stamp for f in frames], stamps)
    ref = reference[index]
    slam_5 = relative_pose_errors(poses, ref, 5.0)
    odom_5 = relative_pose_errors(odom[index], ref, 5.0)
    slam_1 = relative_pose_errors(poses, ref, 1.0)
    print("RPE 5 m median: slam %.3f odom %.3f (90th pct slam %.3f odom %.3f); 1 m median: slam %.3f"
          % (np.median(slam_5), np.median(odom_5), np.percentile(slam_5, 90), np.percentile(odom_5, 90),
             np.median(slam_1)))
    assert np.median(odom_5) > 0.12                   # the injected noise matters
    assert np.median(slam_5) < 0.08 and np.median(slam_5) < 0.5 * np.median(odom_5)
    assert np.median(slam_1) < 0.05
