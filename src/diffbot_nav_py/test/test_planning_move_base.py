"""The move_base state machine driven offline: a kinematic robot, a hand-made map, a fake clock."""
import math

import numpy as np
import pytest

from diffbot_base.geometry import wrap_angle
from diffbot_nav_py import grid
from diffbot_nav_py.costmap.layered import build_costmap
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.planning.move_base import (ABORT_TEXT, PLANNING_R, CycleInput, MoveBase, MoveBaseConfig,
                                              goal_quaternion_valid)
from diffbot_nav_py.planning.navfn import NavfnPlanner
from diffbot_nav_py.planning.recovery import (ClearCostmapConfig, ClearCostmapRecovery, RotateConfig,
                                              RotateRecovery)
from diffbot_nav_py.planning.local_planner import LocalPlanner, limit_acceleration
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig

FOOTPRINT = [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]
COMMON = {"footprint": FOOTPRINT, "obstacle_range": 1.5, "raytrace_range": 3.0,
          "observation_sources": "scan", "map_type": "costmap",
          "scan": {"data_type": "LaserScan", "marking": True, "clearing": True, "min_obstacle_height": 0.1}}
LP = TrajectoryPlannerConfig(max_vel_x=0.3, min_vel_x=0.0, max_vel_theta=1.0, min_vel_theta=-1.0,
                             min_in_place_vel_theta=0.4, acc_lim_theta=2.0, acc_lim_x=1.0, acc_lim_y=0.0,
                             yaw_goal_tolerance=0.2, xy_goal_tolerance=0.2, sim_time=1.5, vx_samples=8,
                             vtheta_samples=15, holonomic_robot=False, meter_scoring=True,
                             pdist_scale=1.0, gdist_scale=0.8, occdist_scale=0.01, controller_frequency=10.0,
                             wavefront_global_obstacles=True)


def room(size=80, res=0.05):
    """A walled 4 m room with a wall across the middle that has a door on the right."""
    data = np.zeros((size, size), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    data[40, :] = 100
    data[40, 58:72] = 0
    return data, GridInfo(res, size, size)


class World:
    def __init__(self, data, info, pose, config=MoveBaseConfig(controller_frequency=10.0), recoveries=None):
        self.occ = data == 100
        self.info = info
        self.pose = np.array(pose, dtype=float)
        self.vel = (0.0, 0.0, 0.0)
        self.t = 0.0
        self.gcm, _ = build_costmap({**COMMON, "static_map": True, "global_frame": "map"})
        self.gcm.set_static_map(data, info)
        self.lcm, _ = build_costmap({**COMMON, "global_frame": "odom", "rolling_window": True,
                                     "width": 3.0, "height": 3.0, "resolution": 0.05})
        self.lp = LocalPlanner(LP, self.lcm.footprint, self.lcm.inscribed_radius, self.lcm.circumscribed_radius)
        if recoveries is None:
            rot = RotateRecovery("rotate_recovery", RotateConfig(acc_lim_theta=2.0, max_vel_theta=1.0,
                                                                 min_in_place_vel_theta=0.4, yaw_goal_tolerance=0.2))
            recoveries = [ClearCostmapRecovery("conservative_reset", ClearCostmapConfig(reset_distance=3.0)), rot,
                          ClearCostmapRecovery("aggressive_reset", ClearCostmapConfig(reset_distance=1.84)), rot]
        self.mb = MoveBase(config, NavfnPlanner(), self.lp, recoveries)
        self.log = []

    def sense(self):
        angles = self.pose[2] + np.linspace(-0.5, 0.5, 60)
        r = grid.raycast(self.occ, self.info, self.pose[0], self.pose[1], angles, 4.0)
        pts = np.column_stack([self.pose[0] + r * np.cos(angles), self.pose[1] + r * np.sin(angles),
                               np.full(r.shape, 0.3)])[r < 4.0]
        origin = (self.pose[0], self.pose[1], 0.3)
        self.gcm.layers_of("obstacle")[0].add_observation("scan", origin, pts, self.t, self.t)
        self.lcm.layers_of("obstacle")[0].add_observation("scan", origin, pts, self.t, self.t)

    def run(self, seconds, dt=0.1):
        cmd_prev = (0.0, 0.0, 0.0)
        for _ in range(int(seconds / dt)):
            self.sense()
            self.gcm.update_map(*self.pose, self.t)
            self.lcm.update_map(*self.pose, self.t)     # odom == map here
            out = self.mb.cycle(CycleInput(self.t, tuple(self.pose), tuple(self.pose), self.vel,
                                           (0.0, 0.0, 0.0), self.gcm, self.lcm, True))
            if out.recovery:
                self.log.append(out.recovery[2])
            if out.outcome:
                return out
            cmd = out.cmd if out.cmd == (0.0, 0.0, 0.0) else limit_acceleration(cmd_prev, out.cmd, LP, dt)
            cmd_prev = cmd
            v, w = cmd[0], cmd[2]
            x, y, th = self.pose
            nx, ny = x + v * math.cos(th) * dt, y + v * math.sin(th) * dt
            c, r = self.info.world_to_cell(nx, ny)
            assert not self.occ[r, c], f"collision at ({nx:.2f}, {ny:.2f})"
            self.pose = np.array([nx, ny, th + w * dt])
            self.vel = (v, 0.0, w)
            self.t += dt
        return None


def test_reaches_a_goal_through_the_door():
    data, info = room()
    w = World(data, info, (1.0, 1.0, 0.0))
    w.mb.set_goal((1.0, 3.0, math.pi / 2), 0.0)
    out = w.run(90.0)
    assert out is not None and out.outcome == "succeeded", (w.pose, w.mb.state)
    assert math.hypot(w.pose[0] - 1.0, w.pose[1] - 3.0) <= 0.2 + 0.05
    assert abs(wrap_angle(w.pose[2] - math.pi / 2)) <= 0.25
    assert w.log == []


def test_goal_in_a_wall_is_aborted_at_once_and_the_robot_stays():
    data, info = room()
    w = World(data, info, (1.0, 1.0, 0.0))
    w.mb.set_goal((1.0, 2.02, 0.0), 0.0)
    out = w.run(2.0)
    assert out.outcome == "aborted" and "lies in an obstacle" in out.text
    assert out.cmd == (0.0, 0.0, 0.0)
    assert w.pose[:2].tolist() == [1.0, 1.0]
    w.mb.set_goal((9.0, 1.0, 0.0), w.t)
    out = w.run(1.0)
    assert out.outcome == "aborted" and "off the global costmap" in out.text


def test_unreachable_goal_runs_the_recoveries_in_order_then_aborts():
    data, info = room()
    data[40, 58:72] = 100                                   # close the door
    w = World(data, info, (1.0, 1.0, 0.0), MoveBaseConfig(controller_frequency=10.0, planner_patience=1.0))
    w.mb.set_goal((1.0, 3.0, 0.0), 0.0)
    out = w.run(60.0)
    assert out is not None and out.outcome == "aborted"
    assert out.text == ABORT_TEXT[PLANNING_R]
    assert w.log == ["conservative_reset", "rotate_recovery", "aggressive_reset", "rotate_recovery"]


def test_cancel_during_recovery_stops_it():
    data, info = room()
    data[40, 58:72] = 100
    w = World(data, info, (1.0, 1.0, 0.0), MoveBaseConfig(controller_frequency=10.0, planner_patience=0.5))
    w.mb.set_goal((1.0, 3.0, 0.0), 0.0)
    for _ in range(200):
        w.run(0.1)
        if w.log and w.log[-1] == "rotate_recovery":
            break
    assert w.mb.active_recovery is not None
    w.mb.cancel()
    out = w.run(0.5)
    assert out is None and not w.mb.active
    assert w.mb.cycle(CycleInput(w.t, tuple(w.pose), tuple(w.pose), (0, 0, 0), (0, 0, 0), w.gcm, w.lcm)).publish_cmd is False


def test_lost_pose_or_odom_stops_the_robot():
    data, info = room()
    w = World(data, info, (1.0, 1.0, 0.0))
    w.mb.set_goal((1.0, 3.0, 0.0), 0.0)
    w.run(3.0)
    for inp in (CycleInput(w.t, None, tuple(w.pose), w.vel, (0, 0, 0), w.gcm, w.lcm),
                CycleInput(w.t, tuple(w.pose), tuple(w.pose), None, (0, 0, 0), w.gcm, w.lcm),
                CycleInput(w.t, tuple(w.pose), tuple(w.pose), w.vel, (0, 0, 0), w.gcm, w.lcm, False)):
        out = w.mb.cycle(inp)
        assert out.publish_cmd and out.cmd == (0.0, 0.0, 0.0) and out.outcome is None


def test_goal_waits_for_the_map():
    data, info = room()
    w = World(data, info, (1.0, 1.0, 0.0))
    w.gcm, _ = build_costmap({**COMMON, "static_map": True, "global_frame": "map"})   # no map yet
    w.mb.set_goal((1.0, 3.0, 0.0), 0.0)
    for k in range(100):                                     # 10 s: longer than planner_patience
        out = w.mb.cycle(CycleInput(k * 0.1, (1.0, 1.0, 0.0), (1.0, 1.0, 0.0), (0, 0, 0), (0, 0, 0),
                                    w.gcm, w.lcm))
        assert out.outcome is None and out.cmd == (0.0, 0.0, 0.0)
    assert w.log == [] and w.mb.state == "PLANNING"
    w.gcm.set_static_map(data, info)
    w.t = 10.0
    out = w.run(90.0)
    assert out is not None and out.outcome == "succeeded"


def test_planner_frequency_replans_around_a_person_on_the_plan():
    """With planner_frequency > 0 (our move_base.yaml), a person who steps onto the plan once the
    robot drives is planned around: a new global plan clears the person, the robot follows it
    without touching them and reaches the goal. With planner_frequency 0 the first plan is kept."""
    data, info = room()
    data[40, 58:72] = 100                              # the lower half: a 4 m x 2 m hall
    px, py, radius = 1.9, 1.0, 0.2
    for pf in (1.0, 0.0):
        w = World(data.copy(), info, (0.5, 1.0, 0.0),
                  MoveBaseConfig(controller_frequency=10.0, planner_frequency=pf,
                                 oscillation_timeout=20.0, oscillation_distance=0.2))
        w.mb.set_goal((3.5, 1.0, 0.0), 0.0)
        plans = []
        w.run(1.0)
        assert w.mb.plan is not None and abs(w.mb.plan[:, 1] - py).max() < 0.05   # straight through
        cx, cy = info.cell_to_world(*np.meshgrid(np.arange(info.width), np.arange(info.height)))
        w.occ |= np.hypot(cx - px, cy - py) <= radius  # the person steps in 1.4 m ahead
        closest, out = math.inf, None
        for _ in range(400):
            out = w.run(0.1)
            closest = min(closest, math.hypot(w.pose[0] - px, w.pose[1] - py))
            if w.mb.plan is not None and (not plans or plans[-1] is not w.mb.plan):
                plans.append(w.mb.plan)
            if out is not None or (pf == 0.0 and w.t > 6.0):
                break
        clear = [p for p in plans if np.hypot(p[:, 0] - px, p[:, 1] - py).min() > radius + 0.1]
        if pf == 0.0:
            assert len(plans) == 1 and not clear
            continue
        assert clear, "no plan around the person"
        assert out is not None and out.outcome == "succeeded", (w.pose, w.mb.state, w.t)
        assert closest > radius + 0.125, closest       # the robot's half width: no contact
        assert math.hypot(w.pose[0] - 3.5, w.pose[1] - 1.0) <= 0.25


def test_goal_quaternion_must_be_a_rotation_about_z():
    s, c = math.sin(0.4), math.cos(0.4)
    assert goal_quaternion_valid(0.0, 0.0, s, c) and goal_quaternion_valid(0.0, 0.0, 2 * s, 2 * c)
    assert goal_quaternion_valid(0.0, 0.0, 0.0, -1.0)
    assert not goal_quaternion_valid(0.0, 0.0, 0.0, 0.0)                      # zero
    assert not goal_quaternion_valid(0.0, 0.0, math.nan, 1.0)                 # not finite
    assert not goal_quaternion_valid(math.sin(0.1), 0.0, 0.0, math.cos(0.1))  # rolled by 0.2 rad
    assert goal_quaternion_valid(math.sin(0.01), 0.0, 0.0, math.cos(0.01))    # 0.02 rad: within 1e-3


def test_external_plan_clears_round_the_start_and_ends_at_the_goal():
    data, info = room()
    w = World(data, info, (1.0, 1.0, 0.0))
    w.gcm.update_map(1.0, 1.0, 0.0, 0.0)
    master = w.gcm.master
    c, r, _ = master.world_to_map(1.0, 1.0)
    master.data[r - 2:r + 3, c - 2:c + 3] = 254                  # the robot stands in an obstacle
    before = master.data.copy()
    assert not w.mb.make_plan(w.gcm, (1.0, 1.0), (1.0, 3.0, 0.0)).ok
    result = w.mb.external_plan(w.gcm, (1.0, 1.0, 0.0), (1.0, 3.0, 0.0), 0.0)
    assert result.ok and np.array_equal(master.data, before)     # planned, then restored
    assert result.path[-1].tolist() == [1.0, 3.0, 0.0]
    strict = MoveBase(MoveBaseConfig(make_plan_clear_costmap=False), NavfnPlanner(), w.lp, [])
    assert not strict.external_plan(w.gcm, (1.0, 1.0, 0.0), (1.0, 3.0, 0.0), 0.0).ok
    # a goal in the wall: the plan ends within the tolerance, then the goal itself is added
    wall = (1.0, 2.02, 0.0)
    result = w.mb.external_plan(w.gcm, (1.0, 1.5, 0.0), wall, 0.3)
    assert result.ok and result.path[-1].tolist() == list(wall)
    assert math.hypot(*(result.path[-2, :2] - wall[:2])) > 0.05
    plain = MoveBase(MoveBaseConfig(make_plan_add_unreachable_goal=False), NavfnPlanner(), w.lp, [])
    assert math.hypot(*(plain.external_plan(w.gcm, (1.0, 1.5, 0.0), wall, 0.3).path[-1, :2] - wall[:2])) > 0.05
