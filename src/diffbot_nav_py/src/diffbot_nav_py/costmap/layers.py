"""costmap_2d's static, obstacle and inflation layers (no ROS).

Each layer has a frozen config dataclass holding upstream's parameter names and runtime defaults
and an ``update_costs(master, ...)`` that writes into the master :class:`Costmap2D` in place.
Layers work on whole grids with numpy: no per-cell Python loops.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.params import check_ranges, ranged

from .. import grid
from ..grid import GridInfo
from .costmap2d import (FREE_SPACE, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION,
                        Costmap2D, shift_grid)
from .footprint import polygon_cells

# --------------------------------------------------------------------------------------------
# static layer


@dataclass(frozen=True)
class StaticLayerConfig:
    enabled: bool = True
    map_topic: str = "map"                 # OccupancyGrid topic
    first_map_only: bool = False           # ignore maps after the first
    subscribe_to_updates: bool = False     # also subscribe <map_topic>_updates
    track_unknown_space: bool = True       # unknown map cells -> 255 (else 0)
    use_maximum: bool = False              # max() into the master instead of overwriting
    lethal_cost_threshold: int = 100       # map value >= this -> 254
    unknown_cost_value: int = -1           # map value meaning unknown
    trinary_costmap: bool = True           # free/lethal/unknown only (else scaled values)


class StaticLayer:
    """The map as costs: unknown -> 255 (or 0), >= lethal_cost_threshold -> 254, else 0 (or scaled)."""

    kind = "static"

    def __init__(self, name: str, config: StaticLayerConfig = StaticLayerConfig()) -> None:
        self.name = name
        self.config = config
        self.costs: Optional[np.ndarray] = None
        self.info: Optional[GridInfo] = None

    @property
    def has_map(self) -> bool:
        return self.costs is not None

    def interpret(self, values: np.ndarray) -> np.ndarray:
        """uint8 costs of OccupancyGrid values (int8 / int array) as upstream's interpretValue."""
        c = self.config
        v = np.asarray(values).astype(np.int32)
        if c.trinary_costmap:
            out = np.where(v >= c.lethal_cost_threshold, LETHAL_OBSTACLE, FREE_SPACE)
        else:
            scaled = np.clip(v.astype(float) / c.lethal_cost_threshold, 0.0, 1.0) * LETHAL_OBSTACLE
            out = np.where(v >= c.lethal_cost_threshold, LETHAL_OBSTACLE, scaled.astype(np.int32))
        unknown_value = NO_INFORMATION if c.track_unknown_space else FREE_SPACE
        out = np.where(v == c.unknown_cost_value, unknown_value, out)
        return out.astype(np.uint8)

    def set_map(self, data: np.ndarray, info: GridInfo) -> None:
        """Take a new map (int8 OccupancyGrid values shaped ``info.shape``)."""
        if self.costs is not None and self.config.first_map_only:
            return
        self.costs = self.interpret(data)
        self.info = info

    def update_patch(self, data: np.ndarray, x: int, y: int) -> None:
        """Apply a map_msgs/OccupancyGridUpdate patch (values shaped (h, w) at cell x, y)."""
        if self.costs is None:
            return
        h, w = data.shape
        self.costs[y:y + h, x:x + w] = self.interpret(data)[:self.costs.shape[0] - y,
                                                            :self.costs.shape[1] - x]

    def reset(self) -> None:
        """Static data is not cleared by resets (upstream re-reads the same map)."""

    def update_costs(self, master: Costmap2D, **_) -> None:
        if not self.config.enabled or self.costs is None:
            return
        m = master.info
        if m == self.info:
            layer = self.costs
        else:  # rolling window or different grid: sample the map under each master cell centre
            cx, cy = m.cell_to_world(np.arange(m.width), np.arange(m.height))
            cols, rows = self.info.world_to_cell(cx, cy)
            ok_c = (cols >= 0) & (cols < self.info.width)
            ok_r = (rows >= 0) & (rows < self.info.height)
            layer = self.costs[np.clip(rows, 0, self.info.height - 1)[:, None],
                               np.clip(cols, 0, self.info.width - 1)[None, :]]
            inside = ok_r[:, None] & ok_c[None, :]
            layer = np.where(inside, layer, NO_INFORMATION).astype(np.uint8)
            if not self.config.use_maximum:  # outside the map nothing is written
                master.data[inside] = layer[inside]
                return
        if self.config.use_maximum:
            update_with_max(master.data, layer)
        else:
            master.data[...] = layer


def update_with_max(master: np.ndarray, layer: np.ndarray) -> None:
    """costmap_2d updateWithMax: skip unknown layer cells; unknown master cells take the layer."""
    known = layer != NO_INFORMATION
    take = known & ((master == NO_INFORMATION) | (layer > master))
    master[take] = layer[take]


# --------------------------------------------------------------------------------------------
# obstacle layer


@dataclass(frozen=True)
class ObservationSourceConfig:
    name: str
    topic: str = ""                        # default: the source name
    sensor_frame: str = ""                 # default: the message's frame
    observation_persistence: float = 0.0   # s an observation is kept (0: only the latest)
    expected_update_rate: float = 0.0      # s between messages before the source is stale (0: off)
    data_type: str = ranged("PointCloud", choices=("PointCloud", "PointCloud2", "LaserScan"))
    min_obstacle_height: float = 0.0       # m, in the global frame
    max_obstacle_height: float = 2.0       # m
    inf_is_valid: bool = False             # +Inf ranges clear (LaserScan)
    marking: bool = True
    clearing: bool = False
    obstacle_range: float = 2.5            # m: points farther are not marked
    raytrace_range: float = 3.0            # m: rays are cut here

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.topic:
            object.__setattr__(self, "topic", self.name)


@dataclass(frozen=True)
class ObstacleLayerConfig:
    enabled: bool = True
    footprint_clearing_enabled: bool = True
    max_obstacle_height: float = 2.0       # m
    combination_method: int = ranged(1, choices=(0, 1, 99))  # 0 overwrite, 1 maximum, 99 nothing
    track_unknown_space: bool = False      # unobserved cells stay 255
    observation_sources: str = ""          # space-separated source names
    obstacle_range: float = 2.5            # m, default for the sources
    raytrace_range: float = 3.0            # m, default for the sources
    sources: Tuple[ObservationSourceConfig, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass
class Observation:
    """Points seen by one sensor message, in the costmap's global frame.

    ``points`` (N, 3) [m] are the returns (already filtered to the source's height limits by
    :meth:`ObstacleLayer.add_observation`); ``origin`` (3,) is the sensor position.
    """

    origin: np.ndarray
    points: np.ndarray
    stamp: float
    obstacle_range: float
    raytrace_range: float


class ObservationBuffer:
    """The observations of one source kept for observation_persistence seconds (0: the latest)."""

    def __init__(self, config: ObservationSourceConfig) -> None:
        self.config = config
        self.observations: List[Observation] = []
        self.last_updated: Optional[float] = None

    def add(self, obs: Observation, now: float) -> None:
        if self.config.observation_persistence <= 0.0:
            self.observations = [obs]
        else:
            self.observations.append(obs)
        self.last_updated = now
        self.purge(now)

    def purge(self, now: float) -> None:
        if self.config.observation_persistence > 0.0 and self.observations:
            keep = [o for o in self.observations[:-1]
                    if now - o.stamp <= self.config.observation_persistence]
            self.observations = keep + [self.observations[-1]]

    def is_current(self, now: float) -> bool:
        if self.config.expected_update_rate == 0.0:
            return True
        if self.last_updated is None:
            return False
        return now - self.last_updated <= self.config.expected_update_rate


def scan_points(ranges: Sequence[float], angle_min: float, angle_increment: float,
                range_min: float, range_max: float, inf_is_valid: bool) -> np.ndarray:
    """(N, 2) points [m] in the sensor frame of a LaserScan, as laser_geometry projects them.

    NaN is dropped (REP 117: an error, it never clears); with ``inf_is_valid`` +Inf becomes
    range_max - 1e-4 so that it clears; readings outside [range_min, range_max) are dropped.
    """
    r = np.asarray(ranges, dtype=float)
    angles = angle_min + angle_increment * np.arange(r.size)
    if inf_is_valid:
        r = np.where(np.isposinf(r), range_max - 1e-4, r)
    ok = np.isfinite(r) & (r >= range_min) & (r < range_max)
    return np.column_stack([r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])])


class ObstacleLayer:
    """Marks sensor returns as lethal and clears the cells the rays crossed."""

    kind = "obstacle"

    def __init__(self, name: str, config: ObstacleLayerConfig = ObstacleLayerConfig()) -> None:
        self.name = name
        self.config = config
        self.buffers: Dict[str, ObservationBuffer] = {s.name: ObservationBuffer(s) for s in config.sources}
        self.grid: Optional[np.ndarray] = None
        # beyond upstream: the cells this layer has observed (cleared, marked or under the
        # footprint), whatever track_unknown_space says; the local planner's seen floor
        self.seen: Optional[np.ndarray] = None
        self.info: Optional[GridInfo] = None
        self.warnings: List[str] = []      # for the node to log (throttled)

    @property
    def default_value(self) -> int:
        return NO_INFORMATION if self.config.track_unknown_space else FREE_SPACE

    def add_observation(self, source: str, origin, points, stamp: float, now: float) -> None:
        """Buffer points (N, 3) [m, global frame] seen from ``origin`` (x, y, z) by ``source``."""
        buf = self.buffers[source]
        s = buf.config
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        pts = pts[np.isfinite(pts).all(1)]
        pts = pts[(pts[:, 2] >= s.min_obstacle_height) & (pts[:, 2] <= s.max_obstacle_height)]
        buf.add(Observation(np.asarray(origin, dtype=float), pts, stamp, s.obstacle_range,
                            s.raytrace_range), now)

    def is_current(self, now: float) -> bool:
        return all(b.is_current(now) for b in self.buffers.values())

    def _match(self, master: Costmap2D) -> None:
        if self.grid is None or self.info is None:
            self.info = master.info
            self.grid = np.full(master.info.shape, self.default_value, dtype=np.uint8)
            return
        if self.info == master.info:
            return
        old, new = self.info, master.info
        if (old.resolution == new.resolution and old.shape == new.shape):
            cell_ox = int(round((new.origin_x - old.origin_x) / new.resolution))
            cell_oy = int(round((new.origin_y - old.origin_y) / new.resolution))
            self.grid = shift_grid(self.grid, cell_ox, cell_oy, self.default_value)
            if self.seen is not None:
                self.seen = shift_grid(self.seen, cell_ox, cell_oy, False)
        else:
            self.grid = np.full(new.shape, self.default_value, dtype=np.uint8)
            self.seen = None
        self.info = new

    def reset(self) -> None:
        if self.grid is not None:
            self.grid.fill(self.default_value)
            self.seen = None
        for b in self.buffers.values():
            b.observations = []

    def clear_outside(self, mask_keep: np.ndarray) -> None:
        """Set every cell outside ``mask_keep`` to NO_INFORMATION (clear_costmap_recovery).

        ``seen`` is kept: the recovery forgets obstacles that may have gone, not the floor."""
        if self.grid is not None and self.grid.shape == mask_keep.shape:
            self.grid[~mask_keep] = NO_INFORMATION

    def _see(self, rows: np.ndarray, cols: np.ndarray) -> None:
        """Mark cells observed (``seen`` is made on the first observation)."""
        if self.seen is None:
            self.seen = np.zeros(self.grid.shape, dtype=bool)
        self.seen[rows, cols] = True

    def raytrace(self, info: GridInfo, obs: Observation) -> None:
        """Clear the cells crossed by the rays from the sensor to each point (end cell kept)."""
        ox, oy = float(obs.origin[0]), float(obs.origin[1])
        oc, orow = info.world_to_cell(ox, oy)
        if not info.in_bounds(oc, orow):
            self.warnings.append(f"{self.name}: sensor origin ({ox:.2f}, {oy:.2f}) is outside the "
                                 "costmap; not clearing with it")
            return
        if obs.points.size == 0:
            return
        dx, dy = obs.points[:, 0] - ox, obs.points[:, 1] - oy
        d = np.hypot(dx, dy)
        scale = np.where(d > obs.raytrace_range, obs.raytrace_range / np.maximum(d, 1e-12), 1.0)
        # clip the rays to the map: upstream shortens them to the last cell inside
        x1, y1 = ox + dx * scale, oy + dy * scale
        eps = 1e-6 * info.resolution
        x1 = np.clip(x1, info.origin_x + eps, info.origin_x + info.size_x - eps)
        y1 = np.clip(y1, info.origin_y + eps, info.origin_y + info.size_y - eps)
        cols, rows, _ = grid.trace_rays(info, ox, oy, x1, y1)
        self.grid[rows, cols] = FREE_SPACE
        self._see(rows, cols)

    def mark(self, info: GridInfo, obs: Observation) -> None:
        if obs.points.size == 0:
            return
        d2 = (obs.points[:, 0] - obs.origin[0]) ** 2 + (obs.points[:, 1] - obs.origin[1]) ** 2
        pts = obs.points[(d2 < obs.obstacle_range ** 2)
                         & (obs.points[:, 2] <= self.config.max_obstacle_height)]
        cols, rows = info.world_to_cell(pts[:, 0], pts[:, 1])
        ok = info.in_bounds(cols, rows)
        self.grid[rows[ok], cols[ok]] = LETHAL_OBSTACLE
        self._see(rows[ok], cols[ok])

    def update_costs(self, master: Costmap2D, now: float = 0.0, footprint_world=None, **_) -> None:
        self._match(master)
        if not self.config.enabled:
            return
        info = master.info
        for buf in self.buffers.values():
            buf.purge(now)
        for buf in self.buffers.values():       # clearing first, then marking, as upstream
            if buf.config.clearing:
                for obs in buf.observations:
                    self.raytrace(info, obs)
        for buf in self.buffers.values():
            if buf.config.marking:
                for obs in buf.observations:
                    self.mark(info, obs)
        if self.config.footprint_clearing_enabled and footprint_world is not None:
            cols, rows = polygon_cells(info, footprint_world)
            self.grid[rows, cols] = FREE_SPACE
            self._see(rows, cols)
        method = self.config.combination_method
        if method == 1:
            update_with_max(master.data, self.grid)
        elif method == 0:
            known = self.grid != NO_INFORMATION
            master.data[known] = self.grid[known]


# --------------------------------------------------------------------------------------------
# inflation layer


@dataclass(frozen=True)
class InflationLayerConfig:
    enabled: bool = True
    inflation_radius: float = ranged(0.55, ge=0)     # m
    cost_scaling_factor: float = ranged(10.0, ge=0)  # 1/m
    inflate_unknown: bool = False

    def __post_init__(self) -> None:
        check_ranges(self)


def inflation_cost(distance: np.ndarray, inscribed_radius: float, cost_scaling_factor: float) -> np.ndarray:
    """costmap_2d computeCost for distances [m] to the nearest lethal cell (uint8).

    0 -> 254; <= inscribed -> 253; else floor(252·exp(-factor·(d - inscribed))).
    """
    d = np.asarray(distance, dtype=float)
    factor = np.exp(-cost_scaling_factor * (d - inscribed_radius))
    cost = np.floor((INSCRIBED_INFLATED_OBSTACLE - 1) * factor)
    cost = np.where(d <= inscribed_radius, INSCRIBED_INFLATED_OBSTACLE, cost)
    cost = np.where(d == 0, LETHAL_OBSTACLE, cost)
    return np.clip(cost, 0, 254).astype(np.uint8)


class InflationLayer:
    """Inflates lethal cells with the exponential decay, from a Euclidean distance transform."""

    kind = "inflation"

    def __init__(self, name: str, config: InflationLayerConfig = InflationLayerConfig()) -> None:
        self.name = name
        self.config = config

    def reset(self) -> None:
        pass

    def update_costs(self, master: Costmap2D, inscribed_radius: float = 0.0, **_) -> None:
        c = self.config
        if not c.enabled or master.data.size == 0:
            return
        res = master.resolution
        lethal = master.data == LETHAL_OBSTACLE
        if not lethal.any():
            return
        # upstream inflates every cell within ceil(radius / resolution) cells of a lethal cell
        cell_radius = max(0.0, math.ceil(c.inflation_radius / res)) * res
        dist = grid.distance_field(lethal, res, max_dist=cell_radius + res)
        near = dist <= cell_radius + 1e-9
        cost = np.zeros(master.data.shape, dtype=np.uint8)
        cost[near] = inflation_cost(dist[near], inscribed_radius, c.cost_scaling_factor)
        old = master.data
        unknown = old == NO_INFORMATION
        if c.inflate_unknown:
            take_unknown = unknown & (cost > FREE_SPACE)
        else:
            take_unknown = unknown & (cost >= INSCRIBED_INFLATED_OBSTACLE)
        new = np.maximum(old, cost)
        new[take_unknown] = cost[take_unknown]
        master.data[...] = new
