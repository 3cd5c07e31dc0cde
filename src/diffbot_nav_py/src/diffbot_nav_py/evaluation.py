"""Measures of how good a map or a trajectory is, against ground truth (no ROS).

Used by the SLAM/AMCL tests, the thesis experiments' report and the benchmarks, so that every
figure is computed the same way.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np
from scipy import ndimage

from .grid import GridInfo


@dataclass(frozen=True)
class MapScore:
    precision: float   # share of the map's occupied cells within `tolerance` of a true occupied cell
    recall: float      # share of the true occupied cells within `tolerance` of a map occupied cell
    map_cells: int     # occupied cells in the map
    truth_cells: int   # occupied cells in the ground truth (inside the compared area)


def resample_occupied(occupied: np.ndarray, info: GridInfo, target: GridInfo) -> np.ndarray:
    """Bool grid on ``target`` that is true where a cell centre falls in an occupied cell of ``occupied``."""
    cols, rows = np.meshgrid(np.arange(target.width), np.arange(target.height))
    x, y = target.cell_to_world(cols, rows)
    c, r = info.world_to_cell(x, y)
    ok = info.in_bounds(c, r)
    out = np.zeros(target.shape, dtype=bool)
    out[ok] = occupied[r[ok], c[ok]]
    return out


def map_precision_recall(map_occupied: np.ndarray, map_info: GridInfo, truth_occupied: np.ndarray,
                         truth_info: GridInfo, tolerance_cells: float = 2.0,
                         observed: np.ndarray | None = None) -> MapScore:
    """Occupied-cell precision and recall within ``tolerance_cells`` (of the map's resolution).

    The truth is resampled onto the map's grid (both must be in the same frame). ``observed``
    (bool on the map's grid, e.g. the cells the map knows: not unknown) limits recall to the
    true walls the robot could have seen; without it every true wall in the map's area counts.
    """
    truth = resample_occupied(truth_occupied, truth_info, map_info)
    if observed is not None:
        # a true wall counts when a known map cell lies within the tolerance of it
        near_known = ndimage.distance_transform_edt(~observed) <= tolerance_cells
        truth = truth & near_known
    dist_to_truth = ndimage.distance_transform_edt(~truth) if truth.any() else np.full(truth.shape, np.inf)
    dist_to_map = ndimage.distance_transform_edt(~map_occupied) if map_occupied.any() \
        else np.full(truth.shape, np.inf)
    n_map, n_truth = int(map_occupied.sum()), int(truth.sum())
    precision = float((dist_to_truth[map_occupied] <= tolerance_cells).mean()) if n_map else 0.0
    recall = float((dist_to_map[truth] <= tolerance_cells).mean()) if n_truth else 0.0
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
    out[:, 2] = (np.interp(query, times, yaw) + np.pi) % (2 * np.pi) - np.pi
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
    yaw = np.abs((est[:, 2] - ref[:, 2] + np.pi) % (2 * np.pi) - np.pi)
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
