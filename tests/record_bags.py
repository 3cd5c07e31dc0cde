#!/usr/bin/python3
"""Regenerate every committed bag under tests/bags/ from the simulator (seeded, reproducible).

    /usr/bin/python3 tests/record_bags.py [NAME ...]     (default: all bags)

Each bag is a drive of the simulated robot recorded by diffbot_nav_py.sim.recording (the
simulator's own classes stepped in simulated time: scripted operator -> firmware model ->
world + robot body -> base_controller's odometry -> Kinect + depthimage_to_laserscan or the
360° lidar). Topics and frames as the live simulator (sim.launch) publishes them:

  /rpm                    geometry_msgs/Vector3Stamped  firmware: x left, y right [rpm], z loop dt [s]
  /gyro                   geometry_msgs/Vector3         z yaw rate [rad/s] (base_controller's use_imu input)
  /odom                   nav_msgs/Odometry             base_controller's odometry (odom -> base_link)
  /tf                     odom -> base_link             (base_controller)
  /tf_static              the URDF's fixed joints       (robot_state_publisher, latched)
  /base_pose_ground_truth nav_msgs/Odometry             sim_world's ground truth, frame map (the world)
  /scan                   sensor_msgs/LaserScan         camera_depth_frame (Kinect) or laser (lidar)
  /sim/obstacles          visualization_msgs/MarkerArray sim_world's obstacle set (latched), at each change

The robot starts at the world's origin, so a SLAM map frame coincides with the world. Bag time
starts at START seconds. docs/testing.md describes each bag and the suites that replay it.
"""
import math
import os
import sys

import numpy as np
import rosbag
import rospy
import yaml
from geometry_msgs.msg import TransformStamped, Vector3, Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from diffbot_base.conversions import diagonal_covariance, yaw_to_quaternion
from diffbot_nav_py.depth_to_scan import DepthToScanConfig
from diffbot_nav_py.ros.sim_markers import obstacles_to_array
from diffbot_nav_py.sim.recording import ObstacleChange, Scenario, Teleport, fixed_joints, record
from diffbot_nav_py.sim.robot import RobotConfig
from diffbot_nav_py.sim.world import Obstacle
from diffbot_nav_py.teleop import OperatorConfig

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BAGS = os.path.join(HERE, "bags")
URDF = os.path.join(ROOT, "src", "diffbot_bringup", "urdf", "diffbot.urdf")
CONFIG = os.path.join(ROOT, "src", "diffbot_bringup", "config")
START = 100.0          # bag time of the first message [s]


def world(name):
    return os.path.join(ROOT, "maps", name + ".yaml")


def kinect_scan_config():
    """depthimage_to_laserscan as sim.launch runs it: config yaml + scan_height 10."""
    with open(os.path.join(CONFIG, "depthimage_to_laserscan.yaml")) as f:
        params = yaml.safe_load(f)
    return DepthToScanConfig(**{**params, "scan_height": 10})


OPERATOR = OperatorConfig(waypoints=[[0.0, 0.0]])     # scripted_operator's defaults (0.15 m/s)

SCENARIOS = {
    # SLAM: the cluttered room of thesis environment 2, out through its door into the corridor
    # and back, with the 360° lidar (the thesis's future-work sensor).
    "slam_room_corridor_lidar": Scenario(
        "slam_room_corridor_lidar", world("room_corridor"), URDF, sensor="lidar", scan_rate=5.0,
        waypoints=[[2.7, 0.5], [2.5, -0.7], [2.5, -2.0], [2.5, -3.2], [6.5, -3.2], [2.5, -3.1],
                   [2.5, -2.0], [2.5, -0.7], [0.3, 0.4], [0.0, 0.0]],
        operator=OPERATOR, seed=11),
    # SLAM with loop closure (slam_karto): the lobby with the Kinect, once round both pillars
    # (anticlockwise) and on along the first leg again, so the last scans see what the first
    # ones saw after 20 m of drifting odometry; at 0.25 m/s to keep the bag short.
    "slam_lobby_loop_kinect": Scenario(
        "slam_lobby_loop_kinect", world("lobby"), URDF, sensor="kinect", scan_rate=5.0,
        depth_to_scan=kinect_scan_config(),
        waypoints=[[6.5, -0.4, 6.283], [6.6, 2.9, 6.283], [-0.5, 2.9, 6.283], [-0.6, 0.0, 6.283],
                   [3.5, -0.3]],
        operator=OperatorConfig(waypoints=[[0.0, 0.0]], max_speed=0.2), seed=81),
    # AMCL (and odometry): the elevator lobby of thesis environment 1 with the Kinect: a full turn
    # on the spot (for global localisation), then a tour.
    "amcl_lobby_kinect": Scenario(
        "amcl_lobby_kinect", world("lobby"), URDF, sensor="kinect", scan_rate=5.0,
        depth_to_scan=kinect_scan_config(), spin=2.0 * math.pi,
        waypoints=[[3.0, -0.5], [6.5, -0.5], [7.0, 1.0], [7.0, 3.5], [3.5, 3.2], [0.5, 3.0]],
        operator=OPERATOR, seed=21),
    # AMCL global localisation in the small test room (6 x 4 m, one pillar off-centre: the only
    # thing that breaks its symmetry): a full turn on the spot, then a loop round the pillar.
    "amcl_test_room_kinect": Scenario(
        "amcl_test_room_kinect", world("test_room"), URDF, sensor="kinect", scan_rate=5.0,
        depth_to_scan=kinect_scan_config(), spin=2.0 * math.pi,
        waypoints=[[3.2, -1.0], [3.3, 1.6], [1.5, 1.6], [-1.0, 1.0], [-1.0, -1.0], [1.5, -1.0]],
        operator=OPERATOR, seed=51),
    # AMCL kidnapping in the test room: at 30 s the robot is lifted from the room's east half to
    # its north-west corner (sim reset to another pose) while the odometry goes on as if nothing happened;
    # there it looks around (a turn on the spot) and goes on with the tour.
    "amcl_test_room_kidnap": Scenario(
        "amcl_test_room_kidnap", world("test_room"), URDF, sensor="kinect", scan_rate=5.0,
        depth_to_scan=kinect_scan_config(),
        waypoints=[[3.2, -1.0], [3.3, 1.6], [1.5, 1.6], [-1.0, 1.0], [-1.0, -1.0], [1.5, -1.0]],
        teleports=[Teleport(30.0, (-1.0, 1.6, 0.0), 2.0 * math.pi)],
        operator=OPERATOR, seed=61),
    # odometry with wheel slip (no sensor): a slippery floor, the gyro on /gyro.
    "odom_lobby_slip": Scenario(
        "odom_lobby_slip", world("lobby"), URDF, sensor="none",
        waypoints=[[3.0, -0.5], [6.5, -0.5], [7.0, 1.0], [7.0, 3.0], [4.0, 3.0]],
        robot=RobotConfig(slip=True, slip_mean=0.1, slip_std=0.1, slip_time=1.0),
        operator=OperatorConfig(waypoints=[[0.0, 0.0]], max_turn=1.0), seed=41),
    # costmaps: in the test room (not in its map) a person (0.4 m cylinder) and a box stand
    # 1.1-1.4 m ahead of the Kinect; the robot stands still while the person is there (0-6 s)
    # and after the person has walked away (6-10 s: the floor it stood on is seen free again),
    # then drives 0.4 m towards the box and stands (lead-out 4 s). /sim/obstacles has the truth.
    "costmap_test_room_kinect": Scenario(
        "costmap_test_room_kinect", world("test_room"), URDF, sensor="kinect", scan_rate=5.0,
        depth_to_scan=kinect_scan_config(), lead_in=10.0, lead_out=4.0, waypoints=[[0.55, 0.0]],
        obstacles=[ObstacleChange(0.0, Obstacle("person/0", "cylinder", 1.4, -0.4, size_x=0.4,
                                                height=1.7)),
                   ObstacleChange(0.0, Obstacle("box/1", "box", 1.35, 0.4, yaw=0.3, size_x=0.3,
                                                size_y=0.5, height=0.6)),
                   ObstacleChange(6.0, remove="person/0")],
        operator=OPERATOR, seed=71),
}


def stamp_of(t):
    """Bag time of simulated time t, to the microsecond (the scans' and the odometry's clocks
    then agree exactly at common instants, as the live nodes' stamps do)."""
    return rospy.Time.from_sec(round(START + t, 6))


def static_transforms(stamp):
    msg = TFMessage()
    for joint in fixed_joints(URDF):
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id, t.child_frame_id = joint.parent, joint.child
        t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = joint.xyz
        r = t.transform.rotation
        r.x, r.y, r.z, r.w = joint.quaternion
        msg.transforms.append(t)
    return msg


def odometry_msg(stamp, frame, child, d, covariance=None):
    msg = Odometry()
    msg.header.stamp, msg.header.frame_id, msg.child_frame_id = stamp, frame, child
    msg.pose.pose.position.x, msg.pose.pose.position.y = d["x"], d["y"]
    msg.pose.pose.orientation = yaw_to_quaternion(d["yaw"])
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = d["v"], d["omega"]
    if covariance is not None:
        msg.pose.covariance = msg.twist.covariance = diagonal_covariance(covariance)
    return msg


def write_bag(scenario, path):
    counts = {}
    latched = {"topic": "/tf_static", "type": TFMessage._type, "md5sum": TFMessage._md5sum,
               "message_definition": TFMessage._full_text, "latching": "1"}
    latched_obstacles = {"topic": "/sim/obstacles", "type": MarkerArray._type,
                         "md5sum": MarkerArray._md5sum,
                         "message_definition": MarkerArray._full_text, "latching": "1"}
    with rosbag.Bag(path, "w", compression=rosbag.Compression.BZ2) as bag:
        t0 = stamp_of(0.0)
        bag.write("/tf_static", static_transforms(t0), t0, connection_header=latched)
        for event in record(scenario):
            stamp = stamp_of(event.time)
            d = event.data
            counts[event.topic] = counts.get(event.topic, 0) + 1
            if event.topic == "collision":
                raise RuntimeError(f"{scenario.name}: the robot ran into {d} at t={event.time:.1f} s")
            if event.topic == "rpm":
                msg = Vector3Stamped()
                msg.header.stamp = stamp
                msg.vector.x, msg.vector.y, msg.vector.z = d
                bag.write("/rpm", msg, stamp)
            elif event.topic == "gyro":
                bag.write("/gyro", Vector3(z=d), stamp)
            elif event.topic == "odom":
                odom = odometry_msg(stamp, "odom", "base_link", d, d["covariance"])
                bag.write("/odom", odom, stamp)
                t = TransformStamped()
                t.header = odom.header
                t.child_frame_id = "base_link"
                t.transform.translation.x, t.transform.translation.y = d["x"], d["y"]
                t.transform.rotation = odom.pose.pose.orientation
                bag.write("/tf", TFMessage([t]), stamp)
            elif event.topic == "obstacles":
                bag.write("/sim/obstacles", obstacles_to_array(d, "map", stamp), stamp,
                          connection_header=latched_obstacles)
            elif event.topic == "ground_truth":
                bag.write("/base_pose_ground_truth", odometry_msg(stamp, "map", "base_link", d), stamp)
            elif event.topic == "scan":
                scan = LaserScan()
                scan.header.stamp, scan.header.frame_id = stamp, d["frame"]
                scan.angle_min, scan.angle_max = d["angle_min"], d["angle_max"]
                scan.angle_increment = d["angle_increment"]
                scan.scan_time = d["scan_time"]
                scan.range_min, scan.range_max = d["range_min"], d["range_max"]
                scan.ranges = np.asarray(d["ranges"], dtype=np.float32).tolist()
                bag.write("/scan", scan, stamp)
            last = event.time
    return counts, last


def main(names):
    os.makedirs(BAGS, exist_ok=True)
    for name in names or sorted(SCENARIOS):
        if name not in SCENARIOS:
            sys.exit(f"record_bags: unknown bag {name!r} (known: {', '.join(sorted(SCENARIOS))})")
        path = os.path.join(BAGS, name + ".bag")
        counts, duration = write_bag(SCENARIOS[name], path)
        print(f"{path}: {duration:.1f} s, {os.path.getsize(path) / 1024:.0f} KiB, "
              + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))


if __name__ == "__main__":
    main(sys.argv[1:])
