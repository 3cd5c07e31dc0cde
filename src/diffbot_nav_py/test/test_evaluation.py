"""evaluation: map precision/recall, trajectory errors, path length."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_nav_py.evaluation import (interpolate_poses, map_precision_recall, path_length, rmse,
                                       trajectory_errors)
from diffbot_nav_py.grid import GridInfo


def room(n=40):
    occ = np.zeros((n, n), dtype=bool)
    occ[5, 5:35] = occ[34, 5:35] = occ[5:35, 5] = occ[5:35, 34] = True
    return occ


def test_identical_map_scores_one():
    info = GridInfo(0.05, 40, 40)
    s = map_precision_recall(room(), info, room(), info)
    assert s.precision == 1.0 and s.recall == 1.0 and s.map_cells == s.truth_cells


def test_shift_within_and_beyond_tolerance():
    info = GridInfo(0.05, 40, 40)
    shifted = np.roll(room(), 2, axis=1)
    s = map_precision_recall(shifted, info, room(), info, tolerance_cells=2)
    assert s.precision == 1.0 and s.recall == 1.0
    shifted = np.roll(room(), 4, axis=1)
    s = map_precision_recall(shifted, info, room(), info, tolerance_cells=2)
    assert s.precision < 0.8 and s.recall < 0.8


def test_missing_wall_lowers_recall_not_precision_and_observed_mask():
    info = GridInfo(0.05, 40, 40)
    partial = room()
    partial[34, :] = False                      # the top wall was never mapped
    s = map_precision_recall(partial, info, room(), info)
    # of the 30 top-wall cells only columns 5, 6 and 33, 34 lie within 2 cells of the side walls
    assert s.precision == 1.0 and s.recall == pytest.approx((116 - 26) / 116)
    observed = np.zeros((40, 40), dtype=bool)
    observed[:30, :] = True                     # the robot never saw the top part
    s = map_precision_recall(partial, info, room(), info, observed=observed)
    assert s.recall == 1.0


def test_truth_on_a_finer_grid():
    fine = GridInfo(0.025, 80, 80)
    truth = np.kron(room(), np.ones((2, 2), dtype=bool))
    s = map_precision_recall(room(), GridInfo(0.05, 40, 40), truth, fine)
    assert s.precision == 1.0 and s.recall == 1.0


def test_interpolation_across_pi_and_errors():
    t = np.array([0.0, 1.0])
    poses = np.array([[0.0, 0.0, math.pi - 0.1], [1.0, 2.0, -math.pi + 0.1]])
    mid = interpolate_poses(t, poses, np.array([0.5]))[0]
    assert_allclose(mid[:2], [0.5, 1.0])
    assert abs(abs(mid[2]) - math.pi) < 1e-9
    pos, yaw = trajectory_errors(np.array([0.5, 2.0]), np.array([[0.5, 1.3, math.pi]]).repeat(2, 0), t, poses)
    assert_allclose(pos, [0.3])            # the estimate at t=2 is outside the truth: dropped
    assert_allclose(yaw, [0.0], atol=1e-9)
    assert rmse(np.array([3.0, 4.0])) == pytest.approx(math.sqrt(12.5))
    assert path_length(np.array([[0, 0, 0], [3, 4, 0], [3, 5, 1]])) == 6.0


def test_map_in_another_frame():
    """A SLAM map anchored at the robot's start pose (1.0, 0.5, 90 deg) in the world."""
    from diffbot_base.geometry import compose, inverse
    world_info = GridInfo(0.05, 40, 40)
    start = (1.0, 0.5, math.pi / 2)
    # build the map in the start frame: rotate the world's walls into it
    tr, tc = np.nonzero(room())
    wx, wy = world_info.cell_to_world(tc, tr)
    local = compose(inverse(start), np.stack([wx, wy, np.zeros_like(wx)], 1))
    map_info = GridInfo(0.05, 60, 60, -1.5, -1.5)
    c, r = map_info.world_to_cell(local[:, 0], local[:, 1])
    m = np.zeros((60, 60), dtype=bool)
    m[r, c] = True
    s = map_precision_recall(m, map_info, room(), world_info, map_in_truth=start)
    assert s.precision == 1.0 and s.recall == 1.0
    s = map_precision_recall(m, map_info, room(), world_info)          # frames ignored: poor
    assert s.precision < 0.5
    assert_allclose(compose(start, compose(inverse(start), [0.3, -0.2, 1.0])), [0.3, -0.2, 1.0], atol=1e-12)
