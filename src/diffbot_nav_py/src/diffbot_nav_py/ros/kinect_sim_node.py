"""ROS adapters for :mod:`diffbot_nav_py.sim.render`: the ``kinect_sim`` and ``lidar_sim`` nodes.

Both load the same world as ``sim_world`` (``~world``), follow its ``base_pose_ground_truth``
and ``sim/obstacles``, and read where the sensor sits on the robot from tf (the URDF through
robot_state_publisher: ``~base_frame`` -> ``~frame_id``). Each output is stamped with the
ground-truth pose it was rendered from, so it agrees with tf at that time.

``kinect_sim`` publishes ``camera/depth/image_raw`` (16UC1 mm, 0 invalid, or 32FC1 m, NaN
invalid, per ``~encoding``) and ``camera/depth/camera_info`` in ``camera_depth_optical_frame``
at ``~rate`` (30 Hz). ``lidar_sim`` publishes ``scan`` (sensor_msgs/LaserScan, 360°) in
``laser``. Nothing is rendered while nobody subscribes.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Optional

import numpy as np
import rospy
import tf2_ros
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image, LaserScan
from visualization_msgs.msg import MarkerArray

from diffbot_base.conversions import quaternion_to_yaw
from diffbot_base.geometry import matrix_to_yaw, pose2d_to_matrix, quaternion_to_matrix
from diffbot_base.params import check_ranges, frame_field, param_error, ranged
from diffbot_base.ros.tf import TF_ERRORS
from diffbot_base.ros import load_config

from ..mapio import MapLoadError
from ..sim.render import (DepthCamera, DepthCameraConfig, Lidar, LidarConfig, depth_to_16uc1)
from ..sim.world import World
from .depth_image import array_to_image, camera_info
from .sim_markers import array_to_obstacles


@dataclass(frozen=True)
class SensorNodeConfig:
    """Private parameters shared by kinect_sim and lidar_sim."""

    world: str = ""                     # the world's map yaml (as sim_world's)
    wall_height: float = 2.5            # [m]
    unknown_is_wall: bool = True
    rate: float = ranged(30.0, gt=0)    # frames per simulated second [Hz]
    # sensor frame ('' = camera_depth_optical_frame / laser)
    frame_id: str = frame_field("", required=False)
    base_frame: str = frame_field("base_link", required=False)  # base_pose_ground_truth's frame
    encoding: str = ranged("16UC1", choices=("16UC1", "32FC1"))  # kinect_sim: mm or m
    seed: int = 1                       # random seed of the noise

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.world:
            raise param_error("world", "the path of the world's map yaml (required)", self.world)


class SensorNode:
    """Common plumbing: world, ground truth, obstacles, sensor mount from tf, a timer."""

    name = "sensor_sim"
    default_frame = ""
    sensor_config_cls = DepthCameraConfig

    def __init__(self) -> None:
        own = tuple(SensorNodeConfig.__dataclass_fields__)
        sensor_keys = tuple(self.sensor_config_cls.__dataclass_fields__)
        self.config = load_config(SensorNodeConfig, self.name, ignore=sensor_keys)
        self.sensor_config = load_config(self.sensor_config_cls, self.name, ignore=own)
        try:
            self.world = World.load(self.config.world, self.config.wall_height,
                                    self.config.unknown_is_wall)
        except (ValueError, MapLoadError) as err:
            rospy.logfatal("%s: %s", self.name, err)
            raise SystemExit(2)
        self.frame_id = self.config.frame_id or self.default_frame
        self.rng = np.random.default_rng(self.config.seed)
        self.lock = threading.Lock()
        self.pose: Optional[Odometry] = None
        self.last_stamp = rospy.Time(0)
        self.mount = None                     # (rotation 3x3, translation 3) sensor in base
        self.tf_buffer = tf2_ros.Buffer()
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        rospy.Subscriber("base_pose_ground_truth", Odometry, self.on_pose, queue_size=5)
        rospy.Subscriber("sim/obstacles", MarkerArray, self.on_obstacles, queue_size=5)
        self.timer = None

    def start(self) -> "SensorNode":
        """Start rendering: only once the subclass has made its publishers (a timer started in
        __init__ fired before them, died on the AttributeError, and the sensor stayed silent)."""
        self.timer = rospy.Timer(rospy.Duration(1.0 / self.config.rate), self.on_timer, reset=True)
        return self

    def on_pose(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        if not all(math.isfinite(v) for v in (p.x, p.y, q.x, q.y, q.z, q.w)):
            rospy.logwarn_throttle(5.0, "%s: non-finite ground-truth pose ignored", self.name)
            return
        with self.lock:
            self.pose = msg

    def on_obstacles(self, msg: MarkerArray) -> None:
        try:
            obstacles = array_to_obstacles(msg)
        except ValueError as err:
            rospy.logwarn_throttle(5.0, "%s: bad sim/obstacles: %s", self.name, err)
            return
        with self.lock:
            self.world.clear()
            for o in obstacles:
                self.world.add(o)

    def lookup_mount(self) -> bool:
        try:
            t = self.tf_buffer.lookup_transform(self.config.base_frame, self.frame_id,
                                                rospy.Time(0), rospy.Duration(0.05))
        except TF_ERRORS as err:
            rospy.logwarn_throttle(5.0, "%s: waiting for tf %s -> %s (robot_state_publisher with "
                                   "the URDF): %s", self.name, self.config.base_frame,
                                   self.frame_id, err)
            return False
        q, p = t.transform.rotation, t.transform.translation
        self.mount = (quaternion_to_matrix(q.x, q.y, q.z, q.w), np.array([p.x, p.y, p.z]))
        rospy.loginfo("%s: sensor %s at (%.3f, %.3f, %.3f) in %s", self.name, self.frame_id,
                      p.x, p.y, p.z, self.config.base_frame)
        return True

    def wanted(self) -> bool:
        """True while someone listens (rendering costs CPU; nobody listening, nothing drawn)."""
        return True

    def on_timer(self, event) -> None:
        try:
            self.tick()
        except Exception as err:   # noqa: BLE001 - an exception here would end rospy's timer thread
            rospy.logerr_throttle(5.0, "%s: frame not rendered: %r", self.name, err)

    def tick(self) -> None:
        if not self.wanted():
            return
        if self.mount is None and not self.lookup_mount():
            return
        with self.lock:
            pose = self.pose
            if pose is None or pose.header.stamp <= self.last_stamp:
                return                              # no new ground truth (sim paused)
            self.last_stamp = pose.header.stamp
            p, q = pose.pose.pose.position, pose.pose.pose.orientation
            yaw = quaternion_to_yaw(q)
            base_rot = pose2d_to_matrix((p.x, p.y, yaw))[:3, :3]
            rot = base_rot @ self.mount[0]
            trans = base_rot @ self.mount[1] + np.array([p.x, p.y, 0.0])
            self.render(rot, trans, pose.header.stamp)


class KinectSimNode(SensorNode):
    name = "kinect_sim"
    default_frame = "camera_depth_optical_frame"
    sensor_config_cls = DepthCameraConfig

    def __init__(self) -> None:
        super().__init__()
        self.camera = DepthCamera(self.sensor_config, self.rng)
        self.image_pub = rospy.Publisher("camera/depth/image_raw", Image, queue_size=2)
        self.info_pub = rospy.Publisher("camera/depth/camera_info", CameraInfo, queue_size=2)

    def wanted(self) -> bool:
        return self.image_pub.get_num_connections() + self.info_pub.get_num_connections() > 0

    def render(self, rot, trans, stamp) -> None:
        depth = self.camera.render(self.world, rot, trans)
        cfg = self.sensor_config
        fx, fy, cx, cy = cfg.intrinsics
        if self.config.encoding == "16UC1":
            image = array_to_image(depth_to_16uc1(depth), "16UC1", stamp, self.frame_id)
        else:
            image = array_to_image(depth.astype(np.float32), "32FC1", stamp, self.frame_id)
        self.info_pub.publish(camera_info(cfg.width, cfg.height, fx, fy, cx, cy, stamp,
                                          self.frame_id))
        self.image_pub.publish(image)


class LidarSimNode(SensorNode):
    name = "lidar_sim"
    default_frame = "laser"
    sensor_config_cls = LidarConfig

    def __init__(self) -> None:
        super().__init__()
        self.lidar = Lidar(self.sensor_config, self.rng)
        self.scan_pub = rospy.Publisher("scan", LaserScan, queue_size=5)

    def wanted(self) -> bool:
        return self.scan_pub.get_num_connections() > 0

    def render(self, rot, trans, stamp) -> None:
        yaw = matrix_to_yaw(rot)
        ranges = self.lidar.scan(self.world, trans[0], trans[1], trans[2], yaw)
        cfg = self.sensor_config
        scan = LaserScan()
        scan.header.stamp = stamp
        scan.header.frame_id = self.frame_id
        scan.angle_min = -math.pi
        scan.angle_increment = 2.0 * math.pi / cfg.beams
        scan.angle_max = scan.angle_min + (cfg.beams - 1) * scan.angle_increment
        scan.scan_time = 1.0 / self.config.rate
        scan.range_min, scan.range_max = cfg.range_min, cfg.range_max
        scan.ranges = ranges.tolist()
        self.scan_pub.publish(scan)


def main() -> None:
    rospy.init_node("kinect_sim")
    KinectSimNode().start()
    rospy.spin()


def main_lidar() -> None:
    rospy.init_node("lidar_sim")
    LidarSimNode().start()
    rospy.spin()
