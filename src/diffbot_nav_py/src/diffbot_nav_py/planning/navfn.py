"""navfn-compatible global planning on a costmap (no ROS): Dijkstra, or A* with use_dijkstra false.

navfn's cost translation is kept exactly (reference: navstack.md §6): costmap 253/254 -> obstacle,
255 -> obstacle unless ``allow_unknown`` (then 253), c < 253 -> 50 + 0.8·c (integer), the map
border is an obstacle and the robot's own cell is cleared. The search runs on scipy's C Dijkstra
(``scipy.sparse.csgraph``) over the 8-connected grid: moving into a cell costs its navfn cost times
the step length (1 or √2 cells); diagonal moves may not cut an obstacle corner. This is the
graph form of navfn's wavefront (navfn interpolates the potential over 4 neighbours; the graph
form gives the same cell costs and an exactly optimal 8-connected path, which tests can check).
A* is the same search with a consistent octile heuristic (Johnson reweighting), so it returns
the same path cost while expanding fewer cells. The search stops early (csgraph's ``limit``,
grown until the goal is settled) as navfn stops once the potential reaches the goal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from ..costmap.costmap2d import Costmap2D

COST_NEUTRAL = 50
COST_FACTOR = 0.8
COST_OBS = 254
COST_OBS_ROS = 253
COST_UNKNOWN_ROS = 255

# (drow, dcol) of the 8 neighbours: 4 straight first, then the diagonals
DIRECTIONS = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))
STEP = np.array([math.hypot(dr, dc) for dr, dc in DIRECTIONS])


@dataclass(frozen=True)
class NavfnConfig:
    """navfn's parameters (``~NavfnROS/``) plus global_planner's ``use_dijkstra``."""

    allow_unknown: bool = True             # unknown (255) cells may be planned through
    default_tolerance: float = 0.0         # m, goal tolerance for move_base's plans
    visualize_potential: bool = False      # publish the potential (PointCloud2)
    planner_window_x: float = 0.0          # m, restrict planning to a window around the robot (0: off)
    planner_window_y: float = 0.0          # m
    use_dijkstra: bool = True              # false: A*
    planner_costmap_publish_frequency: float = 0.0  # accepted for compatibility

    def __post_init__(self) -> None:
        if self.default_tolerance < 0:
            raise ValueError(f"default_tolerance must be >= 0, got {self.default_tolerance}")


@dataclass
class PlanResult:
    ok: bool
    path: np.ndarray            # (N, 3) x, y, yaw [m, rad] in the costmap frame; last = the goal used
    message: str = ""
    cost: float = math.inf      # potential of the goal cell (navfn units)
    potential: Optional[np.ndarray] = None   # (h, w) float, inf where not reached


def navfn_costs(costmap_data: np.ndarray, allow_unknown: bool) -> np.ndarray:
    """navfn's cost array (int16 50..253, 254 obstacle) of a costmap byte grid, border obstacle."""
    c = np.asarray(costmap_data).astype(np.int32)
    out = np.full(c.shape, COST_OBS, dtype=np.int16)
    low = c < COST_OBS_ROS
    out[low] = np.minimum((COST_NEUTRAL + COST_FACTOR * c[low]).astype(np.int32), COST_OBS - 1)
    if allow_unknown:
        out[c == COST_UNKNOWN_ROS] = COST_OBS - 1
    out[0, :] = out[-1, :] = COST_OBS
    out[:, 0] = out[:, -1] = COST_OBS
    return out


_NEIGHBOURS: Dict[Tuple[int, int], Tuple[np.ndarray, np.ndarray]] = {}


def _neighbours(shape: Tuple[int, int]) -> Tuple[np.ndarray, np.ndarray]:
    """(N, 8) neighbour flat indices (self where off the grid) and the (N, 8) in-grid mask."""
    if shape not in _NEIGHBOURS:
        h, w = shape
        rows = np.arange(h)[:, None]
        cols = np.arange(w)[None, :]
        nb = np.empty((h * w, 8), dtype=np.int32)
        inb = np.empty((h * w, 8), dtype=bool)
        self_idx = (rows * w + cols).ravel()
        for k, (dr, dc) in enumerate(DIRECTIONS):
            r, c = rows + dr, cols + dc
            ok = ((r >= 0) & (r < h) & (c >= 0) & (c < w))
            ok = np.broadcast_to(ok, (h, w)).ravel()
            idx = (np.clip(r, 0, h - 1) * w + np.clip(c, 0, w - 1)).ravel()
            nb[:, k] = np.where(ok, idx, self_idx)
            inb[:, k] = ok
        if len(_NEIGHBOURS) > 4:
            _NEIGHBOURS.clear()
        _NEIGHBOURS[shape] = (nb, inb)
    return _NEIGHBOURS[shape]


def grid_graph(passable: np.ndarray, enter_cost: np.ndarray, corner_cutting: bool = False) -> sp.csr_matrix:
    """Directed 8-connected graph: u -> v exists when v is passable; weight = step · enter_cost[v].

    Without ``corner_cutting`` a diagonal step needs both cells beside it to be passable.
    """
    shape = passable.shape
    n = passable.size
    nb, inb = _neighbours(shape)
    pas = passable.ravel()
    valid = inb & pas[nb]
    if not corner_cutting:
        # diagonal k = 4.. (dr, dc): straight neighbours (dr, 0) and (0, dc)
        straight = {d: k for k, d in enumerate(DIRECTIONS[:4])}
        for k in range(4, 8):
            dr, dc = DIRECTIONS[k]
            k1, k2 = straight[(dr, 0)], straight[(0, dc)]
            valid[:, k] &= valid[:, k1] & valid[:, k2]
    self_idx = np.arange(n, dtype=np.int32)[:, None]
    indices = np.where(valid, nb, self_idx).ravel()
    data = np.where(valid, STEP[None, :] * enter_cost.ravel()[nb], 1.0).ravel()
    indptr = np.arange(0, 8 * n + 1, 8, dtype=np.int64 if 8 * n > 2**31 - 1 else np.int32)
    g = sp.csr_matrix((data, indices, indptr), shape=(n, n), copy=False)
    g.has_sorted_indices = False
    return g


def octile(rows: np.ndarray, cols: np.ndarray, r0: int, c0: int) -> np.ndarray:
    dr, dc = np.abs(rows - r0), np.abs(cols - c0)
    return np.maximum(dr, dc) + (math.sqrt(2.0) - 1.0) * np.minimum(dr, dc)


def search(costs: np.ndarray, start: Tuple[int, int], goal: Optional[Tuple[int, int]] = None,
           use_dijkstra: bool = True) -> Tuple[np.ndarray, np.ndarray]:
    """Potential (h, w) [navfn cost units, inf where not reached] and predecessors from start (row, col).

    With a ``goal`` (row, col) the search may stop once the goal is settled (cells farther than
    the goal may then stay inf); without one it covers everything reachable.
    """
    h, w = costs.shape
    passable = costs < COST_OBS
    g = grid_graph(passable, costs.astype(float))
    s = start[0] * w + start[1]
    if goal is None or not passable[goal]:
        dist, pred = dijkstra(g, directed=True, indices=s, return_predecessors=True)
        return dist.reshape(h, w), pred
    gidx = goal[0] * w + goal[1]
    if use_dijkstra:
        hs = COST_NEUTRAL * float(octile(np.array(start[0]), np.array(start[1]), *goal))
        limit = 1.5 * hs + 4 * COST_NEUTRAL
        graph = g
        offset = None
    else:
        rows, cols = np.divmod(np.arange(h * w), w)
        hv = COST_NEUTRAL * octile(rows, cols, goal[0], goal[1])   # consistent: every step >= 50·len
        # reduced weights w + h(v) - h(u) >= 0 (clipped against rounding)
        coo_rows = np.repeat(np.arange(h * w), np.diff(g.indptr))
        data = np.maximum(g.data + hv[g.indices] - hv[coo_rows], 0.0)
        graph = sp.csr_matrix((data, g.indices, g.indptr), shape=g.shape, copy=False)
        # the goal's reduced distance is the path's excess over the straight line: start the limit
        # at a quarter of the heuristic (a detour of 25 %) rather than near zero
        limit = max(4 * COST_NEUTRAL, 0.25 * float(hv[s]))
        offset = hv[s] - hv
    while True:
        dist, pred = dijkstra(graph, directed=True, indices=s, return_predecessors=True, limit=limit)
        if np.isfinite(dist[gidx]) or not np.isfinite(limit):
            break
        limit = limit * 4 if limit < 1e12 else np.inf
    if offset is not None:
        dist = dist + offset
    return dist.reshape(h, w), pred


def extract_path(pred: np.ndarray, shape: Tuple[int, int], start: Tuple[int, int],
                 goal: Tuple[int, int]) -> np.ndarray:
    """(N, 2) cells (row, col) from start to goal following the predecessors."""
    w = shape[1]
    s, node = start[0] * w + start[1], goal[0] * w + goal[1]
    chain = [node]
    while node != s:
        node = int(pred[node])
        if node < 0:
            return np.zeros((0, 2), dtype=np.int64)
        chain.append(node)
    chain = np.asarray(chain[::-1])
    return np.column_stack(np.divmod(chain, w))


class NavfnPlanner:
    """navfn/NavfnROS's makePlan on a :class:`Costmap2D`."""

    def __init__(self, config: NavfnConfig = NavfnConfig()) -> None:
        self.config = config
        self.last_potential: Optional[np.ndarray] = None

    def planning_costs(self, costmap: Costmap2D, start_cell: Tuple[int, int],
                       clear_radius: float = 0.0) -> np.ndarray:
        c = self.config
        costs = navfn_costs(costmap.data, c.allow_unknown)
        r0, c0 = start_cell
        if clear_radius > 0:
            # the robot may start inside inflation (navigation#5685): cells within the inscribed
            # radius that are not lethal become passable at the highest cost
            k = int(math.ceil(clear_radius / costmap.resolution))
            rs, cs = slice(max(r0 - k, 0), r0 + k + 1), slice(max(c0 - k, 0), c0 + k + 1)
            rr, cc = np.mgrid[rs, cs]
            near = np.hypot(rr - r0, cc - c0) * costmap.resolution <= clear_radius
            block = costs[rs, cs]
            lethal = costmap.data[rs, cs] >= 254
            block[near & ~lethal & (block >= COST_OBS)] = COST_OBS - 1
        costs[r0, c0] = COST_NEUTRAL                 # navfn clears the robot's cell
        if c.planner_window_x > 0 or c.planner_window_y > 0:
            res = costmap.resolution
            hx = 0.5 * c.planner_window_x / res if c.planner_window_x > 0 else np.inf
            hy = 0.5 * c.planner_window_y / res if c.planner_window_y > 0 else np.inf
            rows = np.arange(costs.shape[0])[:, None]
            cols = np.arange(costs.shape[1])[None, :]
            outside = (np.abs(rows - r0) > hy) | (np.abs(cols - c0) > hx)
            costs[outside] = COST_OBS
        return costs

    def goal_candidates(self, costmap: Costmap2D, gx: float, gy: float, tolerance: float):
        """Points (x, y) of the square goal ± tolerance in resolution steps (navfn's scan)."""
        res = costmap.resolution
        if tolerance <= 0:
            return np.array([gx]), np.array([gy])
        steps = np.arange(-tolerance, tolerance + 1e-9, res)
        xs, ys = np.meshgrid(gx + steps, gy + steps)
        return xs.ravel(), ys.ravel()

    def goal_blocked(self, costmap: Costmap2D, gx: float, gy: float, tolerance: float) -> bool:
        """True when the goal and every candidate within tolerance is an obstacle for navfn."""
        costs = navfn_costs(costmap.data, self.config.allow_unknown)
        xs, ys = self.goal_candidates(costmap, gx, gy, tolerance)
        col, row, inside = costmap.world_to_map(xs, ys)
        return not np.any(inside & (costs[row, col] < COST_OBS))

    def make_plan(self, costmap: Costmap2D, start_xy: Tuple[float, float], goal: Tuple[float, float, float],
                  tolerance: Optional[float] = None, clear_radius: float = 0.0) -> PlanResult:
        """Plan from start (x, y) to goal (x, y, yaw), all in the costmap's frame."""
        tol = self.config.default_tolerance if tolerance is None else float(tolerance)
        empty = np.zeros((0, 3))
        sc, sr, s_in = costmap.world_to_map(start_xy[0], start_xy[1])
        if not bool(s_in):
            return PlanResult(False, empty, "The robot's start position is off the global costmap. "
                              "Planning will always fail, are you sure the robot has been properly localized?")
        gx, gy, gyaw = goal
        xs, ys = self.goal_candidates(costmap, gx, gy, tol)
        gc, gr, g_in = costmap.world_to_map(xs, ys)
        if not np.any(g_in):
            return PlanResult(False, empty, "The goal sent to the navfn planner is off the global costmap. "
                              "Planning will always fail to this goal.")
        start = (int(sr), int(sc))
        costs = self.planning_costs(costmap, start, clear_radius)
        exact_goal = (int(gr[len(gr) // 2]), int(gc[len(gc) // 2])) if tol <= 0 else None
        if tol <= 0:
            exact_goal = (int(gr[0]), int(gc[0]))
        pot, pred = search(costs, start, exact_goal if tol <= 0 else None, self.config.use_dijkstra)
        self.last_potential = pot
        # best candidate: finite potential, nearest to the goal
        cand_pot = np.where(g_in, pot[gr, gc], np.inf)
        finite = np.isfinite(cand_pot)
        if not finite.any():
            return PlanResult(False, empty, "Failed to get a plan: no reachable cell within "
                              f"{tol:.2f} m of the goal ({gx:.2f}, {gy:.2f})", potential=pot)
        d2 = np.where(finite, (xs - gx) ** 2 + (ys - gy) ** 2, np.inf)
        best = int(np.argmin(d2))
        goal_cell = (int(gr[best]), int(gc[best]))
        cells = extract_path(pred, costs.shape, start, goal_cell)
        if len(cells) == 0:
            return PlanResult(False, empty, "Failed to get a plan from potential when a legal "
                              "potential was found", potential=pot)
        wx, wy = costmap.info.cell_to_world(cells[:, 1], cells[:, 0])
        path = np.column_stack([wx, wy, np.zeros(len(wx))])
        path[0, :2] = start_xy
        best_xy = (float(xs[best]), float(ys[best]))
        if len(path) > 1:
            path[-1, :2] = best_xy
        path = np.vstack([path, [best_xy[0], best_xy[1], gyaw]])
        return PlanResult(True, path, "", float(pot[goal_cell]), pot)
