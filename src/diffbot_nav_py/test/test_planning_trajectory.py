"""planning.trajectory: scoring and choosing among the rollouts (obstacles, limits, blind reverse, oscillation flags)."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE
from diffbot_nav_py.costmap.footprint import footprint_radii
from diffbot_nav_py.planning.local_planner import limit_acceleration
from diffbot_nav_py.planning.trajectory import TrajectoryPlanner
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig

from planning_fixtures import FOOTPRINT, THESIS, empty_local


def test_obstacle_ahead_is_not_driven_into():
    tp = TrajectoryPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    cm.data[40:60, 58:62] = LETHAL_OBSTACLE                   # a block 0.4 m ahead across the path
    plan = np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41)])
    assert tp.update_plan(cm, plan)
    best, cost, ro, k = tp.find_best(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cost >= 0
    assert not (best[0] > 0.1 and abs(best[2]) < 0.05)      # not straight on at speed
    straight = np.flatnonzero((ro.samples[:, 0] == ro.samples[:, 0].max()) & (ro.samples[:, 2] == 0))
    assert (ro.cost[straight] == -1).all()                   # the straight rollout collides


def test_rollouts_respect_velocity_and_acceleration_limits():
    tp = TrajectoryPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    plan = np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41)])
    tp.update_plan(cm, plan)
    vel = (0.05, 0.0, 0.1)
    best, cost, ro, k = tp.find_best(cm, (0.0, 0.0, 0.0), vel)
    s = ro.samples
    assert (s[:, 0] <= THESIS.max_vel_x + 1e-12).all() and (s[:, 0] >= THESIS.min_vel_x - 1e-12).all()
    assert (np.abs(s[:, 2]) <= THESIS.max_vel_theta + 1e-12).all()
    # simulated accelerations never exceed the limits
    dt = THESIS.sim_time / ro.steps
    for i in range(0, len(s), 37):
        p = ro.poses[i, :ro.steps[i]]
        if len(p) < 3:
            continue
        omega = np.diff(p[:, 2]) / dt[i]
        assert np.all(np.abs(np.diff(np.concatenate([[vel[2]], omega]))) <= THESIS.acc_lim_theta * dt[i] + 1e-9)
    # the command limiter keeps every published step within acc_lim · dt
    out = limit_acceleration((0.0, 0.0, 0.0), (0.15, 0.0, 0.25), THESIS, 0.1)
    assert_allclose(out, (0.1, 0.0, 0.02))
    assert limit_acceleration((0.1, 0, 0.0), (0.5, 0, 0.0), THESIS, 1.0)[0] == pytest.approx(0.15)


def test_barely_moving_samples_do_not_win():
    cfg = TrajectoryPlannerConfig(**{**THESIS.__dict__, "goal_distance_metric": "plan"})
    tp = TrajectoryPlanner(cfg, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = empty_local()
    t = np.linspace(0, 2.0, 41)
    plan = np.column_stack([t * math.cos(0.8), t * math.sin(0.8)])   # plan at 46 deg, robot faces 0
    tp.update_plan(cm, plan)
    best, cost, ro, k = tp.find_best(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cost >= 0
    assert abs(best[0]) >= cfg.trans_stopped_velocity or abs(best[2]) >= cfg.min_in_place_vel_theta


def test_blind_reverse_false_backs_up_only_onto_seen_floor():
    # thesis's min_vel_x -0.15: with the goal 1.5 m behind, upstream's choice is to back up, even
    # though the forward-looking sensor never saw the floor behind (the costmap calls it free)
    cm = empty_local()
    plan = np.column_stack([np.linspace(0, -1.5, 31), np.zeros(31), np.full(31, math.pi)])
    ahead = np.zeros(cm.data.shape, dtype=bool)
    xs, _ = cm.info.cell_to_world(np.arange(cm.info.width), np.arange(cm.info.height))
    ahead[:, xs >= 0.0] = True              # seen: the floor ahead only (and, always, under the robot)

    def best(config, seen):
        tp = TrajectoryPlanner(config, FOOTPRINT, *footprint_radii(FOOTPRINT))
        tp.seen = seen
        assert tp.update_plan(cm, plan)
        sample, cost, ro, _ = tp.find_best(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        return sample, cost, ro

    upstream, cost, _ = best(THESIS, ahead)
    assert cost >= 0 and upstream[0] < -0.05                        # backs up blind
    guarded = TrajectoryPlannerConfig(**{**THESIS.__dict__, "blind_reverse": False})
    sample, cost, ro = best(guarded, ahead)
    assert cost >= 0 and sample[0] >= 0.0                           # turns or drives forward instead
    back = ro.samples[:, 0] < -0.02                                 # > 6 cm in sim_time 3 s
    assert back.sum() >= 8 * THESIS.vtheta_samples and (ro.cost[back] == -1).all()
    # floor seen behind (say, before a turn): backing up is allowed again, as upstream chose
    sample, cost, _ = best(guarded, np.ones_like(ahead))
    assert cost >= 0 and np.array_equal(sample, upstream)
    # nothing seen yet: no backing up at all
    sample, cost, _ = best(guarded, None)
    assert cost >= 0 and sample[0] >= 0.0


def test_reverse_arcs_do_not_count_as_rotations_for_the_oscillation_flags():
    # upstream flags every sample that is not forward; with the thesis's negative min_vel_x a
    # reverse arc then blocked the in-place rotations and the reset point moved with the robot
    cm = empty_local()
    plan = np.column_stack([np.linspace(0, -1.5, 31), np.zeros(31), np.full(31, math.pi)])
    tp = TrajectoryPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    assert tp.update_plan(cm, plan)
    tp.prev_xy = (5.0, 5.0)
    sample, cost, _, _ = tp.find_best(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cost >= 0 and sample[0] < 0                     # backs up (see above)
    assert not (tp.rotating_left or tp.rotating_right or tp.stuck_left or tp.stuck_right)
    assert tp.prev_xy == (5.0, 5.0)                        # the reset point does not move along
    # an in-place rotation still sets them and the point to move away from
    tp.reset_oscillation()
    tp.prev_xy = (5.0, 5.0)
    plan_side = np.column_stack([np.zeros(31), np.linspace(0, 1.5, 31), np.full(31, math.pi / 2)])
    wall = empty_local()
    wall.data[:, 50 + 5:] = LETHAL_OBSTACLE                 # a wall 0.25 m ahead: no forward arc
    assert tp.update_plan(wall, plan_side)
    sample, cost, _, _ = tp.find_best(wall, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cost >= 0 and sample[0] == 0.0 and sample[2] != 0.0   # turns on the spot
    assert tp.rotating_left or tp.rotating_right
    assert tp.prev_xy == (0.0, 0.0)
