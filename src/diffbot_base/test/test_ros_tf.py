"""diffbot_base.ros.tf: transforms as plain values, lookups as (x, y, yaw) (no master)."""
import math

import numpy as np
import pytest
import rospy
import tf2_ros
from geometry_msgs.msg import Transform, TransformStamped

from diffbot_base.conversions import yaw_to_quaternion
from diffbot_base.ros.tf import TF_ERRORS, lookup_pose2d, transform_to_matrix, transform_to_pose2d


def test_transform_to_matrix_upside_down_laser():
    t = Transform()
    t.translation.x, t.translation.z = 0.1, 0.3
    t.rotation.x, t.rotation.w = 1.0, 0.0        # roll pi: the laser is mounted upside down
    m = transform_to_matrix(t)
    # a point 1 m to the laser's left (+y) is 1 m to the robot's right (-y)
    np.testing.assert_allclose(m @ [0.0, 1.0, 0.0, 1.0], [0.1, -1.0, 0.3, 1.0], atol=1e-12)
    t.rotation.x, t.rotation.z, t.rotation.w = 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)  # yaw 90 deg
    np.testing.assert_allclose(transform_to_matrix(t) @ [1.0, 0.0, 0.0, 1.0], [0.1, 1.0, 0.3, 1.0], atol=1e-12)


def test_pose2d_of_a_transform_or_a_stamped_one():
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = "odom", "base_link"
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = 1.0, -2.0, 0.5
    t.transform.rotation = yaw_to_quaternion(2.5)
    np.testing.assert_allclose(transform_to_pose2d(t), (1.0, -2.0, 2.5), atol=1e-12)
    np.testing.assert_allclose(transform_to_pose2d(t.transform), (1.0, -2.0, 2.5), atol=1e-12)


class _Buffer:
    """A tf2_ros.Buffer stand-in (the real one asks the master for the time)."""

    def __init__(self, transform):
        self.transform, self.calls = transform, []

    def lookup_transform(self, target, source, stamp, timeout):
        self.calls.append((target, source, stamp, timeout))
        if (target, source) != ("odom", "base_link"):
            raise tf2_ros.LookupException(f"{target} <- {source}")
        return self.transform


def test_lookup_pose2d_strips_slashes_and_defaults_to_the_latest():
    t = TransformStamped()
    t.transform.translation.x, t.transform.translation.y = 1.0, -2.0
    t.transform.rotation = yaw_to_quaternion(-0.5)
    buffer = _Buffer(t)
    np.testing.assert_allclose(lookup_pose2d(buffer, "/odom", "/base_link"), (1.0, -2.0, -0.5), atol=1e-12)
    assert buffer.calls[-1] == ("odom", "base_link", rospy.Time(0), rospy.Duration(0.0))
    lookup_pose2d(buffer, "odom", "base_link", rospy.Time(3), 0.5)
    assert buffer.calls[-1] == ("odom", "base_link", rospy.Time(3), rospy.Duration(0.5))
    with pytest.raises(TF_ERRORS):
        lookup_pose2d(buffer, "odom", "laser")
