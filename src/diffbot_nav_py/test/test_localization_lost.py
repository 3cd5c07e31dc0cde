"""The lost check (localization/lost.py): ScanFit and LostMonitor, against a ray-cast box."""
import math

import numpy as np
import pytest

from diffbot_nav_py.localization.lost import LostMonitor, ScanFit
from diffbot_nav_py.mapio import OccupancyMap

FOV = np.radians(np.linspace(-28.5, 28.5, 60))   # the Kinect's 57 deg view


def box_scan(pose, half_x=5.0, half_y=1.5, max_range=4.0):
    """Ranges from pose inside an axis-aligned box centred on the origin; +Inf beyond max_range."""
    x, y, yaw = pose
    a = yaw + FOV
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (half_x - x) / c, np.where(c < 0, (-half_x - x) / c, np.inf))
        ty = np.where(s > 0, (half_y - y) / s, np.where(s < 0, (-half_y - y) / s, np.inf))
    r = np.minimum(tx, ty)
    return np.where(r > max_range, np.inf, r)


def box_grid(half_x=5.0, half_y=1.5, resolution=0.05):
    """Occupancy of the box's walls (one cell thick) on a grid centred on the origin."""
    from diffbot_nav_py.grid import GridInfo
    info = GridInfo(resolution, int(2 * half_x / resolution) + 3, int(2 * half_y / resolution) + 3,
                    -half_x - resolution, -half_y - resolution)
    xs, ys = info.cell_to_world(*np.meshgrid(np.arange(info.width), np.arange(info.height)))
    occupied = (np.abs(np.abs(xs) - half_x) < resolution / 2 + 1e-9) | (np.abs(np.abs(ys) - half_y) < resolution / 2 + 1e-9)
    occupied &= (np.abs(xs) <= half_x + 1e-9) & (np.abs(ys) <= half_y + 1e-9)
    return occupied, info


def turn_scans(pose, steps=12):
    x, y, yaw = pose
    return [((x, y, yaw + k * 2 * math.pi / steps), FOV, box_scan((x, y, yaw + k * 2 * math.pi / steps)))
            for k in range(steps)]


def test_scan_fit_tells_the_true_pose_from_a_wrong_one():
    occupied, info = box_grid()
    fit = ScanFit(occupied, info, tolerance=0.2)
    scans = turn_scans((1.0, 0.3, 0.2))
    share, count = fit.fit(scans)
    assert count > 300 and share > 0.95
    # the same scans placed 1 m along the corridor and turned by 30 deg: most endpoints miss
    wrong = [((p[0] + 1.0, p[1], p[2] + math.radians(30)), h, r) for p, h, r in scans]
    assert fit.fit(wrong)[0] < 0.5
    # endpoints off the grid count as misses; scans without a finite reading count for nothing
    off = [((p[0] + 20.0, p[1], p[2]), h, r) for p, h, r in scans]
    assert fit.fit(off)[0] == 0.0
    share, count = fit.fit([((0.0, 0.0, 0.0), FOV, np.full(60, np.nan))])
    assert count == 0 and math.isnan(share)


def box_map():
    occupied, info = box_grid()
    return OccupancyMap(np.where(occupied, 100, 0).astype(np.int8), info)


def feed(monitor, t0, seconds, true_path, estimate_offset=(0.0, 0.0, 0.0), rate=5.0):
    """Scans along ``true_path(t)`` (the box's own view), checked at the true pose shifted by
    ``estimate_offset`` (a confident but wrong estimate); returns the first time it says lost."""
    for k in range(int(seconds * rate)):
        t = t0 + k / rate
        pose = true_path(t)
        est = (pose[0] + estimate_offset[0], pose[1] + estimate_offset[1], pose[2] + estimate_offset[2])
        if monitor.add(t, est, FOV, box_scan(pose)):
            return t
    return None


def turning(t):
    return (1.0, 0.3, 0.4 * t)


def test_a_confident_wrong_estimate_is_lost_after_the_window():
    monitor = LostMonitor(box_map(), lost_fit=0.25, lost_time=5.0, min_points=100)
    assert feed(monitor, 0.0, 20.0, turning) is None                  # the true pose: never lost
    assert monitor.share() > 0.9
    # kidnapped: the estimate now 2 m and 90 deg away from where the robot really is
    lost_at = feed(monitor, 20.0, 20.0, turning, estimate_offset=(-2.0, 0.5, math.pi / 2))
    assert lost_at is not None and 20.0 + 0.8 * 5.0 - 0.5 <= lost_at <= 20.0 + 5.0 + 0.5


def test_a_robot_standing_behind_an_unmapped_obstacle_is_not_lost():
    monitor = LostMonitor(box_map(), lost_fit=0.25, lost_time=5.0, min_points=50)
    standing = lambda t: (1.0, 0.3, 0.2)                                # noqa: E731
    # the view is blocked by a person 0.8 m ahead: no reading fits, but the robot does not move
    for k in range(100):
        assert not monitor.add(k / 5.0, standing(0), FOV, np.full(60, 0.8))
    assert monitor.share() == 0.0
    # ... the same readings while it turns would count as lost
    for k in range(100, 200):
        if monitor.add(k / 5.0, turning(k / 5.0), FOV, np.full(60, 0.8)):
            break
    else:
        pytest.fail("a turning robot whose scans never fit was not called lost")


def test_no_readings_and_time_going_back():
    monitor = LostMonitor(box_map(), lost_time=2.0)
    for k in range(50):                               # NaN only (a covered camera): nothing to judge
        assert not monitor.add(k / 5.0, turning(k / 5.0), FOV, np.full(60, np.nan))
    assert monitor.share() is None
    monitor.add(10.0, turning(10.0), FOV, box_scan(turning(10.0)))
    monitor.add(3.0, turning(3.0), FOV, box_scan(turning(3.0)))        # a bag loop: start over
    assert len(monitor._rows) == 1
    with pytest.raises(ValueError, match="lost_fit"):
        LostMonitor(box_map(), lost_fit=1.5)
