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
