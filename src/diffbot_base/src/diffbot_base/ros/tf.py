"""The tf side of every diffbot node: the exceptions a lookup raises, and transforms as plain values.

Import ``TF_ERRORS`` to catch a failed lookup (never spell the tuple out again);
:func:`lookup_pose2d` returns a lookup as ``(x, y, yaw)``; :func:`transform_to_pose2d` and
:func:`transform_to_matrix` convert a ``geometry_msgs/Transform(Stamped)`` that is already in
hand. The arithmetic is :mod:`diffbot_base.geometry`'s. :class:`OthersTransformListener` is a
``tf2_ros.TransformListener`` that skips the node's own broadcasts (a node that publishes tf at
20 Hz would otherwise receive and decode each of its messages again).
"""
from __future__ import annotations

import threading
from typing import Tuple

import numpy as np
import rospy
import tf2_ros
from tf2_msgs.msg import TFMessage

from ..geometry import homogeneous_matrix, quaternion_to_yaw, strip_frame

TF_ERRORS = (tf2_ros.LookupException, tf2_ros.ConnectivityException, tf2_ros.ExtrapolationException)


def _transform(t):
    """The geometry_msgs/Transform of a Transform or a TransformStamped."""
    return t.transform if hasattr(t, "transform") else t


def transform_to_pose2d(t) -> Tuple[float, float, float]:
    """(x, y, yaw) of a geometry_msgs/Transform or TransformStamped (z, roll and pitch dropped)."""
    tr = _transform(t)
    q = tr.rotation
    return tr.translation.x, tr.translation.y, quaternion_to_yaw(q.x, q.y, q.z, q.w)


def transform_to_matrix(t) -> np.ndarray:
    """4x4 homogeneous matrix of a geometry_msgs/Transform or TransformStamped (full 3-D: an
    upside-down laser stays upside down)."""
    tr = _transform(t)
    p, q = tr.translation, tr.rotation
    return homogeneous_matrix((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


def lookup_pose2d(buffer: tf2_ros.Buffer, target: str, source: str, stamp=None,
                  timeout: float = 0.0) -> Tuple[float, float, float]:
    """(x, y, yaw) of frame ``source`` in frame ``target`` at ``stamp`` (None: the latest),
    waiting up to ``timeout`` [s]; frame ids may carry a leading slash. Raises one of
    ``TF_ERRORS`` when the transform is not there."""
    t = buffer.lookup_transform(strip_frame(target), strip_frame(source),
                                rospy.Time(0) if stamp is None else stamp, rospy.Duration(timeout))
    return transform_to_pose2d(t)


class OthersTransformListener(tf2_ros.TransformListener):
    """tf2_ros.TransformListener that ignores ``/tf`` messages published by this node itself.

    For a node that only looks up transforms others publish (slam_gmapping broadcasts map -> odom
    but looks up odom -> base_link): its own messages arrive raw (rospy.AnyMsg) and are dropped
    by the publisher's name without being decoded; the others are decoded and stored as by
    tf2_ros. /tf_static is handled as by tf2_ros.
    """

    def __init__(self, buffer, queue_size=None, buff_size=65536) -> None:
        self.buffer = buffer
        self.own_name = rospy.get_name()
        self.last_update = rospy.Time.now()
        self.last_update_lock = threading.Lock()
        self.tf_sub = rospy.Subscriber("/tf", rospy.AnyMsg, self._raw_callback, queue_size=queue_size,
                                       buff_size=buff_size)
        self.tf_static_sub = rospy.Subscriber("/tf_static", TFMessage, self.static_callback,
                                              queue_size=queue_size, buff_size=buff_size)

    def _raw_callback(self, raw) -> None:
        header = getattr(raw, "_connection_header", None) or {}
        if header.get("callerid") == self.own_name:
            return
        msg = TFMessage().deserialize(raw._buff)
        msg._connection_header = header
        self.callback(msg)
