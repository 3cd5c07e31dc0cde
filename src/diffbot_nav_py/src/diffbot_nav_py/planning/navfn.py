"""navfn-compatible global planning on a costmap (no ROS): Dijkstra, or A* with use_dijkstra false.

navfn's cost translation is kept exactly (reference: navstack.md §6): costmap 253/254 -> obstacle,
255 -> obstacle unless ``allow_unknown`` (then 253), c < 253 -> 50 + 0.8·c (integer), the map
border is an obstacle and the robot's own cell is cleared. The search runs over the 8-connected
grid: moving into a cell costs its navfn cost times the step length (1 or √2 cells); diagonal
moves may not cut an obstacle corner. This is the graph form of navfn's wavefront (navfn
interpolates the potential over 4 neighbours; the graph form gives the same cell costs and an
exactly optimal 8-connected path, which tests can check). It is computed as a vectorised
bucketed wavefront (all open cells within one cheapest step of the smallest potential are
expanded together, as navfn's priority buffers do), which gives exactly the potentials of a
heap Dijkstra (scipy's csgraph on the same graph was used before and is the test oracle) at
about a third of its time on a 1000x1000 map. A* is the same wavefront keyed by potential +
a consistent octile heuristic, so it returns the same path cost while expanding fewer cells.
The search stops once the goal's potential is final, as navfn stops once the potential
reaches the goal.
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from diffbot_base.params import check_ranges, ranged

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
    default_tolerance: float = ranged(0.0, ge=0)   # m, goal tolerance for move_base's plans
    visualize_potential: bool = False      # publish the potential (PointCloud2)
    planner_window_x: float = 0.0          # m, restrict planning to a window around the robot (0: off)
    planner_window_y: float = 0.0          # m
    use_dijkstra: bool = True              # false: A*
    planner_costmap_publish_frequency: float = 0.0  # accepted for compatibility

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass
class PlanResult:
    ok: bool
    path: np.ndarray            # (N, 3) x, y, yaw [m, rad] in the costmap frame; last = the goal used
    message: str = ""
    cost: float = math.inf      # potential of the goal cell (navfn units)
    potential: Optional[np.ndarray] = None   # (h, w) float, inf where not reached


def _translate(c: np.ndarray, allow_unknown: bool) -> np.ndarray:
    c = c.astype(np.int32)
    out = np.full(c.shape, COST_OBS, dtype=np.int16)
    low = c < COST_OBS_ROS
    out[low] = np.minimum((COST_NEUTRAL + COST_FACTOR * c[low]).astype(np.int32), COST_OBS - 1)
    if allow_unknown:
        out[c == COST_UNKNOWN_ROS] = COST_OBS - 1
    return out


# the translation of every byte value, per allow_unknown: a uint8 costmap is one table lookup
_BYTE_COSTS = {u: _translate(np.arange(256), u) for u in (False, True)}


def navfn_costs(costmap_data: np.ndarray, allow_unknown: bool) -> np.ndarray:
    """navfn's cost array (int16 50..253, 254 obstacle) of a costmap byte grid, border obstacle."""
    c = np.asarray(costmap_data)
    out = _BYTE_COSTS[bool(allow_unknown)].take(c) if c.dtype == np.uint8 else _translate(c, allow_unknown)
    out[0, :] = out[-1, :] = COST_OBS
    out[:, 0] = out[:, -1] = COST_OBS
    return out


def padded_costs(costs: np.ndarray) -> np.ndarray:
    """(h+2, w+2) float navfn cost of the cell entered, inf for obstacles and the 1-cell frame."""
    h, w = costs.shape
    cf = np.empty((h + 2, w + 2))
    cf[0] = cf[-1] = cf[:, 0] = cf[:, -1] = np.inf
    inner = cf[1:-1, 1:-1]
    inner[...] = costs                      # a masked copyto took twice as long
    inner[costs >= COST_OBS] = np.inf
    return cf


def corner_cut_bits(cf: np.ndarray) -> np.ndarray:
    """(h+2, w+2) uint8 of a padded cost grid: bit j set where diagonal step 4 + j from the cell
    would enter a passable cell past an obstacle corner (a straight neighbour beside the step is
    blocked), the only diagonals the corner rule removes: a step into a blocked cell costs inf
    anyway. Such cells are few (convex obstacle corners), so the search checks them apart."""
    blocked = np.isinf(cf)
    h, w = cf.shape
    # candidates: passable cells with a blocked straight neighbour (obstacle boundaries), then
    # the 4 diagonals checked for those only (a tenth of the grid-wide operations)
    near = np.zeros_like(blocked)
    inner = near[1:-1, 1:-1]
    np.logical_or(blocked[:-2, 1:-1], blocked[2:, 1:-1], out=inner)
    inner |= blocked[1:-1, :-2]
    inner |= blocked[1:-1, 2:]
    inner &= ~blocked[1:-1, 1:-1]
    u = np.flatnonzero(near)
    flat = blocked.ravel()
    bits = np.zeros(cf.size, dtype=np.uint8)
    for j, (dr, dc) in enumerate(DIRECTIONS[4:]):
        cut = (flat[u + dr * w] | flat[u + dc]) & ~flat[u + dr * w + dc]
        bits[u[cut]] |= np.uint8(1 << j)
    return bits.reshape(h, w)


# per corner_cut_bits value, what the 4 diagonal weights get added: 0, or inf where cut
CUT_PENALTY = np.array([[np.inf if (b >> j) & 1 else 0.0 for b in range(16)] for j in range(4)])


def octile_heuristic(h: int, w: int, goal: Tuple[int, int]) -> np.ndarray:
    """(h+2)*(w+2) flat: COST_NEUTRAL x the octile distance [cells] of each padded cell to ``goal``
    (row, col): a consistent A* heuristic, every step costs >= COST_NEUTRAL per cell of length."""
    dr = np.abs(np.arange(h + 2, dtype=float) - 1 - goal[0])[:, None]
    dc = np.abs(np.arange(w + 2, dtype=float) - 1 - goal[1])[None, :]
    out = np.maximum(dr, dc)
    mn = np.minimum(dr, dc)
    mn *= math.sqrt(2.0) - 1.0
    out += mn
    out *= COST_NEUTRAL
    return out.ravel()


SQRT2 = float(STEP[4])
_workspaces = threading.local()


def _workspace(n: int, name: str, dtype) -> np.ndarray:
    """A grid-sized array of this thread's search kept for its next plan on a grid of ``n`` cells
    (a fresh 8 MB array per plan costs its page faults every time: several ms on a 1000x1000
    map). Open flags are all False between searches; the other arrays are written before read."""
    ws = getattr(_workspaces, "arrays", None)
    if ws is None or ws["n"] != n:
        ws = _workspaces.arrays = {"n": n}
    if name not in ws:
        ws[name] = np.zeros(n, dtype=dtype)
    return ws[name]


def search(costs: np.ndarray, start: Tuple[int, int], goal: Optional[Tuple[int, int]] = None,
           use_dijkstra: bool = True) -> Tuple[np.ndarray, np.ndarray]:
    """Potential (h, w) [navfn cost units, inf where not reached] from start (row, col), and the
    padded cost grid (see :func:`padded_costs`) for :func:`extract_path`.

    A vectorised bucketed wavefront (label-correcting Dijkstra): every pass takes all open cells
    whose key (potential, + the octile heuristic for A*) lies within a band above the smallest
    key and relaxes their 8 neighbours at once; a cell improved later is opened again. Each
    potential is the minimum over its neighbours of potential + step weight (step length ·
    cost of the cell entered, computed for the expanded cells only: a table of all 8 weights
    per cell would be 64 MB on a 1000x1000 map, and filling and reading it took half the
    time), with the same float operations as a heap Dijkstra, so the values are identical to
    scipy's csgraph dijkstra on the same graph (the tests compare them). With a ``goal``
    (row, col) the search stops once the goal's potential is no larger than any open key (it
    is then final); cells not final at that moment stay inf. Without one it covers everything
    reachable.

    Layout (the profile's hot spots, history 2026-12-25): the candidates of a pass are an
    (8, m) array, direction-major, so every numpy operation runs along the m expanded cells
    (an (m, 8) array made each broadcast and reduction loop over rows of 8); the diagonal
    steps are scaled by one scalar product; the corner rule is applied only to the few cells
    :func:`corner_cut_bits` marks (a step into an obstacle costs inf anyway, so only convex
    obstacle corners matter); A* keeps its keys (potential + heuristic) in a grid updated
    where potentials change instead of adding the two over the open list every pass. The
    passes and the cells each takes are those of the previous implementation.
    """
    h, w = costs.shape
    wp = w + 2
    n = (h + 2) * wp
    cf = padded_costs(costs)
    cflat = cf.ravel()
    bits = corner_cut_bits(cf).ravel()
    # the candidates' rows: the 4 diagonals, then the 4 straight steps. A cell reached twice in a
    # pass keeps the last value written first, and the straight step is usually the cheaper one:
    # written last, it leaves the duplicate loop below fewer rounds (a third fewer on the benchmark)
    off = np.array([dr * wp + dc for dr, dc in DIRECTIONS[4:] + DIRECTIONS[:4]], dtype=np.intp)[:, None]
    d = _workspace(n, "potential", float)
    d.fill(np.inf)
    in_open = _workspace(n, "open", bool)
    stamp = _workspace(n, "stamp", np.int32)
    s = (start[0] + 1) * wp + start[1] + 1
    g = -1
    if goal is not None and costs[goal] < COST_OBS:
        g = (goal[0] + 1) * wp + goal[1] + 1
    heur = None
    if g >= 0 and not use_dijkstra:
        heur = octile_heuristic(h, w, goal)
        key = _workspace(n, "key", float)
        key.fill(np.inf)
    else:
        key = d
    d[s] = 0.0
    if heur is not None:
        key[s] = heur[s]
    open_ = np.array([s], dtype=np.intp)
    in_open[s] = True
    fmin = np.inf
    # Dijkstra: a band of one cheapest step expands only final cells (each cell once). A*'s
    # reduced step costs can be ~0, so no band is exact; a wider one re-expands a few cells but
    # needs far fewer passes (10 steps: fastest on the benchmark maps)
    band = COST_NEUTRAL if heur is None else 10.0 * COST_NEUTRAL
    try:
        while open_.size:
            keys = key.take(open_)
            fmin = keys.min()
            if g >= 0 and d[g] <= fmin:
                break
            take = keys < fmin + band
            sel = open_[take]
            open_ = open_[~take]
            in_open[sel] = False
            nbr = off + sel                   # (8, m): each cell's neighbours, diagonals first
            cand = cflat.take(nbr)            # cost of the cell entered
            cand[:4] *= SQRT2
            b = bits.take(sel)                # diagonals past an obstacle corner: inf
            corner = np.flatnonzero(b)
            if corner.size:
                cand[:4, corner] += CUT_PENALTY.take(b.take(corner), axis=1)
            cand += d.take(sel)
            better = np.flatnonzero(cand < d.take(nbr))
            if not better.size:
                continue
            t = nbr.ravel().take(better)
            cv = cand.ravel().take(better)
            d[t] = cv
            tt, cc = t, cv
            while True:              # a cell reached twice in this pass keeps the smaller value
                lost = cc < d.take(tt)
                if not lost.any():
                    break
                tt, cc = tt[lost], cc[lost]
                d[tt] = cc
            if heur is not None:
                key[t] = d.take(t) + heur.take(t)
            new = t[~in_open.take(t)]
            if new.size:             # open each cell once (the last duplicate wins the stamp)
                k = np.arange(new.size)
                stamp[new] = k
                new = new[stamp.take(new) == k]
                in_open[new] = True
                open_ = np.concatenate([open_, new])
        if not open_.size:
            fmin = np.inf
        if heur is None:
            final = d <= fmin
        else:
            # potential + heuristic <= fmin; the slack absorbs the heuristic's rounding (octile in
            # floats may exceed the true remaining cost by an ulp along the optimal path itself)
            final = key <= fmin + 1e-9 * abs(fmin)
        pot = np.where(final, d, np.inf).reshape(h + 2, wp)[1:-1, 1:-1]
    except BaseException:
        in_open.fill(False)                      # the workspace's flags all False again
        raise
    in_open[open_] = False
    return pot, cf


def extract_path(pot: np.ndarray, cf: np.ndarray, start: Tuple[int, int],
                 goal: Tuple[int, int]) -> np.ndarray:
    """(N, 2) cells (row, col) from start to goal: back from the goal, each step goes to the first
    neighbour (DIRECTIONS order) whose potential plus the step weight equals the cell's potential
    (the predecessor of a Dijkstra search; any such chain is an optimal path). ``cf`` is the
    padded cost grid :func:`search` returns."""
    h, w = pot.shape
    r, c = goal
    if not np.isfinite(pot[r, c]):
        return np.zeros((0, 2), dtype=np.int64)
    chain = [(r, c)]
    while (r, c) != tuple(start):
        here = pot[r, c]
        enter = cf[r + 1, c + 1]                # the cost of entering (r, c), padded indices
        for k, (dr, dc) in enumerate(DIRECTIONS):
            pr, pc = r - dr, c - dc             # the neighbour a step in direction k leads from
            if not (0 <= pr < h and 0 <= pc < w):
                continue
            # a diagonal step may not cut a corner: both cells beside it passable
            if k >= 4 and (math.isinf(cf[pr + 1 + dr, pc + 1]) or math.isinf(cf[pr + 1, pc + 1 + dc])):
                continue
            if pot[pr, pc] + enter * STEP[k] == here:
                r, c = pr, pc
                break
        else:
            return np.zeros((0, 2), dtype=np.int64)
        chain.append((r, c))
    return np.asarray(chain[::-1], dtype=np.int64)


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
            # clipped to the grid: a robot within k cells of the map's edge (mgrid does not clip)
            rs = slice(max(r0 - k, 0), min(r0 + k + 1, costs.shape[0]))
            cs = slice(max(c0 - k, 0), min(c0 + k + 1, costs.shape[1]))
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
        pot, padded = search(costs, start, exact_goal if tol <= 0 else None, self.config.use_dijkstra)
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
        cells = extract_path(pot, padded, start, goal_cell)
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
