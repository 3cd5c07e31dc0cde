"""ROS adapter for :mod:`diffbot_nav_py.freenect`: ``kinect_freenect``, the real Kinect's depth
(the part of freenect_camera the robot uses). Publishes ``camera/depth/image_raw`` (16UC1 mm,
0 invalid, 640x480) and ``camera/depth/camera_info`` in ``~frame_id``
(camera_depth_optical_frame) as fast as the device delivers (30 Hz). No library or no device:
a clear error, retried every ``~retry_period`` s; the node never exits on its own.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import rospy
from sensor_msgs.msg import CameraInfo, Image

from diffbot_base.params import check_ranges, frame_field, ranged
from diffbot_base.ros import load_config

from ..freenect import (DEFAULT_CX, DEFAULT_CY, DEFAULT_FX, DEFAULT_FY, DEPTH_FORMATS, HEIGHT,
                        WIDTH, FreenectSync, KinectUnavailable)
from .depth_image import array_to_image, camera_info


@dataclass(frozen=True)
class KinectConfig:
    """Private parameters of kinect_freenect."""

    device_index: int = ranged(0, ge=0)            # libfreenect device index
    depth_format: str = ranged("mm", choices=tuple(sorted(DEPTH_FORMATS)))  # mm (device-side) or 11bit
    frame_id: str = frame_field("camera_depth_optical_frame", required=False)
    fx: float = DEFAULT_FX                          # depth camera intrinsics [px]
    fy: float = DEFAULT_FY
    cx: float = DEFAULT_CX
    cy: float = DEFAULT_CY
    retry_period: float = ranged(2.0, gt=0)        # [s] between attempts to open the device
    preload: str = ""                              # library loaded first (fakenect replay)
    fakenect_path: str = ""                        # FAKENECT_PATH for a fakenect recording

    def __post_init__(self) -> None:
        check_ranges(self)


class KinectFreenectNode:
    def __init__(self) -> None:
        self.config = load_config(KinectConfig, "kinect_freenect")
        if self.config.fakenect_path:
            os.environ["FAKENECT_PATH"] = self.config.fakenect_path
        self.image_pub = rospy.Publisher("camera/depth/image_raw", Image, queue_size=2)
        self.info_pub = rospy.Publisher("camera/depth/camera_info", CameraInfo, queue_size=2)
        self.frames = 0

    def publish(self, mm) -> None:
        c = self.config
        stamp = rospy.Time.now()
        self.info_pub.publish(camera_info(WIDTH, HEIGHT, c.fx, c.fy, c.cx, c.cy, stamp, c.frame_id))
        self.image_pub.publish(array_to_image(mm, "16UC1", stamp, c.frame_id))
        self.frames += 1

    def run(self) -> None:
        c = self.config
        device = None
        while not rospy.is_shutdown():
            if c.fakenect_path and not os.path.isfile(os.path.join(c.fakenect_path, "INDEX.txt")):
                # fakenect would exit the process on a missing recording
                rospy.logerr_throttle(30.0, "kinect_freenect: no fakenect recording at %s "
                                      "(INDEX.txt); retrying every %.1f s", c.fakenect_path,
                                      c.retry_period)
                rospy.sleep(c.retry_period)
                continue
            try:
                if device is None:
                    device = FreenectSync(c.device_index, c.depth_format, c.preload)
                mm, _timestamp = device.get_depth()
            except KinectUnavailable as err:
                rospy.logerr_throttle(30.0, "kinect_freenect: %s; retrying every %.1f s",
                                      err, c.retry_period)
                if device is not None:
                    device.stop()
                rospy.sleep(c.retry_period)
                continue
            if self.frames == 0:
                rospy.loginfo("kinect_freenect: Kinect %d streaming depth (%s)", c.device_index,
                              c.depth_format)
            self.publish(mm)
        if device is not None:
            device.stop()


def main() -> None:
    rospy.init_node("kinect_freenect")
    KinectFreenectNode().run()
