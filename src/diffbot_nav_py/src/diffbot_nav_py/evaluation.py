"""Measures of how good a map or a trajectory is, against ground truth (no ROS).

Used by the SLAM/AMCL tests, the thesis experiments' report and the benchmarks, so that every
figure is computed the same way.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np
from scipy import ndimage

from diffbot_base.geometry import inverse, transform_points, wrap_angle

from .grid import GridInfo


@dataclass(frozen=True)
class MapScore:
    precision: float   # share of the map's occupied cells within `tolerance` of a true occupied cell
    recall: float      # share of the true occupied cells within `tolerance` of a map occupied cell
    map_cells: int     # occupied cells in the map
    truth_cells: int   # occupied cells in the ground truth (inside the compared area)


def distance_lookup(occupied: np.ndarray, info: GridInfo, x, y) -> np.ndarray:
    """Distance [m] from world points to the nearest occupied cell of a grid (inf off the grid)."""
    if not occupied.any():
        return np.full(np.shape(x), np.inf)
    edt = ndimage.distance_transform_edt(~occupied) * info.resolution
    c, r = info.world_to_cell(x, y)
    ok = info.in_bounds(c, r)
    out = np.full(np.shape(x), np.inf)
    out[ok] = edt[r[ok], c[ok]]
    return out


def map_precision_recall(map_occupied: np.ndarray, map_info: GridInfo, truth_occupied: np.ndarray,
                         truth_info: GridInfo, tolerance_cells: float = 2.0,
                         observed: np.ndarray | None = None,
                         map_in_truth: Tuple[float, float, float] = (0.0, 0.0, 0.0)) -> MapScore:
    """Occupied-cell precision and recall within ``tolerance_cells`` (of the map's resolution).

    ``map_in_truth`` is the pose (x, y, yaw) of the map's frame in the truth's frame (a SLAM map
    starts where the robot started). ``observed`` (bool on the map's grid, e.g. the cells the map
    knows: not unknown) limits recall to the true walls the robot could have seen: a true wall
    counts when a known map cell lies within the tolerance of it. Without it every true wall in
    the map's area counts.
    """
    tol = tolerance_cells * map_info.resolution
    mr, mc = np.nonzero(map_occupied)
    mx, my = map_info.cell_to_world(mc, mr)
    tx_of_map, ty_of_map = transform_points(np.column_stack([mx, my]), map_in_truth).T
    to_truth = distance_lookup(truth_occupied, truth_info, tx_of_map, ty_of_map)
    tr, tc = np.nonzero(truth_occupied)
    tx, ty = truth_info.cell_to_world(tc, tr)
    mx_of_truth, my_of_truth = transform_points(np.column_stack([tx, ty]), inverse(map_in_truth)).T
    c, r = map_info.world_to_cell(mx_of_truth, my_of_truth)
    considered = map_info.in_bounds(c, r)
    if observed is not None:
        near_known = distance_lookup(np.asarray(observed, bool), map_info, mx_of_truth, my_of_truth) <= tol
        considered &= near_known
    to_map = distance_lookup(map_occupied, map_info, mx_of_truth[considered], my_of_truth[considered])
    n_map, n_truth = int(mr.size), int(considered.sum())
    precision = float((to_truth <= tol).mean()) if n_map else 0.0
    recall = float((to_map <= tol).mean()) if n_truth else 0.0
    return MapScore(precision, recall, n_map, n_truth)


def interpolate_poses(times: np.ndarray, poses: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Poses (N, 3) [x, y, yaw] sampled at ``times`` (increasing), interpolated at ``query``;
    yaw is unwrapped first so the interpolation crosses ±pi correctly. Queries outside are clamped."""
    times = np.asarray(times, float)
    poses = np.asarray(poses, float)
    yaw = np.unwrap(poses[:, 2])
    out = np.empty((len(query), 3))
    out[:, 0] = np.interp(query, times, poses[:, 0])
    out[:, 1] = np.interp(query, times, poses[:, 1])
    out[:, 2] = wrap_angle(np.interp(query, times, yaw))
    return out


def trajectory_errors(times: np.ndarray, poses: np.ndarray, truth_times: np.ndarray,
                      truth_poses: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Position error [m] and absolute yaw error [rad] of each estimated pose against the truth
    interpolated at the same time (estimates outside the truth's time span are dropped)."""
    times = np.asarray(times, float)
    inside = (times >= truth_times[0]) & (times <= truth_times[-1])
    est = np.asarray(poses, float)[inside]
    ref = interpolate_poses(truth_times, truth_poses, times[inside])
    pos = np.hypot(est[:, 0] - ref[:, 0], est[:, 1] - ref[:, 1])
    yaw = np.abs(wrap_angle(est[:, 2] - ref[:, 2]))
    return pos, yaw


def rmse(errors: np.ndarray) -> float:
    """Root mean square of an error series (nan when empty)."""
    errors = np.asarray(errors, float)
    return float(np.sqrt(np.mean(errors ** 2))) if errors.size else float("nan")


def path_length(poses: np.ndarray) -> float:
    """Length [m] of the polyline through the (x, y) of the poses."""
    poses = np.asarray(poses, float)
    if len(poses) < 2:
        return 0.0
    return float(np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1])).sum())
