"""Kinematics against hand-computed answers (thesis robot: D 0.1 m, L 0.23 m, 64 x 12 counts)."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.kinematics import (DiffDriveGeometry, counts_to_distance, distance_to_counts,
                                     integrate_arc, integrate_wheels, rpm_to_speed, speed_to_rpm,
                                     twist_to_wheel_rpm, wheel_rpm_to_twist)

L = 0.23


def test_counts_per_turn_and_travel():
    g = DiffDriveGeometry()
    assert g.counts_per_wheel_turn == 768
    # one wheel turn rolls pi * 0.1 m
    assert_allclose(counts_to_distance(768), math.pi * 0.1)
    assert_allclose(counts_to_distance(-384), -math.pi * 0.05)
    assert_allclose(distance_to_counts(math.pi * 0.1), 768)
    assert_allclose(distance_to_counts(counts_to_distance(12345)), 12345)


def test_rpm_speed():
    # 60 rpm = one turn per second = 0.31416 m/s
    assert_allclose(rpm_to_speed(60.0), 0.1 * math.pi)
    assert_allclose(rpm_to_speed(-120.0), -0.2 * math.pi)
    assert_allclose(speed_to_rpm(0.5), 0.5 * 60 / (0.1 * math.pi))


def test_twist_to_wheels_signs():
    # forward: both wheels positive and equal
    left, right = twist_to_wheel_rpm(0.2, 0.0)
    assert_allclose([left, right], [0.2 * 60 / (math.pi * 0.1)] * 2)
    # counter-clockwise spin: right wheel forward, left backward (the firmware's minus for left)
    left, right = twist_to_wheel_rpm(0.0, 1.0)
    rim = 0.5 * L * 1.0
    assert_allclose([left, right], [-rim * 60 / (math.pi * 0.1), rim * 60 / (math.pi * 0.1)])
    # a left turn while driving: right faster than left
    left, right = twist_to_wheel_rpm(0.3, 0.5)
    assert right > left > 0


def test_twist_round_trip():
    v, w = np.array([0.0, 0.1, -0.3, 0.5]), np.array([0.0, -1.0, 0.7, 0.2])
    left, right = twist_to_wheel_rpm(v, w)
    v2, w2 = wheel_rpm_to_twist(left, right)
    assert_allclose(v2, v, atol=1e-12)
    assert_allclose(w2, w, atol=1e-12)


def test_straight_line():
    x, y, yaw = integrate_wheels(0.0, 0.0, 0.0, 1.0, 1.0, L)
    assert_allclose([x, y, yaw], [1.0, 0.0, 0.0], atol=1e-15)
    # heading 90 degrees: moves along +y
    x, y, yaw = integrate_wheels(1.0, 2.0, math.pi / 2, 0.5, 0.5, L)
    assert_allclose([x, y, yaw], [1.0, 2.5, math.pi / 2], atol=1e-15)


def test_quarter_circle_left():
    # radius R to the left: the centre turns pi/2 and ends at (R, R)
    R = 0.5
    dyaw = math.pi / 2
    ds_left, ds_right = (R - L / 2) * dyaw, (R + L / 2) * dyaw
    x, y, yaw = integrate_wheels(0.0, 0.0, 0.0, ds_left, ds_right, L)
    assert_allclose([x, y, yaw], [R, R, math.pi / 2], atol=1e-12)


def test_quarter_circle_right_in_many_steps():
    # the exact arc composes: 1000 small steps give the same answer as one big one
    R = 1.2
    dyaw = -math.pi / 2
    n = 1000
    ds_left, ds_right = (R + L / 2) * abs(dyaw) / n, (R - L / 2) * abs(dyaw) / n
    pose = (0.0, 0.0, 0.0)
    for _ in range(n):
        pose = integrate_wheels(*pose, ds_left, ds_right, L)
    assert_allclose(pose, [R, -R, -math.pi / 2], atol=1e-9)


def test_spin_in_place():
    d = 0.25 * math.pi * L  # each wheel rolls a quarter of the turning circle: yaw += pi/2
    x, y, yaw = integrate_wheels(0.3, -0.2, 0.1, -d / 2, d / 2, L)
    assert_allclose([x, y], [0.3, -0.2], atol=1e-15)
    assert_allclose(yaw, 0.1 + math.pi / 4)


def test_reverse():
    x, y, yaw = integrate_wheels(0.0, 0.0, 0.0, -0.4, -0.4, L)
    assert_allclose([x, y, yaw], [-0.4, 0.0, 0.0], atol=1e-15)
    # backing up with the left wheel faster: dyaw = (ds_r - ds_l)/L > 0, the base moves backwards
    # along a chord pointing at yaw + dyaw/2, so it ends behind (x < 0) and to the right (y < 0)
    x, y, yaw = integrate_wheels(0.0, 0.0, 0.0, -0.5, -0.3, L)
    assert yaw > 0 and x < 0 and y < 0


def test_tiny_rotation_limit_is_smooth():
    # no division blow-up: dyaw = 0, 1e-300, 1e-12 agree with the straight line to first order
    for dyaw in (0.0, 1e-300, -1e-300, 1e-15, 1e-12, 1e-8):
        x, y, yaw = integrate_arc(0.0, 0.0, 0.0, 2.0, dyaw)
        assert math.isfinite(x) and math.isfinite(y)
        assert_allclose(x, 2.0 * math.cos(dyaw / 2), rtol=1e-15, atol=1e-15)
        assert_allclose(y, 2.0 * math.sin(dyaw / 2), rtol=1e-12, atol=1e-300)
    # the arc converges to the chord formula 2 r sin(dyaw/2)
    dyaw = 1e-4
    x, y, _ = integrate_arc(0.0, 0.0, 0.0, 1.0, dyaw)
    r = 1.0 / dyaw
    assert_allclose([x, y], [r * math.sin(dyaw), 2 * r * math.sin(dyaw / 2) ** 2], rtol=1e-12)


def test_yaw_wrapping():
    # integrating across +pi wraps to the negative side (wrap_angle itself: test_geometry)
    _, _, yaw = integrate_arc(0.0, 0.0, 3.0, 0.0, 0.5)
    assert_allclose(yaw, 3.5 - 2 * math.pi)
    assert -math.pi <= yaw < math.pi


def test_vectorised_matches_scalar():
    rng = np.random.default_rng(3)
    ds_l, ds_r = rng.normal(size=50) * 0.1, rng.normal(size=50) * 0.1
    yaw0 = rng.uniform(-math.pi, math.pi, 50)
    xs, ys, yaws = integrate_wheels(np.zeros(50), np.zeros(50), yaw0, ds_l, ds_r, L)
    for i in range(50):
        assert_allclose((xs[i], ys[i], yaws[i]), integrate_wheels(0.0, 0.0, yaw0[i], ds_l[i], ds_r[i], L))


def test_geometry_validation():
    with pytest.raises(ValueError, match="track_width"):
        DiffDriveGeometry(track_width=0.0)
    with pytest.raises(ValueError, match="wheel_diameter"):
        DiffDriveGeometry(wheel_diameter=float("nan"))
