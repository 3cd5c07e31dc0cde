"""depth_to_scan (the depthimage_to_laserscan algorithm) on hand-computed depth images."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_nav_py.depth_to_scan import (DepthToScanConfig, DepthToScanError, depth_to_metres,
                                          depth_to_scan, scan_geometry, scan_rows)

# a 5 px wide toy camera: fx = 2, cx = 2 -> columns at x/z = -1, -0.5, 0, 0.5, 1
FX, CX, CY = 2.0, 2.0, 1.0


def image(value, height=3, width=5):
    return np.full((height, width), value, dtype=np.float64)


def test_geometry_of_toy_camera():
    g = scan_geometry(5, FX, CX)
    assert_allclose([g.angle_min, g.angle_max, g.angle_increment],
                    [-math.pi / 4, math.pi / 4, math.pi / 8])
    assert g.count == 5


def test_geometry_of_upstream_fixture():
    # upstream gtest fixture: 640 px, fx 570.342, cx 314.5
    g = scan_geometry(640, 570.342, 314.5)
    assert_allclose(g.angle_max, math.atan(314.5 / 570.342))
    assert_allclose(g.angle_min, -math.atan(324.5 / 570.342))
    assert_allclose(g.angle_increment, (g.angle_max - g.angle_min) / 639)


def test_flat_wall_gives_horizontal_distance_per_bearing():
    # a wall 2 m ahead, perpendicular to the optical axis: column u sees it at
    # range 2*sqrt(1 + ((u-cx)/fx)^2) and bearing -atan((u-cx)/fx); column 0 (left) -> last bin
    _, ranges = depth_to_scan(image(2.0), FX, CX, CY)
    expected = [2 * math.sqrt(2), 2 * math.sqrt(1.25), 2.0, 2 * math.sqrt(1.25), 2 * math.sqrt(2)]
    assert_allclose(ranges, expected, rtol=1e-6)
    assert ranges.dtype == np.float32


def test_left_side_of_image_is_positive_angle():
    depth = image(np.nan)
    depth[:, 0] = 1.0            # only the leftmost column sees something
    g, ranges = depth_to_scan(depth, FX, CX, CY)
    assert np.isfinite(ranges[4]) and np.isnan(ranges[:4]).all()
    assert g.angle_min + 4 * g.angle_increment == pytest.approx(math.pi / 4)


def test_16uc1_millimetres_and_zero_invalid():
    raw = np.array([[0, 1000, 2000, 3000, 0]] * 3, dtype=np.uint16)
    depth = depth_to_metres(raw, "16UC1")
    _, ranges = depth_to_scan(depth, FX, CX, CY)
    assert np.isnan(ranges[0]) and np.isnan(ranges[4])
    assert_allclose(ranges[1:4], [3.0 * math.sqrt(1.25), 2.0, 1.0 * math.sqrt(1.25)], rtol=1e-6)


def test_unsupported_encoding_is_refused():
    with pytest.raises(DepthToScanError, match="unsupported encoding"):
        depth_to_metres(np.zeros((3, 5), np.uint8), "rgb8")


def test_rows_used_follow_cy_and_scan_height():
    assert scan_rows(6, 2.5, 1) == (2, 3)
    assert scan_rows(6, 2.5, 3) == (1, 4)
    depth = image(np.nan, height=6)
    depth[3, 2] = 1.0                          # one row below the scan row
    _, ranges = depth_to_scan(depth, FX, CX, 2.5)
    assert np.isnan(ranges[2])
    _, ranges = depth_to_scan(depth, FX, CX, 2.5, DepthToScanConfig(scan_height=3))
    assert ranges[2] == pytest.approx(1.0)
    with pytest.raises(DepthToScanError, match="too large"):
        depth_to_scan(depth, FX, CX, 2.5, DepthToScanConfig(scan_height=7))


def test_nearest_point_over_the_rows_wins():
    # upstream testScanHeight: stripes of 0.5 m and 3.0 m -> every valid range < 0.9 * 3.0
    depth = np.full((480, 640), 3.0)
    depth[::2] = 0.5
    for scan_height in (2, 5, 40, 100):
        _, ranges = depth_to_scan(depth, 570.342, 314.5, 235.5,
                                  DepthToScanConfig(scan_height=scan_height))
        assert np.isfinite(ranges).sum() > 600
        assert (ranges[np.isfinite(ranges)] < 0.9 * 3.0).all()


def test_out_of_range_is_nan_like_upstream_or_inf_with_use_inf():
    depth = image(np.nan)
    depth[:, 1] = 20.0          # beyond range_max 10
    depth[:, 2] = 0.1           # below range_min 0.45
    depth[:, 3] = 5.0
    _, ranges = depth_to_scan(depth, FX, CX, CY)
    # column u goes to bin 4 - u
    assert np.isnan(ranges[[0, 2, 3, 4]]).all()
    assert ranges[1] == pytest.approx(5.0 * math.sqrt(1.25))
    _, ranges = depth_to_scan(depth, FX, CX, CY, DepthToScanConfig(use_inf=True))
    assert ranges[3] == np.inf and ranges[2] == -np.inf
    assert ranges[1] == pytest.approx(5.0 * math.sqrt(1.25))
    assert np.isnan(ranges[0]) and np.isnan(ranges[4])  # invalid pixels never become Inf


def test_precedence_finite_beats_inf_beats_nan():
    depth = image(np.nan)
    depth[0, 2] = np.inf
    depth[1, 2] = 3.0                      # finite in range with an Inf above it
    depth[0, 1] = np.inf                   # only +Inf and NaN
    depth[0, 3] = np.inf
    depth[1, 3] = -np.inf                  # both infinities: -Inf (too close) wins
    cfg = DepthToScanConfig(scan_height=3)
    _, ranges = depth_to_scan(depth, FX, CX, CY, cfg)
    assert ranges[2] == pytest.approx(3.0)
    assert ranges[3] == np.inf
    assert ranges[1] == -np.inf
    assert np.isnan(ranges[0]) and np.isnan(ranges[4])


def test_all_nan_gives_all_nan_and_random_values_stay_in_range():
    _, ranges = depth_to_scan(np.full((480, 640), np.nan), 570.342, 314.5, 235.5)
    assert ranges.shape == (640,) and np.isnan(ranges).all()
    rng = np.random.default_rng(7)
    depth = rng.uniform(0.0, 0.5, (480, 640))
    cfg = DepthToScanConfig(scan_height=10)
    _, ranges = depth_to_scan(depth, 570.342, 314.5, 235.5, cfg)
    good = ranges[np.isfinite(ranges)]
    assert good.size > 0
    assert (good >= cfg.range_min).all() and (good <= cfg.range_max).all()


def test_positive_inf_image_is_never_negative_or_all_nan():
    _, ranges = depth_to_scan(np.full((480, 640), np.inf), 570.342, 314.5, 235.5)
    assert not np.isfinite(ranges).any()
    assert (ranges[~np.isnan(ranges)] > 0).all()
    assert np.isnan(ranges).mean() <= 0.8


def test_config_validation_names_the_parameter():
    with pytest.raises(ValueError, match="range_max"):
        DepthToScanConfig(range_min=2.0, range_max=1.0)
    with pytest.raises(ValueError, match="scan_height"):
        DepthToScanConfig(scan_height=0)
    assert DepthToScanConfig(output_frame_id="/camera_depth_frame").output_frame_id == \
        "camera_depth_frame"
