"""localization.scan_stitching: scans as one point set in a reference frame."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.geometry import compose
from diffbot_nav_py.localization.scan_stitching import stitch_scans


def test_stitch_drops_nan_inf_and_far_readings():
    headings = np.array([0.0, 0.5, 1.0, 1.5, 2.0, 2.5])
    ranges = np.array([1.0, np.nan, np.inf, -np.inf, 3.5, 2.0])
    pts = stitch_scans([((0.0, 0.0, 0.0), headings, ranges)], (0.0, 0.0, 0.0), voxel=None)
    expected = np.array([[math.cos(h) * r, math.sin(h) * r] for h, r in ((0.0, 1.0), (2.0, 3.5), (2.5, 2.0))])
    assert_allclose(pts, expected)
    pts = stitch_scans([((0.0, 0.0, 0.0), headings, ranges)], (0.0, 0.0, 0.0), voxel=None, max_range=3.0)
    assert_allclose(pts, expected[[0, 2]])
    assert stitch_scans([((0, 0, 0), headings, np.full(6, np.nan))], (0, 0, 0)).shape == (0, 2)
    assert stitch_scans([], (0, 0, 0)).shape == (0, 2)
    with pytest.raises(ValueError):
        stitch_scans([((0, 0, 0), headings, ranges[:3])], (0, 0, 0))

def test_stitch_composes_frames():
    world_point = np.array([2.0, 1.0])
    odom_a, odom_b = (0.3, -0.2, 0.4), (1.1, 0.5, 2.0)
    reference = (0.7, 0.1, -1.0)
    scans = []
    for odom in (odom_a, odom_b):
        # the point as this base pose sees it: heading and range in the base frame
        c, s = math.cos(odom[2]), math.sin(odom[2])
        dx, dy = world_point - odom[:2]
        local = (c * dx + s * dy, -s * dx + c * dy)
        scans.append((odom, np.array([math.atan2(local[1], local[0])]), np.array([math.hypot(*local)])))
    pts = stitch_scans(scans, reference, voxel=None)
    assert pts.shape == (2, 2)
    assert_allclose(pts[0], pts[1], atol=1e-12)
    # and it is the world point in the reference frame: reference o p == world point
    assert_allclose(compose(reference, (pts[0][0], pts[0][1], 0.0))[:2], world_point, atol=1e-12)

def test_stitch_voxel_thinning():
    rng = np.random.default_rng(0)
    headings = rng.uniform(-math.pi, math.pi, 4000)
    ranges = rng.uniform(0.5, 2.0, 4000)
    scans = [((0.0, 0.0, 0.0), headings, ranges)]
    raw = stitch_scans(scans, (0.0, 0.0, 0.0), voxel=None)
    thin = stitch_scans(scans, (0.0, 0.0, 0.0), voxel=0.1)
    keys = np.floor(thin / 0.1).astype(int)
    assert len(np.unique(keys, axis=0)) == len(thin)                        # one per voxel
    assert len(thin) == len(np.unique(np.floor(raw / 0.1).astype(int), axis=0))   # every voxel kept
    assert len(thin) < len(raw) / 2
    assert_allclose(stitch_scans(scans, (0.0, 0.0, 0.0), voxel=0.1), thin)  # deterministic
    # each kept point is the mean of the raw points of its voxel
    k0 = keys[0]
    members = raw[(np.floor(raw / 0.1).astype(int) == k0).all(axis=1)]
    assert_allclose(thin[0], members.mean(axis=0))
