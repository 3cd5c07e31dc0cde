"""Laser scans as the SLAM core sees them: beam angles and origin in the robot base frame.

Beam directions are rotated into the base frame through the laser's full 3-D orientation and
projected on the ground plane, so a laser mounted rotated, upside down (roll π: the angles run
the other way) or with any beam count and field of view needs no special case. Ranges follow
upstream gmapping: non-finite, zero, below range_min or beyond maxRange are ignored; readings in
(maxUrange, maxRange] only clear free space up to maxUrange (no endpoint is marked).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from diffbot_base.geometry import quaternion_is_valid, quaternion_to_matrix


@dataclass(frozen=True)
class LaserGeometry:
    """A laser's placement on the robot: origin (x, y) [m] and beam angles [rad] in the base frame."""

    x: float
    y: float
    angles: np.ndarray = field(repr=False)
    tilt: float = 0.0          # angle [rad] between the scan plane's normal and the vertical
    upside_down: bool = False  # the scan plane's normal points down


def laser_geometry(translation, quaternion, angle_min: float, angle_increment: float,
                   count: int) -> LaserGeometry:
    """Geometry of a scan of ``count`` beams from base→laser (translation xyz, quaternion xyzw)."""
    if count < 0:
        raise ValueError("negative beam count")
    if not quaternion_is_valid(*quaternion):
        raise ValueError(f"invalid quaternion {[float(v) for v in quaternion]}")
    rot = quaternion_to_matrix(*quaternion)
    a = angle_min + angle_increment * np.arange(count)
    local = np.stack([np.cos(a), np.sin(a), np.zeros(count)])
    in_base = rot @ local
    angles = np.arctan2(in_base[1], in_base[0])
    normal_z = float(rot[2, 2])
    tilt = float(np.arccos(min(1.0, abs(normal_z))))
    return LaserGeometry(float(translation[0]), float(translation[1]), angles, tilt, normal_z < 0)


@dataclass(frozen=True)
class Scan:
    """One scan in the base frame: beam angles [rad], ranges [m] (raw), laser origin, stamp [s]."""

    angles: np.ndarray
    ranges: np.ndarray
    laser_x: float = 0.0
    laser_y: float = 0.0
    stamp: float = 0.0

    @staticmethod
    def from_geometry(geometry: LaserGeometry, ranges, stamp: float = 0.0) -> "Scan":
        ranges = np.asarray(ranges, dtype=float)
        if ranges.shape != geometry.angles.shape:
            raise ValueError(f"{ranges.size} ranges for {geometry.angles.size} beam angles")
        return Scan(geometry.angles, ranges, geometry.x, geometry.y, stamp)


@dataclass(frozen=True)
class PreparedScan:
    """Per-beam end points in the base frame, split into hits (marked) and clear-only beams."""

    laser_x: float
    laser_y: float
    points: np.ndarray    # (B, 2) end points of all usable beams [m], base frame
    hit: np.ndarray       # (B,) bool: the end point is an obstacle (range <= maxUrange)
    stamp: float = 0.0

    @property
    def hit_points(self) -> np.ndarray:
        return self.points[self.hit]


def prepare_scan(scan: Scan, range_min: float, max_range: float, max_urange: float) -> PreparedScan:
    """Apply gmapping's range rules (see the module docstring) and compute the end points."""
    r = np.asarray(scan.ranges, dtype=float)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r > 0) & (r >= range_min) & (r <= max_range)
    r = np.where(valid, r, 0.0)
    hit = valid & (r <= max_urange)
    r_used = np.minimum(r[valid], max_urange)
    a = scan.angles[valid]
    points = np.stack([scan.laser_x + r_used * np.cos(a), scan.laser_y + r_used * np.sin(a)], axis=1)
    return PreparedScan(scan.laser_x, scan.laser_y, points, hit[valid], scan.stamp)
