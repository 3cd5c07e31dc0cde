"""diffbot_base.geometry: quaternions against hand-made rotations, the pose algebra against its laws."""
import math

import numpy as np
from numpy.testing import assert_allclose

from diffbot_base.geometry import (compose, homogeneous_matrix, inverse, matrix_to_yaw, normalize_quaternion,
                                   pose2d_to_matrix, quaternion_is_valid, quaternion_to_matrix, quaternion_to_yaw,
                                   relative, rpy_to_quaternion, strip_frame, transform_points, wrap_angle,
                                   yaw_to_quaternion)


def test_yaw_quarter_turn_and_identity():
    s = math.sin(math.pi / 4)
    assert_allclose(quaternion_to_matrix(0, 0, s, s), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    assert_allclose(quaternion_to_matrix(0, 0, 0, 0), np.eye(3))
    assert_allclose(quaternion_to_matrix(0, 0, 0, 2.0), np.eye(3))   # normalised


def test_quaternion_to_matrix_yaw_and_roll_pi():
    half = 0.5 * 0.7
    r = quaternion_to_matrix(0.0, 0.0, math.sin(half), math.cos(half))
    assert_allclose(r, [[math.cos(0.7), -math.sin(0.7), 0], [math.sin(0.7), math.cos(0.7), 0], [0, 0, 1]], atol=1e-12)
    flip = quaternion_to_matrix(1.0, 0.0, 0.0, 0.0)          # roll = pi
    assert_allclose(flip, np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    assert_allclose(quaternion_to_matrix(0, 0, 0, 0), np.eye(3))


def test_optical_frame_rotation():
    # camera_depth_frame -> camera_depth_optical_frame, rpy (-pi/2, 0, -pi/2): q = (-0.5, 0.5, -0.5, 0.5)
    r = quaternion_to_matrix(-0.5, 0.5, -0.5, 0.5)
    # optical z (forward) is the parent's x, optical x (right) is -y, optical y (down) is -z
    assert_allclose(r, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)


def test_rpy_to_quaternion_matches_the_urdf_optical_frame_and_composes_fixed_axes():

    # the URDF's optical joint rpy (-pi/2, 0, -pi/2) is the quaternion (-0.5, 0.5, -0.5, 0.5)
    assert_allclose(rpy_to_quaternion(-math.pi / 2, 0.0, -math.pi / 2), (-0.5, 0.5, -0.5, 0.5), atol=1e-12)
    # fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll)
    roll, pitch, yaw = 0.3, -0.7, 2.1
    rx = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]])
    ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]])
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    assert_allclose(quaternion_to_matrix(*rpy_to_quaternion(roll, pitch, yaw)), rz @ ry @ rx, atol=1e-12)


def test_one_rule_for_a_quaternion_that_is_not_a_rotation():
    for bad in [(0, 0, 0, 0), (float("nan"), 0, 0, 1), (0, 0, float("inf"), 1), (1e-9, 0, 0, 0)]:
        assert normalize_quaternion(*bad) == (0.0, 0.0, 0.0, 1.0)
        assert_allclose(quaternion_to_matrix(*bad), np.eye(3))
        assert not quaternion_is_valid(*bad)
    assert quaternion_is_valid(0, 0, 0, 2.0)
    assert_allclose(normalize_quaternion(0, 0, 0, 2.0), (0, 0, 0, 1))
    assert quaternion_to_yaw(0, 0, 0, 0) == 0.0


def test_yaw_round_trip_and_homogeneous_matrix():
    for yaw in np.linspace(-math.pi, math.pi, 13)[:-1]:
        assert_allclose(quaternion_to_yaw(*yaw_to_quaternion(yaw)), yaw, atol=1e-12)
    m = homogeneous_matrix((1.0, 2.0, 3.0), yaw_to_quaternion(math.pi / 2))
    assert_allclose(m @ [1.0, 0.0, 0.0, 1.0], [1.0, 3.0, 3.0, 1.0], atol=1e-12)


def test_matrix_to_yaw_of_rotations_and_homogeneous_matrices():
    for yaw in np.linspace(-math.pi, math.pi, 13)[1:]:
        q = yaw_to_quaternion(yaw)
        assert_allclose(matrix_to_yaw(quaternion_to_matrix(*q)), yaw, atol=1e-12)
        assert_allclose(matrix_to_yaw(homogeneous_matrix((1.0, -2.0, 0.5), q)), yaw, atol=1e-12)
    # roll and pitch do not change the heading of the x axis; an upside-down frame keeps its yaw
    assert_allclose(matrix_to_yaw(quaternion_to_matrix(*rpy_to_quaternion(math.pi, 0.0, 0.4))), 0.4, atol=1e-12)
    assert_allclose(matrix_to_yaw(quaternion_to_matrix(*rpy_to_quaternion(0.3, -0.2, -2.0))), -2.0, atol=1e-12)
    assert isinstance(matrix_to_yaw(np.eye(4)), float) and matrix_to_yaw(np.eye(4)) == 0.0


def test_pose2d_to_matrix_agrees_with_compose_and_the_quaternion_matrix():
    a, b = (1.0, -2.0, 2.5), (0.3, 0.4, -1.0)
    m = pose2d_to_matrix(a) @ pose2d_to_matrix(b)
    c = compose(a, b)
    assert_allclose([m[0, 3], m[1, 3], matrix_to_yaw(m)], c, atol=1e-12)
    assert_allclose(pose2d_to_matrix(a), homogeneous_matrix((1.0, -2.0, 0.0), yaw_to_quaternion(2.5)), atol=1e-12)
    assert_allclose(pose2d_to_matrix(a)[:2, :2] @ [0.3, 0.4] + a[:2], transform_points([(0.3, 0.4)], a)[0], atol=1e-12)


def test_wrap_angle_interval():
    assert_allclose(wrap_angle(math.pi), -math.pi)
    assert_allclose(wrap_angle(-math.pi), -math.pi)
    assert_allclose(wrap_angle(3 * math.pi / 2), -math.pi / 2)
    assert_allclose(wrap_angle(np.array([0.0, 2 * math.pi + 0.1, -7.0])), [0.0, 0.1, -7.0 + 2 * math.pi], atol=1e-12)


def test_pose_algebra_laws_on_single_poses_and_arrays():
    rng = np.random.default_rng(4)
    a = rng.uniform([-5, -5, -math.pi], [5, 5, math.pi], (50, 3))
    b = rng.uniform([-5, -5, -math.pi], [5, 5, math.pi], (50, 3))
    assert_allclose(compose(a, inverse(a)), np.zeros((50, 3)), atol=1e-12)
    assert_allclose(compose(a, relative(a, b)), b, atol=1e-12)
    assert_allclose(compose(a[3], b[3]), compose(a, b)[3], atol=1e-12)
    # a quarter turn then a step forward goes along +y
    assert_allclose(compose([1.0, 2.0, math.pi / 2], [1.0, 0.0, 0.0]), [1.0, 3.0, math.pi / 2], atol=1e-12)
    # points transform as the poses do
    pts = transform_points(b[:, :2], a[7])
    assert_allclose(pts, compose(a[7], np.column_stack([b[:, :2], np.zeros(50)]))[:, :2], atol=1e-12)

    # a single pose composed with its inverse on either side (amcl's map -> odom correction)
    a, b = (1.0, 2.0, 0.5), (-0.3, 0.7, 2.9)
    assert_allclose(compose(a, inverse(a)), (0, 0, 0), atol=1e-12)
    assert_allclose(compose(compose(a, b), inverse(b)), a, atol=1e-12)


def test_strip_frame():
    assert strip_frame("/base_link") == "base_link"
    assert strip_frame("odom") == "odom"
