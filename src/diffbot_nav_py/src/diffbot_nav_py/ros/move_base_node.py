"""ROS adapter of :mod:`diffbot_nav_py.planning.move_base`: the ``move_base`` node.

Action ``move_base`` (move_base_msgs/MoveBaseAction), ``move_base_simple/goal``; publishes
``cmd_vel``, ``~current_goal``, ``~recovery_status``, ``~NavfnROS/plan`` (+ ``~NavfnROS/potential``
with visualize_potential), ``~TrajectoryPlannerROS/global_plan`` and ``local_plan``; services
``~make_plan``, ``~NavfnROS/make_plan`` (nav_msgs/GetPlan) and ``~clear_costmaps``
(std_srvs/Empty); costmaps under ``~global_costmap/`` and ``~local_costmap/``. The robot's
velocity comes from the ``odom`` topic.
"""
from __future__ import annotations

import math
import threading
from typing import Optional, Tuple

import actionlib
import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, Twist
from move_base_msgs.msg import MoveBaseAction, MoveBaseActionGoal, MoveBaseFeedback, RecoveryStatus
from nav_msgs.msg import Odometry, Path
from nav_msgs.srv import GetPlan, GetPlanResponse
from std_srvs.srv import Empty, EmptyResponse

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion
from diffbot_base.geometry import strip_frame, transform_points
from diffbot_base.ros.tf import TF_ERRORS, lookup_pose2d

from ..planning.config import GLOBAL_COSTMAP, LOCAL_COSTMAP, load_move_base
from ..planning.local_planner import LocalPlanner, limit_acceleration
from ..planning.move_base import CycleInput, MoveBase, goal_quaternion_valid
from ..planning.navfn import NavfnPlanner
from .costmap_2d_ros import Costmap2DROS

_LOG = {"warn": rospy.logwarn, "error": rospy.logerr}


class MoveBaseNode:
    def __init__(self) -> None:
        try:
            p = load_move_base(rospy.get_param("~", {}))
        except ValueError as err:
            rospy.logfatal("move_base: %s", err)
            raise SystemExit(2)
        for level, text in p.messages:
            _LOG[level]("move_base: %s", text)
        self.config, self.lp_config = p.move_base, p.local_planner
        rospy.loginfo("move_base: %s", self.config)
        self.tf = tf2_ros.Buffer(rospy.Duration(10.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self.global_costmap = Costmap2DROS(GLOBAL_COSTMAP, self.tf)
        self.local_costmap = Costmap2DROS(LOCAL_COSTMAP, self.tf)
        self.gp_ns = gp_ns = p.global_planner_ns
        lp_ns = p.local_planner_ns
        self.navfn = NavfnPlanner(p.navfn)
        lcm = self.local_costmap.costmap
        self.local_planner = LocalPlanner(self.lp_config, lcm.footprint, lcm.inscribed_radius,
                                          lcm.circumscribed_radius)
        self.move_base = MoveBase(self.config, self.navfn, self.local_planner, p.recoveries, p.clearing_radius)
        self.lock = threading.RLock()
        self.odom: Optional[Tuple[float, float, float]] = None
        self.odom_time = -math.inf
        self.last_cmd = (0.0, 0.0, 0.0)
        self.last_cmd_time = -math.inf
        self.costmaps_running = True

        self.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=1)
        self.current_goal_pub = rospy.Publisher("~current_goal", PoseStamped, queue_size=1)
        self.recovery_pub = rospy.Publisher("~recovery_status", RecoveryStatus, queue_size=1)
        self.plan_pub = rospy.Publisher("~%s/plan" % gp_ns, Path, queue_size=1)
        self.potential_pub = None
        if self.navfn.config.visualize_potential:
            from sensor_msgs.msg import PointCloud2
            self.potential_pub = rospy.Publisher("~%s/potential" % gp_ns, PointCloud2, queue_size=1)
        self.lp_global_pub = rospy.Publisher("~%s/global_plan" % lp_ns, Path, queue_size=1)
        self.lp_local_pub = rospy.Publisher("~%s/local_plan" % lp_ns, Path, queue_size=1)
        self.action_goal_pub = rospy.Publisher("move_base/goal", MoveBaseActionGoal, queue_size=1)
        rospy.Subscriber("odom", Odometry, self.on_odom, queue_size=5)
        rospy.Subscriber("move_base_simple/goal", PoseStamped, self.on_simple_goal, queue_size=1)
        rospy.Service("~make_plan", GetPlan, self.on_make_plan)
        rospy.Service("~%s/make_plan" % gp_ns, GetPlan, self.on_make_plan)
        rospy.Service("~clear_costmaps", Empty, self.on_clear_costmaps)

        self.server = actionlib.SimpleActionServer("move_base", MoveBaseAction, auto_start=False)
        self.server.register_goal_callback(self.on_goal)
        self.server.register_preempt_callback(self.on_preempt)
        self.server.start()
        if self.config.shutdown_costmaps:
            self.stop_costmaps()
        rospy.loginfo("move_base: %s: %s", gp_ns, self.navfn.config)
        rospy.loginfo("move_base: %s: %s", lp_ns, self.lp_config)
        rospy.loginfo("move_base: recovery behaviors: %s", [(r.name, r.type) for r in p.recoveries])
        self.thread = threading.Thread(target=self.control_loop, daemon=True)
        self.thread.start()

    # callbacks ----------------------------------------------------------------------------------
    def on_odom(self, msg: Odometry) -> None:
        t = msg.twist.twist
        vals = (t.linear.x, t.linear.y, t.angular.z)
        if not all(math.isfinite(v) for v in vals):
            rospy.logwarn_throttle(5.0, "move_base: odom with a non-finite twist ignored")
            return
        with self.lock:
            self.odom = vals
            self.odom_time = rospy.Time.now().to_sec()

    def on_simple_goal(self, msg: PoseStamped) -> None:
        rospy.logdebug("move_base: wrapping the simple goal into an action goal")
        action_goal = MoveBaseActionGoal()
        action_goal.header.stamp = rospy.Time.now()
        action_goal.goal.target_pose = msg
        self.action_goal_pub.publish(action_goal)

    def goal_to_global(self, pose: PoseStamped) -> Optional[Tuple[float, float, float]]:
        frame = strip_frame(pose.header.frame_id) or self.global_costmap.config.global_frame
        x, y = pose.pose.position.x, pose.pose.position.y
        yaw = quaternion_to_yaw(pose.pose.orientation)
        gframe = self.global_costmap.config.global_frame
        if frame == gframe:
            return x, y, yaw
        try:
            t = lookup_pose2d(self.tf, gframe, frame, timeout=0.5)
        except TF_ERRORS as err:
            rospy.logwarn("move_base: failed to transform the goal from %s into %s: %s", frame, gframe, err)
            return None
        gx, gy = transform_points([(x, y)], t)[0]
        return float(gx), float(gy), yaw + t[2]

    def on_goal(self) -> None:
        goal = self.server.accept_new_goal()
        pose = goal.target_pose
        q = pose.pose.orientation
        if not goal_quaternion_valid(q.x, q.y, q.z, q.w):
            self.server.set_aborted(text="Aborting on goal because it was sent with an invalid quaternion")
            rospy.logerr("move_base: goal with an invalid quaternion rejected")
            self.stop_robot()
            return
        g = self.goal_to_global(pose)
        if g is None or not all(math.isfinite(v) for v in g):
            self.server.set_aborted(text="Aborting: the goal cannot be transformed into the global frame "
                                    f"'{self.global_costmap.config.global_frame}'")
            self.stop_robot()
            return
        if self.config.shutdown_costmaps and not self.costmaps_running:
            self.start_costmaps()
        with self.lock:
            self.move_base.set_goal(g, rospy.Time.now().to_sec())
        msg = PoseStamped()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = self.global_costmap.config.global_frame
        msg.pose.position.x, msg.pose.position.y = g[0], g[1]
        msg.pose.orientation = yaw_to_quaternion(g[2])
        self.current_goal_pub.publish(msg)
        rospy.loginfo("move_base: new goal (%.2f, %.2f, %.2f) in %s", g[0], g[1], g[2], msg.header.frame_id)

    def on_preempt(self) -> None:
        with self.lock:     # the control cycle publishes under this lock too: no command after the stop
            self.move_base.cancel()
            self.stop_robot()
        if self.server.is_active():
            self.server.set_preempted()
        rospy.loginfo("move_base: goal cancelled; stopping")
        if self.config.shutdown_costmaps:
            self.stop_costmaps()

    def on_make_plan(self, req) -> GetPlanResponse:
        resp = GetPlanResponse()
        resp.plan.header.frame_id = self.global_costmap.config.global_frame
        resp.plan.header.stamp = rospy.Time.now()
        if self.move_base.active:
            rospy.logerr("move_base must be in an inactive state to make a plan for an external user")
            return resp
        if req.start.header.frame_id:
            start = self.goal_to_global(req.start)
        else:
            start = self.global_costmap.get_robot_pose()
        goal = self.goal_to_global(req.goal)
        if start is None or goal is None:
            rospy.logerr("move_base: make_plan: start or goal cannot be put in the global frame")
            return resp
        with self.global_costmap.lock:
            result = self.move_base.external_plan(self.global_costmap.costmap, start, goal, req.tolerance)
        if not result.ok:
            rospy.logwarn("move_base: make_plan: %s", result.message)
            return resp
        resp.plan = self.path_msg(result.path, resp.plan.header.frame_id)
        return resp

    def on_clear_costmaps(self, _req) -> EmptyResponse:
        self.global_costmap.reset()
        self.local_costmap.reset()
        rospy.loginfo("move_base: costmaps cleared")
        return EmptyResponse()

    # helpers ------------------------------------------------------------------------------------
    def path_msg(self, path: np.ndarray, frame: str) -> Path:
        msg = Path()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = frame
        identity = yaw_to_quaternion(0.0)
        for i, (x, y, yaw) in enumerate(path):
            p = PoseStamped()
            p.header = msg.header
            p.pose.position.x, p.pose.position.y = float(x), float(y)
            p.pose.orientation = yaw_to_quaternion(float(yaw)) if i == len(path) - 1 else identity
            msg.poses.append(p)
        return msg

    def publish_potential(self, pot: np.ndarray) -> None:
        from sensor_msgs import point_cloud2
        from sensor_msgs.msg import PointField
        info = self.global_costmap.costmap.master.info
        rows, cols = np.nonzero(np.isfinite(pot))
        x, y = info.cell_to_world(cols, rows)
        fields = [PointField("x", 0, PointField.FLOAT32, 1), PointField("y", 4, PointField.FLOAT32, 1),
                  PointField("z", 8, PointField.FLOAT32, 1), PointField("pot", 12, PointField.FLOAT32, 1)]
        header = Path().header
        header.stamp = rospy.Time.now()
        header.frame_id = self.global_costmap.config.global_frame
        pts = np.column_stack([x, y, np.zeros(len(x)), pot[rows, cols]]).astype(np.float32)
        self.potential_pub.publish(point_cloud2.create_cloud(header, fields, pts.tolist()))

    def stop_robot(self) -> None:
        self.last_cmd = (0.0, 0.0, 0.0)
        self.last_cmd_time = rospy.Time.now().to_sec()
        self.cmd_pub.publish(Twist())

    def publish_cmd(self, cmd) -> None:
        if cmd == (0.0, 0.0, 0.0):
            self.stop_robot()
            return
        # the time since the last command (a loaded machine runs the loop slower than
        # controller_frequency; the rollouts assumed the real acceleration), within 1..3 periods
        period = 1.0 / self.config.controller_frequency
        now = rospy.Time.now().to_sec()
        dt = min(max(now - self.last_cmd_time, period), 3.0 * period)
        cmd = limit_acceleration(self.last_cmd, cmd, self.lp_config, dt)
        self.last_cmd = cmd
        self.last_cmd_time = now
        t = Twist()
        t.linear.x, t.linear.y, t.angular.z = cmd
        self.cmd_pub.publish(t)

    def stop_costmaps(self) -> None:
        self.global_costmap.stop()
        self.local_costmap.stop()
        self.costmaps_running = False

    def start_costmaps(self) -> None:
        self.global_costmap.start()
        self.local_costmap.start()
        self.costmaps_running = True

    def global_to_local(self) -> Optional[Tuple[float, float, float]]:
        g, l = self.global_costmap.config.global_frame, self.local_costmap.config.global_frame
        if g == l:
            return 0.0, 0.0, 0.0
        try:
            return lookup_pose2d(self.tf, l, g, timeout=0.05)
        except TF_ERRORS as err:
            rospy.logwarn_throttle(5.0, "move_base: no transform %s <- %s: %s", l, g, err)
            return None

    # the loop -----------------------------------------------------------------------------------
    def control_loop(self) -> None:
        rate = rospy.Rate(self.config.controller_frequency)
        period = 1.0 / self.config.controller_frequency
        while not rospy.is_shutdown():
            start = rospy.Time.now()
            try:
                self.cycle()
            except Exception as err:   # never die with the robot moving
                rospy.logerr_throttle(2.0, "move_base: control cycle failed: %r; stopping", err)
                self.stop_robot()
            elapsed = (rospy.Time.now() - start).to_sec()
            if elapsed > period and self.move_base.active:
                rospy.logwarn_throttle(10.0, "Control loop missed its desired rate of %.4fHz... the loop "
                                       "actually took %.4f seconds", self.config.controller_frequency, elapsed)
            try:
                rate.sleep()
            except rospy.ROSInterruptException:
                break
            except rospy.ROSTimeMovedBackwardsException:
                pass

    def cycle(self) -> None:
        if not self.move_base.active:
            return
        now = rospy.Time.now().to_sec()
        gpose = self.global_costmap.get_robot_pose()
        lpose = self.local_costmap.get_robot_pose()
        with self.lock:
            vel = self.odom
            if self.config.odom_timeout > 0 and now - self.odom_time > self.config.odom_timeout:
                vel = None
        g2l = self.global_to_local()
        if g2l is None:
            gpose = None
        with self.global_costmap.lock, self.local_costmap.lock, self.lock:
            if not self.move_base.active:
                return
            inp = CycleInput(now, gpose, lpose, vel, g2l, self.global_costmap.costmap,
                             self.local_costmap.costmap, self.local_costmap.costmap.is_current(now))
            out = self.move_base.cycle(inp)
        for w in out.warnings:
            rospy.logwarn_throttle(2.0, "move_base: %s", w)
        for e in out.errors:
            rospy.logerr("move_base: %s", e)
        # the visualisation topics are built only for their subscribers (a Path of a few hundred
        # poses is a few hundred Python objects)
        if out.new_plan is not None:
            pubs = [p for p in (self.plan_pub, self.lp_global_pub) if p.get_num_connections() > 0]
            if pubs:
                msg = self.path_msg(out.new_plan, self.global_costmap.config.global_frame)
                for pub in pubs:
                    pub.publish(msg)
            if (self.potential_pub is not None and self.navfn.last_potential is not None
                    and self.potential_pub.get_num_connections() > 0):
                self.publish_potential(self.navfn.last_potential)
        if (out.local_plan is not None and len(out.local_plan)
                and self.lp_local_pub.get_num_connections() > 0):
            self.lp_local_pub.publish(self.path_msg(out.local_plan, self.local_costmap.config.global_frame))
        if out.recovery is not None:
            idx, total, name = out.recovery
            rospy.logwarn("move_base: running recovery behavior %d/%d: %s", idx + 1, total, name)
            status = RecoveryStatus()
            status.pose_stamped.header.stamp = rospy.Time.now()
            status.pose_stamped.header.frame_id = self.global_costmap.config.global_frame
            if gpose is not None:
                status.pose_stamped.pose.position.x, status.pose_stamped.pose.position.y = gpose[0], gpose[1]
                status.pose_stamped.pose.orientation = yaw_to_quaternion(gpose[2])
            status.current_recovery_number = idx
            status.total_number_of_recoveries = total
            status.recovery_behavior_name = name
            self.recovery_pub.publish(status)
        if out.publish_cmd:
            with self.lock:
                # a cancel that came in while this cycle computed has already sent the stop: a
                # command of the cancelled goal must not follow it (zero commands always pass)
                if self.move_base.active or out.cmd == (0.0, 0.0, 0.0):
                    self.publish_cmd(out.cmd)
        if out.outcome is not None and self.server.is_active():
            if out.outcome == "succeeded":
                rospy.loginfo("move_base: %s", out.text)
                self.server.set_succeeded(text=out.text)
            else:
                self.server.set_aborted(text=out.text)
            if self.config.shutdown_costmaps:
                self.stop_costmaps()
        elif self.server.is_active() and gpose is not None:
            fb = MoveBaseFeedback()
            fb.base_position.header.stamp = rospy.Time.now()
            fb.base_position.header.frame_id = self.global_costmap.config.global_frame
            fb.base_position.pose.position.x, fb.base_position.pose.position.y = gpose[0], gpose[1]
            fb.base_position.pose.orientation = yaw_to_quaternion(gpose[2])
            self.server.publish_feedback(fb)


def main() -> None:
    rospy.init_node("move_base")
    MoveBaseNode()
    rospy.spin()
