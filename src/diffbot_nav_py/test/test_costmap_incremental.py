"""Incremental inflation (re-inflate only round what changed) equals re-inflating the whole grid,
on random sequences of updates, rolling-window moves included."""
import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D, shift_grid
from diffbot_nav_py.costmap.inflation import InflationLayer, InflationLayerConfig, inflate, merge_rects
from diffbot_nav_py.costmap.layered import build_costmap
from diffbot_nav_py.grid import GridInfo

THESIS_FOOTPRINT = [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]


def _random_base(rng, shape):
    base = np.zeros(shape, dtype=np.uint8)
    base[rng.random(shape) < 0.02] = LETHAL_OBSTACLE
    base[rng.random(shape) < 0.05] = NO_INFORMATION
    base[rng.random(shape) < 0.02] = rng.integers(1, 254)
    return base


def _edit(rng, base):
    """A random update: a few small patches of new values, sometimes a big one, sometimes none."""
    h, w = base.shape
    for _ in range(rng.integers(0, 4)):
        size = rng.integers(1, 40 if rng.random() < 0.2 else 6)
        r, c = rng.integers(0, h), rng.integers(0, w)
        value = rng.choice([0, LETHAL_OBSTACLE, NO_INFORMATION, int(rng.integers(1, 253))])
        base[r:r + size, c:c + size] = value


@pytest.mark.parametrize("seed", range(6))
def test_incremental_inflation_equals_full_on_random_sequences(seed):
    rng = np.random.default_rng(seed)
    res = 0.05
    shape = (int(rng.integers(30, 90)), int(rng.integers(30, 90)))
    config = InflationLayerConfig(inflation_radius=float(rng.choice([0.0, 0.1, 0.3, 0.55])),
                                  cost_scaling_factor=float(rng.choice([3.0, 10.0])),
                                  inflate_unknown=bool(seed % 2))
    layer = InflationLayer("inflation", config)
    info = GridInfo(res, shape[1], shape[0], -1.0, -2.0)
    base = _random_base(rng, shape)
    inscribed = 0.135
    partial = 0
    for step in range(40):
        if rng.random() < 0.3:            # a rolling window move of a few cells
            dx, dy = (int(v) for v in rng.integers(-4, 5, size=2))
            base = shift_grid(base, dx, dy, 0)
            entered = shift_grid(np.ones(shape, dtype=bool), dx, dy, False) == 0
            base[entered] = _random_base(rng, shape)[entered]
            info = GridInfo(res, shape[1], shape[0], info.origin_x + dx * res, info.origin_y + dy * res)
        if rng.random() < 0.05:
            inscribed = float(rng.choice([0.1, 0.135, 0.2]))
        _edit(rng, base)
        cm = Costmap2D(info)
        cm.data[...] = base
        layer.update_costs(cm, inscribed_radius=inscribed)
        assert_array_equal(cm.data, inflate(base, res, inscribed, config), err_msg=f"step {step}")
        partial += layer.last_cells < base.size
    assert partial > 5                    # most updates re-inflated only part of the grid


def test_merge_rects_merges_overlaps_only():
    assert merge_rects([(0, 10, 0, 10), (5, 15, 5, 15)]) == [(0, 10, 0, 10), (5, 15, 5, 15)]
    assert merge_rects([(0, 10, 0, 10), (0, 10, 5, 15)]) == [(0, 10, 0, 15)]
    assert merge_rects([(0, 10, 0, 10), (2, 4, 2, 4), (3, 3, 0, 9)]) == [(0, 10, 0, 10)]


def _scan_points(rng, x, y, yaw):
    a = yaw + np.radians(np.linspace(-28.5, 28.5, 160))
    r = rng.uniform(0.6, 3.5, a.size)
    return np.column_stack([x + r * np.cos(a), y + r * np.sin(a), np.full(a.size, 0.3)])


@pytest.mark.parametrize("rolling", [True, False])
def test_layered_costmap_incremental_equals_full_while_driving(rolling):
    params = {"global_frame": "odom", "rolling_window": rolling, "width": 6.0, "height": 5.0,
              "resolution": 0.05, "origin_x": -3.0, "origin_y": -2.5, "footprint": THESIS_FOOTPRINT,
              "obstacle_range": 2.5, "raytrace_range": 3.0, "observation_sources": "scan",
              "scan": {"data_type": "LaserScan", "marking": True, "clearing": True}}
    if rolling:
        del params["origin_x"], params["origin_y"]
    a, _ = build_costmap(params)
    b, _ = build_costmap(params)
    b.layers_of("inflation")[0].incremental = False
    rng = np.random.default_rng(7)
    x, y, yaw = 0.0, 0.0, 0.0
    for k in range(30):
        x += 0.04 * math.cos(yaw) + rng.uniform(-0.02, 0.02)
        y += 0.04 * math.sin(yaw)
        yaw += rng.uniform(-0.3, 0.3)
        pts = _scan_points(rng, x, y, yaw)
        for cm in (a, b):
            cm.layers_of("obstacle")[0].add_observation("scan", (x, y, 0.3), pts, k, k)
            cm.update_map(x, y, yaw, float(k))
        assert a.master.info == b.master.info
        assert_array_equal(a.master.data, b.master.data, err_msg=f"update {k}")
        if k == 12:
            for cm in (a, b):
                cm.clear_around(x, y, 1.0, ["obstacles"])
    assert a.layers_of("inflation")[0].last_cells < a.master.data.size
