"""The SLAM core's fast paths give the same numbers as the plain formulation they replace.

Registration's unordered free-cell tracing (maps.free_cells) against grid.trace_rays; the
matcher's bilinear lookups (in place, corner gathers, particle rows) against the textbook
formula; the whole filter with the corner table against the level-table path.
"""
import numpy as np
import pytest

from diffbot_nav_py.grid import GridInfo, trace_rays
from diffbot_nav_py.slam import GmappingConfig, GridSlam, Scan, laser_geometry
from diffbot_nav_py.slam import matcher
from diffbot_nav_py.slam.maps import ParticleMaps, free_cells
from diffbot_nav_py.slam.matcher import build_fields, hill_climb, score
from diffbot_nav_py.slam.scan import prepare_scan
from diffbot_nav_py.slam.synthetic import loop_trajectory, noisy_odometry, room_world, simulate_scans


def _rays(rng, n, b, info):
    ox = rng.uniform(info.origin_x + 1, info.origin_x + 3, (n, 1))
    oy = rng.uniform(info.origin_y + 1, info.origin_y + 3, (n, 1))
    a = rng.uniform(-np.pi, np.pi, (n, b))
    r = rng.uniform(0.0, 2.5, (n, b))
    r[:, :3] = [0.0, 1e-9, 0.05]            # zero length, tiny, within one cell
    a[:, 3:6] = [0.0, np.pi / 2, np.pi]      # axis-aligned
    return ox, oy, ox + r * np.cos(a), oy + r * np.sin(a)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_free_cells_are_the_cells_trace_rays_crosses(seed):
    rng = np.random.default_rng(seed)
    info = GridInfo(0.05, 90, 80, -0.3, 0.2)
    n, b = 4, 60
    ox, oy, px, py = _rays(rng, n, b, info)
    # some rays leave the grid: trace_rays keeps only the cells inside, so must free_cells
    px[:, -4:] += 3.0
    got = free_cells(info, np.broadcast_to(ox, px.shape), np.broadcast_to(oy, py.shape), px, py)
    cols, rows, ray = trace_rays(info, np.broadcast_to(ox, px.shape), np.broadcast_to(oy, py.shape), px, py)
    expected = (ray // b * info.height + rows) * info.width + cols
    assert got.size == expected.size           # each (ray, cell) once, as trace_rays gives it
    np.testing.assert_array_equal(np.sort(got), np.sort(expected))
    assert got.min() >= 0 and got.max() < n * info.height * info.width


def _reference_bilinear(fields, lut, x, y):
    """The textbook lookup: lut[level] at the four corners, interpolated (float32), null outside."""
    n, h, w = fields.level.shape
    u = (x - fields.x0) / fields.resolution - 0.5
    v = (y - fields.y0) / fields.resolution - 0.5
    c0, r0 = np.floor(u), np.floor(v)
    fu, fv = (u - c0).astype(np.float32), (v - r0).astype(np.float32)
    c0, r0 = c0.astype(np.int64), r0.astype(np.int64)
    inside = (c0 >= 0) & (c0 < w - 1) & (r0 >= 0) & (r0 < h - 1)
    part = np.arange(n).reshape((n,) + (1,) * (x.ndim - 1))
    base = np.where(inside, (part * h + r0) * w + c0, 0)
    flat = fields.level.reshape(-1)
    f00, f01, f10, f11 = (lut[flat[base + k]] for k in (0, 1, w, w + 1))
    top = f00 + (f01 - f00) * fu
    bottom = f10 + (f11 - f10) * fu
    return np.where(inside, top + (bottom - top) * fv, lut[-1])


def _random_fields(rng, n=5, h=40, w=50, kernel=2):
    maps = ParticleMaps(n, 0.05)
    maps.ensure(0.0, 0.0, w * 0.05 - 1e-6, h * 0.05 - 1e-6)
    occupied = rng.random(maps.hits.shape) < 0.05
    maps.visits[:] = 4
    maps.hits[:] = np.where(occupied, 4, 0)
    return build_fields(maps, 0.25, kernel, 0.05, 0.075, (0.0, 0.0, w * 0.05, h * 0.05))


def test_bilinear_lookups_equal_the_textbook_formula_bit_for_bit():
    rng = np.random.default_rng(3)
    fields = _random_fields(rng)
    n = fields.level.shape[0]
    # points inside, on cell borders, near and beyond the window's edges
    x = rng.uniform(-0.2, 2.7, (n, 6, 70))
    y = rng.uniform(-0.2, 2.2, (n, 6, 70))
    x[:, :, :5] = np.array([0.0, 0.025, 0.075, 2.475, 2.5])
    for lut in (fields.score_lut, fields.loglik_lut):
        np.testing.assert_array_equal(fields._bilinear(lut, x, y), _reference_bilinear(fields, lut, x, y))
    # rows looked up in other particles' fields, as the climb does for its active particles
    idx = np.array([4, 1, 1])
    np.testing.assert_array_equal(fields.score_at(x[:3], y[:3], idx), fields.subset(idx).score_at(x[:3], y[:3]))


def test_the_climb_is_the_same_with_and_without_the_corner_table(monkeypatch):
    rng = np.random.default_rng(4)
    world = room_world()
    maps = ParticleMaps(8, 0.05)
    geometry = laser_geometry((0.1, 0.0, 0.3), (0, 0, 0, 1), -0.5, 1.0 / 159, 160)
    truth = np.array([[2.0, 2.0, 0.3]])
    ranges = simulate_scans(world, truth, geometry.angles, 5.0, (geometry.x, geometry.y), 0.01, rng)[0]
    prepared = prepare_scan(Scan.from_geometry(geometry, ranges), 0.05, 5.0, 5.0)
    maps.register(np.repeat(truth, 8, axis=0), prepared)
    start = truth + rng.normal(0.0, [0.04, 0.04, 0.03], (8, 3))
    points = prepared.hit_points
    fields = build_fields(maps, 0.25, 1, 0.05, 0.075, (0.0, 0.0, 8.0, 7.0))
    fast = hill_climb(fields, start, points, 0.05, 0.05, 5)
    monkeypatch.setattr(matcher, "QUAD_VALUES_MAX", 0)       # force the level-table path
    slow_fields = build_fields(maps, 0.25, 1, 0.05, 0.075, (0.0, 0.0, 8.0, 7.0))
    slow = hill_climb(slow_fields, start, points, 0.05, 0.05, 5)
    assert slow_fields._score_quads is None and fields._score_quads is not None
    np.testing.assert_array_equal(fast[0], slow[0])
    np.testing.assert_array_equal(fast[1], slow[1])
    np.testing.assert_array_equal(score(fields, fast[0], points), fast[1])
