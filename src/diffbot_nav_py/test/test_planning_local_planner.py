"""planning.local_planner: commands along the plan, goal tolerances, the own footprint, blind reverse, replanning."""
import math

import numpy as np
import pytest

from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE
from diffbot_nav_py.costmap.footprint import footprint_radii
from diffbot_nav_py.planning.local_planner import LocalPlanner, limit_acceleration
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig

from planning_fixtures import FOOTPRINT, THESIS, empty_local


def test_straight_corridor_gives_forward_motion():
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    cm.data[:, :] = 0
    cm.data[int(0.4 / 0.05) + 50:, :] = LETHAL_OBSTACLE        # walls at y = +-0.4 m
    cm.data[:50 - int(0.4 / 0.05), :] = LETHAL_OBSTACLE
    plan = np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41), np.zeros(41)])
    lp.set_plan(plan)
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.15, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok
    assert cmd.vx == pytest.approx(0.15) and cmd.vtheta == pytest.approx(0.0)
    assert len(cmd.local_plan) > 1 and cmd.local_plan[-1, 0] > 0.3


def test_goal_tolerance_rotate_then_reached():
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    plan = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.1, 0.0, math.pi / 2]])
    lp.set_plan(plan)
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok and cmd.vx == 0.0 and cmd.vtheta == pytest.approx(0.25)   # within xy tolerance: rotate
    assert not lp.is_goal_reached()
    fresh = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    fresh.set_plan(plan)
    cmd = fresh.compute_velocity_commands(cm, (0.0, 0.0, 0.3), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok and cmd.vtheta == 0.0 and 0 <= cmd.vx < 0.1                # arriving moving: stop first
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, math.pi / 2 - 0.1), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok and lp.is_goal_reached()


def test_latch_xy_goal_tolerance():
    cfg = TrajectoryPlannerConfig(**{**THESIS.__dict__, "latch_xy_goal_tolerance": True})
    lp = LocalPlanner(cfg, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    lp.set_plan(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, math.pi]]))
    lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert lp.xy_latch
    cmd = lp.compute_velocity_commands(cm, (-0.3, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.vx == 0.0 and abs(cmd.vtheta) > 0                          # still rotating in place


def test_boxed_in_has_no_legal_trajectory():
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    cm.data[:, :] = LETHAL_OBSTACLE
    cm.data[45:56, 44:57] = 0                                 # a box just larger than the robot
    lp.set_plan(np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41), np.zeros(41)]))
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert not cmd.ok


def test_robot_in_the_inscribed_zone_can_still_leave():
    from diffbot_nav_py.costmap.layers import InflationLayer, InflationLayerConfig
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    cm.data[:, 50 + 2] = LETHAL_OBSTACLE                     # a wall 0.10 m in front of the centre
    InflationLayer("i", InflationLayerConfig()).update_costs(cm, inscribed_radius=0.135)
    c, r, _ = cm.world_to_map(0.0, 0.0)
    assert cm.data[r, c] == 253                              # the robot's own cell is "inscribed"
    lp.set_plan(np.column_stack([np.linspace(0, -2.0, 41), np.zeros(41), np.full(41, math.pi)]))
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok and (cmd.vx < 0 or abs(cmd.vtheta) > 0)


def test_blind_reverse_false_through_the_local_planner_and_move_base_cycle():
    from diffbot_nav_py.costmap.layered import build_costmap
    params = {"global_frame": "odom", "rolling_window": True, "width": 5.0, "height": 5.0,
              "resolution": 0.05, "observation_sources": "scan", "footprint": FOOTPRINT.tolist(),
              "scan": {"data_type": "LaserScan", "marking": True, "clearing": True}}
    costmap, _ = build_costmap(params)
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    a = np.radians(np.linspace(-28.5, 28.5, 57))
    cone = np.column_stack([2.0 * np.cos(a), 2.0 * np.sin(a), np.full(57, 0.3)])
    costmap.layers_of("obstacle")[0].add_observation("scan", (0.1, 0.0, 0.3), cone, 0.0, 0.0)
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    plan = np.column_stack([np.linspace(0, -1.5, 31), np.zeros(31), np.full(31, math.pi)])
    out = {}
    for blind in (True, False):
        cfg = TrajectoryPlannerConfig(**{**THESIS.__dict__, "blind_reverse": blind})
        lp = LocalPlanner(cfg, FOOTPRINT, *footprint_radii(FOOTPRINT))
        lp.set_plan(plan)
        out[blind] = lp.compute_velocity_commands(costmap.master, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                                  (0.0, 0.0, 0.0), None, costmap.seen())
    assert out[True].ok and out[True].vx < -0.05
    assert out[False].ok and out[False].vx >= 0.0 and abs(out[False].vtheta) > 0.0


def test_replanning_does_not_reset_the_oscillation_flags():
    # a goal behind the robot, backing up refused (floor behind unseen), a new global plan every
    # second (planner_frequency 1 Hz): the robot must turn round (one way, after at most one change of mind). Resetting the flags on
    # each plan (as we once did; upstream's setPlan keeps them) made it turn left and right in
    # turn for ever (e2e_obstacle, 2026-12-13)
    cfg = TrajectoryPlannerConfig(**{**THESIS.__dict__, "blind_reverse": False, "goal_distance_metric": "plan"})
    lp = LocalPlanner(cfg, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    xs, _ = cm.info.cell_to_world(np.arange(cm.info.width), np.arange(cm.info.height))
    seen = np.zeros(cm.data.shape, dtype=bool)
    seen[:, xs <= 0.0] = True                 # the robot faces west: it has seen the west only
    plan = np.column_stack([np.linspace(0, 1.5, 31), np.zeros(31), np.zeros(31)])
    yaw, omega, turns = math.pi - 0.3, 0.0, []
    for i in range(300):                      # 30 s at 10 Hz
        if i % 10 == 0:
            lp.set_plan(plan)
        cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, yaw), (0.0, 0.0, omega), (0.0, 0.0, 0.0), None, seen)
        assert cmd.ok and cmd.vx >= 0.0
        if cmd.vx > 0.0:
            break                             # facing the goal well enough to drive off
        omega = limit_acceleration((0.0, 0.0, omega), (cmd.vx, 0.0, cmd.vtheta), cfg, 0.1)[2]
        yaw += omega * 0.1
        if cmd.vtheta != 0.0:
            turns.append(math.copysign(1.0, cmd.vtheta))
    # upstream's flags allow one change of direction (the second sets stuck_left/right)
    changes = int(np.count_nonzero(np.diff(turns)))
    assert turns and changes <= 1, turns
    assert cmd.vx > 0.0 and abs(float(wrap_angle(yaw))) < math.pi / 2, (i, yaw)   # drives off east
