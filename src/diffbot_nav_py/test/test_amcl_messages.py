"""amcl node message helpers (no master): the packed particle cloud."""
import io

import numpy as np
from geometry_msgs.msg import Pose, PoseArray

from diffbot_nav_py.ros.amcl_node import PackedPoseArray


def test_packed_pose_array_is_byte_identical_to_genpy():
    rng = np.random.default_rng(0)
    particles = rng.uniform(-5, 5, (7, 3))
    packed = np.zeros((7, 7))
    packed[:, 0], packed[:, 1] = particles[:, 0], particles[:, 1]
    packed[:, 5], packed[:, 6] = np.sin(particles[:, 2] / 2), np.cos(particles[:, 2] / 2)
    fast = PackedPoseArray(packed)
    ref = PoseArray()
    for msg in (fast, ref):
        msg.header.frame_id, msg.header.seq = "map", 42
    for row in packed:
        p = Pose()
        p.position.x, p.position.y = row[0], row[1]
        p.orientation.z, p.orientation.w = row[5], row[6]
        ref.poses.append(p)
    a, b = io.BytesIO(), io.BytesIO()
    fast.serialize(a)
    ref.serialize(b)
    assert a.getvalue() == b.getvalue()
    back = PoseArray().deserialize(a.getvalue())
    assert len(back.poses) == 7 and back.poses[3].position.y == packed[3, 1]
