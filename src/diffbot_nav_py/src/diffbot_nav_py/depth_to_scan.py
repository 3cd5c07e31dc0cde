"""Depth image -> planar laser scan (the algorithm of upstream ``depthimage_to_laserscan``).

Pure numpy, no ROS. The node ``depthimage_to_laserscan`` converts messages and calls
:func:`depth_to_scan`; offline tools and tests call it on arrays directly.

Geometry (pinhole model, as image_geometry): a pixel (u, v) with depth z [m] along the optical
axis lies at x = (u - cx)·z/fx to the right of the axis. Its bearing in the scan frame (x forward,
y left, z up) is ``-atan2((u - cx)/fx, 1)`` and its range is the horizontal distance
``hypot(x, z)`` (not the raw depth). The scan has one bin per image column:
``angle_max = atan(cx/fx)`` (the ray through column 0), ``angle_min = -atan((width-1-cx)/fx)``
(the last column), ``angle_increment = (angle_max - angle_min)/(width - 1)``; a pixel goes into
the nearest bin, ``round((bearing - angle_min)/angle_increment)`` (upstream truncates, which
shifts pixels by up to one bin where atan is non-linear; the scan angles are those of upstream). The rows used are
``int(cy - scan_height//2) .. + scan_height``; each bin keeps the nearest valid point over them.

Invalid and out-of-range values (REP 117: NaN = no valid reading, +Inf = nothing within range,
-Inf = too close):

- Invalid pixels (16UC1 value 0, 32FC1 NaN) give NaN, as upstream. A Kinect reports 0 both for
  "too far" and for "too close / shadow", so an invalid pixel must never clear an obstacle.
- Finite ranges outside ``[range_min, range_max]`` give NaN, as upstream's code does (its wiki
  says ±Inf, depthimage_to_laserscan#61). With ``use_inf`` (our extra option, default false =
  upstream) they give +Inf beyond ``range_max`` and -Inf below ``range_min`` instead, so that a
  costmap with ``inf_is_valid`` clears along the beams that saw free space up to ``range_max``
  (navigation#808). The bringup launch files set ``use_inf: true``.
- Per bin, a finite in-range value beats ±Inf, which beats NaN; when both -Inf and +Inf occur in
  one bin, -Inf (something too close) wins over +Inf (upstream keeps whichever came last).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from diffbot_base.params import check_ranges, frame_field, param_error, ranged

ENCODINGS = ("16UC1", "32FC1")


class DepthToScanError(ValueError):
    """An image the conversion cannot use (unsupported encoding, scan_height too large, ...)."""


@dataclass(frozen=True)
class DepthToScanConfig:
    """Private parameters of ``depthimage_to_laserscan`` (upstream names and defaults)."""

    scan_height: int = ranged(1, ge=1, le=500)    # image rows used [px]
    scan_time: float = ranged(0.033, ge=0)        # time between scans [s] (copied into the scan)
    range_min: float = ranged(0.45, ge=0)         # [m]
    range_max: float = 10.0                       # [m], > range_min
    output_frame_id: str = frame_field("camera_depth_frame")  # frame of the scan (x forward, z up)
    use_inf: bool = False                         # extra: out-of-range -> ±Inf instead of NaN

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.range_max > self.range_min:
            raise param_error("range_max", "> 'range_min'", self.range_max)


@dataclass(frozen=True)
class ScanGeometry:
    """Angles of the scan made from an image of a given width and intrinsics [rad]."""

    angle_min: float
    angle_max: float
    angle_increment: float
    count: int


def scan_geometry(width: int, fx: float, cx: float) -> ScanGeometry:
    """Scan angles for an image ``width`` px wide with focal length fx and centre cx [px]."""
    if width < 2:
        raise DepthToScanError(f"depth image must be at least 2 px wide, got {width}")
    if not (math.isfinite(fx) and fx > 0 and math.isfinite(cx)):
        raise DepthToScanError(f"camera_info has an invalid focal length fx={fx} or cx={cx}")
    angle_max = math.atan2(cx, fx)
    angle_min = -math.atan2(width - 1 - cx, fx)
    return ScanGeometry(angle_min, angle_max, (angle_max - angle_min) / (width - 1), width)


def depth_to_metres(raw: np.ndarray, encoding: str) -> np.ndarray:
    """Depth image [m] as float64, invalid pixels NaN, from a 16UC1 (mm, 0 invalid) or 32FC1
    (m, non-finite invalid; ±Inf kept) array of shape (height, width)."""
    if encoding == "16UC1":
        depth = raw.astype(np.float64) * 1e-3
        depth[raw == 0] = np.nan
        return depth
    if encoding == "32FC1":
        return raw.astype(np.float64)
    raise DepthToScanError(f"Depth image has unsupported encoding: {encoding!r} "
                           f"(supported: {', '.join(ENCODINGS)})")


def scan_rows(height: int, cy: float, scan_height: int) -> Tuple[int, int]:
    """First and one-past-last image row used for the scan (upstream's offset rule)."""
    half = scan_height // 2
    if half > cy or half > height - cy:
        raise DepthToScanError(f"scan_height ({scan_height} px) is too large for the image "
                               f"height ({height} px) and cy ({cy:.1f})")
    first = int(cy - half)
    first = max(0, min(first, height - scan_height))
    return first, first + scan_height


def depth_to_scan(depth: np.ndarray, fx: float, cx: float, cy: float,
                  config: DepthToScanConfig = DepthToScanConfig()) -> Tuple[ScanGeometry, np.ndarray]:
    """Convert one depth image [m] (float, NaN invalid, shape (height, width)) to scan ranges.

    Returns the scan geometry and float32 ranges [m], one per image column, bin 0 at the
    right-hand edge of the image (angle_min), as upstream.
    """
    depth = np.asarray(depth, dtype=np.float64)
    if depth.ndim != 2:
        raise DepthToScanError(f"depth image must be 2-D, got shape {depth.shape}")
    height, width = depth.shape
    geometry = scan_geometry(width, fx, cx)
    first, last = scan_rows(height, cy, config.scan_height)
    band = depth[first:last]                                   # (rows, width)

    u = np.arange(width, dtype=np.float64)
    slope = (u - cx) / fx                                      # x / z of each column
    bearing = -np.arctan(slope)
    index = np.rint((bearing - geometry.angle_min) / geometry.angle_increment)
    index = np.clip(index.astype(np.int64), 0, width - 1)

    with np.errstate(invalid="ignore"):
        r = band * np.sqrt(1.0 + slope * slope)                # hypot(x, z) for finite depth
        finite = np.isfinite(r)
        in_range = finite & (r >= config.range_min) & (r <= config.range_max)
    nearest = np.where(in_range, r, np.inf).min(axis=0)        # per column
    has_valid = in_range.any(axis=0)
    neg_inf = (band == -np.inf).any(axis=0)
    pos_inf = (band == np.inf).any(axis=0)
    if config.use_inf:
        neg_inf |= (finite & (r < config.range_min)).any(axis=0)
        pos_inf |= (finite & (r > config.range_max)).any(axis=0)
    # scatter columns into bins (nearly one-to-one; several columns may share a bin);
    # per bin: finite in range (rank 0) beats -Inf (1) beats +Inf (2) beats NaN (3)
    ranges = np.full(width, np.nan)
    rank = np.where(has_valid, 0, np.where(neg_inf, 1, np.where(pos_inf, 2, 3)))
    best_rank = np.full(width, 4)
    np.minimum.at(best_rank, index, rank)
    winners = rank == best_rank[index]
    finite_winner = winners & has_valid
    bins_finite = np.full(width, np.inf)
    np.minimum.at(bins_finite, index[finite_winner], nearest[finite_winner])
    ranges[best_rank == 0] = bins_finite[best_rank == 0]
    ranges[best_rank == 1] = -np.inf
    ranges[best_rank == 2] = np.inf
    return geometry, ranges.astype(np.float32)
