"""base_local_planner's MapGrid: path and goal distance wavefronts over the local costmap (no ROS).

4-connected breadth-first wavefronts from the plan cells (path distance) and from the local goal
(goal distance) that do not enter obstacle cells, run on scipy's csgraph; :func:`densify` puts
the plan on every cell it crosses first.
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order

from ..costmap.costmap2d import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D


class MapGrid:
    """Path / goal distance wavefronts over the local costmap (base_local_planner MapGrid)."""

    def __init__(self, goal_metric: str = "hops") -> None:
        self.shape: Optional[Tuple[int, int]] = None
        self.goal_metric = goal_metric

    _BASE: dict = {}

    @classmethod
    def _edges(cls, blocked: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """(N, 4) neighbour indices (self where off the grid or blocked) of the 4-connected grid."""
        h, w = blocked.shape
        n = h * w
        if blocked.shape not in cls._BASE:
            idx = np.arange(n).reshape(h, w)
            nbs = []
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                r = np.arange(h)[:, None] + dr
                c = np.arange(w)[None, :] + dc
                ok = np.broadcast_to((r >= 0) & (r < h) & (c >= 0) & (c < w), (h, w))
                nb = np.clip(r, 0, h - 1) * w + np.clip(c, 0, w - 1)
                nbs.append(np.where(ok, nb, idx).ravel())
            if len(cls._BASE) > 4:
                cls._BASE.clear()
            base = np.stack(nbs, 1)
            # int32 for the graph, intp to gather with (numpy converts int32 indices each time)
            cls._BASE[blocked.shape] = (base.astype(np.int32), base.astype(np.intp),
                                        np.arange(n, dtype=np.int32)[:, None], idx)
        base, base_intp, self_idx, idx = cls._BASE[blocked.shape]
        return np.where(blocked.ravel()[base_intp], self_idx, base), idx

    @staticmethod
    def hop_distance(nb: np.ndarray, sources: np.ndarray, with_roots: bool = False):
        """Breadth-first hop counts from the nearest source (inf where not reached).

        scipy's C breadth-first search from a virtual node linked to every source gives the BFS
        order and tree. Its queue is FIFO, so the order lists the cells level by level and the
        position of each cell's parent never decreases along it: level L + 1 starts at the first
        position whose parent lies in level L (a binary search per level, no pass over the grid),
        and the hop count of every cell is its level. With ``with_roots``, the source each cell
        descends from is passed down the tree one level (one slice of the order) at a time.
        """
        n = nb.shape[0]
        sources = np.unique(sources).astype(np.int32)
        indices = np.concatenate([nb.ravel(), sources])
        indptr = np.concatenate([np.arange(0, 4 * n + 1, 4), [4 * n + sources.size]]).astype(np.int32)
        g = sp.csr_matrix((np.ones(indices.size), indices, indptr), shape=(n + 1, n + 1))
        order, pred = breadth_first_order(g, n, directed=True, return_predecessors=True)
        m = order.size
        pos = np.empty(n + 1, dtype=np.int64)
        pos[order] = np.arange(m)
        ppos = pos[pred[order[1:]]]             # parent's position, for positions 1..m-1: sorted
        # level k (k = 1: the sources, hop count 0) is positions [starts[k - 1], starts[k])
        starts = [1]
        while starts[-1] < m:
            starts.append(int(ppos.searchsorted(starts[-1])) + 1)
        starts = np.asarray(starts)
        dist = np.full(n + 1, np.inf)
        dist[order[1:]] = np.repeat(np.arange(starts.size - 1, dtype=float), np.diff(starts))
        dist = dist[:n]
        if not with_roots:
            return dist
        rootpos = np.arange(m)                  # per position: the position of its source
        for a, b in zip(starts[1:-1].tolist(), starts[2:].tolist()):
            rootpos[a:b] = rootpos[ppos[a - 1:b - 1]]
        roots = np.arange(n)                    # unreached cells: themselves
        roots[order[1:]] = order[rootpos[1:]]
        return dist, roots

    def compute(self, costmap: Costmap2D, targets: np.ndarray,
                extra_blocked: Optional[np.ndarray] = None,
                arc: Optional[np.ndarray] = None, unblock=None) -> Tuple[np.ndarray, np.ndarray]:
        """(path distance, goal distance) grids [cells] for plan cells ``targets`` (M, 2) (row, col).

        4-connected wavefronts that do not enter obstacle cells (lethal, inscribed, unknown), as
        upstream's MapGrid; obstacle cells get obstacle_costs = cells, cells not reached
        unreachable = cells + 1 (upstream's values); the local goal is the last target.
        """
        data = costmap.data
        h, w = data.shape
        n = h * w
        blocked = (data == LETHAL_OBSTACLE) | (data == INSCRIBED_INFLATED_OBSTACLE) | (data == NO_INFORMATION)
        if extra_blocked is not None:
            blocked = blocked | extra_blocked
        if unblock is not None:       # (rows, cols) under the robot: it stands there, so it can leave
            blocked[unblock[0], unblock[1]] = False
        nb, _ = self._edges(blocked)
        flat = targets[:, 0] * w + targets[:, 1]
        unreached = np.where(blocked.ravel(), float(n), n + 1.0)
        path, roots = self.hop_distance(nb, flat, with_roots=True)
        if self.goal_metric == "plan" and arc is not None:
            # beyond upstream (4-connected hops to the local goal): hops back to the nearest plan
            # cell + the plan's remaining length from there [cells]. Following a curving or diagonal
            # plan is then progress (with hops it may not be, and thesis's pdist_scale 1.0 >
            # gdist_scale 0.8 keeps the robot standing on the plan); it still never crosses obstacles
            remaining = np.full(n, np.inf)
            remaining_per_cell = arc[-1] - arc                       # per target, in cells
            np.minimum.at(remaining, flat, remaining_per_cell)
            goal = path + np.where(np.isfinite(path), remaining[np.minimum(np.maximum(roots, 0), n - 1)], np.inf)
        else:
            goal = self.hop_distance(nb, flat[-1:])
        return (np.where(np.isfinite(path), path, unreached).reshape(h, w),
                np.where(np.isfinite(goal), goal, unreached).reshape(h, w))


def densify(plan_xy: np.ndarray, resolution: float) -> np.ndarray:
    """Insert points so that consecutive plan points are at most one resolution apart."""
    if len(plan_xy) < 2:
        return plan_xy
    seg = np.diff(plan_xy, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / resolution).astype(int))
    first = np.repeat(np.cumsum(n) - n, n)            # index of each segment's first point
    t = (np.arange(first.size) - first) / np.repeat(n, n)   # j / k for j = 0..k-1, as per segment
    base = np.repeat(plan_xy[:-1], n, axis=0)
    step = np.repeat(seg, n, axis=0)
    return np.vstack([base + t[:, None] * step, plan_xy[-1:]])
