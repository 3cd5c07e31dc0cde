"""conversions.quaternion_to_matrix against hand-made rotations."""
import math

import numpy as np
from numpy.testing import assert_allclose

from diffbot_base.conversions import quaternion_to_matrix


def test_yaw_quarter_turn_and_identity():
    s = math.sin(math.pi / 4)
    assert_allclose(quaternion_to_matrix(0, 0, s, s), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    assert_allclose(quaternion_to_matrix(0, 0, 0, 0), np.eye(3))
    assert_allclose(quaternion_to_matrix(0, 0, 0, 2.0), np.eye(3))   # normalised


def test_optical_frame_rotation():
    # camera_depth_frame -> camera_depth_optical_frame, rpy (-pi/2, 0, -pi/2): q = (-0.5, 0.5, -0.5, 0.5)
    r = quaternion_to_matrix(-0.5, 0.5, -0.5, 0.5)
    # optical z (forward) is the parent's x, optical x (right) is -y, optical y (down) is -z
    assert_allclose(r, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)


def test_rpy_to_quaternion_matches_the_urdf_optical_frame_and_composes_fixed_axes():
    from diffbot_base.conversions import rpy_to_quaternion
    # the URDF's optical joint rpy (-pi/2, 0, -pi/2) is the quaternion (-0.5, 0.5, -0.5, 0.5)
    assert_allclose(rpy_to_quaternion(-math.pi / 2, 0.0, -math.pi / 2), (-0.5, 0.5, -0.5, 0.5), atol=1e-12)
    # fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll)
    roll, pitch, yaw = 0.3, -0.7, 2.1
    rx = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]])
    ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]])
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    assert_allclose(quaternion_to_matrix(*rpy_to_quaternion(roll, pitch, yaw)), rz @ ry @ rx, atol=1e-12)
