"""The simulated world: a map_server map of full-height walls plus movable obstacles. No ROS.

Walls are the map's occupied cells (and, with ``unknown_is_wall``, its unknown cells; the area
outside the map is a wall too), ``wall_height`` high. Obstacles are vertical cylinders or
oriented boxes standing on the floor, with a height, placed and removed at run time (the person
stepping into the path in thesis experiment 3). All lengths in metres, angles in radians, in the
world (map) frame.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Dict, Iterable, Optional

import numpy as np

from diffbot_base.params import check_ranges, ranged

from ..grid import GridInfo
from ..mapio import OccupancyMap, load_map

SHAPES = ("cylinder", "box")


@dataclass(frozen=True)
class Obstacle:
    """An obstacle on the floor. ``size_x``/``size_y``: box edges along its own x/y axes, or the
    cylinder's diameter (size_x); ``yaw``: box orientation; ``height`` above the floor."""

    id: str
    shape: str = ranged("cylinder", choices=SHAPES)
    x: float = ranged(0.0, finite=True)
    y: float = ranged(0.0, finite=True)
    yaw: float = ranged(0.0, finite=True)
    size_x: float = ranged(0.4, gt=0, finite=True)
    size_y: float = ranged(0.4, gt=0, finite=True)
    height: float = ranged(1.7, gt=0, finite=True)

    def __post_init__(self) -> None:
        check_ranges(self)
        if self.shape == "cylinder":
            object.__setattr__(self, "size_y", self.size_x)

    @property
    def radius(self) -> float:
        return 0.5 * self.size_x

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where the floor points (x, y) lie inside the obstacle's footprint."""
        dx, dy = np.asarray(x) - self.x, np.asarray(y) - self.y
        if self.shape == "cylinder":
            return dx * dx + dy * dy < self.radius ** 2
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        return (np.abs(lx) < 0.5 * self.size_x) & (np.abs(ly) < 0.5 * self.size_y)


class World:
    """Walls from a grid plus a set of obstacles keyed by id."""

    def __init__(self, walls: np.ndarray, info: GridInfo, wall_height: float = 2.5,
                 obstacles: Iterable[Obstacle] = ()) -> None:
        walls = np.asarray(walls, dtype=bool)
        if walls.shape != info.shape:
            raise ValueError(f"wall grid shape {walls.shape} does not match {info.shape}")
        if not wall_height > 0:
            raise ValueError(f"wall_height must be > 0, got {wall_height!r}")
        self.walls = walls
        self.info = info
        self.wall_height = float(wall_height)
        self.obstacles: Dict[str, Obstacle] = {}
        self.version = 0                      # bumped on every obstacle change
        for obstacle in obstacles:
            self.add(obstacle)

    @classmethod
    def from_map(cls, occupancy_map: OccupancyMap, wall_height: float = 2.5,
                 unknown_is_wall: bool = True) -> "World":
        walls = occupancy_map.occupied | (occupancy_map.unknown if unknown_is_wall else False)
        return cls(walls, occupancy_map.info, wall_height)

    @classmethod
    def load(cls, yaml_path: str, wall_height: float = 2.5, unknown_is_wall: bool = True) -> "World":
        """A world from a map_server yaml (raises mapio.MapLoadError naming the problem)."""
        return cls.from_map(load_map(yaml_path), wall_height, unknown_is_wall)

    # obstacles -------------------------------------------------------------------------------
    def add(self, obstacle: Obstacle) -> None:
        """Place an obstacle, replacing one with the same id (this is how it moves)."""
        self.obstacles[obstacle.id] = obstacle
        self.version += 1

    def remove(self, obstacle_id: str) -> Optional[Obstacle]:
        removed = self.obstacles.pop(obstacle_id, None)
        if removed is not None:
            self.version += 1
        return removed

    def clear(self) -> None:
        if self.obstacles:
            self.obstacles.clear()
            self.version += 1

    def moved(self, obstacle_id: str, **changes) -> Obstacle:
        """The obstacle with some fields changed (it is not placed; call add)."""
        return replace(self.obstacles[obstacle_id], **changes)

    # queries ---------------------------------------------------------------------------------
    def wall_at(self, x, y) -> np.ndarray:
        """True where floor points lie in a wall cell or outside the map."""
        col, row = self.info.world_to_cell(x, y)
        inside = self.info.in_bounds(col, row)
        hit = np.ones(np.shape(col), dtype=bool)
        hit[inside] = self.walls[row[inside], col[inside]]
        return hit

    def obstacle_at(self, x, y) -> Optional[str]:
        """Id of the first obstacle covering any of the floor points, or None."""
        for obstacle in self.obstacles.values():
            if obstacle.contains(x, y).any():
                return obstacle.id
        return None

    def blocked(self, x, y) -> np.ndarray:
        """Bool per floor point: inside a wall or an obstacle."""
        hit = self.wall_at(x, y)
        for obstacle in self.obstacles.values():
            hit |= obstacle.contains(x, y)
        return hit
