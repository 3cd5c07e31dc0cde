"""grid.raycast_from (one origin, many rays; the simulator's fast path) equals grid.raycast."""
import numpy as np
from numpy.testing import assert_allclose

from diffbot_nav_py.grid import GridInfo, raycast, raycast_from


def random_map(seed, shape=(60, 80), fill=0.08):
    rng = np.random.default_rng(seed)
    occ = rng.random(shape) < fill
    occ[25:35, 40:42] = True                              # a wall
    return occ, GridInfo(0.05, shape[1], shape[0], -1.3, 0.7)


def test_matches_raycast_on_random_maps_and_poses():
    for seed in range(8):
        occ, info = random_map(seed)
        rng = np.random.default_rng(100 + seed)
        free = np.argwhere(~occ)
        for _ in range(5):
            r, c = free[rng.integers(len(free))]
            x, y = info.cell_to_world(c, r)
            x, y = float(x) + rng.uniform(-0.02, 0.02), float(y) + rng.uniform(-0.02, 0.02)
            angles = rng.uniform(-np.pi, np.pi, 200)
            for edge_hits in (False, True):
                for max_range in (0.7, 5.0):
                    expected = raycast(occ, info, x, y, angles, max_range, edge_hits=edge_hits)
                    got = raycast_from(occ, info, x, y, angles, max_range, edge_hits=edge_hits)
                    assert_allclose(got, expected, atol=1e-9)


def test_axis_aligned_rays_start_inside_and_outside():
    occ = np.zeros((10, 10), bool)
    occ[:, 7] = True
    info = GridInfo(0.1, 10, 10)
    a = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])
    assert_allclose(raycast_from(occ, info, 0.25, 0.55, a, 5.0), [0.45, 5.0, 5.0, 5.0])
    assert_allclose(raycast_from(occ, info, 0.25, 0.55, a, 5.0, edge_hits=True), [0.45, 0.45, 0.25, 0.55])
    assert_allclose(raycast_from(occ, info, 0.75, 0.5, a, 5.0), 0.0)          # inside a wall
    assert_allclose(raycast_from(occ, info, -1.0, 0.5, a, 5.0), 5.0)          # outside the grid
    assert raycast_from(occ, info, 0.25, 0.55, np.zeros((2, 3)), 5.0).shape == (2, 3)


def test_matches_raycast_for_narrow_fans_like_a_camera():
    for seed in range(6):
        occ, info = random_map(seed, fill=0.04)
        rng = np.random.default_rng(200 + seed)
        free = np.argwhere(~occ)
        for _ in range(6):
            r, c = free[rng.integers(len(free))]
            x, y = (float(v) for v in info.cell_to_world(c, r))
            mid = rng.uniform(-np.pi, np.pi)
            angles = mid + np.linspace(-0.5, 0.5, 160)       # 57° like the Kinect
            expected = raycast(occ, info, x, y, angles, 5.0, edge_hits=True)
            assert_allclose(raycast_from(occ, info, x, y, angles, 5.0, edge_hits=True), expected,
                            atol=1e-9)
