"""Reader for old-format CARMEN logs (the Radish "corrected" logs; line format: docs/slam.md).

``FLASER n r1 … rn x y theta odom_x odom_y odom_theta ipc_timestamp hostname logger_timestamp``:
a front laser of n beams spread evenly over 180° (−90° … +90°, counter-clockwise, both ends
included), ranges in metres, with the robot pose and odometry pose at the scan. Other message
types (ODOM, PARAM, NEFF, comments) are skipped. ``.gz`` files are read transparently.
"""
from __future__ import annotations

import gzip
from dataclasses import dataclass
from typing import List

import numpy as np


@dataclass
class CarmenLaser:
    stamp: float            # ipc_timestamp [s]
    ranges: np.ndarray      # (n,) [m]
    pose: np.ndarray        # (3,) x, y, theta of the robot at the scan (reference in corrected logs)
    odom: np.ndarray        # (3,) odometry pose field

    @property
    def angles(self) -> np.ndarray:
        return front_laser_angles(len(self.ranges))


def front_laser_angles(count: int) -> np.ndarray:
    """Beam angles [rad] of a CARMEN front laser: ``count`` beams evenly over −π/2 … +π/2."""
    if count == 1:
        return np.zeros(1)
    return np.linspace(-np.pi / 2, np.pi / 2, count)


class CarmenFormatError(ValueError):
    pass


def parse_flaser(line: str, lineno: int = 0) -> CarmenLaser:
    fields = line.split()
    try:
        n = int(fields[1])
        values = [float(v) for v in fields[2:2 + n + 6]]
        stamp = float(fields[2 + n + 6])
    except (IndexError, ValueError) as err:
        raise CarmenFormatError(f"line {lineno}: malformed FLASER message ({err})") from None
    if len(values) != n + 6 or n < 0:
        raise CarmenFormatError(f"line {lineno}: FLASER with {n} beams is truncated")
    return CarmenLaser(stamp, np.array(values[:n]), np.array(values[n:n + 3]), np.array(values[n + 3:n + 6]))


def read_carmen(path: str) -> List[CarmenLaser]:
    """All FLASER messages of a log, in file order."""
    opener = gzip.open if path.endswith(".gz") else open
    lasers = []
    with opener(path, "rt") as log:
        for lineno, line in enumerate(log, 1):
            if line.startswith("FLASER "):
                lasers.append(parse_flaser(line, lineno))
    return lasers
