"""sim.render: ray casting of walls, floor and obstacles; Kinect depth images; the 360° lidar."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.sim.render import (DepthCamera, DepthCameraConfig, Lidar, LidarConfig,
                                       cast_rays, depth_to_16uc1)
from diffbot_nav_py.sim.world import Obstacle, World

RES = 0.05
FACE = 1.95           # inner faces of the walls of the 4 m room at +-1.95 m
# optical frame (z forward, x right, y down) of a camera looking along world +x
LOOK_X = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def room():
    n = 80
    walls = np.zeros((n, n), bool)
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    return World(walls, GridInfo(RES, n, n, -2.0, -2.0), wall_height=2.0)


def noiseless(**kw):
    return DepthCamera(DepthCameraConfig(noise_a=0.0, noise_b=0.0, **kw))


def test_horizontal_rays_hit_the_wall_faces():
    a = np.array([0.0, math.pi / 2, math.pi, math.pi / 4])
    d = np.column_stack([np.cos(a), np.sin(a), np.zeros(4)])
    t = cast_rays(room(), np.array([[0.0, 0.0, 0.4]]), d, 10.0)
    assert_allclose(t, [FACE, FACE, FACE, FACE * math.sqrt(2)], atol=1e-9)


def test_floor_and_passing_over_walls_and_max_range():
    d = np.array([[1.0, 0.0, -1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 0.0]]) / [[math.sqrt(2)], [math.sqrt(2)], [1]]
    t = cast_rays(room(), np.array([[0.0, 0.0, 0.4]]), d, 10.0)
    assert t[0] == pytest.approx(0.4 * math.sqrt(2))              # floor 0.4 m ahead
    assert t[1] == np.inf                                         # climbs over the 2 m wall
    assert cast_rays(room(), np.array([[0.0, 0.0, 0.4]]), d[2:], 1.0)[0] == np.inf


def test_cylinder_side_and_top_and_box():
    world = room()
    world.add(Obstacle("p", "cylinder", 1.0, 0.0, size_x=0.4, height=1.0))
    o = np.array([[0.0, 0.0, 0.4]])
    assert cast_rays(world, o, np.array([[1.0, 0, 0]]), 10.0)[0] == pytest.approx(0.8)
    # from above: straight down onto the cap at z = 1.0
    assert cast_rays(world, np.array([[1.0, 0.0, 1.5]]), np.array([[0, 0, -1.0]]), 10.0)[0] == \
        pytest.approx(0.5)
    world.clear()
    world.add(Obstacle("b", "box", 1.0, 0.0, yaw=0.3, size_x=0.2, size_y=1.0, height=0.3))
    # a horizontal ray at 0.4 m passes over the 0.3 m box, a lower one hits it
    assert cast_rays(world, o, np.array([[1.0, 0, 0]]), 10.0)[0] == pytest.approx(FACE)
    low = cast_rays(world, np.array([[0.0, 0.0, 0.1]]), np.array([[1.0, 0, 0]]), 10.0)[0]
    # the turned box's near face crosses y = 0 at x = 1 - 0.1/cos(0.3)
    assert low == pytest.approx(1.0 - 0.1 / math.cos(0.3), abs=1e-9)


def test_depth_image_of_a_flat_wall_is_flat_and_floor_rows_are_nearer():
    cam = noiseless(width=40, height=30)
    depth = cam.render(room(), LOOK_X, np.array([0.0, 0.0, 0.4]))
    fx, fy, cx, cy = cam.config.intrinsics
    assert depth.shape == (30, 40)
    assert_allclose(depth[:15], FACE, atol=1e-9)                  # upper half: the wall
    # lower rows: where the floor is nearer than the wall, depth = h / ((v - cy)/fy)
    v = np.arange(30)
    slope = (v - cy) / fy
    with np.errstate(divide="ignore"):
        expected = np.where(slope > 0, np.minimum(0.4 / slope, FACE), FACE)
    assert_allclose(depth[:, 20], expected, atol=1e-9)
    assert (depth[-1] < FACE).all()


def test_intrinsics_give_the_kinect_field_of_view():
    fx, fy, cx, cy = DepthCameraConfig(width=640, height=480).intrinsics
    assert 2 * math.degrees(math.atan(320 / fx)) == pytest.approx(57.0)
    assert 2 * math.degrees(math.atan(240 / fy)) == pytest.approx(43.5)
    assert (cx, cy) == (319.5, 239.5)


def test_range_limits_noise_and_16uc1():
    cam = DepthCamera(DepthCameraConfig(width=40, height=30, max_range=1.9),
                      rng=np.random.default_rng(5))
    depth = cam.render(room(), LOOK_X, np.array([0.0, 0.0, 0.4]))
    assert np.isnan(depth[:15]).all()                              # wall beyond max_range
    cam = DepthCamera(DepthCameraConfig(width=40, height=30), rng=np.random.default_rng(5))
    depth = cam.render(room(), LOOK_X, np.array([0.0, 0.0, 0.4]))
    err = depth[:15] - FACE
    sigma = 0.0012 + 0.0019 * (FACE - 0.4) ** 2
    assert abs(err.mean()) < 3 * sigma / math.sqrt(err.size) + 1e-4
    assert err.std() == pytest.approx(sigma, rel=0.15)
    near = noiseless(width=40, height=30, min_range=2.5).render(room(), LOOK_X, np.array([0, 0, 0.4]))
    assert np.isnan(near).all()                                    # everything too close
    mm = depth_to_16uc1(np.array([[1.2344, np.nan, 70.0]]))
    assert mm.dtype == np.uint16 and mm.tolist() == [[1234, 0, 65535]]


def test_dropout_invalidates_about_that_fraction():
    cam = DepthCamera(DepthCameraConfig(width=80, height=60, dropout=0.2), rng=np.random.default_rng(2))
    depth = cam.render(room(), LOOK_X, np.array([0.0, 0.0, 0.4]))
    assert np.isnan(depth).mean() == pytest.approx(0.2, abs=0.03)


def test_lidar_preset_sees_the_room_and_an_obstacle():
    world = room()
    lidar = Lidar(LidarConfig(beams=8, noise=0.0))
    r = lidar.scan(world, 0.0, 0.0, 0.3, 0.0)
    # beams at -pi, -3pi/4, ... : axis beams at FACE, diagonals at FACE*sqrt(2)
    assert_allclose(r, [FACE, FACE * math.sqrt(2)] * 4, atol=1e-6)
    world.add(Obstacle("p", "cylinder", 1.0, 0.0, size_x=0.4))
    r = lidar.scan(world, 0.0, 0.0, 0.3, 0.0)
    assert r[4] == pytest.approx(0.8)                              # beam 4 is angle 0
    assert lidar.scan(world, 0.0, 0.0, 0.3, 0.0).dtype == np.float32
    short = Lidar(LidarConfig(beams=8, noise=0.0, range_max=1.0)).scan(world, -1.0, 0.0, 0.3, 0.0)
    assert short[0] == pytest.approx(0.95) and np.isposinf(short[1:]).all()
