"""grid.py: indexing round trips, ray casting and tracing against hand-computed answers."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from diffbot_nav_py.grid import GridInfo, distance_field, raycast, trace_rays


def box_world(n=20, res=0.1):
    """n x n cells of res with a one-cell wall all around."""
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ, GridInfo(res, n, n, 0.0, 0.0)


def test_world_cell_round_trip():
    info = GridInfo(0.05, 40, 30, -1.0, 2.0)
    cols, rows = np.meshgrid(np.arange(40), np.arange(30))
    x, y = info.cell_to_world(cols, rows)
    c2, r2 = info.world_to_cell(x, y)
    assert_array_equal(c2, cols)
    assert_array_equal(r2, rows)
    assert info.world_to_cell(-1.0, 2.0) == (0, 0)
    assert info.world_to_cell(-1.0001, 2.0)[0] == -1
    assert info.in_bounds(39, 29) and not info.in_bounds(40, 0) and not info.in_bounds(0, -1)
    assert info.index(3, 2) == 3 + 2 * 40
    assert info.shape == (30, 40)


def test_grid_info_validation():
    with pytest.raises(ValueError, match="resolution"):
        GridInfo(0.0, 10, 10)
    with pytest.raises(ValueError, match="size"):
        GridInfo(0.1, 2.5, 10)


def test_raycast_axis_aligned():
    occ, info = box_world()
    # from the centre (1, 1): inner faces of the walls are at 0.1 and 1.9
    r = raycast(occ, info, 1.0, 1.0, np.array([0.0, math.pi / 2, math.pi, -math.pi / 2]), 5.0)
    assert_allclose(r, [0.9, 0.9, 0.9, 0.9], atol=1e-9)


def test_raycast_diagonal_and_max_range():
    occ, info = box_world()
    r = raycast(occ, info, 1.0, 1.0, math.pi / 4, 5.0)
    assert_allclose(r, 0.9 * math.sqrt(2), atol=1e-9)   # into the corner cell
    assert raycast(occ, info, 1.0, 1.0, 0.0, 0.5) == 0.5
    # a grid with no walls: leaving the grid is a miss, or a hit at the edge with edge_hits
    free = np.zeros((10, 10), dtype=bool)
    info2 = GridInfo(0.1, 10, 10)
    assert raycast(free, info2, 0.5, 0.5, 0.0, 3.0) == 3.0
    assert_allclose(raycast(free, info2, 0.5, 0.5, 0.0, 3.0, edge_hits=True), 0.5)


def test_raycast_start_inside_obstacle_and_outside_grid():
    occ, info = box_world()
    assert raycast(occ, info, 0.05, 1.0, 0.0, 5.0) == 0.0
    assert raycast(occ, info, -3.0, 1.0, 0.0, 5.0) == 5.0


def test_raycast_broadcast_poses_by_beams():
    occ, info = box_world()
    xs = np.array([[0.5], [1.0], [1.5]])
    beams = np.array([[0.0, math.pi]])
    r = raycast(occ, info, xs, 1.0, beams, 5.0)
    assert r.shape == (3, 2)
    assert_allclose(r, [[1.4, 0.4], [0.9, 0.9], [0.4, 1.4]], atol=1e-9)


def test_raycast_matches_brute_force_marching():
    rng = np.random.default_rng(7)
    occ = rng.random((30, 30)) < 0.08
    info = GridInfo(0.1, 30, 30, -1.5, -1.5)
    x = rng.uniform(-1.4, 1.4, 200)
    y = rng.uniform(-1.4, 1.4, 200)
    a = rng.uniform(-math.pi, math.pi, 200)
    r = raycast(occ, info, x, y, a, 2.0)
    ts = np.arange(0.0, 2.0, 0.0005)
    for i in range(200):
        c, rr = info.world_to_cell(x[i] + ts * math.cos(a[i]), y[i] + ts * math.sin(a[i]))
        ok = info.in_bounds(c, rr)
        hits = np.flatnonzero(ok & occ[np.clip(rr, 0, 29), np.clip(c, 0, 29)])
        first_out = np.flatnonzero(~ok)
        expected = ts[hits[0]] if hits.size and (not first_out.size or hits[0] < first_out[0]) else 2.0
        assert abs(r[i] - expected) < 0.001, (i, r[i], expected)


def test_trace_rays_cells_in_order_without_end():
    info = GridInfo(1.0, 10, 10)
    cols, rows, ray = trace_rays(info, [0.5, 0.5], [0.5, 0.5], [4.5, 0.5], [0.5, 3.5])
    assert_array_equal(cols[ray == 0], [0, 1, 2, 3])
    assert_array_equal(rows[ray == 0], [0, 0, 0, 0])
    assert_array_equal(cols[ray == 1], [0, 0, 0])
    assert_array_equal(rows[ray == 1], [0, 1, 2])
    # a diagonal visits one cell per boundary crossing: |dc| + |dr| cells, 4-connected
    cols, rows, ray = trace_rays(info, 0.5, 0.5, 3.7, 2.2)
    assert len(cols) == 3 + 2
    steps = np.abs(np.diff(cols)) + np.abs(np.diff(rows))
    assert_array_equal(steps, 1)
    assert (cols[-1], rows[-1]) != (3, 2)


def test_trace_rays_unordered_holds_the_same_pairs():
    info = GridInfo(0.1, 40, 30, -1.0, -1.0)
    rng = np.random.default_rng(4)
    x0, y0 = rng.uniform(-0.9, 2.9, 50), rng.uniform(-0.9, 1.9, 50)
    x1, y1 = rng.uniform(-1.5, 3.5, 50), rng.uniform(-1.5, 2.5, 50)
    ordered = trace_rays(info, x0, y0, x1, y1)
    loose = trace_rays(info, x0, y0, x1, y1, ordered=False)
    assert len(loose[0]) == len(ordered[0]) > 100
    key = lambda c, r, i: sorted(zip(i.tolist(), c.tolist(), r.tolist()))  # noqa: E731
    assert key(*loose) == key(*ordered)
    assert not np.all(np.diff(loose[2]) >= 0)     # really not sorted by ray


def test_trace_rays_clips_to_grid_and_degenerate():
    info = GridInfo(1.0, 5, 5)
    cols, rows, _ = trace_rays(info, -2.5, 0.5, 3.5, 0.5)
    assert_array_equal(cols, [0, 1, 2])
    cols, rows, ray = trace_rays(info, 1.2, 1.2, 1.7, 1.9)   # same cell: nothing
    assert cols.size == 0 and ray.size == 0


def test_distance_field():
    occ = np.zeros((5, 7), dtype=bool)
    occ[2, 3] = True
    d = distance_field(occ, 0.5)
    assert d[2, 3] == 0.0
    assert_allclose(d[2, 5], 1.0)
    assert_allclose(d[0, 1], 0.5 * math.hypot(2, 2))
    assert_allclose(distance_field(occ, 0.5, max_dist=0.6).max(), 0.6)
    assert np.isinf(distance_field(np.zeros((3, 3), bool), 0.1)).all()
