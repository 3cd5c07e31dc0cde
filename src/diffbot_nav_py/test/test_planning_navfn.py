"""planning.navfn: Dijkstra/A* against reference searches, the cost translation, goals in walls, starts in inflation."""
import heapq
import math

import numpy as np
import pytest

from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.planning.navfn import (COST_OBS, DIRECTIONS, NavfnConfig, NavfnPlanner, navfn_costs,
                                           search)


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


@pytest.mark.parametrize("seed", range(6))
def test_plan_steps_are_legal_and_add_up_to_the_potential(seed):
    # the path is extracted from the potential with step weights computed cell by cell: every
    # step must be a legal graph edge (no corner cut) and the steps' weights, added from the
    # start, must give the goal's potential exactly (as the search added them)
    rng = np.random.default_rng(300 + seed)
    cm = Costmap2D(GridInfo(0.1, 45, 38))
    cm.data[...] = rng.integers(0, 253, size=cm.data.shape)
    cm.data[rng.random(cm.data.shape) < 0.2 + 0.03 * seed] = LETHAL_OBSTACLE
    for use_dijkstra in (True, False):
        planner = NavfnPlanner(NavfnConfig(use_dijkstra=use_dijkstra))
        start = (int(rng.integers(1, 37)), int(rng.integers(1, 44)))
        costs = planner.planning_costs(cm, start)
        full, _ = search(costs, start, None)
        reachable = np.argwhere(np.isfinite(full) & (full > 0))
        for goal in map(tuple, reachable[rng.choice(len(reachable), 4)]):
            gx, gy = cm.info.cell_to_world(goal[1], goal[0])
            sx, sy = cm.info.cell_to_world(start[1], start[0])
            r = planner.make_plan(cm, (float(sx), float(sy)), (float(gx), float(gy), 0.0))
            assert r.ok and r.cost == full[goal]
            cols, rows, _ = cm.world_to_map(r.path[:-1, 0], r.path[:-1, 1])
            total = 0.0
            for (r0, c0), (r1, c1) in zip(zip(rows, cols), zip(rows[1:], cols[1:])):
                dr, dc = int(r1 - r0), int(c1 - c0)
                assert max(abs(dr), abs(dc)) == 1 and costs[r1, c1] < COST_OBS
                if dr and dc:
                    assert costs[r0 + dr, c0] < COST_OBS and costs[r0, c0 + dc] < COST_OBS
                total += math.hypot(dr, dc) * float(costs[r1, c1])
            assert total == r.cost


def test_searches_in_a_row_do_not_share_state():
    # search keeps its grid-sized arrays for the next plan on a grid of the same size: a search
    # stopped early (cells still open), an A* search and one on another grid size before must
    # not change a later result
    rng = np.random.default_rng(7)
    cm = Costmap2D(GridInfo(0.1, 40, 30))
    cm.data[...] = rng.integers(0, 253, size=cm.data.shape)
    cm.data[rng.random(cm.data.shape) < 0.2] = LETHAL_OBSTACLE
    start = (3, 4)
    costs = NavfnPlanner().planning_costs(cm, start)
    ref = scipy_potential(costs, start)
    first, _ = search(costs, start, None)
    reach = np.argwhere(np.isfinite(ref))
    goal = tuple(reach[np.argsort(ref[np.isfinite(ref)])[len(reach) // 2]])   # half the map still open
    for use_dijkstra in (True, False):
        search(costs, start, goal, use_dijkstra=use_dijkstra)      # stops with cells still open
        again, _ = search(costs, start, None)
        assert np.array_equal(again, ref) and np.array_equal(first, ref)
        search(np.full((12, 9), COST_OBS - 100, dtype=np.int16), (5, 5), None)   # another size
        again, _ = search(costs, start, None)
        assert np.array_equal(again, ref)


def test_corner_cut_bits_mark_exactly_the_diagonals_the_corner_rule_removes():
    # the search applies the corner rule only where corner_cut_bits says: a passable cell whose
    # diagonal step enters a passable cell with a blocked cell beside the step
    from diffbot_nav_py.planning.navfn import corner_cut_bits, padded_costs
    rng = np.random.default_rng(21)
    for _ in range(5):
        costs = np.where(rng.random((17, 23)) < 0.3, COST_OBS, 50).astype(np.int16)
        cf = padded_costs(costs)
        bits = corner_cut_bits(cf)
        blocked = np.isinf(cf)
        expected = np.zeros_like(bits)
        for r in range(1, cf.shape[0] - 1):
            for c in range(1, cf.shape[1] - 1):
                for j, (dr, dc) in enumerate(DIRECTIONS[4:]):
                    if (not blocked[r, c] and not blocked[r + dr, c + dc]
                            and (blocked[r + dr, c] or blocked[r, c + dc])):
                        expected[r, c] |= 1 << j
        assert np.array_equal(bits, expected)
        assert bits.any()
