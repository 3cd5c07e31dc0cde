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


def stepwise_trace_rays(info, x0, y0, x1, y1):
    """The previous trace_rays loop (subset of still-active rays each step, argsort at the end):
    the oracle for the masked, table-based traversal."""
    from diffbot_nav_py.grid import segment_setup
    x0, (col, row, step_c, step_r, t_max_c, t_max_r, t_delta_c, t_delta_r), end_c, end_r, remaining = \
        segment_setup(info, x0, y0, x1, y1)
    ray = np.arange(x0.size)
    out_c, out_r, out_i = [np.zeros(0, int)], [np.zeros(0, int)], [np.zeros(0, int)]
    active = remaining > 0
    while True:
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        c, r = col[idx], row[idx]
        inb = info.in_bounds(c, r)
        out_c.append(c[inb])
        out_r.append(r[inb])
        out_i.append(ray[idx][inb])
        along_c = t_max_c[idx] < t_max_r[idx]
        col[idx] = c + np.where(along_c, step_c[idx], 0)
        row[idx] = r + np.where(along_c, 0, step_r[idx])
        t_max_c[idx] += np.where(along_c, t_delta_c[idx], 0.0)
        t_max_r[idx] += np.where(along_c, 0.0, t_delta_r[idx])
        remaining[idx] -= 1
        active[idx] = (remaining[idx] > 0) & ~((col[idx] == end_c[idx]) & (row[idx] == end_r[idx]))
    cols, rows, rays = np.concatenate(out_c), np.concatenate(out_r), np.concatenate(out_i)
    order = np.argsort(rays, kind="stable")
    return cols[order], rows[order], rays[order]


@pytest.mark.parametrize("seed", range(12))
def test_trace_rays_equals_the_stepwise_traversal(seed):
    rng = np.random.default_rng(seed)
    info = GridInfo(0.05 * (1 + seed % 3), 50 + seed, 40 + 2 * seed, origin_x=-0.7 * seed, origin_y=0.3 * (seed % 5))
    n = 20000 if seed == 11 else int(rng.integers(1, 700))     # seed 11: several chunks of rays
    x0, y0 = rng.uniform(-3, 5, n), rng.uniform(-3, 5, n)
    x1, y1 = x0 + rng.normal(0, 2, n), y0 + rng.normal(0, 2, n)
    if seed % 4 == 0:                          # zero-length, axis-aligned, on a cell boundary
        x1[:3] = x0[:3]
        y1[1] = y0[1]
        x0[3] = np.floor(x0[3] / info.resolution) * info.resolution + info.origin_x
    if seed % 5 == 0:                          # one origin (a scan)
        x0[:], y0[:] = 0.5, 0.5
    got = trace_rays(info, x0, y0, x1, y1)
    want = stepwise_trace_rays(info, x0, y0, x1, y1)
    for g, w in zip(got, want):
        assert_array_equal(g, w)
    assert got[0].size > 0


@pytest.mark.parametrize("seed", range(6))
def test_trace_rays_ties_on_cell_corners_as_the_stepwise_traversal(seed):
    """Rays between cell corners and half cells (exact diagonals, axis-aligned rays, crossings of a
    column and a row line at the same time): trace_rays merges the two kinds of crossing by time,
    and a tie must go to the row step as in the loop."""
    rng = np.random.default_rng(100 + seed)
    res = (0.05, 0.1, 1.0)[seed % 3]
    info = GridInfo(res, 30 + seed, 25, origin_x=-0.4 * seed * res, origin_y=0.25 * res)
    n = 600
    q = res * 0.5 * rng.integers(-6, 70, (4, n))
    x0, y0 = info.origin_x + q[0], info.origin_y + q[1]
    x1, y1 = info.origin_x + q[2], info.origin_y + q[3]
    k, d = rng.integers(0, 30, n), rng.choice([-1, 0, 1], (2, n))
    x1[::2], y1[::2] = (x0 + d[0] * k * res)[::2], (y0 + d[1] * k * res)[::2]
    got = trace_rays(info, x0, y0, x1, y1)
    want = stepwise_trace_rays(info, x0, y0, x1, y1)
    for g, w in zip(got, want):
        assert_array_equal(g, w)
    assert got[0].size > 0
