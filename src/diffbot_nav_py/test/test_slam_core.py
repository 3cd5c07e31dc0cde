"""Unit tests of the SLAM building blocks: laser geometry, ranges, motion model, weights, maps."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.geometry import compose, inverse, relative
from diffbot_nav_py.slam.config import GmappingConfig
from diffbot_nav_py.slam.maps import ParticleMaps
from diffbot_nav_py.slam.motion import sample_motion
from diffbot_nav_py.slam.rbpf import GridSlam, entropy, neff, normalised_weights, systematic_resample
from diffbot_nav_py.slam.scan import Scan, laser_geometry, prepare_scan
from diffbot_nav_py.slam.synthetic import room_world, simulate_scans


def test_pose_algebra_round_trip():
    rng = np.random.default_rng(0)
    a = rng.uniform(-3, 3, (20, 3))
    b = rng.uniform(-3, 3, (20, 3))
    assert_allclose(compose(a, relative(a, b)), b, atol=1e-12)
    assert_allclose(compose(a, inverse(a)), np.zeros((20, 3)), atol=1e-12)


def test_config_defaults_are_upstream_and_validated():
    cfg = GmappingConfig()
    assert (cfg.particles, cfg.delta, cfg.linearUpdate, cfg.angularUpdate) == (30, 0.05, 1.0, 0.5)
    assert (cfg.srr, cfg.srt, cfg.str, cfg.stt) == (0.1, 0.2, 0.1, 0.2)
    assert cfg.effective_tf_delay == cfg.transform_publish_period
    assert cfg.ranges_for(20.0) == (pytest.approx(19.99), pytest.approx(19.99))
    assert GmappingConfig(maxUrange=5.0).ranges_for(20.0) == (pytest.approx(19.99), 5.0)
    assert GmappingConfig(base_frame="/base_footprint").base_frame == "base_footprint"
    with pytest.raises(ValueError, match="particles"):
        GmappingConfig(particles=0)
    with pytest.raises(ValueError, match="resampleThreshold"):
        GmappingConfig(resampleThreshold=1.5)


def test_laser_geometry_upright_rotated_and_upside_down():
    a0, inc, n = -1.0, 0.5, 5
    expected = a0 + inc * np.arange(n)
    upright = laser_geometry((0.2, 0.1, 0.3), (0, 0, 0, 1), a0, inc, n)
    assert_allclose(upright.angles, expected, atol=1e-12)
    assert (upright.x, upright.y, upright.upside_down) == (0.2, 0.1, False)
    yawed = laser_geometry((0, 0, 0), (0, 0, np.sin(0.25), np.cos(0.25)), a0, inc, n)
    assert_allclose(yawed.angles, expected + 0.5, atol=1e-12)
    flipped = laser_geometry((0, 0, 0), (1, 0, 0, 0), a0, inc, n)   # roll pi: mounted upside down
    assert flipped.upside_down
    assert_allclose(flipped.angles, -expected, atol=1e-12)
    tilted = laser_geometry((0, 0, 0), (0, np.sin(0.05), 0, np.cos(0.05)), 0.0, 0.1, 3)
    assert tilted.tilt == pytest.approx(0.1)


def test_prepare_scan_applies_gmapping_range_rules():
    angles = np.zeros(7)
    ranges = np.array([np.nan, np.inf, -np.inf, 0.0, 0.05, 3.0, 8.0])
    prepared = prepare_scan(Scan(angles, ranges), range_min=0.1, max_range=10.0, max_urange=5.0)
    # NaN, inf, 0 and below range_min are dropped; 8 m > maxUrange only clears up to 5 m
    assert_allclose(prepared.points[:, 0], [3.0, 5.0])
    assert prepared.hit.tolist() == [True, False]
    assert len(prepare_scan(Scan(angles, ranges), 0.1, 6.0, 5.0).points) == 1   # 8 m > maxRange


def test_motion_model_zero_motion_and_noise_statistics():
    rng = np.random.default_rng(1)
    poses = np.tile([1.0, 2.0, 0.3], (5, 1))
    still = sample_motion(poses, [0, 0, 0.1], [0, 0, 0.1], 0.1, 0.2, 0.1, 0.2, rng)
    assert_allclose(still, poses)
    many = np.zeros((20000, 3))
    moved = sample_motion(many, [0, 0, 0], [1.0, 0, 0], 0.1, 0.2, 0.1, 0.2, rng)
    assert moved[:, 0].mean() == pytest.approx(1.0, abs=0.005)
    assert moved[:, 0].std() == pytest.approx(0.1, rel=0.05)         # srr * 1 m
    assert moved[:, 1].std() == pytest.approx(0.03, rel=0.05)        # 0.3 srr (lateral)
    assert moved[:, 2].std() == pytest.approx(0.1, rel=0.05)         # str * 1 m
    turned = sample_motion(many, [0, 0, 0], [0, 0, 1.0], 0.1, 0.2, 0.1, 0.2, rng)
    assert turned[:, 2].std() == pytest.approx(0.2, rel=0.05)        # stt * 1 rad
    assert turned[:, 0].std() == pytest.approx(0.2, rel=0.05)        # srt * 1 rad


def test_weights_neff_entropy_and_systematic_resampling():
    uniform = normalised_weights(np.zeros(10), 3.0)
    assert neff(uniform) == pytest.approx(10.0)
    assert entropy(uniform) == pytest.approx(np.log(10))
    # ogain smooths: a log-likelihood gap of ogain*N*ln(2) halves the weight
    w = normalised_weights(np.array([0.0, -3.0 * 2 * np.log(2)]), 3.0)
    assert_allclose(w, [2 / 3, 1 / 3])
    degenerate = np.array([0.0, 1.0, 0.0, 0.0])
    assert neff(degenerate) == pytest.approx(1.0)
    assert entropy(degenerate) == 0.0
    rng = np.random.default_rng(2)
    idx = systematic_resample(np.array([0.5, 0.5, 0.0, 0.0]), rng)
    assert sorted(idx.tolist()) == [0, 0, 1, 1]
    counts = np.bincount(systematic_resample(np.array([0.1, 0.2, 0.3, 0.4] * 25) / 25, rng), minlength=100)
    assert counts.max() <= 2 and counts.sum() == 100


def _room_scan():
    world = room_world()
    angles = np.linspace(-np.pi, np.pi, 180, endpoint=False)
    pose = np.array([1.5, 4.0, 0.0])
    return pose, Scan(angles, simulate_scans(world, pose[None], angles, 8.0)[0])


def _run_with_one_good_particle(threshold):
    """4 particles share a first scan; then three are displaced far beyond the matcher's reach."""
    cfg = GmappingConfig(particles=4, resampleThreshold=threshold, temporalUpdate=0.0,
                         srr=0.0, srt=0.0, str=0.0, stt=0.0, xmin=-2, ymin=-2, xmax=14, ymax=10)
    slam = GridSlam(cfg, np.random.default_rng(0))
    pose, scan = _room_scan()
    assert slam.process(scan, pose, 0.0, 8.0)
    slam.poses[1:] += np.array([[0.8, -0.7, 0.6], [-0.9, 0.8, -0.5], [0.7, 0.9, 0.7]])
    assert slam.process(Scan(scan.angles, scan.ranges, stamp=1.0), pose, 0.0, 8.0)
    return slam, pose


def test_selective_resampling_follows_neff_threshold():
    slam, pose = _run_with_one_good_particle(0.5)
    assert slam.resamples == 1                         # Neff ~ 1 < 0.5 N: resampled onto particle 0
    assert_allclose(slam.poses, np.tile(pose, (4, 1)), atol=0.03)
    assert slam.neff < 2 and slam.entropy == pytest.approx(np.log(4))   # weights reset to uniform
    assert_allclose(slam.map_to_odom(), [0, 0, 0], atol=0.03)
    kept, _ = _run_with_one_good_particle(0.1)          # Neff ~ 1 > 0.1 N: no resampling
    assert kept.resamples == 0
    assert kept.best_index == 0
    assert np.abs(kept.poses[1:, :2] - pose[:2]).max() > 0.4
    assert kept.entropy < 0.1


def _weights_after_a_small_offset(minimum_score):
    """2 particles share a first scan; particle 1 is then moved 0.1 m, within the matcher's reach."""
    cfg = GmappingConfig(particles=2, temporalUpdate=0.0, minimumScore=minimum_score, srr=0.0, srt=0.0,
                         str=0.0, stt=0.0, xmin=-2, ymin=-2, xmax=14, ymax=10)
    slam = GridSlam(cfg, np.random.default_rng(0))
    pose, scan = _room_scan()
    assert slam.process(scan, pose, 0.0, 8.0)
    slam.poses[1] += np.array([0.1, -0.05, 0.02])
    kept = slam.poses.copy()
    assert slam.process(Scan(scan.angles, scan.ranges, stamp=1.0), pose, 0.0, 8.0)
    return slam, pose, kept


def test_weight_is_the_likelihood_at_the_pose_kept():
    # accepted: the displaced particle matches back and weighs as much as the other one
    slam, pose, _ = _weights_after_a_small_offset(0.0)
    assert_allclose(slam.poses, np.tile(pose, (2, 1)), atol=0.02)
    assert abs(slam.weight_sum[0] - slam.weight_sum[1]) < 5.0
    # refused (score below minimumScore): each particle keeps its pose, and its weight is the scan's
    # likelihood there (upstream), not at the match it did not take
    slam, pose, kept = _weights_after_a_small_offset(1e9)
    assert_allclose(slam.poses, kept)
    assert slam.weight_sum[0] > slam.weight_sum[1] + 50.0
    assert slam.best_index == 0


def test_maps_grow_beyond_bounds_and_keep_content():
    maps = ParticleMaps(2, 0.1, anchor_x=-1.0, anchor_y=-1.0, grow_margin=0.5)
    scan = prepare_scan(Scan(np.array([0.0]), np.array([1.0])), 0.0, 5.0, 5.0)
    maps.register(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, np.pi / 2]]), scan)
    first = maps.info
    col, row = first.world_to_cell(1.05, 0.05)
    assert maps.occupancy(0, 0.25)[row, col] == 100
    assert maps.occupancy(0, 0.25)[first.world_to_cell(0.55, 0.05)[::-1]] == 0
    # the second particle looked along +y
    col, row = first.world_to_cell(0.05, 1.05)
    assert maps.occupancy(1, 0.25)[row, col] == 100
    # a far scan makes the maps grow; old cells stay at the same world position
    far = prepare_scan(Scan(np.array([np.pi]), np.array([4.0])), 0.0, 5.0, 5.0)
    assert maps.register(np.array([[0.0, 0.0, 0.0]] * 2), far) is None
    grown = maps.info
    assert grown.width > first.width and grown.origin_x < first.origin_x
    assert (grown.origin_x - (-1.0)) / 0.1 == pytest.approx(round((grown.origin_x + 1.0) / 0.1))
    col, row = grown.world_to_cell(1.05, 0.05)
    assert maps.occupancy(0, 0.25)[row, col] == 100
    col, row = grown.world_to_cell(-3.95, 0.05)
    assert maps.occupancy(0, 0.25)[row, col] == 100
    # resampling copies whole maps
    maps.resample(np.array([1, 1]))
    col, row = grown.world_to_cell(0.05, 1.05)
    assert (maps.occupancy(0, 0.25)[row, col], maps.occupancy(1, 0.25)[row, col]) == (100, 100)


def test_update_gating_linear_angular_temporal():
    cfg = GmappingConfig(particles=3, linearUpdate=1.0, angularUpdate=0.5, temporalUpdate=2.0)
    slam = GridSlam(cfg, np.random.default_rng(0))
    angles = np.linspace(-1, 1, 30)
    scan = lambda t: Scan(angles, np.full(30, 2.0), stamp=t)  # noqa: E731
    assert slam.process(scan(0.0), [0, 0, 0], 0.0, 10.0)        # first scan always
    assert not slam.process(scan(0.1), [0.5, 0, 0], 0.0, 10.0)
    assert slam.process(scan(0.2), [1.01, 0, 0], 0.0, 10.0)     # 1 m travelled in total
    assert not slam.process(scan(0.3), [1.01, 0, 0.3], 0.0, 10.0)
    assert slam.process(scan(0.4), [1.01, 0, 0.6], 0.0, 10.0)   # 0.6 rad turned
    assert not slam.process(scan(1.0), [1.01, 0, 0.6], 0.0, 10.0)
    assert slam.process(scan(2.5), [1.01, 0, 0.6], 0.0, 10.0)   # 2.1 s since the last update
    assert slam.updates == 4
    with pytest.raises(ValueError):
        slam.process(scan(3.0), [np.nan, 0, 0], 0.0, 10.0)
