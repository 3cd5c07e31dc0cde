"""The driving policy for global localisation (experiments/explore.py), against a ray-cast world."""
import math

import numpy as np
import pytest

from diffbot_nav_py.experiments.explore import DRIVE, FACE, TURN, LocalisationDrive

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


def drive(policy, pose, steps, dt=0.1):
    """Integrate the policy's commands (unicycle), returning the poses visited."""
    x, y, yaw = pose
    visited = []
    for k in range(steps):
        policy.add_scan((x, y, yaw), FOV, box_scan((x, y, yaw)))
        v, w = policy.command((x, y, yaw), k * dt)
        assert abs(w) <= policy.turn_rate + 1e-9 and 0.0 <= v <= policy.speed
        x, y, yaw = x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw + w * dt
        visited.append((x, y, yaw))
    return np.array(visited)


def test_turns_a_full_turn_before_driving():
    policy = LocalisationDrive(turn_rate=0.5)
    path = drive(policy, (0.0, 0.0, 0.0), int(2 * math.pi / 0.5 / 0.1) - 2)
    assert policy.phase == TURN
    assert np.allclose(path[:, :2], 0.0)


def test_drives_down_the_open_corridor_not_into_the_side_wall():
    # a 10 x 3 m corridor along x: the open headings are +x and -x; the side walls are 1.5 m off
    policy = LocalisationDrive(turn_rate=0.5, speed=0.2, leg=1.0)
    path = drive(policy, (0.0, 0.0, 1.0), 400)
    assert policy.legs >= 1
    moved = path[-1, :2] - path[0, :2]
    assert abs(moved[0]) >= 0.9, moved          # a leg of about 1 m along the corridor
    assert abs(path[:, 1]).max() < 0.5          # never towards a side wall
    assert (np.abs(path[:, 0]) < 5.0 - 0.8 + 0.1).all()


def test_stops_a_leg_at_min_front_and_turns_again():
    # a short box: the open way is only 2 m long; the leg must end >= min_front from the wall
    policy = LocalisationDrive(turn_rate=0.5, speed=0.2, leg=5.0, min_front=0.8)
    path = drive(policy, (0.0, 0.0, 0.0), 600)
    assert policy.legs >= 1
    assert (np.abs(path[:, 0]) <= 5.0 - 0.8 + 0.05).all()


def test_does_not_drive_when_everything_is_close():
    # a 1.2 x 1.2 m box: nowhere is 0.2 m beyond min_front, so it keeps turning on the spot
    policy = LocalisationDrive(turn_rate=0.5)
    x = y = yaw = 0.0
    for k in range(500):
        policy.add_scan((x, y, yaw), FOV, box_scan((x, y, yaw), 0.6, 0.6))
        v, w = policy.command((x, y, yaw), k * 0.1)
        assert v == 0.0
        yaw += w * 0.1
    assert policy.phase == TURN and policy.legs == 0


def test_nan_and_inf_readings():
    policy = LocalisationDrive(bins=8)
    assert policy.best_heading() is None
    policy.add_scan((0.0, 0.0, 0.0), FOV, np.full(60, np.nan))      # no reading at all: nothing learnt
    assert policy.best_heading() is None
    policy.add_scan((0.0, 0.0, 0.0), FOV, np.full(60, np.inf))      # nothing within range: open
    policy.add_scan((0.0, 0.0, math.pi / 2), FOV, np.full(60, 1.0))
    heading, clearance = policy.best_heading()
    # the open bins (4 m) have a 1 m or an unseen neighbour: a bin is only as open as those
    assert clearance == pytest.approx(1.0)
    for yaw in np.arange(0.0, 2 * math.pi, math.pi / 8):
        policy.add_scan((0.0, 0.0, yaw), FOV, np.full(60, 2.0))
    policy.add_scan((0.0, 0.0, math.pi), FOV, np.full(60, np.inf))
    heading, clearance = policy.best_heading()
    assert abs(abs(heading) - math.pi) < math.radians(30) and clearance == pytest.approx(2.0)


def test_prefers_not_to_drive_straight_back():
    policy = LocalisationDrive(bins=36)
    policy._last_leg_heading = 0.0             # the last leg went along +x
    for yaw in np.arange(0.0, 2 * math.pi, math.radians(20)):
        reading = 3.0 if abs(math.cos(yaw)) > 0.9 else 1.0     # as open ahead as behind
        policy.add_scan((0.0, 0.0, yaw), np.zeros(1), np.array([reading]))
    heading, _ = policy.best_heading()
    assert abs(heading) < math.radians(30)


def test_phases_in_order():
    policy = LocalisationDrive(turn_rate=0.5, speed=0.2)
    phases = []
    x = y = yaw = 0.0
    for k in range(400):
        policy.add_scan((x, y, yaw), FOV, box_scan((x, y, yaw)))
        v, w = policy.command((x, y, yaw), k * 0.1)
        if not phases or phases[-1] != policy.phase:
            phases.append(policy.phase)
        x, y, yaw = x + v * 0.1 * math.cos(yaw), y + v * 0.1 * math.sin(yaw), yaw + w * 0.1
    assert phases[:4] == [TURN, FACE, DRIVE, TURN]


def test_rejects_too_few_bins():
    with pytest.raises(ValueError):
        LocalisationDrive(bins=2)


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
    from diffbot_nav_py.experiments.explore import ScanFit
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
