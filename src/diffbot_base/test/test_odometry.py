"""WheelOdometry (the base_controller algorithm) against hand-computed poses."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.geometry import wrap_angle
from diffbot_base.kinematics import speed_to_rpm
from diffbot_base.odometry import (COVARIANCE_AT_REST, COVARIANCE_MOVING, InvalidInput,
                                   OdometryConfig, WheelOdometry)
from diffbot_base.params import config_from_params

L = 0.23


def run(odom, rpm_left, rpm_right, n, dt=0.1, t0=0.0, gyro=None):
    for i in range(n):
        if gyro is not None:
            odom.set_gyro(gyro, t0 + i * dt)
        odom.update(rpm_left, rpm_right, dt, t0 + i * dt)
    return odom.state


def test_straight_forward_and_twist():
    odom = WheelOdometry()
    s = run(odom, 60.0, 60.0, 10)           # 1 s at one wheel turn per second
    assert_allclose([s.x, s.y, s.yaw], [0.1 * math.pi, 0.0, 0.0], atol=1e-12)
    assert_allclose([s.v, s.omega], [0.1 * math.pi, 0.0], atol=1e-12)


def test_quarter_circle_left_exact():
    R, T = 0.5, 2.0
    omega = (math.pi / 2) / T
    left, right = speed_to_rpm((R - L / 2) * omega), speed_to_rpm((R + L / 2) * omega)
    odom = WheelOdometry()
    s = run(odom, left, right, 20)
    assert_allclose([s.x, s.y, s.yaw], [R, R, math.pi / 2], atol=1e-12)
    assert_allclose([s.v, s.omega], [R * omega, omega], atol=1e-12)   # rates, not increments


def test_spin_and_reverse():
    odom = WheelOdometry()
    rim = 0.5 * L * 1.0                      # 1 rad/s
    s = run(odom, -speed_to_rpm(rim), speed_to_rpm(rim), 10)
    assert_allclose([s.x, s.y, s.yaw], [0.0, 0.0, 1.0], atol=1e-12)
    s = run(odom, -30.0, -30.0, 10)           # back up 0.5 wheel turn along heading 1 rad
    d = -0.05 * math.pi
    assert_allclose([s.x, s.y, s.yaw], [d * math.cos(1.0), d * math.sin(1.0), 1.0], atol=1e-12)
    assert s.v < 0


def test_spin_clockwise_sign():
    odom = WheelOdometry()
    s = run(odom, 20.0, -20.0, 5)
    assert s.yaw < 0 and s.omega < 0
    assert_allclose([s.x, s.y], [0.0, 0.0], atol=1e-15)


def test_imu_blend():
    cfg = OdometryConfig(use_imu=True, alpha=0.25)
    odom = WheelOdometry(cfg)
    s = run(odom, 60.0, 60.0, 10, gyro=0.4)   # wheels say straight, gyro says 0.4 rad/s
    dyaw = 0.75 * 0.4 * 1.0
    ds = 0.1 * math.pi
    R = ds / dyaw
    assert_allclose([s.x, s.y, s.yaw], [R * math.sin(dyaw), R * (1 - math.cos(dyaw)), dyaw], atol=1e-12)
    # without use_imu the gyro is ignored and the heading comes from the wheels
    odom = WheelOdometry(OdometryConfig(use_imu=False, alpha=0.25))
    s = run(odom, 60.0, 60.0, 10, gyro=0.4)
    assert_allclose(s.yaw, 0.0)


def test_alpha_one_is_wheels_only():
    odom = WheelOdometry(OdometryConfig(use_imu=True, alpha=1.0))
    s = run(odom, -10.0, 10.0, 3, gyro=5.0)
    assert_allclose(s.yaw, 3 * 0.1 * 2 * (10 / 60 * math.pi * 0.1) / L)


def test_scale_factors_by_sign():
    cfg = OdometryConfig(linear_scale_positive=1.1, linear_scale_negative=0.9,
                         angular_scale_positive=1.2, angular_scale_negative=0.8)
    odom = WheelOdometry(cfg)
    s = run(odom, 60.0, 60.0, 10)
    assert_allclose(s.x, 1.1 * 0.1 * math.pi)
    s = run(odom, -60.0, -60.0, 10)
    assert_allclose(s.x, 0.2 * 0.1 * math.pi, atol=1e-12)
    rim = 0.5 * L
    s = run(odom, -speed_to_rpm(rim), speed_to_rpm(rim), 10)
    assert_allclose(s.yaw, 1.2)
    s = run(odom, speed_to_rpm(rim), -speed_to_rpm(rim), 10)
    assert_allclose(s.yaw, 0.4, atol=1e-12)


def test_rejects_bad_input_and_keeps_pose():
    odom = WheelOdometry()
    run(odom, 30.0, 30.0, 3)
    before = (odom.state.x, odom.state.y, odom.state.yaw)
    for bad in [(float("nan"), 0.0, 0.1), (0.0, float("inf"), 0.1), (241.0, 0.0, 0.1),
                (0.0, -241.0, 0.1), (10.0, 10.0, 0.0), (10.0, 10.0, -0.1), (10.0, 10.0, float("nan")),
                (10.0, 10.0, 5.0)]:
        with pytest.raises(InvalidInput):
            odom.update(*bad, 1.0)
    assert (odom.state.x, odom.state.y, odom.state.yaw) == before
    odom.update(239.0, 239.0, 0.1, 1.0)     # just under 2 x max_rpm is accepted
    with pytest.raises(InvalidInput):
        odom.set_gyro(float("nan"))


def test_stale_input_gives_zero_twist():
    odom = WheelOdometry()
    assert odom.twist(0.0) == (0.0, 0.0)
    odom.update(60.0, 60.0, 0.1, 10.0)
    assert odom.twist(10.4)[0] > 0
    assert odom.twist(10.6) == (0.0, 0.0)
    assert odom.is_stale(10.6) and not odom.is_stale(10.5)


def test_covariance_switches():
    odom = WheelOdometry()
    assert odom.covariance_diagonal() == COVARIANCE_MOVING   # nothing measured yet
    odom.update(0.0, 0.0, 0.1, 0.0)
    assert odom.covariance_diagonal() == COVARIANCE_AT_REST
    odom.update(0.0, 1.0, 0.1, 0.1)
    assert odom.covariance_diagonal() == COVARIANCE_MOVING
    assert COVARIANCE_AT_REST == (1e-9, 1e-3, 1e6, 1e6, 1e6, 1e-9)
    assert COVARIANCE_MOVING == (1e-3, 1e-3, 1e6, 1e6, 1e6, 1e3)


def test_config_from_params():
    cfg, unknown = config_from_params(OdometryConfig, {"publish_rate": 20, "use_imu": True,
                                                       "base_frame": "/base_footprint", "publish_rte": 3})
    assert cfg.publish_rate == 20.0 and cfg.use_imu is True
    assert cfg.base_frame == "base_footprint"          # leading slash dropped
    assert unknown == ["publish_rte"]
    with pytest.raises(ValueError, match="use_imu"):
        config_from_params(OdometryConfig, {"use_imu": "true"})
    with pytest.raises(ValueError, match="alpha"):
        config_from_params(OdometryConfig, {"alpha": 1.5})
    with pytest.raises(ValueError, match="publish_rate"):
        config_from_params(OdometryConfig, {"publish_rate": 0})
    with pytest.raises(ValueError, match="track_width"):
        config_from_params(OdometryConfig, {"track_width": "wide"})


def test_gyro_silence_falls_back_to_wheels():
    odom = WheelOdometry(OdometryConfig(use_imu=True, alpha=0.0))
    odom.set_gyro(0.0, 0.0)
    s = run(odom, -10.0, 10.0, 10, t0=1.0)     # gyro last heard 1 s ago: stale
    assert_allclose(s.yaw, 10 * 0.1 * 2 * (10 / 60 * math.pi * 0.1) / L)


def test_gyro_bias_learned_at_rest_and_removed():
    odom = WheelOdometry(OdometryConfig(use_imu=True, alpha=0.0, gyro_bias_gain=0.1))
    run(odom, 0.0, 0.0, 200, gyro=0.05)          # standing still, the gyro reads its bias
    assert_allclose(odom.gyro_bias, 0.05, rtol=1e-6)
    yaw0 = odom.state.yaw
    s = run(odom, 60.0, 60.0, 10, t0=20.0, gyro=0.05)   # driving straight: no drift from the bias
    assert_allclose(s.yaw, yaw0, atol=1e-7)


def test_slip_detected_and_covariance_inflated():
    cfg = OdometryConfig(use_imu=True, alpha=0.0, slip_threshold=0.3, slip_covariance_scale=1000.0)
    odom = WheelOdometry(cfg)
    rim = 0.5 * L
    # wheels turn at 1 rad/s and the gyro agrees: no slip
    s = run(odom, -speed_to_rpm(rim), speed_to_rpm(rim), 5, gyro=1.0)
    assert not s.slipping and odom.covariance_diagonal() == COVARIANCE_MOVING
    # the wheels spin at 1 rad/s but the body turns at 0.2 rad/s: slip; the heading follows the gyro
    yaw0 = s.yaw
    s = run(odom, -speed_to_rpm(rim), speed_to_rpm(rim), 10, t0=0.5, gyro=0.2)
    assert s.slipping and s.slip_rate == pytest.approx(0.8)
    assert_allclose(s.yaw, yaw0 + 0.2 * 1.0, atol=1e-12)
    cov = odom.covariance_diagonal()
    assert cov[0] == pytest.approx(1.0) and cov[1] == pytest.approx(1.0) and cov[5] == COVARIANCE_MOVING[5]
    # without use_imu there is nothing to compare with
    odom = WheelOdometry(OdometryConfig(use_imu=False))
    s = run(odom, -speed_to_rpm(rim), speed_to_rpm(rim), 5, gyro=0.2)
    assert not s.slipping


def test_gyro_readings_racing_the_rpm_messages_are_each_used_once():
    # a bag replay (or two subscriber threads) delivers the gyro reading of a firmware loop
    # sometimes before, sometimes after that loop's rpm message; the heading must still be the
    # gyro's whole turn, not drop one loop and count the next twice
    rng = np.random.default_rng(3)
    odom = WheelOdometry(OdometryConfig(use_imu=True, alpha=0.0, gyro_bias_gain=0.0))
    dt, n = 0.1, 300
    rates = 0.8 * np.sin(np.arange(n) * 0.07) + 0.3          # loop-average yaw rates [rad/s]
    truth = 0.0
    odom.set_gyro(rates[0], 0.0)                              # the gyro runs before the wheels
    for k in range(n):
        t = (k + 1) * dt
        late = rng.random() < 0.5
        if not late:
            odom.set_gyro(rates[k], t)
        odom.update(-10.0, 10.0, dt, t + 0.001)
        if late:
            odom.set_gyro(rates[k], t + 0.002)
        truth += rates[k] * dt
    odom.update(-10.0, 10.0, dt, (n + 1) * dt)                # one more loop catches up
    truth += rates[-1] * dt
    assert abs(wrap_angle(odom.state.yaw - truth)) < 0.01
