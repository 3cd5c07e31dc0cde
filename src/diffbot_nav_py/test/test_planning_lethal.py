"""move_base never drives its footprint into a cell it knows is lethal (issue 18, item 2).

Each test is one way the footprint could enter a lethal cell: a robot pressed against an
obstacle (lethal cells under its footprint) pushing on or turning into it, backing up blind, a
recovery that forgets what the robot stands against, a footprint outline that slips between
cells. Pure library, no master.
"""
import math

import numpy as np
import pytest

from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE
from diffbot_nav_py.costmap.footprint import footprint_radii, place, polygon_cells
from diffbot_nav_py.planning.local_planner import LocalPlanner
from diffbot_nav_py.planning.trajectory import TrajectoryPlanner
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig

from planning_fixtures import FOOTPRINT, THESIS, empty_local

GUARDED = TrajectoryPlannerConfig(**{**THESIS.__dict__, "blind_reverse": False})


def pressed_costmap(col=53):
    """An empty local costmap with the face of a box (one column of lethal cells, as the Kinect
    marks it: only the surface it saw) under the front edge of the robot at (0, 0, 0): the cells
    of column 53 (x 0.125..0.175) reach into the padded footprint (front at x = 0.16)."""
    cm = empty_local()
    cm.data[46:55, col] = LETHAL_OBSTACLE              # y -0.2..0.2
    return cm


def under_footprint(cm, pose):
    cols, rows = polygon_cells(cm.info, place(FOOTPRINT, *pose))
    return cm.data[rows, cols] == LETHAL_OBSTACLE


def depth_of(cells_xy, pose):
    """How deep (m) each point lies inside the footprint at pose (< 0: outside)."""
    from diffbot_nav_py.costmap.footprint import penetration
    return penetration(cells_xy, FOOTPRINT, *pose)


def test_a_robot_pressed_against_a_box_does_not_push_on_or_turn_into_it():
    cm = pressed_costmap()
    assert under_footprint(cm, (0.0, 0.0, 0.0)).any()          # the face is under the footprint
    behind = np.zeros(cm.data.shape, dtype=bool)
    xs, _ = cm.info.cell_to_world(np.arange(cm.info.width), np.arange(cm.info.height))
    behind[:, xs <= 0.0] = True                                  # its trail: the floor behind it seen
    plans = {"straight on": np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41), np.zeros(41)]),
             "to the right": np.column_stack([np.zeros(41), np.linspace(0, -2.0, 41), np.full(41, -math.pi / 2)])}
    rows, cols = np.nonzero(cm.data == LETHAL_OBSTACLE)
    face = np.column_stack(cm.info.cell_to_world(cols, rows))
    start = depth_of(face, (0.0, 0.0, 0.0))
    for name, plan in plans.items():
        lp = LocalPlanner(GUARDED, FOOTPRINT, *footprint_radii(FOOTPRINT))
        lp.set_plan(plan)
        cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, behind)
        # upstream-like (the own footprint's lethal cells passable): forward or turning into the face
        assert cmd.ok, (name, cmd.message)
        assert cmd.vx < 0.0, (name, cmd.vx, cmd.vtheta)          # it backs off, onto its trail
        traj = cmd.local_plan
        deeper = np.array([depth_of(face, p) for p in traj]) > start[None, :] + 1e-9
        assert not deeper.any(), name
    # nothing behind it seen: it may not back up blind either, and stops (the planner reports)
    lp = LocalPlanner(GUARDED, FOOTPRINT, *footprint_radii(FOOTPRINT))
    lp.set_plan(plans["straight on"])
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, None)
    assert not cmd.ok and "no legal trajectory" in cmd.message


def test_pressed_rotation_to_the_goal_yaw_is_refused():
    # within the xy tolerance the local planner turns on the spot to the goal yaw: not into the face
    cm = pressed_costmap()
    lp = LocalPlanner(GUARDED, FOOTPRINT, *footprint_radii(FOOTPRINT))
    lp.set_plan(np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.1, 0.0, math.pi / 2]]))
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert not cmd.ok and "rotate" in cmd.message
    # free of the face, the same rotation is fine
    lp = LocalPlanner(GUARDED, FOOTPRINT, *footprint_radii(FOOTPRINT))
    lp.set_plan(np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.1, 0.0, math.pi / 2]]))
    cmd = lp.compute_velocity_commands(pressed_costmap(col=60), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok and cmd.vtheta > 0


def test_no_pose_judged_free_has_the_robot_over_a_lethal_cell():
    """The footprint check samples the (padded) outline: a diagonal edge passing a lethal cell
    between two samples at two consecutive poses must not leave part of the cell inside the real
    (unpadded) robot at a pose judged free. Straight drives past one lethal cell, poses 2.5 cm
    apart (sim_granularity), every heading and offset: the deepest corner of the cell in the real
    footprint at any pose before the first collision."""
    from diffbot_nav_py.costmap.collision import footprint_cost
    from diffbot_nav_py.costmap.footprint import penetration
    robot = FOOTPRINT - 0.01 * np.sign(FOOTPRINT)               # without costmap_2d's 1 cm padding
    cm = empty_local()
    cm.data[50, 50] = LETHAL_OBSTACLE
    cx, cy = cm.info.cell_to_world(50, 50)
    h = 0.5 * cm.resolution
    square = np.array([[cx - h, cy - h], [cx + h, cy - h], [cx + h, cy + h], [cx - h, cy + h]])
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(2000):
        th, lateral, phase = rng.uniform(-math.pi, math.pi), rng.uniform(-0.2, 0.2), rng.uniform(0, 0.025)
        s = np.arange(-0.6, 0.3, 0.025) + phase
        x, y = cx + s * math.cos(th) - lateral * math.sin(th), cy + s * math.sin(th) + lateral * math.cos(th)
        _, hit = footprint_cost(cm, FOOTPRINT, x, y, np.full(x.shape, th))
        k = int(np.argmax(hit)) if hit.any() else len(x)
        if k:
            worst = max(worst, float(penetration(square, robot, x[:k], y[:k], np.full(k, th)).max()))
    assert worst <= 0.003, worst        # one sample per cell (upstream): 0.012 m


@pytest.mark.parametrize("forget", ["clear_around", "decay"])
def test_a_forgotten_mark_is_not_seen_floor(forget):
    """The seen floor (what the robot may back onto with blind_reverse false) is floor seen
    free: a mark that clear_costmap_recovery or out_of_view_decay_time forgets was never seen
    free, so its cell leaves the seen floor (it stays for cells a ray cleared)."""
    from diffbot_nav_py.costmap.layered import build_costmap
    params = {"global_frame": "odom", "rolling_window": True, "width": 6.0, "height": 6.0,
              "resolution": 0.05, "observation_sources": "scan", "footprint": FOOTPRINT.tolist(),
              "scan": {"data_type": "LaserScan", "marking": True, "clearing": True}}
    if forget == "decay":
        params["out_of_view_decay_time"] = 1.0
    costmap, _ = build_costmap(params)
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    layer = costmap.layers_of("obstacle")[0]
    sensor = np.eye(4)
    sensor[2, 3] = 0.3
    a0 = math.radians(-28.5)
    # an arc of wall 1.2 m round the sensor, seen across the 57 deg fan
    layer.add_scan("scan", np.full(57, 1.2), a0, -2 * a0 / 56, 0.45, 4.0, sensor, 0.0, 0.0)
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    mark = costmap.master.world_to_map(1.2, 0.0)
    free = costmap.master.world_to_map(0.8, 0.0)
    assert costmap.master.data[mark[1], mark[0]] == LETHAL_OBSTACLE
    assert costmap.seen()[mark[1], mark[0]] and costmap.seen()[free[1], free[0]]
    layer.buffers["scan"].observations = []                          # turned away: nothing in view
    if forget == "clear_around":
        costmap.clear_around(0.0, 0.0, 1.0, ["obstacles"])          # keeps the 1 m square only
        costmap.update_map(0.0, 0.0, math.pi, 0.1)
    else:
        costmap.update_map(0.0, 0.0, math.pi, 2.0)
    assert costmap.master.data[mark[1], mark[0]] != LETHAL_OBSTACLE  # forgotten ...
    assert not costmap.seen()[mark[1], mark[0]]                       # ... and not floor to back onto
    assert costmap.seen()[free[1], free[0]]


def test_the_local_costmap_keeps_the_box_the_robot_stands_against():
    """With the project's local costmap (footprint_clearing_enabled false, config/
    local_costmap_params.yaml), a box face that came under the footprint (the robot touched it,
    or odometry counted its wheels spinning against it) stays lethal at the next update, and the
    planner still refuses to push on; upstream's footprint clearing (the default) erases it, and
    the planner, with the Kinect blind within 0.45 m, would drive on into the box."""
    import pathlib
    import yaml
    from diffbot_nav_py.costmap.layered import build_costmap
    config = pathlib.Path(__file__).resolve().parents[2] / "diffbot_bringup/config"
    common = yaml.safe_load((config / "costmap_common_params.yaml").read_text())
    local = yaml.safe_load((config / "local_costmap_params.yaml").read_text())["local_costmap"]
    plan = np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41), np.zeros(41)])
    forward = {}
    common["shadow_depth"] = 0.0                 # the face alone (the box's inside unmarked)
    for name, params in (("project", dict(common, **local)),
                         ("upstream", dict(common, **{k: v for k, v in local.items() if k != "obstacle_layer"}))):
        costmap, warnings = build_costmap(params)
        assert not warnings
        costmap.update_map(-0.2, 0.0, 0.0, 0.0)
        sensor = np.eye(4)
        sensor[:3, 3] = (-1.1, 0.0, 0.3)                          # seen from 1.0 m further back
        a0 = math.radians(-10.0)
        layer = costmap.layers_of("obstacle")[0]
        layer.add_scan("scan", np.full(21, 1.2), a0, -2 * a0 / 20, 0.45, 4.0, sensor, 0.0, 0.0)
        costmap.update_map(-0.2, 0.0, 0.0, 0.0)                   # the face at x ~ 0.1 m
        layer.buffers["scan"].observations = []                   # now within 0.45 m: the Kinect sees nothing
        costmap.update_map(0.0, 0.0, 0.0, 1.0)                    # the robot pressed against it
        info = costmap.master.info
        cx, cy = info.cell_to_world(*np.meshgrid(np.arange(info.width), np.arange(info.height)))
        front = (cx > 0.0) & (cx < 0.2) & (np.abs(cy) < 0.15)          # the face under the front edge
        lp = LocalPlanner(GUARDED, FOOTPRINT, *footprint_radii(FOOTPRINT))
        lp.set_plan(plan)
        cmd = lp.compute_velocity_commands(costmap.master, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                           None, costmap.seen())
        forward[name] = (int((costmap.master.data[front] == LETHAL_OBSTACLE).sum()), cmd.ok and cmd.vx > 0)
    assert forward["project"][0] >= 3 and not forward["project"][1], forward
    assert forward["upstream"][0] == 0 and forward["upstream"][1], forward
