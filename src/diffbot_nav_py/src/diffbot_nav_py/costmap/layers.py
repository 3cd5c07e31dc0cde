"""costmap_2d's layers (no ROS): the static layer here, the obstacle layer in :mod:`.obstacle`
and the inflation layer in :mod:`.inflation` (all importable from this module).

Each layer has a frozen config dataclass holding upstream's parameter names and runtime defaults
and an ``update_costs(master, ...)`` that writes into the master :class:`Costmap2D` in place.
Layers work on whole grids with numpy: no per-cell Python loops.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from ..grid import GridInfo
from .costmap2d import FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D, update_with_max
from .inflation import InflationLayer, InflationLayerConfig, inflation_cost
from .obstacle import (Observation, ObservationBuffer, ObservationSourceConfig, ObstacleLayer,
                       ObstacleLayerConfig, beam_reach, in_fan, scan_fan, scan_points)

__all__ = ["StaticLayer", "StaticLayerConfig", "update_with_max", "InflationLayer",
           "InflationLayerConfig", "inflation_cost", "Observation", "ObservationBuffer",
           "ObservationSourceConfig", "ObstacleLayer", "ObstacleLayerConfig", "beam_reach", "in_fan",
           "scan_fan", "scan_points"]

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
