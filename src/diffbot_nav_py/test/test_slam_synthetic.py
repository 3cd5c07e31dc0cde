"""End-to-end SLAM on a synthetic room: ray-cast scans from a known world, noisy odometry.

The map must match the world (occupied-cell precision and recall within 2 cells, both >= 0.9,
recall counted on the walls the robot could see) and the trajectory must be far closer to the
ground truth than the odometry it was given.
"""
import numpy as np
import pytest

from diffbot_nav_py.evaluation import map_precision_recall, rmse, trajectory_errors
from diffbot_nav_py.slam import GmappingConfig, GridSlam, Scan, laser_geometry
from diffbot_nav_py.slam.synthetic import loop_trajectory, noisy_odometry, room_world, simulate_scans

DT = 0.1


def _run(geometry, max_range, particles=30, seed=3, trans_noise=0.05, drift=0.03):
    world = room_world()
    truth = loop_trajectory(0.1)
    rng = np.random.default_rng(1)
    odom = noisy_odometry(truth, trans_noise, trans_noise, rng, drift=drift)
    ranges = simulate_scans(world, truth, geometry.angles, max_range, (geometry.x, geometry.y),
                            noise=0.01, rng=rng)
    ranges[::7, ::5] = np.nan                          # dropped readings (REP-117 NaN)
    cfg = GmappingConfig(particles=particles, seed=seed, linearUpdate=0.5, angularUpdate=0.3,
                         xmin=-2, ymin=-2, xmax=14, ymax=10)
    slam = GridSlam(cfg)
    for k in range(len(truth)):
        slam.process(Scan.from_geometry(geometry, ranges[k], stamp=k * DT), odom[k], 0.05, max_range)
    return world, truth, odom, slam


@pytest.mark.parametrize("mount", ["upright", "upside_down"])
def test_room_loop_map_and_trajectory(mount):
    quaternion = (0, 0, 0, 1) if mount == "upright" else (1, 0, 0, 0)
    geometry = laser_geometry((0.1, 0.0, 0.25), quaternion, -np.pi / 2, np.pi / 180, 181)
    world, truth, odom, slam = _run(geometry, 8.0, particles=30 if mount == "upright" else 12)
    times = np.arange(len(truth)) * DT
    stamps, poses = slam.trajectory()
    slam_err, slam_yaw = trajectory_errors(stamps, poses, times, truth)
    odom_err, _ = trajectory_errors(stamps, odom[np.round(stamps / DT).astype(int)], times, truth)
    assert len(stamps) == slam.updates > 40
    assert rmse(odom_err) > 1.0                         # the odometry alone is badly off ...
    assert rmse(slam_err) < 0.10                        # ... SLAM stays within 10 cm
    assert slam_err.max() < 0.2 and slam_yaw.max() < 0.1
    grid = slam.occupancy_map()
    score = map_precision_recall(grid.data == 100, grid.info, world.occupied, world.info, 2.0,
                                 observed=grid.data >= 0)
    assert score.precision >= 0.9 and score.recall >= 0.9, score
    # the odometry's own map (particles = 1 following odometry, no correction) is far worse
    odom_map = GridSlam(GmappingConfig(particles=1, srr=0, srt=0, str=0, stt=0, minimumScore=1e9,
                                       linearUpdate=0.5, angularUpdate=0.3, xmin=-2, ymin=-2,
                                       xmax=14, ymax=10))
    ranges = simulate_scans(world, truth, geometry.angles, 8.0, (geometry.x, geometry.y))
    for k in range(len(truth)):
        odom_map.process(Scan.from_geometry(geometry, ranges[k], stamp=k * DT), odom[k], 0.05, 8.0)
    bad = odom_map.occupancy_map()
    bad_score = map_precision_recall(bad.data == 100, bad.info, world.occupied, world.info, 2.0,
                                     observed=bad.data >= 0)
    assert bad_score.precision < 0.7


def test_map_grows_beyond_initial_bounds_and_map_to_odom_is_consistent():
    geometry = laser_geometry((0.0, 0.0, 0.0), (0, 0, 0, 1), -np.pi, np.pi / 90, 180)
    world = room_world()
    truth = loop_trajectory(0.1)[:60]
    ranges = simulate_scans(world, truth, geometry.angles, 8.0)
    cfg = GmappingConfig(particles=5, seed=0, xmin=0, ymin=0, xmax=2, ymax=2, linearUpdate=0.5)
    slam = GridSlam(cfg)
    for k in range(len(truth)):
        slam.process(Scan.from_geometry(geometry, ranges[k], stamp=k * DT), truth[k], 0.0, 8.0)
    grid = slam.occupancy_map()
    # the published map covers the initial bounds and everything seen beyond them, aligned
    assert grid.info.origin_x <= -0.1 and grid.info.origin_y <= -0.1
    assert grid.info.origin_x + grid.info.size_x >= 11.9
    assert ((grid.info.origin_x - cfg.xmin) / cfg.delta) == pytest.approx(
        round((grid.info.origin_x - cfg.xmin) / cfg.delta))
    score = map_precision_recall(grid.data == 100, grid.info, world.occupied, world.info, 2.0,
                                 observed=grid.data >= 0)
    assert score.precision >= 0.9 and score.recall >= 0.9, score
    # odometry = truth here: the best particle sits at the truth and map->odom is ~identity
    np.testing.assert_allclose(slam.map_to_odom(), [0, 0, 0], atol=0.06)


def test_kinect_narrow_field_of_view_with_matcher_prior():
    """57° and 160 beams to 5 m (the Kinect's fake laser): many views hold one wall only, where
    gmapping's matcher slides along the wall; with the odometry prior (priorWeight) it does not."""
    fov = np.radians(57)
    geometry = laser_geometry((0.1, 0.0, 0.3), (0, 0, 0, 1), -fov / 2, fov / 159, 160)
    world = room_world()
    truth = loop_trajectory(0.08, 0.16)
    rng = np.random.default_rng(1)
    odom = noisy_odometry(truth, 0.02, 0.02, rng, drift=0.01)
    ranges = simulate_scans(world, truth, geometry.angles, 5.0, (geometry.x, geometry.y), noise=0.01, rng=rng)
    results = {}
    for weight in (0.0, 1.0):
        cfg = GmappingConfig(particles=20, seed=3, linearUpdate=0.5, angularUpdate=0.3, priorWeight=weight,
                             xmin=-2, ymin=-2, xmax=14, ymax=10)
        slam = GridSlam(cfg)
        for k in range(len(truth)):
            slam.process(Scan.from_geometry(geometry, ranges[k], stamp=k * 0.2), odom[k], 0.05, 5.0)
        stamps, poses = slam.trajectory()
        idx = np.round(stamps / 0.2).astype(int)
        results[weight] = (rmse(np.hypot(*(poses[:, :2] - truth[idx, :2]).T)),
                           rmse(np.hypot(*(odom[idx, :2] - truth[idx, :2]).T)), slam.occupancy_map())
    with_prior, odom_rmse, grid = results[1.0]
    assert odom_rmse > 0.5
    # measured: 0.18 m with the prior, over 2 m without (the upstream matcher)
    assert with_prior < 0.3 and with_prior < 0.5 * results[0.0][0], (with_prior, results[0.0][0])
    score = map_precision_recall(grid.data == 100, grid.info, world.occupied, world.info, 2.0,
                                 observed=grid.data >= 0)
    assert score.precision >= 0.7 and score.recall >= 0.8, score   # measured 0.81 / 0.91
