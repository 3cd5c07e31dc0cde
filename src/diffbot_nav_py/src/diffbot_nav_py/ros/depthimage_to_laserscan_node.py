"""ROS adapter for :mod:`diffbot_nav_py.depth_to_scan`: the ``depthimage_to_laserscan`` node.

Drop-in for the upstream node: subscribes ``image`` (sensor_msgs/Image, 16UC1 mm or 32FC1 m) and
the ``camera_info`` beside it (the image topic's namespace + ``camera_info``, as image_transport's
CameraSubscriber), lazily (only while ``scan`` has subscribers), and publishes ``scan``
(sensor_msgs/LaserScan) in ``~output_frame_id``. Private parameters: ``scan_height`` (1),
``scan_time`` (0.033 s), ``range_min`` (0.45 m), ``range_max`` (10 m), ``output_frame_id``
(camera_depth_frame) and our extra ``use_inf`` (false: out-of-range readings are NaN as upstream).
"""
from __future__ import annotations

import threading
from typing import Optional

import rospy
from sensor_msgs.msg import CameraInfo, Image, LaserScan

from diffbot_base.ros import load_config

from ..depth_to_scan import DepthToScanConfig, DepthToScanError, depth_to_metres, depth_to_scan
from .depth_image import ImageFormatError, image_to_array, intrinsics


def info_topic_for(image_topic: str) -> str:
    """The camera_info topic image_transport pairs with an image topic."""
    namespace = image_topic.rsplit("/", 1)[0] if "/" in image_topic else ""
    return namespace + "/camera_info"


class _LazyListener(rospy.SubscribeListener):
    def __init__(self, node: "DepthImageToLaserScanNode") -> None:
        super().__init__()
        self.node = node

    def peer_subscribe(self, topic_name, topic_publish, peer_publish):
        self.node.update_subscription()

    def peer_unsubscribe(self, topic_name, num_peers):
        self.node.update_subscription(num_peers)


class DepthImageToLaserScanNode:
    def __init__(self) -> None:
        self.config = config = load_config(DepthToScanConfig, "depthimage_to_laserscan")
        self.lock = threading.Lock()
        self.info: Optional[CameraInfo] = None
        self.infos = {}                       # recent camera_info by stamp (exact pairing)
        self.subs = []
        self.image_topic = rospy.resolve_name("image")
        self.info_topic = info_topic_for(self.image_topic)
        self.pub = rospy.Publisher("scan", LaserScan, queue_size=10,
                                   subscriber_listener=_LazyListener(self))
        rospy.loginfo("depthimage_to_laserscan: image %s, camera_info %s", self.image_topic,
                      self.info_topic)
        self.update_subscription()

    def update_subscription(self, num_peers: Optional[int] = None) -> None:
        wanted = (self.pub.get_num_connections() if num_peers is None else num_peers) > 0
        with self.lock:
            if wanted and not self.subs:
                self.subs = [rospy.Subscriber(self.info_topic, CameraInfo, self.on_info,
                                              queue_size=5),
                             rospy.Subscriber(self.image_topic, Image, self.on_image,
                                              queue_size=5, buff_size=2 ** 24)]
            elif not wanted and self.subs:
                for sub in self.subs:
                    sub.unregister()
                self.subs = []

    def on_info(self, msg: CameraInfo) -> None:
        with self.lock:
            self.info = msg
            self.infos[msg.header.stamp] = msg
            if len(self.infos) > 10:
                del self.infos[min(self.infos)]

    def on_image(self, msg: Image) -> None:
        with self.lock:
            info = self.infos.get(msg.header.stamp, self.info)
        if info is None:
            rospy.logwarn_throttle(5.0, "depthimage_to_laserscan: no camera_info on %s yet; "
                                   "dropping depth images", self.info_topic)
            return
        if (info.width, info.height) != (msg.width, msg.height):
            rospy.logwarn_throttle(5.0, "depthimage_to_laserscan: camera_info is %dx%d but the "
                                   "image is %dx%d; dropping", info.width, info.height,
                                   msg.width, msg.height)
            return
        fx, _fy, cx, cy = intrinsics(info)
        try:
            depth = depth_to_metres(image_to_array(msg), msg.encoding)
            geometry, ranges = depth_to_scan(depth, fx, cx, cy, self.config)
        except (DepthToScanError, ImageFormatError) as err:
            rospy.logerr_throttle(1.0, "depthimage_to_laserscan: could not convert the depth "
                                  "image to a laser scan: %s", err)
            return
        scan = LaserScan()
        scan.header.stamp = msg.header.stamp
        scan.header.frame_id = self.config.output_frame_id
        scan.angle_min = geometry.angle_min
        scan.angle_max = geometry.angle_max
        scan.angle_increment = geometry.angle_increment
        scan.time_increment = 0.0
        scan.scan_time = self.config.scan_time
        scan.range_min = self.config.range_min
        scan.range_max = self.config.range_max
        scan.ranges = ranges.tolist()
        self.pub.publish(scan)


def main() -> None:
    rospy.init_node("depthimage_to_laserscan")
    DepthImageToLaserScanNode()
    rospy.spin()
