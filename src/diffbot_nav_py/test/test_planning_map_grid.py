"""planning.map_grid: the path/goal wavefronts (hops and the plan metric) against a plain BFS."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE, Costmap2D
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.planning.map_grid import MapGrid


def test_map_grid_wavefront_goes_around_obstacles():
    cm = Costmap2D(GridInfo(1.0, 10, 10))
    cm.data[5, 0:9] = LETHAL_OBSTACLE
    path, goal = MapGrid().compute(cm, np.array([[0, 0], [0, 1], [0, 2]]))
    assert goal[0, 3] == 1 and goal[0, 4] == 2 and goal[1, 2] == 1
    assert path[1, 1] == 1 and path[2, 0] == 2
    assert goal[5, 3] == 100                                 # obstacle cells: obstacle cost (cells)
    assert goal[6, 2] == 7 + 6 + 7                           # around the wall's open end at column 9
    assert goal[9, 9] == 7 + 9 and goal[4, 3] == 5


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
