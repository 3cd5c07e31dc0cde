"""planning: navfn Dijkstra/A* against a reference search, trajectory rollouts, goal logic, recoveries."""
import heapq
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from diffbot_nav_py.costmap.footprint import footprint_radii, pad_footprint
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.planning.navfn import (COST_OBS, DIRECTIONS, NavfnConfig, NavfnPlanner, navfn_costs,
                                           search)
from diffbot_nav_py.planning.recovery import RecoveryContext, RotateConfig, RotateRecovery
from diffbot_nav_py.planning.trajectory import (LocalPlanner, MapGrid, TrajectoryPlanner,
                                                TrajectoryPlannerConfig, limit_acceleration)

FOOTPRINT = pad_footprint(np.array([[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]), 0.01)
THESIS = TrajectoryPlannerConfig(
    max_vel_x=0.15, min_vel_x=-0.15, max_vel_theta=0.25, min_vel_theta=-0.25, min_in_place_vel_theta=0.25,
    escape_vel=-0.1, acc_lim_theta=0.2, acc_lim_x=1.0, acc_lim_y=0.0, yaw_goal_tolerance=0.2,
    xy_goal_tolerance=0.2, sim_time=3.0, vx_samples=20, vtheta_samples=30, holonomic_robot=False,
    meter_scoring=True, dwa=False, pdist_scale=1.0, gdist_scale=0.8, occdist_scale=0.01)


def reference_dijkstra(costs, start, goal):
    """Plain heap Dijkstra on the same 8-connected graph (test oracle, not fast)."""
    h, w = costs.shape
    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if (r, c) == goal:
            return d
        if d > dist[(r, c)]:
            continue
        for dr, dc in DIRECTIONS:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or costs[nr, nc] >= COST_OBS:
                continue
            if dr and dc and (costs[r + dr, c] >= COST_OBS or costs[r, c + dc] >= COST_OBS):
                continue
            nd = d + math.hypot(dr, dc) * costs[nr, nc]
            if nd < dist.get((nr, nc), math.inf):
                dist[(nr, nc)] = nd
                heapq.heappush(heap, (nd, (nr, nc)))
    return math.inf


def random_costmap(seed, n=30):
    rng = np.random.default_rng(seed)
    cm = Costmap2D(GridInfo(0.1, n, n))
    cm.data[...] = rng.integers(0, 200, size=(n, n))
    cm.data[rng.random((n, n)) < 0.25] = LETHAL_OBSTACLE
    cm.data[2, 2] = cm.data[n - 3, n - 3] = 0
    return cm


def test_navfn_cost_translation():
    c = navfn_costs(np.array([[0, 0, 0, 0, 0], [0, 100, 252, 253, 0], [0, 254, 255, 0, 0],
                              [0, 0, 0, 0, 0]], dtype=np.uint8), allow_unknown=True)
    assert c[1, 1] == 130 and c[1, 2] == 251 and c[1, 3] == COST_OBS
    assert c[2, 1] == COST_OBS and c[2, 2] == 253 and c[2, 3] == 50
    assert (c[0] == COST_OBS).all() and (c[:, 0] == COST_OBS).all()   # the border is an obstacle
    assert navfn_costs(np.full((3, 3), 255, np.uint8), allow_unknown=False)[1, 1] == COST_OBS


@pytest.mark.parametrize("seed", range(6))
def test_dijkstra_is_optimal_and_astar_matches(seed):
    cm = random_costmap(seed)
    planner = NavfnPlanner()
    costs = planner.planning_costs(cm, (2, 2))
    goal = (27, 27)
    expected = reference_dijkstra(costs, (2, 2), goal)
    pot, _ = search(costs, (2, 2), goal, use_dijkstra=True)
    pot_a, _ = search(costs, (2, 2), goal, use_dijkstra=False)
    if math.isinf(expected):
        assert math.isinf(pot[goal]) and math.isinf(pot_a[goal])
    else:
        assert pot[goal] == pytest.approx(expected, rel=1e-9)
        assert pot_a[goal] == pytest.approx(expected, rel=1e-9)
        result = planner.make_plan(cm, (0.25, 0.25), (2.75, 2.75, 0.5))
        assert result.ok
        assert result.cost == pytest.approx(expected, rel=1e-9)
        # the path is connected, stays in passable cells and its cost is the potential
        cols, rows, _ = cm.world_to_map(result.path[1:-1, 0], result.path[1:-1, 1])
        assert (costs[rows, cols] < COST_OBS).all()
        steps = np.abs(np.diff(np.column_stack([rows, cols]), axis=0))
        assert steps.max() <= 1
        assert result.path[-1].tolist() == [2.75, 2.75, 0.5]


def scipy_potential(costs, start):
    """The previous implementation's search (scipy's C heap Dijkstra on the explicit 8-connected
    graph, entering a cell costs step · cost, no corner cutting): the oracle for the wavefront."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import dijkstra
    h, w = costs.shape
    pas = costs < COST_OBS
    rows, cols, weights = [], [], []
    for r in range(h):
        for c in range(w):
            for dr, dc in DIRECTIONS:
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w) or not pas[nr, nc]:
                    continue
                if dr and dc and not (pas[r + dr, c] and pas[r, c + dc]):
                    continue
                rows.append(r * w + c)
                cols.append(nr * w + nc)
                weights.append(math.hypot(dr, dc) * float(costs[nr, nc]))
    g = sp.csr_matrix((weights, (rows, cols)), shape=(h * w, h * w))
    return dijkstra(g, directed=True, indices=start[0] * w + start[1]).reshape(h, w)


@pytest.mark.parametrize("seed", range(8))
def test_wavefront_potential_equals_scipy_dijkstra_exactly(seed):
    rng = np.random.default_rng(100 + seed)
    cm = Costmap2D(GridInfo(0.1, 40, 33))
    cm.data[...] = rng.integers(0, 253, size=cm.data.shape)
    cm.data[rng.random(cm.data.shape) < 0.1 + 0.05 * seed] = LETHAL_OBSTACLE
    cm.data[rng.random(cm.data.shape) < 0.05] = NO_INFORMATION
    planner = NavfnPlanner(NavfnConfig(allow_unknown=bool(seed % 2)))
    start = (int(rng.integers(1, 32)), int(rng.integers(1, 39)))
    costs = planner.planning_costs(cm, start)
    ref = scipy_potential(costs, start)
    full, _ = search(costs, start, None)
    assert np.array_equal(full, ref)                 # bit-identical, inf where unreachable
    reachable = np.argwhere(np.isfinite(ref) & (ref > 0))
    for goal in map(tuple, reachable[rng.choice(len(reachable), 5)]):
        pot, _ = search(costs, start, goal, use_dijkstra=True)
        assert pot[goal] == ref[goal]
        done = np.isfinite(pot)
        assert np.array_equal(pot[done], ref[done]) and (ref[~done] >= ref[goal]).all()
        pot_a, _ = search(costs, start, goal, use_dijkstra=False)
        assert pot_a[goal] == ref[goal]
        assert np.array_equal(pot_a[np.isfinite(pot_a)], ref[np.isfinite(pot_a)])


def test_astar_plans_where_the_heuristic_is_exact():
    # on an empty map the octile heuristic equals the remaining cost along the diagonal: its
    # rounding must not cut the optimal path out of the potential the path is extracted from
    empty = Costmap2D(GridInfo(0.05, 150, 120))
    plans = [NavfnPlanner(NavfnConfig(use_dijkstra=d)).make_plan(empty, (0.3, 0.4), (6.9, 5.6, 0.0))
             for d in (True, False)]
    assert plans[0].ok and plans[1].ok
    assert plans[1].cost == plans[0].cost
    assert len(plans[1].path) == len(plans[0].path)


def test_plan_through_the_gap_of_a_wall():
    cm = Costmap2D(GridInfo(0.05, 100, 100))
    cm.data[50, :] = LETHAL_OBSTACLE
    cm.data[50, 80:84] = 0
    r = NavfnPlanner().make_plan(cm, (1.0, 1.0), (1.0, 4.0, 0.0))
    assert r.ok
    cols, rows, _ = cm.world_to_map(r.path[:, 0], r.path[:, 1])
    crossing = cols[rows == 50]
    assert crossing.size and (crossing >= 80).all() and (crossing < 84).all()
    # straight-line optimality on an empty map: cost = distance in cells x 50
    empty = Costmap2D(GridInfo(0.05, 100, 100))
    r = NavfnPlanner(NavfnConfig(use_dijkstra=False)).make_plan(empty, (1.025, 1.025), (4.025, 1.025, 0.0))
    assert r.cost == pytest.approx(60 * 50)


def test_goal_in_wall_tolerance_and_unknown():
    cm = Costmap2D(GridInfo(0.1, 50, 50))
    cm.data[:, 30:33] = LETHAL_OBSTACLE
    p = NavfnPlanner()
    r = p.make_plan(cm, (1.0, 1.0), (3.15, 2.0, 0.0))
    assert not r.ok and "no reachable cell" in r.message
    assert p.goal_blocked(cm, 3.15, 2.0, 0.0)
    r = p.make_plan(cm, (1.0, 1.0), (3.15, 2.0, 0.0), tolerance=0.3)
    assert r.ok
    assert r.path[-1, 0] == pytest.approx(2.95)            # nearest reachable point of the square
    assert not p.goal_blocked(cm, 3.15, 2.0, 0.3)
    r = p.make_plan(cm, (1.0, 1.0), (30.0, 2.0, 0.0))
    assert not r.ok and "off the global costmap" in r.message
    cm.data[:, 20:23] = NO_INFORMATION
    assert NavfnPlanner().make_plan(cm, (1.0, 1.0), (2.5, 2.0, 0.0)).ok
    assert not NavfnPlanner(NavfnConfig(allow_unknown=False)).make_plan(cm, (1.0, 1.0), (2.5, 2.0, 0.0)).ok


def test_start_inside_inflation_can_leave():
    cm = Costmap2D(GridInfo(0.05, 60, 60))
    cm.data[:, 34:] = 253                                   # robot starts in the inscribed zone
    cm.data[:, 40:] = LETHAL_OBSTACLE
    p = NavfnPlanner()
    assert not p.make_plan(cm, (1.8, 1.0), (0.5, 1.0, 0.0)).ok          # navfn: only its own cell
    assert p.make_plan(cm, (1.8, 1.0), (0.5, 1.0, 0.0), clear_radius=0.135).ok


@pytest.mark.parametrize("start", [(0.02, 1.0), (2.98, 1.0), (1.0, 0.02), (1.0, 2.98), (2.98, 2.98)])
def test_start_at_the_costmap_edge(start):
    # within clear_radius of the edge the cleared patch is clipped to the grid (it was a shape
    # mismatch that failed every control cycle of a robot localised at the map's edge)
    cm = Costmap2D(GridInfo(0.05, 60, 60))
    r = NavfnPlanner().make_plan(cm, start, (1.5, 1.5, 0.0), clear_radius=0.15)
    assert r.ok, r.message


def test_map_grid_wavefront_goes_around_obstacles():
    cm = Costmap2D(GridInfo(1.0, 10, 10))
    cm.data[5, 0:9] = LETHAL_OBSTACLE
    path, goal = MapGrid().compute(cm, np.array([[0, 0], [0, 1], [0, 2]]))
    assert goal[0, 3] == 1 and goal[0, 4] == 2 and goal[1, 2] == 1
    assert path[1, 1] == 1 and path[2, 0] == 2
    assert goal[5, 3] == 100                                 # obstacle cells: obstacle cost (cells)
    assert goal[6, 2] == 7 + 6 + 7                           # around the wall's open end at column 9
    assert goal[9, 9] == 7 + 9 and goal[4, 3] == 5


def _empty_local(n=100, res=0.05):
    # origin half a cell off so that the robot (0, 0) and the plan along y = 0 sit on cell centres
    return Costmap2D(GridInfo(res, n, n, -n * res / 2 - res / 2, -n * res / 2 - res / 2))


@pytest.mark.parametrize("seed", range(4))
def test_hop_distance_and_roots_equal_a_plain_fifo_bfs(seed):
    from collections import deque
    rng = np.random.default_rng(seed)
    h, w = 30 + seed, 40
    blocked = rng.random((h, w)) < 0.15 + 0.1 * seed
    nb, _ = MapGrid._edges(blocked)
    sources = rng.choice(h * w, 1 + 7 * seed)
    dist, roots = MapGrid.hop_distance(nb, sources, with_roots=True)
    # oracle: FIFO BFS from the sorted sources, neighbours up, down, left, right (scipy's order)
    ref = np.full(h * w, np.inf)
    ref_root = np.arange(h * w)
    queue = deque()
    for s in np.unique(sources):
        ref[s], ref_root[s] = 0, s
        queue.append(s)
    while queue:
        u = queue.popleft()
        for v in nb[u]:
            if not np.isfinite(ref[v]):
                ref[v], ref_root[v] = ref[u] + 1, ref_root[u]
                queue.append(v)
    assert np.array_equal(dist, ref)
    assert np.array_equal(roots[np.isfinite(ref)], ref_root[np.isfinite(ref)])
    assert np.array_equal(MapGrid.hop_distance(nb, sources[-1:]), MapGrid.hop_distance(nb, sources[-1:], True)[0])


def test_straight_corridor_gives_forward_motion():
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = _empty_local()
    cm.data[:, :] = 0
    cm.data[int(0.4 / 0.05) + 50:, :] = LETHAL_OBSTACLE        # walls at y = +-0.4 m
    cm.data[:50 - int(0.4 / 0.05), :] = LETHAL_OBSTACLE
    plan = np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41), np.zeros(41)])
    lp.set_plan(plan)
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.15, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok
    assert cmd.vx == pytest.approx(0.15) and cmd.vtheta == pytest.approx(0.0)
    assert len(cmd.local_plan) > 1 and cmd.local_plan[-1, 0] > 0.3


def test_obstacle_ahead_is_not_driven_into():
    tp = TrajectoryPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = _empty_local()
    cm.data[40:60, 58:62] = LETHAL_OBSTACLE                   # a block 0.4 m ahead across the path
    plan = np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41)])
    assert tp.update_plan(cm, plan)
    best, cost, ro, k = tp.find_best(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cost >= 0
    assert not (best[0] > 0.1 and abs(best[2]) < 0.05)      # not straight on at speed
    straight = np.flatnonzero((ro.samples[:, 0] == ro.samples[:, 0].max()) & (ro.samples[:, 2] == 0))
    assert (ro.cost[straight] == -1).all()                   # the straight rollout collides


def loop_simulate(config, pose, vel, samples, steps):
    """The previous step-by-step rollout loop (upstream's order): the oracle for simulate()."""
    c = config
    S = int(steps.max())
    dt = c.sim_time / steps
    K = len(samples)
    acc = np.array([c.acc_lim_x, c.acc_lim_y, c.acc_lim_theta])
    poses = np.empty((K, S, 3))
    x, y, th = np.full(K, float(pose[0])), np.full(K, float(pose[1])), np.full(K, float(pose[2]))
    v = np.tile(np.asarray(vel, dtype=float), (K, 1))
    for i in range(S):
        poses[:, i, 0], poses[:, i, 1], poses[:, i, 2] = x, y, th
        active = i < steps
        dv = samples - v
        lim = acc[None, :] * dt[:, None]
        v = np.where(np.abs(dv) < lim, samples, v + np.sign(dv) * lim)
        nx = x + (v[:, 0] * np.cos(th) + v[:, 1] * np.cos(math.pi / 2 + th)) * dt
        ny = y + (v[:, 0] * np.sin(th) + v[:, 1] * np.sin(math.pi / 2 + th)) * dt
        nth = th + v[:, 2] * dt
        x, y, th = np.where(active, nx, x), np.where(active, ny, y), np.where(active, nth, th)
    return poses


@pytest.mark.parametrize("seed", range(6))
def test_vectorised_rollouts_equal_the_step_loop(seed):
    rng = np.random.default_rng(seed)
    config = THESIS if seed % 2 == 0 else TrajectoryPlannerConfig(acc_lim_y=float(seed > 2), holonomic_robot=True)
    tp = TrajectoryPlanner(config, FOOTPRINT, 0.135, 0.22)
    samples = np.column_stack([rng.uniform(-0.6, 0.6, 300), rng.choice([0.0, 0.1, -0.3], 300),
                               rng.uniform(-1.2, 1.2, 300)])
    samples[:20] = [0.0, 0.0, 0.0]                 # no motion, and samples equal to the velocity
    vel = (float(rng.uniform(-0.2, 0.2)), 0.1 if seed > 2 else 0.0, float(rng.uniform(-0.3, 0.3)))
    samples[20:30] = vel
    pose = tuple(rng.uniform(-5, 5, 3))
    poses, steps, dt = tp.simulate(pose, vel, samples)
    # the same arithmetic in the same order; numpy's SIMD sin/cos may still round the last bit
    # differently for differently laid-out arrays on some processors (AVX-512: 1e-15 seen), so
    # equal to within 1e-12 m / rad, not to the bit
    np.testing.assert_allclose(poses, loop_simulate(config, pose, vel, samples, steps), rtol=0.0, atol=1e-12)


def test_rollouts_respect_velocity_and_acceleration_limits():
    tp = TrajectoryPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = _empty_local()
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


def test_goal_tolerance_rotate_then_reached():
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = _empty_local()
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
    cm = _empty_local()
    lp.set_plan(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, math.pi]]))
    lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert lp.xy_latch
    cmd = lp.compute_velocity_commands(cm, (-0.3, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.vx == 0.0 and abs(cmd.vtheta) > 0                          # still rotating in place


def test_boxed_in_has_no_legal_trajectory():
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = _empty_local()
    cm.data[:, :] = LETHAL_OBSTACLE
    cm.data[45:56, 44:57] = 0                                 # a box just larger than the robot
    lp.set_plan(np.column_stack([np.linspace(0, 2.0, 41), np.zeros(41), np.zeros(41)]))
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert not cmd.ok


def test_rotate_recovery_turns_once_and_stops_on_collision():
    rec = RotateRecovery("rotate_recovery", RotateConfig(acc_lim_theta=1.0, max_vel_theta=1.0,
                                                         min_in_place_vel_theta=0.4, yaw_goal_tolerance=0.1))
    yaw, turned, dt = 0.3, 0.0, 0.05
    ctx = RecoveryContext(local_pose=(0.0, 0.0, yaw), collides=lambda x, y, t: np.zeros(t.shape, bool))
    rec.start(ctx)
    for _ in range(1000):
        step = rec.step(ctx)
        if step.done:
            break
        assert 0.4 <= step.vtheta <= 1.0
        yaw += step.vtheta * dt
        turned += step.vtheta * dt
        ctx.local_pose = (0.0, 0.0, yaw)
    assert step.done and 2 * math.pi - 0.1 <= turned <= 2 * math.pi + 0.1
    ctx = RecoveryContext(local_pose=(0.0, 0.0, 0.0), collides=lambda x, y, t: t > 1.0)
    rec.start(ctx)
    step = rec.step(ctx)
    assert step.done and "collision" in step.message


def test_plan_goal_metric_rewards_following_a_diagonal_plan():
    cm = Costmap2D(GridInfo(1.0, 12, 12))
    cm.data[6, 0:5] = LETHAL_OBSTACLE
    diagonal = np.array([[i, i] for i in range(10)])          # (row, col) along the diagonal
    arc = np.concatenate([[0.0], np.cumsum(np.full(9, math.sqrt(2.0)))])
    hops_path, hops_goal = MapGrid("hops").compute(cm, diagonal)
    path, goal = MapGrid("plan").compute(cm, diagonal, arc=arc)
    assert_allclose(path, hops_path)                         # the path map is upstream's
    # along the plan the goal distance is the remaining plan length
    assert_allclose(goal[diagonal[:, 0], diagonal[:, 1]], arc[-1] - arc)
    # the sideways cell (2, 3) is 1 off the plan at (2, 2) or (3, 3): never better than moving along
    assert goal[2, 3] in (pytest.approx(1 + arc[-1] - arc[2]), pytest.approx(1 + arc[-1] - arc[3]))
    assert goal[3, 3] < goal[2, 3]
    # cells behind the wall reach the plan round its end, never through it
    assert path[7, 0] == 7                                   # (7, 0) -> (7, 5) -> (5, 5) or (7, 7)
    assert goal[7, 0] >= 7 + arc[-1] - arc[7] - 1e-9


def test_barely_moving_samples_do_not_win():
    cfg = TrajectoryPlannerConfig(**{**THESIS.__dict__, "goal_distance_metric": "plan"})
    tp = TrajectoryPlanner(cfg, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = _empty_local()
    t = np.linspace(0, 2.0, 41)
    plan = np.column_stack([t * math.cos(0.8), t * math.sin(0.8)])   # plan at 46 deg, robot faces 0
    tp.update_plan(cm, plan)
    best, cost, ro, k = tp.find_best(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cost >= 0
    assert abs(best[0]) >= cfg.trans_stopped_velocity or abs(best[2]) >= cfg.min_in_place_vel_theta


def test_robot_in_the_inscribed_zone_can_still_leave():
    from diffbot_nav_py.costmap.layers import InflationLayer, InflationLayerConfig
    lp = LocalPlanner(THESIS, FOOTPRINT, *footprint_radii(FOOTPRINT))
    cm = _empty_local()
    cm.data[:, 50 + 2] = LETHAL_OBSTACLE                     # a wall 0.10 m in front of the centre
    InflationLayer("i", InflationLayerConfig()).update_costs(cm, inscribed_radius=0.135)
    c, r, _ = cm.world_to_map(0.0, 0.0)
    assert cm.data[r, c] == 253                              # the robot's own cell is "inscribed"
    lp.set_plan(np.column_stack([np.linspace(0, -2.0, 41), np.zeros(41), np.full(41, math.pi)]))
    cmd = lp.compute_velocity_commands(cm, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cmd.ok and (cmd.vx < 0 or abs(cmd.vtheta) > 0)


def test_blind_reverse_false_backs_up_only_onto_seen_floor():
    # thesis's min_vel_x -0.15: with the goal 1.5 m behind, upstream's choice is to back up, even
    # though the forward-looking sensor never saw the floor behind (the costmap calls it free)
    cm = _empty_local()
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
    cm = _empty_local()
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
    assert cmd.vx > 0.0 and abs(float(np.angle(np.exp(1j * yaw)))) < math.pi / 2, (i, yaw)   # drives off east


def test_reverse_arcs_do_not_count_as_rotations_for_the_oscillation_flags():
    # upstream flags every sample that is not forward; with the thesis's negative min_vel_x a
    # reverse arc then blocked the in-place rotations and the reset point moved with the robot
    cm = _empty_local()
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
    wall = _empty_local()
    wall.data[:, 50 + 5:] = LETHAL_OBSTACLE                 # a wall 0.25 m ahead: no forward arc
    assert tp.update_plan(wall, plan_side)
    sample, cost, _, _ = tp.find_best(wall, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert cost >= 0 and sample[0] == 0.0 and sample[2] != 0.0   # turns on the spot
    assert tp.rotating_left or tp.rotating_right
    assert tp.prev_xy == (0.0, 0.0)
