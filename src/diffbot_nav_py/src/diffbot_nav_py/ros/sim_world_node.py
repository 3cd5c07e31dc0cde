"""ROS adapter for :mod:`diffbot_nav_py.sim`: the ``sim_world`` node (the simulated world).

Subscribes ``sim/wheel_rpm`` (geometry_msgs/Vector3Stamped: x left, y right true wheel speed
[rpm], from firmware_sim, stamped with the simulated time they hold from; on simulated time the
clock waits for them, see :mod:`diffbot_nav_py.sim.simulator`) and ``sim/obstacle`` (visualization_msgs/Marker: ADD a CYLINDER or
CUBE to place or move an obstacle, DELETE, DELETEALL) and ``sim/slip`` (geometry_msgs/Vector3:
x left, y right forced slip fraction in [0, 0.95], a wet patch for fault tests; a negative x
returns to the configured slip model) and ``sim/teleport`` (geometry_msgs/Pose2D: lift the robot
to that pose in the world, stopped — a kidnapping; the wheels and the odometry know nothing of
it). Publishes ``base_pose_ground_truth``
(nav_msgs/Odometry in ``~global_frame``), ``gyro`` (geometry_msgs/Vector3, z the true yaw rate
plus ``~gyro_bias`` and white noise ``~gyro_noise`` [rad/s], with the ground truth: the input of
base_controller's ``use_imu``), ``sim/collision`` (std_msgs/Bool, latched, on change),
``sim/obstacles`` (visualization_msgs/MarkerArray, latched: the full set) and, when
``/use_sim_time`` is true, ``/clock`` at ``~real_time_factor``. Services ``sim/clear_obstacles``
and ``sim/reset`` (std_srvs/Empty). See docs/simulation.md for the parameters.
"""
from __future__ import annotations

import threading
import time

import rospy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool
from std_srvs.srv import Empty, EmptyResponse
import numpy as np
from geometry_msgs.msg import Pose2D, Vector3, Vector3Stamped
from visualization_msgs.msg import Marker, MarkerArray

from diffbot_base.conversions import yaw_to_quaternion
from diffbot_base.geometry import strip_frame
from diffbot_base.ros import load_config

from ..mapio import MapLoadError
from ..sim.robot import RobotConfig
from ..sim.simulator import SimWorldConfig, Simulator
from ..sim.world import Obstacle, World
from .sim_markers import marker_to_obstacle, obstacle_id, obstacles_to_array

ROBOT_KEYS = tuple(RobotConfig.__dataclass_fields__)
SIM_KEYS = tuple(SimWorldConfig.__dataclass_fields__)


class SimWorldNode:
    def __init__(self) -> None:
        self.config = load_config(SimWorldConfig, "sim_world", ignore=ROBOT_KEYS)
        robot_config = load_config(RobotConfig, "sim_world", ignore=SIM_KEYS)
        try:
            world = World.load(self.config.world, self.config.wall_height,
                               self.config.unknown_is_wall)
            for i, spec in enumerate(self.config.obstacles or []):
                spec = dict(spec)
                world.add(Obstacle(str(spec.pop("id", f"obstacle/{i}")), **spec))
        except (ValueError, TypeError, MapLoadError) as err:
            rospy.logfatal("sim_world: %s", err)
            raise SystemExit(2)
        self.sim = Simulator(world, robot_config, self.config)
        self.lock = threading.Lock()
        self.wheels_in = threading.Condition(self.lock)    # notified on each sim/wheel_rpm
        self.sync_lost = False      # wheel_sync gave up waiting; back on when the wheels catch up
        self.publish_clock = bool(rospy.get_param("/use_sim_time", False))
        self.clock_pub = rospy.Publisher("/clock", Clock, queue_size=10) if self.publish_clock else None
        self.gt_pub = rospy.Publisher("base_pose_ground_truth", Odometry, queue_size=10)
        self.collision_pub = rospy.Publisher("sim/collision", Bool, queue_size=1, latch=True)
        self.obstacles_pub = rospy.Publisher("sim/obstacles", MarkerArray, queue_size=1, latch=True)
        rospy.Subscriber("sim/wheel_rpm", Vector3Stamped, self.on_wheel_rpm, queue_size=20)
        rospy.Subscriber("sim/obstacle", Marker, self.on_obstacle, queue_size=20)
        rospy.Subscriber("sim/slip", Vector3, self.on_slip, queue_size=5)
        rospy.Subscriber("sim/teleport", Pose2D, self.on_teleport, queue_size=1)
        self.gyro_pub = rospy.Publisher("gyro", Vector3, queue_size=10)
        self.gyro_rng = np.random.default_rng(self.config.seed + 1)
        rospy.Service("sim/clear_obstacles", Empty, self.on_clear)
        rospy.Service("sim/reset", Empty, self.on_reset)
        self.last_collision = None
        self.gt_every = max(1, int(round(self.config.update_rate / self.config.ground_truth_rate)))
        if self.sim.state.in_collision:
            rospy.logerr("sim_world: the initial pose (%.2f, %.2f) overlaps a wall or obstacle",
                         self.sim.state.x, self.sim.state.y)
        rospy.loginfo("sim_world: world %s (%dx%d cells at %.3f m), clock %s", self.config.world,
                      world.info.width, world.info.height, world.info.resolution,
                      "published" if self.publish_clock else "wall time")

    # inputs -----------------------------------------------------------------------------------
    def now_sim(self) -> float:
        return self.sim.time if self.publish_clock else rospy.Time.now().to_sec()

    def on_wheel_rpm(self, msg: Vector3Stamped) -> None:
        with self.lock:
            # the stamp is the firmware model's simulated time; unstamped or from the future
            # (a publisher on another clock): from now
            stamp = msg.header.stamp.to_sec() if self.publish_clock else 0.0
            now = stamp if 0.0 < stamp <= self.sim.time + self.sim.dt else None
            try:
                self.sim.set_wheel_rpm(msg.vector.x, msg.vector.y, now)
            except ValueError as err:
                rospy.logwarn_throttle(2.0, "sim_world: sim/wheel_rpm: %s", err)
                return
            if self.sync_lost and not self.sim.wheels_behind():
                self.sync_lost = False
                rospy.loginfo("sim_world: the wheel speeds caught up with the clock: the clock "
                              "waits for them again when they fall behind")
            self.wheels_in.notify_all()

    def wait_for_wheels(self) -> bool:
        """Hold the clock while firmware_sim's wheel speeds lag it (``~wheel_sync``), at most
        ``~wheel_sync_timeout`` wall seconds; True if it waited."""
        if not self.publish_clock or self.sync_lost or not self.sim.wheels_behind():
            return False
        deadline = time.monotonic() + self.config.wheel_sync_timeout
        while self.sim.wheels_behind() and not rospy.is_shutdown():
            left = deadline - time.monotonic()
            if left <= 0:
                self.sync_lost = True
                rospy.logwarn("sim_world: no wheel speeds from firmware_sim for %.1f s of wall "
                              "time (newest from %.2f s, clock at %.2f s): the clock runs on "
                              "without them (zero speeds after wheel_rpm_timeout)",
                              self.config.wheel_sync_timeout, self.sim.rpm_time, self.sim.time)
                break
            self.wheels_in.wait(min(left, 0.05))
        return True

    def on_slip(self, msg: Vector3) -> None:
        with self.lock:
            try:
                self.sim.robot.set_slip(None if msg.x < 0 else msg.x, None if msg.x < 0 else msg.y)
            except ValueError as err:
                rospy.logwarn("sim_world: sim/slip refused: %s", err)
                return
        if msg.x < 0:
            rospy.loginfo("sim_world: forced slip off (back to the configured slip model)")
        else:
            rospy.logwarn("sim_world: forced wheel slip left %.2f, right %.2f", msg.x, msg.y)

    def on_obstacle(self, marker: Marker) -> None:
        frame = strip_frame(marker.header.frame_id)
        with self.lock:
            if marker.action == Marker.DELETEALL:
                self.sim.world.clear()
            elif marker.action == Marker.DELETE:
                if self.sim.world.remove(obstacle_id(marker)) is None:
                    rospy.logwarn("sim_world: no obstacle %s to delete", obstacle_id(marker))
            elif frame not in ("", self.config.global_frame):
                rospy.logwarn("sim_world: obstacle %s is in frame '%s'; only '%s' is supported",
                              obstacle_id(marker), frame, self.config.global_frame)
                return
            else:
                try:
                    self.sim.world.add(marker_to_obstacle(marker))
                except ValueError as err:
                    rospy.logwarn("sim_world: obstacle %s refused: %s", obstacle_id(marker), err)
                    return
            obstacles = list(self.sim.world.obstacles.values())
        rospy.loginfo("sim_world: %d obstacle(s) now: %s", len(obstacles),
                      ", ".join(o.id for o in obstacles) or "none")
        self.publish_obstacles(obstacles)

    def on_clear(self, _req) -> EmptyResponse:
        with self.lock:
            self.sim.world.clear()
        self.publish_obstacles([])
        return EmptyResponse()

    def on_teleport(self, msg: Pose2D) -> None:
        if not all(np.isfinite([msg.x, msg.y, msg.theta])):
            rospy.logwarn("sim_world: teleport to a non-finite pose (%r, %r, %r) ignored", msg.x, msg.y, msg.theta)
            return
        with self.lock:
            self.sim.robot.reset((msg.x, msg.y, msg.theta))
            hit = self.sim.state.in_collision
        rospy.logwarn("sim_world: robot teleported to (%.2f, %.2f, %.0f deg)%s", msg.x, msg.y,
                      np.degrees(msg.theta), " - inside a wall or obstacle" if hit else "")

    def on_reset(self, _req) -> EmptyResponse:
        with self.lock:
            c = self.config
            self.sim.robot.reset((c.initial_pose_x, c.initial_pose_y, c.initial_pose_a))
        rospy.loginfo("sim_world: robot reset to its initial pose")
        return EmptyResponse()

    # outputs ----------------------------------------------------------------------------------
    def publish_obstacles(self, obstacles) -> None:
        stamp = rospy.Time.from_sec(self.now_sim())
        self.obstacles_pub.publish(obstacles_to_array(obstacles, self.config.global_frame, stamp))

    def publish_ground_truth(self, stamp: rospy.Time) -> None:
        s = self.sim.state
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = self.config.global_frame
        odom.child_frame_id = self.config.base_frame
        odom.pose.pose.position.x, odom.pose.pose.position.y = s.x, s.y
        odom.pose.pose.orientation = yaw_to_quaternion(s.yaw)
        odom.twist.twist.linear.x = s.v
        odom.twist.twist.angular.z = s.omega
        self.gt_pub.publish(odom)
        gyro = Vector3()
        gyro.z = s.omega + self.config.gyro_bias
        if self.config.gyro_noise > 0:
            gyro.z += self.config.gyro_noise * float(self.gyro_rng.standard_normal())
        self.gyro_pub.publish(gyro)
        if s.in_collision != self.last_collision:
            if s.in_collision:
                rospy.logwarn("sim_world: collision with %s at (%.2f, %.2f); the robot stopped "
                              "(%d so far)", s.contact, s.x, s.y, s.collisions)
            self.last_collision = s.in_collision
            self.collision_pub.publish(Bool(data=s.in_collision))

    def run(self) -> None:
        """The clock: step, publish, pace against the wall clock."""
        self.publish_obstacles(list(self.sim.world.obstacles.values()))
        step_wall = self.sim.dt / (self.config.real_time_factor if self.publish_clock else 1.0)
        next_wall = time.monotonic()
        report_wall, report_sim = next_wall, self.sim.time
        while not rospy.is_shutdown():
            with self.lock:
                if self.wait_for_wheels():
                    next_wall = time.monotonic()     # a held clock does not catch up in a burst
                self.sim.tick()
                sim_time = self.sim.time
                stamp = rospy.Time.from_sec(sim_time) if self.publish_clock else rospy.Time.now()
                if self.clock_pub is not None:
                    self.clock_pub.publish(Clock(clock=stamp))
                if self.sim.steps % self.gt_every == 0:
                    self.publish_ground_truth(stamp)
            next_wall += step_wall
            now = time.monotonic()
            if next_wall > now:
                time.sleep(next_wall - now)
            elif now - next_wall > 1.0:
                next_wall = now            # cannot keep up: do not try to catch up in a burst
            if now - report_wall > 30.0 and self.publish_clock:
                factor = (sim_time - report_sim) / (now - report_wall)
                if factor < 0.9 * self.config.real_time_factor:
                    rospy.logwarn("sim_world: running at %.2fx real time (asked %.2fx): the CPU "
                                  "cannot keep up", factor, self.config.real_time_factor)
                report_wall, report_sim = now, sim_time


def main() -> None:
    rospy.init_node("sim_world")
    SimWorldNode().run()
