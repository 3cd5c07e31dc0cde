"""costmap: values, inflation formula, layers, ray-trace clearing, rolling window, params."""
import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from diffbot_nav_py.costmap.costmap2d import (FREE_SPACE, INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE,
                                              NO_INFORMATION, Costmap2D, to_occupancy_values)
from diffbot_nav_py.costmap.footprint import (footprint_radii, pad_footprint, parse_footprint,
                                              points_in_polygon)
from diffbot_nav_py.costmap.layered import build_costmap
from diffbot_nav_py.costmap.layers import (InflationLayer, InflationLayerConfig, ObservationSourceConfig,
                                           ObstacleLayer, ObstacleLayerConfig, StaticLayer,
                                           StaticLayerConfig, scan_points)
from diffbot_nav_py.grid import GridInfo

THESIS_FOOTPRINT = [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]


def test_occupancy_translation_matches_costmap_2d():
    values = to_occupancy_values(np.array([0, 1, 100, 252, 253, 254, 255], dtype=np.uint8))
    assert values.tolist() == [0, 1, 1 + (97 * 99) // 251, 1 + 97 * 251 // 251, 99, 100, -1]
    assert to_occupancy_values(np.arange(1, 253, dtype=np.uint8)).min() == 1
    assert to_occupancy_values(np.arange(1, 253, dtype=np.uint8)).max() == 98


def test_inflation_formula_exact_around_one_obstacle():
    res, inscribed, radius, factor = 0.05, 0.135, 0.55, 10.0
    cm = Costmap2D(GridInfo(res, 41, 41))
    cm.data[20, 20] = LETHAL_OBSTACLE
    InflationLayer("inflation", InflationLayerConfig(inflation_radius=radius, cost_scaling_factor=factor)) \
        .update_costs(cm, inscribed_radius=inscribed)
    rows, cols = np.mgrid[0:41, 0:41]
    d = np.hypot(rows - 20, cols - 20) * res
    expected = np.zeros((41, 41), dtype=int)
    ring = (d <= math.ceil(radius / res) * res + 1e-9)
    expected[ring] = np.floor(252 * np.exp(-factor * (d[ring] - inscribed)))
    expected[d <= inscribed] = INSCRIBED_INFLATED_OBSTACLE
    expected[20, 20] = LETHAL_OBSTACLE
    assert_array_equal(cm.data, expected)
    # spot value by hand: 4 cells away = 0.20 m -> 252·e^(-0.65) = 131.6 -> 131
    assert cm.data[20, 24] == 131


def test_inflation_upstream_adjacent_to_obstacle_can_still_move():
    cm = Costmap2D(GridInfo(1.0, 10, 10))
    cm.data[0, 0] = LETHAL_OBSTACLE
    InflationLayer("i", InflationLayerConfig(inflation_radius=4.1, cost_scaling_factor=10.0)) \
        .update_costs(cm, inscribed_radius=2.1)
    assert cm.data[0, 0] == 254
    assert cm.data[0, 1] == 253 and cm.data[0, 2] == 253
    assert cm.data[0, 3] < 253
    assert cm.data[1, 1] == 253


def test_inflation_never_lowers_and_keeps_unknown_unless_inscribed():
    cm = Costmap2D(GridInfo(0.1, 20, 1))
    cm.data[0, :] = NO_INFORMATION
    cm.data[0, 0] = LETHAL_OBSTACLE
    cm.data[0, 15] = 200
    InflationLayer("i", InflationLayerConfig(inflation_radius=0.5)).update_costs(cm, inscribed_radius=0.2)
    assert cm.data[0, 1] == 253 and cm.data[0, 2] == 253      # unknown within inscribed -> 253
    assert cm.data[0, 3] == NO_INFORMATION                   # unknown, inflated < 253 -> stays
    assert cm.data[0, 15] == 200


def test_footprint_parse_pad_and_radii():
    fp = parse_footprint("[[-0.15,-0.125], [-0.15,0.125], [0.15,0.125], [0.15,-0.125]]")
    assert_array_equal(fp, parse_footprint(THESIS_FOOTPRINT))
    padded = pad_footprint(fp, 0.01)
    assert_array_equal(padded[0], [-0.16, -0.135])
    inscribed, circumscribed = footprint_radii(padded)
    assert inscribed == pytest.approx(0.135)
    assert circumscribed == pytest.approx(math.hypot(0.16, 0.135))
    with pytest.raises(ValueError, match="at least 3"):
        parse_footprint([[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="pair of numbers"):
        parse_footprint([[0, 0], [1, "a"], [1, 1]])
    assert parse_footprint([]).shape == (0, 2)
    inside = points_in_polygon(np.array([0.0, 0.2, 0.1]), np.array([0.0, 0.0, 0.1]), fp)
    assert inside.tolist() == [True, False, True]


def test_scan_points_nan_inf_and_range():
    pts = scan_points([1.0, np.nan, np.inf, 0.01, 5.0], 0.0, math.pi / 2, 0.05, 4.0, inf_is_valid=False)
    assert pts.shape == (1, 2)
    pts = scan_points([1.0, np.nan, np.inf], 0.0, math.pi / 2, 0.05, 4.0, inf_is_valid=True)
    assert pts.shape == (2, 2)
    assert np.hypot(*pts[1]) == pytest.approx(4.0 - 1e-4)


def _obstacle_layer(**src):
    s = ObservationSourceConfig(name="scan", data_type="LaserScan", clearing=True, marking=True,
                                obstacle_range=2.5, raytrace_range=3.0, **src)
    return ObstacleLayer("obstacle_layer", ObstacleLayerConfig(sources=(s,)))


def test_obstacle_marking_and_ray_trace_clearing():
    layer = _obstacle_layer()
    cm = Costmap2D(GridInfo(0.1, 40, 40))
    layer.add_observation("scan", (0.05, 2.05, 0.3), [[2.05, 2.05, 0.3]], 0.0, 0.0)
    layer.update_costs(cm, now=0.0)
    assert cm.data[20, 20] == LETHAL_OBSTACLE
    assert (cm.data == LETHAL_OBSTACLE).sum() == 1
    # the obstacle moved away: a later ray along the same line passes through its cell and clears it
    layer.add_observation("scan", (0.05, 2.05, 0.3), [[2.45, 2.05, 0.3]], 1.0, 1.0)
    cm.reset()
    layer.update_costs(cm, now=1.0)
    assert cm.data[20, 20] == FREE_SPACE
    assert cm.data[20, 24] == LETHAL_OBSTACLE
    assert (cm.data == LETHAL_OBSTACLE).sum() == 1


def test_obstacle_range_height_and_raytrace_range():
    layer = _obstacle_layer(min_obstacle_height=0.1)
    cm = Costmap2D(GridInfo(0.1, 50, 10))
    layer.grid = np.full(cm.info.shape, LETHAL_OBSTACLE, dtype=np.uint8)
    layer.info = cm.info
    # 2.9 m away: beyond obstacle_range 2.5 (not marked) but clears along the ray; a point at z 0 is dropped
    layer.add_observation("scan", (0.05, 0.55, 0.3), [[2.95, 0.55, 0.3], [1.05, 0.15, 0.0]], 0.0, 0.0)
    layer.update_costs(cm, now=0.0)
    row = cm.data[5]
    assert (row[0:29] == FREE_SPACE).all()
    assert row[29] == LETHAL_OBSTACLE          # end cell neither cleared nor newly marked
    assert cm.data[1, 10] == LETHAL_OBSTACLE    # the z = 0 point did not clear its ray
    # raytrace_range: a point 4 m away clears only up to 3 m
    layer.grid[...] = LETHAL_OBSTACLE
    layer.add_observation("scan", (0.05, 0.55, 0.3), [[4.05, 0.55, 0.3]], 1.0, 1.0)
    cm.reset()
    layer.update_costs(cm, now=1.0)
    assert (cm.data[5, 0:30] == FREE_SPACE).all()
    assert (cm.data[5, 31:] == LETHAL_OBSTACLE).all()


def test_footprint_clearing_and_persistence():
    s = ObservationSourceConfig(name="scan", data_type="LaserScan", observation_persistence=2.0)
    layer = ObstacleLayer("obstacle_layer", ObstacleLayerConfig(sources=(s,)))
    cm = Costmap2D(GridInfo(0.1, 40, 40))
    layer.add_observation("scan", (0.0, 0.0, 0.3), [[1.55, 1.55, 0.3]], 0.0, 0.0)
    layer.add_observation("scan", (0.0, 0.0, 0.3), [[1.05, 1.05, 0.3]], 1.0, 1.0)
    layer.update_costs(cm, now=1.5)
    assert cm.data[15, 15] == LETHAL_OBSTACLE and cm.data[10, 10] == LETHAL_OBSTACLE
    fp = np.array([[1.3, 1.3], [1.3, 1.8], [1.8, 1.8], [1.8, 1.3]])
    cm.reset()
    layer.update_costs(cm, now=1.5, footprint_world=fp)
    assert cm.data[15, 15] == FREE_SPACE and cm.data[10, 10] == LETHAL_OBSTACLE
    # persistence: the t = 0 observation is dropped after 2 s, the latest is always kept
    layer.buffers["scan"].purge(2.5)
    assert [o.stamp for o in layer.buffers["scan"].observations] == [1.0]


def test_rolling_window_keeps_world_positions():
    params = {"global_frame": "odom", "rolling_window": True, "width": 4.0, "height": 4.0,
              "resolution": 0.1, "observation_sources": "scan", "footprint": THESIS_FOOTPRINT,
              "scan": {"data_type": "LaserScan", "clearing": False}}
    costmap, warnings = build_costmap(params)
    assert warnings == []
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    assert costmap.master.info.origin_x == pytest.approx(-2.0)
    costmap.layers_of("obstacle")[0].add_observation("scan", (0, 0, 0.3), [[1.05, 0.55, 0.3]], 0.0, 0.0)
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    assert costmap.master.cost_at(1.05, 0.55) == LETHAL_OBSTACLE
    costmap.layers_of("obstacle")[0].buffers["scan"].observations = []
    costmap.update_map(1.0, -0.5, 0.0, 1.0)            # the window follows the robot
    assert costmap.master.info.origin_x == pytest.approx(-1.0)
    assert costmap.master.info.origin_y == pytest.approx(-2.5)
    assert costmap.master.cost_at(1.05, 0.55) == LETHAL_OBSTACLE   # same world cell
    costmap.update_map(4.0, 0.0, 0.0, 2.0)             # moved out of the window: forgotten
    costmap.update_map(0.0, 0.0, 0.0, 3.0)
    assert costmap.master.cost_at(1.05, 0.55) != LETHAL_OBSTACLE


def test_static_layer_values():
    layer = StaticLayer("static_layer", StaticLayerConfig())
    out = layer.interpret(np.array([-1, 0, 50, 99, 100], dtype=np.int8))
    assert out.tolist() == [NO_INFORMATION, 0, 0, 0, LETHAL_OBSTACLE]
    layer = StaticLayer("s", StaticLayerConfig(track_unknown_space=False, lethal_cost_threshold=50,
                                               trinary_costmap=False))
    out = layer.interpret(np.array([-1, 0, 25, 50], dtype=np.int8))
    assert out.tolist() == [0, 0, 127, LETHAL_OBSTACLE]


def test_flat_and_plugins_styles_build_the_same_global_costmap():
    flat = {"footprint": THESIS_FOOTPRINT, "obstacle_range": 1.5, "raytrace_range": 3.0,
            "observation_sources": "scan", "map_type": "costmap", "static_map": True,
            "scan": {"data_type": "LaserScan", "topic": "scan", "marking": True, "clearing": True,
                     "min_obstacle_height": 0.1}, "global_frame": "map", "robot_base_frame": "/base_link",
            "update_frequency": 2.0, "inflation_radius": 0.4}
    plugins = {"footprint": THESIS_FOOTPRINT, "global_frame": "map", "robot_base_frame": "base_link",
               "update_frequency": 2.0,
               "plugins": [{"name": "static_layer", "type": "costmap_2d::StaticLayer"},
                           {"name": "obstacle_layer", "type": "costmap_2d::ObstacleLayer"},
                           {"name": "inflation_layer", "type": "costmap_2d::InflationLayer"}],
               "obstacle_range": 1.5,
               "obstacle_layer": {"raytrace_range": 3.0, "observation_sources": "scan",
                                  "scan": flat["scan"]},
               "inflation_layer": {"inflation_radius": 0.4}}
    a, wa = build_costmap(flat)
    b, wb = build_costmap(plugins)
    assert wa == [] and wb == []
    assert [(l.name, l.kind, l.config) for l in a.layers] == [(l.name, l.kind, l.config) for l in b.layers]
    assert a.config == b.config
    assert a.config.robot_base_frame == "base_link"
    assert a.layers[1].config.sources[0].obstacle_range == 1.5
    with pytest.raises(ValueError, match="not supported"):
        build_costmap({"plugins": [{"name": "x", "type": "costmap_2d::VoxelGridThing"}]})


def test_global_costmap_from_map_and_clear_around():
    costmap, _ = build_costmap({"static_map": True, "footprint": THESIS_FOOTPRINT,
                                "observation_sources": "scan", "scan": {"data_type": "LaserScan"}})
    assert not costmap.initialized
    data = np.zeros((40, 40), dtype=np.int8)
    data[:, 30] = 100
    data[0:5, 0:5] = -1
    costmap.set_static_map(data, GridInfo(0.1, 40, 40))
    assert costmap.master.info.shape == (40, 40)
    layer = costmap.layers_of("obstacle")[0]
    layer.add_observation("scan", (0.5, 2.0, 0.3), [[1.05, 2.05, 0.3], [2.55, 2.05, 0.3]], 0, 0)
    costmap.update_map(0.5, 2.0, 0.0, 0.0)
    assert costmap.master.cost_at(1.05, 2.05) == LETHAL_OBSTACLE
    assert costmap.master.cost_at(3.05, 0.5) == LETHAL_OBSTACLE          # static wall
    # as upstream's updateWithMax: the obstacle layer (not tracking unknown) overwrites unknown with free
    assert costmap.master.cost_at(0.2, 0.2) == FREE_SPACE
    assert costmap.master.cost_at(3.05 - 0.3, 0.5) > 0                  # inflated
    # conservative reset with a 3 m square keeps the near obstacle, clears the far one
    layer.buffers["scan"].observations = []
    costmap.clear_around(0.5, 2.0, 1.5, ["obstacles"])
    costmap.update_map(0.5, 2.0, 0.0, 1.0)
    assert costmap.master.cost_at(1.05, 2.05) == LETHAL_OBSTACLE
    assert costmap.master.cost_at(2.55, 2.05) != LETHAL_OBSTACLE
    assert costmap.master.cost_at(3.05, 0.5) == LETHAL_OBSTACLE          # static stays
    costmap.reset()
    costmap.update_map(0.5, 2.0, 0.0, 2.0)
    assert costmap.master.cost_at(1.05, 2.05) != LETHAL_OBSTACLE


def test_tracking_unknown_keeps_unknown_map_cells():
    costmap, _ = build_costmap({"static_map": True, "track_unknown_space": True,
                                "observation_sources": "", "robot_radius": 0.2})
    data = np.zeros((20, 20), dtype=np.int8)
    data[0:5, 0:5] = -1
    costmap.set_static_map(data, GridInfo(0.1, 20, 20))
    costmap.update_map(1.0, 1.0, 0.0, 0.0)
    assert costmap.master.cost_at(0.2, 0.2) == NO_INFORMATION
    assert costmap.master.cost_at(1.0, 1.0) == FREE_SPACE
    assert costmap.inscribed_radius == costmap.circumscribed_radius == 0.2


def _reference_outline_max(costmap, outline_m, x, y, yaw):
    """The previous footprint_cost's lookup (clip every outline point into a 1-cell frame)."""
    info = costmap.info
    h, w = info.height, info.width
    inv = 1.0 / info.resolution
    gx = (np.asarray(x, dtype=float) - info.origin_x) * inv
    gy = (np.asarray(y, dtype=float) - info.origin_y) * inv
    outline = (outline_m * inv).astype(np.float32)
    cos = np.cos(yaw).astype(np.float32)[..., None]
    sin = np.sin(yaw).astype(np.float32)[..., None]
    fx = (gx.astype(np.float32) + 1.0)[..., None] + cos * outline[:, 0] - sin * outline[:, 1]
    fy = (gy.astype(np.float32) + 1.0)[..., None] + sin * outline[:, 0] + cos * outline[:, 1]
    padded = np.pad(costmap.data, 1, constant_values=NO_INFORMATION).ravel()
    with np.errstate(invalid="ignore"):
        oc = np.clip(fx.astype(np.int32), 0, w + 1)
        orr = np.clip(fy.astype(np.int32), 0, h + 1)
    return padded[orr * (w + 2) + oc].max(-1)


def reference_footprint_cost(costmap, footprint, x, y, yaw):
    """The oracle for footprint_cost (polygon case): the previous version's per-point clipped
    lookup, for the cost on the once-per-cell outline and for collisions on the outline with
    OUTLINE_SAMPLES_PER_CELL samples per cell (the once-per-cell points and the ones between)."""
    from diffbot_nav_py.costmap.collision import OUTLINE_SAMPLES_PER_CELL
    from diffbot_nav_py.costmap.footprint import outline_points
    coarse = outline_points(np.asarray(footprint, float), costmap.info.resolution)
    k = OUTLINE_SAMPLES_PER_CELL
    nxt = np.roll(coarse, -1, axis=0)
    fine = np.concatenate([coarse] + [coarse + (j / k) * (nxt - coarse) for j in range(1, k)])
    c = _reference_outline_max(costmap, coarse, x, y, yaw)
    f = _reference_outline_max(costmap, fine, x, y, yaw)
    hit = f >= LETHAL_OBSTACLE
    cost = np.where(hit & (c < LETHAL_OBSTACLE), f, c)
    return cost.astype(float), hit


@pytest.mark.parametrize("seed", range(7))
def test_footprint_cost_equals_the_previous_implementation(seed):
    from diffbot_nav_py.costmap.collision import footprint_cost
    rng = np.random.default_rng(seed)
    cm = Costmap2D(GridInfo(0.05, 80 + seed, 60 + 2 * seed, origin_x=-1.3 * seed, origin_y=0.7))
    if seed < 5:
        cm.data[...] = rng.integers(0, 256, size=cm.data.shape)
    else:
        # an inflated costmap (253 beside every lethal cell): the finer outline samples are looked
        # up only near lethal cells, which must still find every collision
        cm.data[...] = 0
        cm.data[rng.integers(0, cm.data.shape[0], 60), rng.integers(0, cm.data.shape[1], 60)] = LETHAL_OBSTACLE
        InflationLayer("i", InflationLayerConfig(inflation_radius=0.3)).update_costs(cm, inscribed_radius=0.1)
    footprint = ([[-0.16, -0.135], [-0.16, 0.135], [0.16, 0.135], [0.16, -0.135]] if seed % 2
                 else [[0.1, 0.0], [0.4, 0.2], [0.4, -0.2]])         # one that does not hold the centre
    x = rng.uniform(-8, 8, 4000) + cm.info.origin_x + 2             # many poses partly or far off the map
    y = rng.uniform(-6, 8, 4000)
    if seed >= 5:                                                   # most on the map
        x = rng.uniform(0, cm.info.size_x, 4000) + cm.info.origin_x
        y = rng.uniform(0, cm.info.size_y, 4000) + cm.info.origin_y
    yaw = rng.uniform(-7, 7, 4000)
    x[:3], y[3], yaw[4] = np.nan, np.nan, np.nan
    x[5], y[6] = np.inf, -np.inf
    cost, hit = footprint_cost(cm, footprint, x, y, yaw)
    ref_cost, ref_hit = reference_footprint_cost(cm, footprint, x, y, yaw)
    assert_array_equal(cost, ref_cost)
    assert_array_equal(hit, ref_hit)
    assert hit[:7].all() and (cost[:7] == NO_INFORMATION).all()
    assert 0 < hit.mean() < 1
    if seed >= 5:       # the finer samples matter: some poses collide only through them
        coarse_only = _reference_outline_max(cm, __import__("diffbot_nav_py.costmap.footprint", fromlist=["x"])
                                             .outline_points(np.asarray(footprint, float), 0.05), x, y, yaw)
        assert (hit & (coarse_only < LETHAL_OBSTACLE)).sum() > 10


def _kinect_cone(yaw, n=57, reach=2.0):
    """Points of a 57-degree fan ``reach`` metres from the origin, centred on ``yaw``."""
    a = yaw + np.radians(np.linspace(-28.5, 28.5, n))
    return np.column_stack([reach * np.cos(a), reach * np.sin(a), np.full(n, 0.3)])


def test_seen_floor_is_what_the_rays_and_the_footprint_covered_and_rolls_with_the_window():
    params = {"global_frame": "odom", "rolling_window": True, "width": 6.0, "height": 6.0,
              "resolution": 0.05, "observation_sources": "scan", "footprint": THESIS_FOOTPRINT,
              "obstacle_range": 1.5, "raytrace_range": 3.0,
              "scan": {"data_type": "LaserScan", "marking": True, "clearing": True}}
    costmap, _ = build_costmap(params)
    assert costmap.seen() is None                       # nothing observed yet
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    costmap.layers_of("obstacle")[0].add_observation("scan", (0.1, 0, 0.3), _kinect_cone(0.0), 0.0, 0.0)
    costmap.update_map(0.0, 0.0, 0.0, 0.0)
    seen = costmap.seen()
    info = costmap.master.info

    def at(x, y):
        c, r = info.world_to_cell(x, y)
        return bool(seen[r, c])
    assert at(1.0, 0.0) and at(1.5, 0.3)                # in the cone
    assert at(-0.12, 0.0) and at(0.0, 0.1)              # under the footprint
    assert not at(-0.5, 0.0) and not at(0.5, 1.0)       # behind the robot, beside the cone
    assert not costmap.master.cost_at(-0.5, 0.0) == NO_INFORMATION   # ... which the costmap calls free
    # the window follows the robot: the same world cells stay seen
    costmap.layers_of("obstacle")[0].buffers["scan"].observations = []
    costmap.update_map(0.6, 0.3, 0.0, 1.0)
    info = costmap.master.info
    seen = costmap.seen()
    assert at(1.0, 0.0) and at(1.5, 0.3) and not at(-0.5, 0.0)
    # clear_costmaps' "clear around" forgets obstacles, not the floor; reset forgets everything
    costmap.clear_around(0.6, 0.3, 0.5, ["obstacles"])
    assert at(1.5, 0.3)
    costmap.reset()
    assert costmap.seen() is None
