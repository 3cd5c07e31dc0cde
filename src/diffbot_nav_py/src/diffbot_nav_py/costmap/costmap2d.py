"""A costmap_2d-like byte grid: values, placement, shifting (rolling window), OccupancyGrid values.

No ROS. The grid is a uint8 numpy array of shape (height, width) indexed [row, col] with row 0
at ``origin_y`` (the layout of :mod:`diffbot_nav_py.grid`). Values are costmap_2d's:
0 free, 1..252 inflated, 253 inscribed, 254 lethal, 255 no information.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np

from ..grid import GridInfo

FREE_SPACE = 0
INSCRIBED_INFLATED_OBSTACLE = 253
LETHAL_OBSTACLE = 254
NO_INFORMATION = 255


def _translation_table() -> np.ndarray:
    """costmap byte -> OccupancyGrid value, as Costmap2DPublisher translates (0..100, -1)."""
    table = np.zeros(256, dtype=np.int8)
    c = np.arange(1, 253)
    table[1:253] = 1 + (97 * (c - 1)) // 251
    table[INSCRIBED_INFLATED_OBSTACLE] = 99
    table[LETHAL_OBSTACLE] = 100
    table[NO_INFORMATION] = -1
    return table


COST_TRANSLATION = _translation_table()


def to_occupancy_values(data: np.ndarray) -> np.ndarray:
    """int8 OccupancyGrid values of a costmap byte grid (0->0, 253->99, 254->100, 255->-1)."""
    return COST_TRANSLATION[np.asarray(data, dtype=np.uint8)]


class Costmap2D:
    """A byte grid placed in the world by a :class:`GridInfo`."""

    def __init__(self, info: GridInfo, default_value: int = FREE_SPACE) -> None:
        self.default_value = int(default_value)
        self.info = info
        self.data = np.full(info.shape, self.default_value, dtype=np.uint8)

    # placement -------------------------------------------------------------------------------
    @property
    def resolution(self) -> float:
        return self.info.resolution

    def resize(self, info: GridInfo) -> None:
        """Take a new placement; every cell becomes the default value."""
        self.info = info
        self.data = np.full(info.shape, self.default_value, dtype=np.uint8)

    def world_to_map(self, x, y) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(col, row, inside) of world point(s); col/row are clipped into the grid where outside."""
        col, row = self.info.world_to_cell(x, y)
        inside = self.info.in_bounds(col, row)
        if self.info.width and self.info.height:
            col = np.minimum(np.maximum(col, 0), self.info.width - 1)   # = np.clip, cheaper
            row = np.minimum(np.maximum(row, 0), self.info.height - 1)
        return col, row, inside

    def cost_at(self, x, y, outside: int = NO_INFORMATION) -> np.ndarray:
        """Cost of the cells under world point(s) (x, y); ``outside`` off the grid."""
        col, row, inside = self.world_to_map(x, y)
        if not (self.info.width and self.info.height):
            return np.full(np.shape(col), outside, dtype=np.uint8)
        return np.where(inside, self.data[row, col], outside).astype(np.uint8)

    def update_origin(self, new_origin_x: float, new_origin_y: float) -> None:
        """Move the grid to a new lower-left corner, keeping the overlapping cells (rolling window).

        As upstream, the shift is a whole number of cells (truncated toward zero) so that cells stay
        aligned; cells that enter the window take the default value.
        """
        res = self.info.resolution
        cell_ox = int((new_origin_x - self.info.origin_x) / res)
        cell_oy = int((new_origin_y - self.info.origin_y) / res)
        if cell_ox == 0 and cell_oy == 0:
            return
        self.data = shift_grid(self.data, cell_ox, cell_oy, self.default_value)
        self.info = GridInfo(res, self.info.width, self.info.height,
                             self.info.origin_x + cell_ox * res, self.info.origin_y + cell_oy * res,
                             self.info.origin_yaw)

    def reset(self, value: int | None = None) -> None:
        """Every cell to ``value`` (default: the default value)."""
        self.data.fill(self.default_value if value is None else int(value))

    def window_mask(self, center_x: float, center_y: float, size_x: float, size_y: float) -> np.ndarray:
        """Bool grid of the cells whose centres lie in the axis-aligned window centred at (x, y)."""
        cols = np.arange(self.info.width)
        rows = np.arange(self.info.height)
        xs, ys = self.info.cell_to_world(cols, rows)
        in_x = np.abs(xs - center_x) <= 0.5 * size_x
        in_y = np.abs(ys - center_y) <= 0.5 * size_y
        return in_y[:, None] & in_x[None, :]


def shift_grid(data: np.ndarray, cell_ox: int, cell_oy: int, fill: int) -> np.ndarray:
    """The grid seen from an origin moved by (cell_ox, cell_oy) cells; new cells are ``fill``."""
    h, w = data.shape
    out = np.full_like(data, fill)
    src_c0, src_r0 = max(cell_ox, 0), max(cell_oy, 0)
    dst_c0, dst_r0 = max(-cell_ox, 0), max(-cell_oy, 0)
    nc, nr = w - abs(cell_ox), h - abs(cell_oy)
    if nc > 0 and nr > 0:
        out[dst_r0:dst_r0 + nr, dst_c0:dst_c0 + nc] = data[src_r0:src_r0 + nr, src_c0:src_c0 + nc]
    return out


def update_with_max(master: np.ndarray, layer: np.ndarray) -> None:
    """costmap_2d updateWithMax: skip unknown layer cells; unknown master cells take the layer."""
    known = layer != NO_INFORMATION
    take = known & ((master == NO_INFORMATION) | (layer > master))
    master[take] = layer[take]
