"""amcl node logic without ROS: update gate, first-scan publication, resample cadence, map->odom."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from amcl_fixtures import room_map, simulate_scan

from diffbot_base.geometry import compose, wrap_angle
from diffbot_nav_py.amcl.config import AmclConfig
from diffbot_nav_py.amcl.localizer import Localizer
from diffbot_nav_py.amcl.sensor import prepare_scan

ANGLES = np.linspace(-math.pi * 0.75, math.pi * 0.75, 181)


def scan_at(pose, rng=None):
    return prepare_scan(simulate_scan(room_map(), pose, ANGLES, 8.0, rng), ANGLES, 0.05, 8.0)


def make(**kw):
    kw.setdefault("seed", 0)
    kw.setdefault("initial_pose_x", 3.0)
    kw.setdefault("initial_pose_y", 2.2)
    loc = Localizer(AmclConfig(**kw))
    assert loc.set_map(room_map()) == []
    return loc


def test_config_defaults_are_upstreams():
    c = AmclConfig()
    assert (c.min_particles, c.max_particles, c.kld_err, c.kld_z) == (100, 5000, 0.01, 0.99)
    assert (c.update_min_d, c.update_min_a, c.resample_interval) == (0.2, math.pi / 6, 2)
    assert (c.recovery_alpha_slow, c.recovery_alpha_fast, c.transform_tolerance) == (0.001, 0.1, 0.1)
    assert (c.laser_model_type, c.laser_max_beams, c.laser_z_hit, c.laser_z_rand) == ("likelihood_field", 30, 0.95, 0.05)
    assert (c.odom_model_type, c.odom_alpha1, c.odom_alpha5) == ("diff", 0.2, 0.2)
    assert_allclose(c.initial_cov_aa, (math.pi / 12) ** 2)
    assert (c.gui_publish_rate, c.save_pose_rate, c.laser_min_range, c.laser_max_range) == (-1.0, 0.5, -1.0, -1.0)
    assert AmclConfig(global_frame_id="/map").global_frame_id == "map"
    assert AmclConfig(min_particles=600, max_particles=500).max_particles == 600
    with pytest.raises(ValueError, match="laser_model_type"):
        AmclConfig(laser_model_type="lidar")
    with pytest.raises(ValueError, match="resample_interval"):
        AmclConfig(resample_interval=0)


def test_no_map_no_update():
    loc = Localizer(AmclConfig(seed=0))
    out = loc.process_scan((0, 0, 0), scan_at((3.0, 2.2, 0.0)))
    assert not out.updated and out.map_odom is None


def test_first_scan_publishes_then_the_gate_is_per_axis():
    loc = make(resample_interval=1)
    first = loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0)))
    assert first.updated and first.publish_pose and first.map_odom is not None
    # 0.15 m in x and 0.15 m in y: 0.21 m Euclidean but below update_min_d on each axis
    out = loc.process_scan((0.15, 0.15, 0.0), scan_at((3.15, 2.35, 0.0)))
    assert not out.updated and not out.publish_pose
    assert out.map_odom == first.map_odom          # the last correction is kept for re-sending
    out = loc.process_scan((0.21, 0.15, 0.0), scan_at((3.21, 2.35, 0.0)))
    assert out.updated and out.publish_pose
    out = loc.process_scan((0.21, 0.15, 0.6), scan_at((3.21, 2.35, 0.6)))   # > pi/6
    assert out.updated


def test_resample_interval_and_publication_only_on_resample():
    loc = make(resample_interval=2)
    loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0)))   # first: update 1 (no resample)
    x = 0.0
    flags = []
    for _ in range(4):
        x += 0.25
        out = loc.process_scan((x, 0.0, 0.0), scan_at((3.0 + x, 2.2, 0.0)))
        flags.append((out.updated, out.resampled, out.publish_pose))
    # updates 2..5 after the first: resampling at the 2nd and 4th sensor update
    assert flags == [(True, True, True), (True, False, False), (True, True, True), (True, False, False)]


def test_nomotion_update_forces_one_update():
    loc = make()
    loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0)))
    assert not loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0))).updated
    loc.request_nomotion_update()
    assert loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0))).updated
    assert not loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0))).updated


def test_a_scan_function_is_called_only_when_the_filter_updates():
    loc = make(resample_interval=1)
    calls = []

    def lazy(pose):
        def build():
            calls.append(pose)
            return scan_at(pose)
        return build
    assert loc.process_scan((0.0, 0.0, 0.0), lazy((3.0, 2.2, 0.0))).updated       # first scan
    assert not loc.process_scan((0.1, 0.0, 0.0), lazy((3.1, 2.2, 0.0))).updated
    assert loc.process_scan((0.25, 0.0, 0.0), lazy((3.25, 2.2, 0.0))).updated
    assert calls == [(3.0, 2.2, 0.0), (3.25, 2.2, 0.0)]


def test_a_scan_function_that_fails_leaves_the_localizer_as_it_was():
    loc = make(resample_interval=1)
    loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0)))
    loc.request_nomotion_update()
    particles, updates = loc.filter.particles.copy(), loc.updates

    def bad():
        raise ValueError("160 ranges but 159 bearings")
    with pytest.raises(ValueError, match="bearings"):
        loc.process_scan((0.3, 0.0, 0.0), bad)
    assert loc.updates == updates and loc.odom_ref == (0.0, 0.0, 0.0)
    assert_allclose(loc.filter.particles, particles)      # no motion update either
    assert loc.force_update                                # the requested update is still due
    assert loc.process_scan((0.0, 0.0, 0.0), scan_at((3.0, 2.2, 0.0))).updated


def test_map_odom_puts_the_base_at_the_estimate():
    loc = make(resample_interval=1)
    odom = (1.0, -0.5, 0.8)
    out = loc.process_scan(odom, scan_at((3.0, 2.2, 0.0)))
    assert_allclose(compose(out.map_odom, odom), out.estimate.mean, atol=1e-9)
    assert_allclose(loc.pose_in_map(odom), out.estimate.mean, atol=1e-9)


def test_tracking_with_noisy_odometry_and_an_odom_frame_offset():
    rng = np.random.default_rng(5)
    loc = make(seed=5, initial_pose_x=1.2, initial_pose_y=2.3, initial_pose_a=0.1,
               odom_model_type="diff-corrected", odom_alpha1=0.005, odom_alpha2=0.005,
               odom_alpha3=0.005, odom_alpha4=0.005, update_min_d=0.1, update_min_a=0.1,
               resample_interval=1, laser_max_beams=60)
    true = np.array([1.0, 2.2, 0.0])
    odom = np.array([5.0, -3.0, 1.0])      # odometry starts somewhere else entirely
    worst = 0.0
    for i in range(80):
        v, w = 0.1, (0.0 if (i // 20) % 2 == 0 else 0.12)
        true = true + [v * math.cos(true[2]), v * math.sin(true[2]), w]
        vn, wn = v * (1 + 0.05 * rng.standard_normal()), w + 0.01 * rng.standard_normal()
        odom = odom + [vn * math.cos(odom[2]), vn * math.sin(odom[2]), wn]
        out = loc.process_scan(tuple(odom), scan_at(true, rng))
        if i >= 10 and out.map_odom is not None:
            est = loc.pose_in_map(odom)
            worst = max(worst, math.hypot(est[0] - true[0], est[1] - true[1]))
            assert abs(wrap_angle(est[2] - true[2])) < 0.1
    assert worst < 0.2, worst


def test_initial_pose_outside_the_map_is_refused_and_at_start_means_global():
    loc = make()
    ok, msg = loc.set_initial_pose((50.0, 50.0, 0.0), np.diag([0.1, 0.1, 0.1]))
    assert not ok and "outside the map" in msg
    assert np.all(np.abs(loc.filter.particles[:, 0] - 3.0) < 3.0)     # cloud untouched
    ok, _ = loc.set_initial_pose((float("nan"), 0.0, 0.0), np.eye(3))
    assert not ok
    loc2 = Localizer(AmclConfig(seed=0, initial_pose_x=-40.0))
    warnings = loc2.set_map(room_map())
    assert len(warnings) == 1 and "outside the map" in warnings[0]
    assert np.all(loc2.map.is_free(loc2.filter.particles[:, 0], loc2.filter.particles[:, 1]))


def test_initial_pose_before_the_map_is_applied_when_it_arrives():
    loc = Localizer(AmclConfig(seed=0))
    ok, _ = loc.set_initial_pose((6.0, 4.0, 1.0), np.diag([0.01, 0.01, 0.01]))
    assert ok
    loc.set_map(room_map())
    assert_allclose(loc.filter.particles.mean(axis=0), (6.0, 4.0, 1.0), atol=0.02)


def test_global_localization_resets_the_odometry_reference():
    loc = make()
    loc.process_scan((0, 0, 0), scan_at((3.0, 2.2, 0.0)))
    assert not loc.process_scan((0.05, 0, 0), scan_at((3.05, 2.2, 0.0))).updated
    assert loc.global_localization()
    assert loc.filter.count == 5000 and np.ptp(loc.filter.particles[:, 0]) > 8.0
    # the first scan after re-initialisation updates and publishes without any motion
    out = loc.process_scan((0.05, 0, 0), scan_at((3.05, 2.2, 0.0)))
    assert out.updated and out.publish_pose


BLIND = np.full(ANGLES.size, 8.0)   # every beam at range_max: the laser model weighs nothing


def cloud_after_drive(var_xy, steps=5, **kw):
    """Drive 0.25 m steps with blind scans, reporting odometry x/y variance var_xy before each."""
    kw = {"use_odom_covariance": True, "odom_model_type": "diff-corrected", "odom_alpha1": 0.005,
          "odom_alpha2": 0.005, "odom_alpha3": 0.005, "odom_alpha4": 0.005, "initial_cov_xx": 1e-8,
          "initial_cov_yy": 1e-8, "initial_cov_aa": 1e-8, "resample_interval": 1,
          "min_particles": 3000, "max_particles": 3000, **kw}
    loc = make(**kw)
    scan = prepare_scan(BLIND, ANGLES, 0.05, 8.0)
    loc.process_scan((0.0, 0.0, 0.0), scan)
    for k in range(1, steps + 1):
        assert loc.set_odometry_covariance(var_xy, var_xy)
        assert loc.process_scan((0.25 * k, 0.0, 0.0), scan).updated
    return loc, loc.filter.particles


def test_a_larger_odometry_covariance_spreads_the_cloud_after_the_same_motion():
    _, nominal = cloud_after_drive(1e-3)            # base_controller's covariance while moving
    _, resting = cloud_after_drive(1e-9)            # smaller than nominal: never narrower
    loc, doubtful = cloud_after_drive(16e-3)        # 16x the variance: 4x the noise std
    _, slipping = cloud_after_drive(1.0)            # base_controller's x1000 on slip: bounded at 10
    assert loc.last_noise_scale == 4.0
    assert np.array_equal(resting, nominal)         # same seed, factor 1: the very same particles
    for cloud, k in ((doubtful, 4.0), (slipping, 10.0)):
        assert_allclose(cloud[:, 2].std(), k * nominal[:, 2].std(), rtol=0.08)
        assert cloud[:, 0].std() > 0.8 * k * nominal[:, 0].std()
        assert np.hypot(*cloud[:, :2].std(axis=0)) > 0.8 * k * np.hypot(*nominal[:, :2].std(axis=0))
    # the option off (upstream behaviour): the reported covariance changes nothing
    _, ignored = cloud_after_drive(1.0, use_odom_covariance=False)
    assert np.array_equal(ignored, nominal)


def test_odometry_covariance_peak_between_updates_counts_and_bad_values_are_refused():
    loc = make(use_odom_covariance=True, odom_covariance_max_scale=5.0)
    scan = prepare_scan(BLIND, ANGLES, 0.05, 8.0)
    loc.process_scan((0.0, 0.0, 0.0), scan)
    loc.set_odometry_covariance(0.1, 1e-3)          # a slip report between two updates ...
    loc.set_odometry_covariance(1e-3, 1e-3)         # ... then nominal again before the scan
    loc.process_scan((0.3, 0.0, 0.0), scan)
    assert loc.last_noise_scale == 5.0              # sqrt(100) = 10, bounded at 5
    loc.process_scan((0.6, 0.0, 0.0), scan)
    assert loc.last_noise_scale == 1.0              # the next interval starts from the latest report
    loc.set_odometry_covariance(4e-3, 0.0)
    loc.process_scan((0.9, 0.0, 0.0), scan)
    assert loc.last_noise_scale == pytest.approx(2.0)
    for bad in ((math.nan, 1e-3), (1e-3, math.inf), (-1.0, 1e-3)):
        assert not loc.set_odometry_covariance(*bad)
    with pytest.raises(ValueError, match="odom_covariance_nominal"):
        AmclConfig(odom_covariance_nominal=0.0)
    with pytest.raises(ValueError, match="odom_covariance_max_scale"):
        AmclConfig(odom_covariance_max_scale=0.5)


def test_a_slip_reported_by_the_odometry_covariance_is_survived():
    # the loop of the rostests with the robot's config/amcl.yaml values (inlined, recovery off as
    # there); at 10 s the wheels slip: the odometry is 0.3 m / 0.3 rad off from then on
    # (amcl_fixtures' "kidnap", which odometry does not notice) and, as base_controller does,
    # reports x1000 its variance for that second. Spreading the cloud while the odometry doubts
    # itself halves the error after the slip (0.19 m instead of 0.36 m with this seed).
    from amcl_fixtures import KINECT_RANGE, LASER_OFFSET, LOOP, LOOP_START, kinect_angles, simulate_drive
    robot = dict(min_particles=500, max_particles=5000, kld_err=0.05, update_min_d=0.1, update_min_a=0.15,
                 resample_interval=1, recovery_alpha_slow=0.0, recovery_alpha_fast=0.0,
                 laser_min_range=0.45, laser_max_range=4.0, laser_max_beams=60, laser_sigma_hit=0.15,
                 odom_model_type="diff-corrected", odom_alpha1=0.05, odom_alpha2=0.02, odom_alpha3=0.02,
                 odom_alpha4=0.02, odom_alpha5=0.0, seed=0, initial_pose_x=LOOP_START[0],
                 initial_pose_y=LOOP_START[1], initial_cov_xx=0.01, initial_cov_yy=0.01, initial_cov_aa=0.01)
    t_slip = 10.0
    drive = simulate_drive(LOOP, seed=0, kidnap=(t_slip, (-0.3, 0.0, -0.3)), lead_in=2.0)
    angles = kinect_angles()
    scans = [prepare_scan(drive["ranges"][k], angles, KINECT_RANGE[0], KINECT_RANGE[1], 0.45, 4.0,
                          (LASER_OFFSET[0], 0.0, 0.0)) for k in range(drive["scan_index"].size)]
    worst = {}
    for use in (True, False):
        loc = Localizer(AmclConfig(use_odom_covariance=use, **robot))
        loc.set_map(room_map())
        errors = []
        for k, i in enumerate(drive["scan_index"]):
            t = drive["t"][i]
            var = 1.0 if abs(t - t_slip) < 0.6 else 1e-3
            loc.set_odometry_covariance(var, var)
            loc.process_scan(tuple(drive["odom"][i]), scans[k])
            pose = loc.pose_in_map(drive["odom"][i])
            if t > t_slip + 5.0:
                errors.append(math.hypot(pose[0] - drive["truth"][i][0], pose[1] - drive["truth"][i][1]))
        worst[use] = max(errors)
    assert worst[True] < 0.27, worst        # relocalised within 5 s and tracked to the end
    assert worst[False] > 0.3, worst        # trusting the odometry (upstream) stays further off
