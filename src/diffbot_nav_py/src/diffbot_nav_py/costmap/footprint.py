"""Robot footprints as costmap_2d handles them: parsing, padding, radii, placing, rasterising.

No ROS. A footprint is an (N, 2) float array of polygon vertices [m] in the robot frame
(x forward, y left).
"""
from __future__ import annotations

import math
from typing import Any, Tuple

import numpy as np
import yaml

from ..grid import GridInfo


def parse_footprint(value: Any) -> np.ndarray:
    """Footprint from a list of [x, y] pairs or the string form "[[x, y], ...]".

    Raises ``ValueError`` naming what is wrong (fewer than 3 points, a point that is not a pair of
    numbers). An empty list or string gives an empty (0, 2) array (= use robot_radius).
    """
    if isinstance(value, str):
        text = value.strip()
        if not text or text == "[]":
            return np.zeros((0, 2))
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as err:
            raise ValueError(f"footprint string {text!r} is not a list of [x, y] points: {err}")
    if value is None:
        return np.zeros((0, 2))
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"footprint must be a list of [x, y] points, got {value!r}")
    if len(value) == 0:
        return np.zeros((0, 2))
    points = []
    for point in value:
        if (not isinstance(point, (list, tuple)) or len(point) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in point)):
            raise ValueError(f"footprint point {point!r} is not a pair of numbers [x, y]")
        points.append((float(point[0]), float(point[1])))
    if len(points) < 3:
        raise ValueError(f"footprint needs at least 3 points, got {len(points)}")
    fp = np.asarray(points)
    if not np.all(np.isfinite(fp)):
        raise ValueError("footprint points must be finite")
    return fp


def footprint_from_radius(radius: float, points: int = 16) -> np.ndarray:
    """The 16-gon costmap_2d makes from ``robot_radius``."""
    angles = np.arange(points) * 2.0 * math.pi / points
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])


def pad_footprint(footprint: np.ndarray, padding: float) -> np.ndarray:
    """Move every vertex ``padding`` [m] outward along x and y (costmap_2d padFootprint)."""
    fp = np.asarray(footprint, dtype=float)
    return fp + padding * np.sign(fp)


def footprint_radii(footprint: np.ndarray) -> Tuple[float, float]:
    """(inscribed, circumscribed) radius [m]: nearest edge and farthest vertex from the origin."""
    fp = np.asarray(footprint, dtype=float)
    circumscribed = float(np.max(np.hypot(fp[:, 0], fp[:, 1])))
    a, b = fp, np.roll(fp, -1, axis=0)
    ab = b - a
    t = np.clip(-(a * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-300), 0.0, 1.0)
    closest = a + t[:, None] * ab
    inscribed = float(np.min(np.hypot(closest[:, 0], closest[:, 1])))
    return inscribed, circumscribed


def place(footprint: np.ndarray, x, y, yaw) -> np.ndarray:
    """Footprint vertices in the world for pose(s) (x, y, yaw): shape (..., N, 2)."""
    fp = np.asarray(footprint, dtype=float)
    x, y, yaw = (np.asarray(v, dtype=float)[..., None] for v in (x, y, yaw))
    c, s = np.cos(yaw), np.sin(yaw)
    wx = x + c * fp[:, 0] - s * fp[:, 1]
    wy = y + s * fp[:, 0] + c * fp[:, 1]
    return np.stack([wx, wy], axis=-1)


def outline_points(footprint: np.ndarray, spacing: float) -> np.ndarray:
    """Points along the closed polygon outline, at most ``spacing`` apart (robot frame, (M, 2))."""
    fp = np.asarray(footprint, dtype=float)
    out = []
    for a, b in zip(fp, np.roll(fp, -1, axis=0)):
        n = max(1, int(math.ceil(np.hypot(*(b - a)) / spacing)))
        t = np.arange(n)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


def penetration(points, footprint, x, y, yaw) -> np.ndarray:
    """How deep [m] world points (N, 2) lie inside the footprint placed at each pose (x, y, yaw:
    arrays of one shape P): shape P + (N,), the distance to the nearest edge inside, minus it
    outside."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    fp = np.asarray(footprint, dtype=float)
    x, y, yaw = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, yaw)))
    shape = x.shape
    x, y, yaw = x.reshape(-1, 1), y.reshape(-1, 1), yaw.reshape(-1, 1)
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = pts[None, :, 0] - x, pts[None, :, 1] - y
    px, py = c * dx + s * dy, -s * dx + c * dy           # (poses, points) in the robot frame
    dist = np.full(px.shape, np.inf)
    for (ax, ay), (bx, by) in zip(fp, np.roll(fp, -1, axis=0)):
        ex, ey = bx - ax, by - ay
        t = np.clip(((px - ax) * ex + (py - ay) * ey) / max(ex * ex + ey * ey, 1e-300), 0.0, 1.0)
        dist = np.minimum(dist, np.hypot(px - ax - t * ex, py - ay - t * ey))
    inside = points_in_polygon(px, py, fp)
    return np.where(inside, dist, -dist).reshape(shape + (len(pts),))


def points_in_polygon(px: np.ndarray, py: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test: True where (px, py) lies inside the polygon (vectorised over points)."""
    px, py = np.asarray(px, float), np.asarray(py, float)
    inside = np.zeros(np.broadcast(px, py).shape, dtype=bool)
    poly = np.asarray(polygon, float)
    for (x1, y1), (x2, y2) in zip(poly, np.roll(poly, -1, axis=0)):   # loop over the few edges
        crosses = (y1 > py) != (y2 > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (px < xint)
    return inside


def polygon_cells(info: GridInfo, polygon: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Cells (cols, rows) covered by a world polygon: cell centres inside it plus its outline cells."""
    poly = np.asarray(polygon, dtype=float)
    c0, r0 = info.world_to_cell(poly[:, 0].min(), poly[:, 1].min())
    c1, r1 = info.world_to_cell(poly[:, 0].max(), poly[:, 1].max())
    c0, r0 = max(int(c0), 0), max(int(r0), 0)
    c1, r1 = min(int(c1), info.width - 1), min(int(r1), info.height - 1)
    if c1 < c0 or r1 < r0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy()
    cols, rows = np.meshgrid(np.arange(c0, c1 + 1), np.arange(r0, r1 + 1))
    cx, cy = info.cell_to_world(cols, rows)
    inside = points_in_polygon(cx, cy, poly)
    edge = outline_points(poly, 0.5 * info.resolution)
    ec, er = info.world_to_cell(edge[:, 0], edge[:, 1])
    ok = info.in_bounds(ec, er)
    cols = np.concatenate([cols[inside], ec[ok]])
    rows = np.concatenate([rows[inside], er[ok]])
    return cols, rows
