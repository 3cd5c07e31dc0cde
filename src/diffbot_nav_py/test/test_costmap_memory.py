"""costmap memory for a depth camera: what a scan may clear (valid returns beyond, inside its fan),
what stays lethal once out of view, and the out_of_view_decay_time option."""
import math

import numpy as np
import pytest

from diffbot_nav_py import grid
from diffbot_nav_py.costmap.costmap2d import FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap2D
from diffbot_nav_py.costmap.layered import build_costmap
from diffbot_nav_py.costmap.layers import (ObservationSourceConfig, ObstacleLayer, ObstacleLayerConfig,
                                           in_fan, scan_fan)
from diffbot_nav_py.grid import GridInfo

THESIS_FOOTPRINT = [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]
FOV = math.radians(57.0)                  # the Kinect's fake laser
RANGE_MIN, RANGE_MAX = 0.45, 4.0


def _pose(x, y, yaw, z=0.3):
    m = np.eye(4)
    m[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    m[:3, 3] = [x, y, z]
    return m


def _layer(inf_is_valid=False, decay=0.0):
    s = ObservationSourceConfig(name="scan", data_type="LaserScan", clearing=True, marking=True,
                                obstacle_range=2.5, raytrace_range=3.0, inf_is_valid=inf_is_valid)
    return ObstacleLayer("obstacle_layer", ObstacleLayerConfig(sources=(s,), out_of_view_decay_time=decay))


def _kinect_scan(occupied, info, x, y, yaw, beams=160):
    """A depthimage_to_laserscan-like scan (use_inf): +Inf beyond range_max, -Inf nearer than
    range_min; (ranges, angle_min, angle_increment)."""
    inc = FOV / (beams - 1)
    angles = yaw - FOV / 2 + inc * np.arange(beams)
    r = grid.raycast_from(occupied, info, x, y, angles, RANGE_MAX + 1.0)
    r = np.where(r > RANGE_MAX, np.inf, np.where(r < RANGE_MIN, -np.inf, r))
    return r, -FOV / 2, inc


def _scan_into(layer, ranges, x, y, yaw, t, angle_min=-FOV / 2, inc=None, angle_max=None):
    ranges = np.asarray(ranges, dtype=float)
    inc = FOV / (ranges.size - 1) if inc is None else inc
    layer.add_scan("scan", ranges, angle_min, inc, RANGE_MIN, RANGE_MAX, _pose(x, y, yaw), t, t,
                   angle_max=angle_max)


def _marked_layer(cells, value=LETHAL_OBSTACLE, **kw):
    """An obstacle layer on a 6 x 6 m grid at 0.05 m with the given (row, col) cells lethal (or
    ``value``)."""
    layer = _layer(**kw)
    cm = Costmap2D(GridInfo(0.05, 120, 120, -3.0, -3.0))
    layer.update_costs(cm, now=0.0)           # makes the layer's grid
    for r, c in cells:
        layer.grid[r, c] = value
    return layer, cm


def _cell(info, x, y):
    c, r = info.world_to_cell(x, y)
    return int(r), int(c)


@pytest.mark.parametrize("reading, inf_is_valid, clears", [
    (np.nan, False, False), (np.nan, True, False),          # no reading (REP 117)
    (-np.inf, True, False),                                 # too close (REP 117)
    (0.30, True, False),                                    # below range_min: the blind zone
    (5.0, True, False),                                     # finite above range_max: dropped, as upstream
    (np.inf, False, False),                                 # nothing within range: only with inf_is_valid
    (np.inf, True, True),
    (2.0, False, True),                                     # a valid return beyond the mark
    (1.0, False, False),                                    # ... in the marked cell: its end cell
    (0.8, False, False),                                    # ... short of it
])
def test_a_mark_is_cleared_only_by_a_valid_return_beyond_it(reading, inf_is_valid, clears):
    info = GridInfo(0.05, 120, 120, -3.0, -3.0)
    mark = _cell(info, 1.0, 0.0)
    layer, cm = _marked_layer([mark], inf_is_valid=inf_is_valid)
    _scan_into(layer, np.full(57, reading), 0.0, 0.0, 0.0, 1.0)
    cm.reset()
    layer.update_costs(cm, now=1.0)
    if not np.isfinite(reading) or reading < RANGE_MIN or reading >= RANGE_MAX:
        # the beam marks nothing: what the cell holds comes from the clearing alone
        assert (layer.grid == LETHAL_OBSTACLE).sum() == (0 if clears else 1)
    assert (layer.grid[mark] == FREE_SPACE) == clears
    assert (cm.data[mark] == LETHAL_OBSTACLE) == (not clears)


def test_nan_beams_are_not_seen():
    layer, cm = _marked_layer([])
    _scan_into(layer, np.full(57, np.nan), 0.0, 0.0, 0.0, 1.0)
    layer.update_costs(cm, now=1.0)
    assert layer.seen is None or not layer.seen.any()
    _scan_into(layer, np.full(57, 2.0), 0.0, 0.0, 0.0, 2.0)
    layer.update_costs(cm, now=2.0)
    assert layer.seen[_cell(cm.info, 1.0, 0.0)] and not layer.seen[_cell(cm.info, -1.0, 0.0)]


def test_a_beam_outside_the_declared_fan_clears_nothing_and_is_reported():
    info = GridInfo(0.05, 120, 120, -3.0, -3.0)
    # 57 beams from -28.5 deg by 1 deg, but 10 more beyond angle_max (a malformed scan)
    inc = math.radians(1.0)
    ranges = np.full(67, 2.2)
    beyond = math.radians(-28.5 + 62)          # beam 62: 5 beams past angle_max (28.5 deg)
    mark = _cell(info, 1.0 * math.cos(beyond), 1.0 * math.sin(beyond))
    for angle_max, cleared in ((math.radians(28.5), False), (math.radians(38.5), True)):
        layer, cm = _marked_layer([mark])
        _scan_into(layer, ranges, 0.0, 0.0, 0.0, 1.0, inc=inc, angle_max=angle_max)
        layer.update_costs(cm, now=1.0)
        assert (layer.grid[mark] == FREE_SPACE) == cleared
        assert any("outside the scan's angle_min..angle_max" in w for w in layer.warnings) != cleared
        # the beams beyond the fan still mark (marking is the safe side)
        far = _cell(info, 2.2 * math.cos(beyond), 2.2 * math.sin(beyond))
        assert layer.grid[far] == LETHAL_OBSTACLE


def test_the_edge_rays_do_not_clear_cells_outside_the_fan_they_graze():
    info = GridInfo(0.05, 120, 120, -3.0, -3.0)
    ranges = np.full(160, 3.5)
    inc = FOV / 159
    fan = scan_fan(_pose(0.0, 0.0, 0.0), -FOV / 2, FOV / 2, inc)
    # the cells the two edge rays cross whose centres lie outside the fan
    edge = np.array([-FOV / 2, FOV / 2])
    cols, rows, _ = grid.trace_rays(info, 0.0, 0.0, 3.0 * np.cos(edge), 3.0 * np.sin(edge))
    out = ~in_fan(info, rows, cols, (0.0, 0.0), fan)
    grazed = list(zip(rows[out], cols[out]))
    assert len(grazed) > 5
    layer, cm = _marked_layer(grazed)
    _scan_into(layer, ranges, 0.0, 0.0, 0.0, 1.0, inc=inc)
    layer.update_costs(cm, now=1.0)
    assert all(layer.grid[rc] == LETHAL_OBSTACLE for rc in grazed)
    # the same returns as a point cloud (no fan): the edge rays clear them (as unknown cells: a
    # lethal one only a ray through its middle clears, test_a_ray_clears_a_mark_only_through_its_middle)
    layer, cm = _marked_layer(grazed, NO_INFORMATION)
    a = -FOV / 2 + inc * np.arange(160)
    pts = np.column_stack([3.5 * np.cos(a), 3.5 * np.sin(a), np.full(160, 0.3)])
    layer.add_observation("scan", (0.0, 0.0, 0.3), pts, 1.0, 1.0)
    layer.update_costs(cm, now=1.0)
    assert all(layer.grid[rc] == FREE_SPACE for rc in grazed)


def test_a_ray_leaving_the_map_is_shortened_along_itself():
    info = GridInfo(0.05, 40, 40, 0.0, 0.0)             # 2 x 2 m
    layer = _layer()
    cm = Costmap2D(info)
    layer.update_costs(cm, now=0.0)
    layer.grid[...] = NO_INFORMATION
    ox, oy, px, py = 0.5, 1.0, 5.0, 3.0                 # the point lies off the map, up and right
    layer.add_observation("scan", (ox, oy, 0.3), [[px, py, 0.3]], 1.0, 1.0)
    layer.update_costs(cm, now=1.0)
    rows, cols = np.nonzero(layer.grid == FREE_SPACE)
    x, y = info.cell_to_world(cols, rows)
    # every cleared cell centre lies within half a cell diagonal of the ray's line
    off = np.abs((x - ox) * (py - oy) - (y - oy) * (px - ox)) / math.hypot(px - ox, py - oy)
    assert len(rows) > 20 and off.max() <= 0.05 * math.sqrt(0.5) + 1e-9
    assert x.max() > 1.9                                # cut at the map's edge, not before


def _room(box_at=(1.5, 0.0), half=0.15):
    """A 10 x 10 m room at 0.05 m with a box; (occupied, info)."""
    info = GridInfo(0.05, 200, 200, -5.0, -5.0)
    occ = np.zeros(info.shape, dtype=bool)
    occ[[0, -1], :] = occ[:, [0, -1]] = True
    xs, ys = info.cell_to_world(np.arange(200), np.arange(200))
    occ |= ((np.abs(ys - box_at[1]) <= half)[:, None] & (np.abs(xs - box_at[0]) <= half)[None, :])
    return occ, info


def _local_costmap(**extra):
    params = {"global_frame": "odom", "rolling_window": True, "width": 6.0, "height": 6.0,
              "resolution": 0.05, "footprint": THESIS_FOOTPRINT, "obstacle_range": 2.5,
              "raytrace_range": 3.0, "observation_sources": "scan",
              "scan": {"data_type": "LaserScan", "marking": True, "clearing": True,
                       "min_obstacle_height": 0.1, "inf_is_valid": True}}
    params.update(extra)
    costmap, warnings = build_costmap(params)
    assert warnings == []
    return costmap


def _step(costmap, occ, info, x, y, yaw, t):
    layer = costmap.layers_of("obstacle")[0]
    ranges, amin, inc = _kinect_scan(occ, info, x, y, yaw)
    layer.add_scan("scan", ranges, amin, inc, RANGE_MIN, RANGE_MAX, _pose(x, y, yaw), t, t)
    costmap.update_map(x, y, yaw, t)


def _box_cost(costmap, box=(1.5, 0.0)):
    """Costs of the box's face cells the scan marked (its west side, seen from the origin)."""
    return costmap.master.cost_at(np.full(5, box[0] - 0.125), box[1] + np.linspace(-0.1, 0.1, 5))


def test_a_box_seen_then_out_of_view_stays_lethal():
    occ, info = _room()
    costmap = _local_costmap()
    _step(costmap, occ, info, 0.0, 0.0, 0.0, 0.0)
    assert (_box_cost(costmap) == LETHAL_OBSTACLE).all()
    # the robot turns left on the spot, 5 deg a scan, until the box is far outside the view
    # (the fan's right edge sweeps across it); every scan has valid returns (the walls)
    for k, yaw in enumerate(np.radians(np.arange(5, 125, 5))):
        _step(costmap, occ, info, 0.0, 0.0, yaw, 0.2 * (k + 1))
    assert (_box_cost(costmap) == LETHAL_OBSTACLE).all()
    assert costmap.master.cost_at(1.5 - 0.3, 0.0) > FREE_SPACE          # still inflated
    # a valid beam through it does clear it: the box is taken away and the robot looks again
    occ_gone, _ = _room(box_at=(50.0, 50.0))
    _step(costmap, occ_gone, info, 0.0, 0.0, 0.0, 10.0)
    assert (_box_cost(costmap) == FREE_SPACE).all()


def test_kinect_57_deg_box_too_near_to_see_stays_lethal_then_decays_only_out_of_view():
    occ, info = _room()
    for decay in (0.0, 1.0):
        costmap = _local_costmap(out_of_view_decay_time=decay)
        t = 0.0
        for x in np.arange(0.0, 1.0, 0.1):              # drive up to the box: marked from 1.4 m
            _step(costmap, occ, info, x, 0.0, 0.0, t)
            t += 0.2
        ranges, _, _ = _kinect_scan(occ, info, 1.0, 0.0, 0.0)
        assert np.isneginf(ranges[60:100]).all()         # 0.35 m to the box: within range_min
        assert (_box_cost(costmap) == LETHAL_OBSTACLE).all()
        for _ in range(20):                              # 4 s nose to the box: the beams read -Inf
            _step(costmap, occ, info, 1.0, 0.0, 0.0, t)
            t += 0.2
        assert (_box_cost(costmap) == LETHAL_OBSTACLE).all()   # in view, unseen: kept (also with decay)
        last_in_view = t - 0.2
        # turn 60 deg left at once: the box (now 45..75 deg right of the heading) leaves the
        # 28.5 deg half-fan; the scans see only walls beyond range_max (+Inf: clearing)
        while t < last_in_view + 0.7:
            _step(costmap, occ, info, 1.0, 0.0, math.radians(60), t)
            t += 0.2
        assert (_box_cost(costmap) == LETHAL_OBSTACLE).all()   # out of view for 0.8 s
        for _ in range(3):
            _step(costmap, occ, info, 1.0, 0.0, math.radians(60), t)
            t += 0.2
        if decay == 0.0:
            assert (_box_cost(costmap) == LETHAL_OBSTACLE).all()   # default: kept for good
        else:
            assert (_box_cost(costmap) == FREE_SPACE).all()         # forgotten after 1 s out of view


def test_beam_reach_is_what_a_beam_saw():
    from diffbot_nav_py.costmap.layers import beam_reach
    ranges = [1.0, np.nan, -np.inf, np.inf, 0.3, 5.0, 4.0, 0.45]
    for inf_is_valid, inf_reach in ((False, np.nan), (True, 4.0 - 1e-4)):
        expected = [1.0, np.nan, np.nan, inf_reach, np.nan, np.nan, np.nan, 0.45]
        np.testing.assert_array_equal(beam_reach(ranges, 0.45, 4.0, inf_is_valid), expected)


def test_shadow_depth_marks_the_unseen_inside_of_a_box_and_a_later_ray_clears_it():
    """shadow_depth (ours, default 0): the cells behind each return along its beam are lethal
    unless a ray of the same scan crossed them. A 0.4 m box seen face-on: its inside (never seen)
    is lethal with 0.4, free with 0 (upstream); the floor beside the box, which the scan's other
    beams crossed, stays free; seen from the side later, rays through the shadow to the wall
    beyond clear it."""
    info = GridInfo(0.05, 120, 120, -3.0, -3.0)
    occ = np.zeros(info.shape, dtype=bool)
    cx, cy = info.cell_to_world(*np.meshgrid(np.arange(info.width), np.arange(info.height)))
    box = (cx >= 1.0) & (cx < 1.4) & (np.abs(cy) < 0.2)
    occ[box] = True
    occ[:, -3:] = True                                  # a wall at x = 2.85
    occ[-3:, :] = True                                  # and one at y = 2.85
    inside = _cell(info, 1.25, 0.0)
    beside = _cell(info, 1.25, 0.35)
    out = {}
    for depth in (0.0, 0.4):
        s = ObservationSourceConfig(name="scan", data_type="LaserScan", clearing=True, marking=True,
                                    obstacle_range=2.5, raytrace_range=3.0)
        layer = ObstacleLayer("obstacle_layer", ObstacleLayerConfig(sources=(s,), shadow_depth=depth))
        cm = Costmap2D(info)
        r, a0, inc = _kinect_scan(occ, info, 0.0, 0.0, 0.0)
        _scan_into(layer, r, 0.0, 0.0, 0.0, 0.0, a0, inc)
        layer.update_costs(cm, now=0.0)
        out[depth] = (layer.grid[inside], layer.grid[beside],
                      bool(layer.seen[inside]))
        if depth:
            # from (1.2, -1.5) looking north (the box not in the way of every beam): the beams
            # to the wall at y = 2.85 that pass x = 1.25 beside the box clear what they cross
            layer.grid[box] = FREE_SPACE                  # the box has gone
            occ2 = occ & ~box
            r, a0, inc = _kinect_scan(occ2, info, 1.25, -1.5, math.pi / 2)
            _scan_into(layer, r, 1.25, -1.5, math.pi / 2, 1.0, a0, inc)
            layer.buffers["scan"].purge(1.0)
            layer.update_costs(cm, now=1.0)
            assert layer.grid[inside] == FREE_SPACE
    assert out[0.0] == (FREE_SPACE, FREE_SPACE, False)          # upstream: the inside looks like floor
    assert out[0.4] == (LETHAL_OBSTACLE, FREE_SPACE, False)     # shadowed, not seen; beside: free


def test_a_ray_clears_a_mark_only_through_its_middle():
    """Beyond upstream: a ray clears a lethal cell only when it passes within a quarter cell of
    its centre; one that clips the cell's corner passes beside the obstacle in it (the end of a
    thin board, whose rays beside it erased it once its end face was out of view). Unknown and
    free cells clear wherever a ray crosses them, as before."""
    info = GridInfo(0.05, 120, 120, -3.0, -3.0)
    target = (60, 80)                                   # row, col: centre (1.0, 0.0)
    cx, cy = info.cell_to_world(target[1], target[0])
    for offset, cleared in ((0.0, True), (0.01, True), (0.02, False), (0.024, False)):
        for value in (LETHAL_OBSTACLE, NO_INFORMATION):
            layer, cm = _marked_layer([target], value)
            # a ray from the origin to (2.5, y) passing the cell centre ``offset`` to its side
            y = (cy + offset) * 2.5 / cx
            layer.add_observation("scan", (0.0, 0.0, 0.3), [[2.5, y, 0.3]], 1.0, 1.0)
            layer.update_costs(cm, now=1.0)
            expect = cleared or value != LETHAL_OBSTACLE
            assert (layer.grid[target] == FREE_SPACE) == expect, (offset, value)


def test_a_scan_is_projected_at_the_update_as_it_would_have_been_on_arrival(monkeypatch):
    """add_scan keeps the scan and projects it when an update uses it: a scan replaced by the next
    one before the update (observation_persistence 0) is never projected, and the update gives the
    same grid as the projection made at once (add_observation of scan_points, as before)."""
    from diffbot_nav_py.costmap import obstacle
    from diffbot_nav_py.costmap.layers import scan_points
    occupied = np.zeros((120, 120), dtype=bool)
    occupied[70:74, 40:90] = True
    info = GridInfo(0.05, 120, 120, -3.0, -3.0)
    first, a0, inc = _kinect_scan(occupied, info, 0.0, 0.0, math.pi / 2)
    second, _, _ = _kinect_scan(occupied, info, 0.1, 0.0, math.pi / 2 - 0.2)
    calls = []
    real = obstacle.scan_points
    monkeypatch.setattr(obstacle, "scan_points", lambda *a: calls.append(a) or real(*a))
    lazy = _layer(inf_is_valid=True)
    _scan_into(lazy, first, 0.0, 0.0, math.pi / 2, 1.0)
    kept = second.copy()
    _scan_into(lazy, second, 0.1, 0.0, math.pi / 2 - 0.2, 1.1)
    second[:] = 0.5                            # the caller reuses its array: the layer kept a copy
    assert calls == []                         # nothing projected yet
    cm = Costmap2D(info)
    lazy.update_costs(cm, now=1.2)
    assert len(calls) == 1                     # only the scan the update used
    eager = _layer(inf_is_valid=True)
    m = _pose(0.1, 0.0, math.pi / 2 - 0.2)
    local = scan_points(kept, a0, inc, RANGE_MIN, RANGE_MAX, True)
    world = np.column_stack([local, np.zeros(len(local))]) @ m[:3, :3].T + m[:3, 3]
    eager.add_observation("scan", m[:3, 3], world, 1.1, 1.1, scan_fan(m, a0, a0 + inc * (kept.size - 1), inc))
    cm2 = Costmap2D(info)
    eager.update_costs(cm2, now=1.2)
    assert (lazy.grid == LETHAL_OBSTACLE).sum() > 8
    np.testing.assert_array_equal(lazy.grid, eager.grid)
    np.testing.assert_array_equal(lazy.seen, eager.seen)
    assert [o.stamp for o in lazy.buffers["scan"].observations] == [1.1]
