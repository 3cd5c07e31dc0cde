"""Collision monitor: zones, approach by time to collision, escaping, and no contact in closed loop."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.kinematics import integrate_arc
from diffbot_nav_py.safety.collision_monitor import (APPROACH, FREE, NO_DATA, SLOWDOWN, STOP,
                                                     CollisionMonitor, CollisionMonitorConfig,
                                                     distance_to_polygon, pad_polygon,
                                                     points_in_polygon, scan_to_points)

SQUARE = np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0], [1.0, -1.0]])


def wall(x, half_width=0.3, n=30):
    """A row of points across the path at distance x ahead of the base centre."""
    return np.stack([np.full(n, x), np.linspace(-half_width, half_width, n)], axis=1)


def monitor(points, **kw):
    m = CollisionMonitor(CollisionMonitorConfig(**kw))
    m.update_points(points, 0.0)
    return m


def test_polygon_helpers():
    inside = points_in_polygon(np.array([[0, 0], [0.99, -0.99], [1.01, 0], [0, -2]]), SQUARE)
    assert inside.tolist() == [True, True, False, False]
    assert_allclose(distance_to_polygon(np.array([[0, 0], [3, 0], [2, 2]]), SQUARE), [0, 2, math.sqrt(2)])
    assert_allclose(pad_polygon(SQUARE, 0.5), SQUARE * 1.5)
    # batched points (T, N, 2)
    assert points_in_polygon(np.zeros((3, 4, 2)), SQUARE).shape == (3, 4)


def test_scan_to_points_drops_invalid():
    pts = scan_to_points(np.array([1.0, np.nan, np.inf, 0.01, 2.0]), -math.pi / 2, math.pi / 4, 0.05, 5.0)
    assert_allclose(pts, [[0.0, -1.0], [2.0 * math.cos(math.pi / 2), 2.0]], atol=1e-12)


def test_no_or_stale_data_stops():
    m = CollisionMonitor()
    assert m.check(0.2, 0.0, 0.0).state == NO_DATA
    m.update_points(wall(3.0), 0.0)
    assert m.check(0.2, 0.0, 0.2).state == FREE
    v = m.check(0.2, 0.0, 0.6)
    assert v.state == NO_DATA and v.v == 0.0


def test_far_obstacle_is_free():
    v = monitor(wall(3.0)).check(0.2, 0.1, 0.0)
    assert v.state == FREE and v.v == 0.2 and v.omega == 0.1


def test_approach_scales_by_time_to_collision():
    # wall 0.5 m beyond the front edge (x = 0.15): at 0.5 m/s contact after ~1.0 s
    v = monitor(wall(0.65)).check(0.5, 0.0, 0.0)
    assert v.state == APPROACH
    assert v.time_to_collision == pytest.approx(1.0, abs=0.1 + 1e-9)
    assert v.v == pytest.approx(0.5 * v.time_to_collision / 1.5)
    # turning at the same time keeps the curvature
    v = monitor(wall(0.65, half_width=2.0)).check(0.5, 0.2, 0.0)
    assert v.omega / v.v == pytest.approx(0.4)


def test_slowdown_zone():
    v = monitor(wall(0.32)).check(0.05, 0.0, 0.0)   # 0.17 m ahead, slowly: no collision within 1.5 s
    assert v.state == SLOWDOWN and v.scale == 0.4 and v.v == pytest.approx(0.02)


def test_stop_zone_and_backing_out():
    m = monitor(wall(0.18))
    assert m.check(0.1, 0.0, 0.0).state == STOP
    assert m.check(0.0, 0.5, 0.0).state == STOP       # the front corners would swing closer
    back = m.check(-0.1, 0.0, 0.0)
    assert back.state == SLOWDOWN and back.v == pytest.approx(-0.04)
    # a single noisy point is ignored (min_points 2)
    assert monitor(np.array([[0.17, 0.0]])).check(0.1, 0.0, 0.0).state != STOP


def test_obstacle_behind_does_not_block_forward():
    v = monitor(wall(-0.5)).check(0.3, 0.0, 0.0)
    assert v.state == FREE and v.v == 0.3


def test_closed_loop_never_touches_an_obstacle():
    """A robot driven at constant commands into random obstacles stops before contact."""
    rng = np.random.default_rng(5)
    cfg = CollisionMonitorConfig()
    footprint = np.asarray(cfg.footprint)
    dt = 0.05
    for trial in range(20):
        obstacle = np.array([rng.uniform(0.3, 1.5), rng.uniform(-0.4, 0.4)]) + rng.normal(0, 0.02, (10, 2))
        cmd = (rng.uniform(0.1, 0.5), rng.uniform(-0.5, 0.5))
        m = CollisionMonitor(cfg)
        x = y = yaw = 0.0
        for step in range(120):
            c, s = math.cos(yaw), math.sin(yaw)
            d = obstacle - np.array([x, y])
            local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
            assert distance_to_polygon(local, footprint).min() > 0.0, f"contact in trial {trial}"
            m.update_points(local, step * dt)
            verdict = m.check(*cmd, step * dt)
            x, y, yaw = integrate_arc(x, y, yaw, verdict.v * dt, verdict.omega * dt)
        assert verdict.v == 0.0 or m.time_to_collision(*cmd) == float("inf")


def test_config_validation():
    with pytest.raises(ValueError, match="footprint"):
        CollisionMonitorConfig(footprint=[[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="slowdown_ratio"):
        CollisionMonitorConfig(slowdown_ratio=0.0)
    with pytest.raises(ValueError, match="slowdown_margin"):
        CollisionMonitorConfig(stop_margin=0.3, slowdown_margin=0.1)
