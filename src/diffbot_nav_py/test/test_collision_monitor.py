"""Collision monitor: zones, approach by time to collision, escaping, and no contact in closed loop."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.kinematics import integrate_arc
from diffbot_nav_py.costmap.footprint import place, polygon_cells
from diffbot_nav_py.safety.collision_monitor import (APPROACH, FREE, NO_DATA, SLOWDOWN, STOP,
                                                     CollisionMonitor, CollisionMonitorConfig,
                                                     distance_to_polygon, pad_polygon,
                                                     points_in_polygon, scan_time, scan_to_points)

SQUARE = np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0], [1.0, -1.0]])


def wall(x, half_width=0.3, n=30):
    """A row of points across the path at distance x ahead of the base centre."""
    return np.stack([np.full(n, x), np.linspace(-half_width, half_width, n)], axis=1)


def monitor(points, **kw):
    m = CollisionMonitor(CollisionMonitorConfig(**kw))
    m.update_points(points, 0.0)
    return m


def test_polygon_helpers():
    inside = points_in_polygon(np.array([[0, 0], [0.99, -0.99], [1.01, 0], [0, -2]]), SQUARE)
    assert inside.tolist() == [True, True, False, False]
    assert_allclose(distance_to_polygon(np.array([[0, 0], [3, 0], [2, 2]]), SQUARE), [0, 2, math.sqrt(2)])
    assert_allclose(pad_polygon(SQUARE, 0.5), SQUARE * 1.5)
    # batched points (T, N, 2)
    assert points_in_polygon(np.zeros((3, 4, 2)), SQUARE).shape == (3, 4)


def test_scan_to_points_drops_invalid():
    pts = scan_to_points(np.array([1.0, np.nan, np.inf, 0.01, 2.0]), -math.pi / 2, math.pi / 4, 0.05, 5.0)
    assert_allclose(pts, [[0.0, -1.0], [2.0 * math.cos(math.pi / 2), 2.0]], atol=1e-12)


def test_no_or_stale_data_stops():
    m = CollisionMonitor()
    assert m.check(0.2, 0.0, 0.0).state == NO_DATA
    m.update_points(wall(3.0), 0.0)
    assert m.check(0.2, 0.0, 0.2).state == FREE
    v = m.check(0.2, 0.0, 0.6)
    assert v.state == NO_DATA and v.v == 0.0


def test_a_scan_counts_for_when_it_was_taken():
    assert scan_time(10.0, 10.3) == 10.0          # 0.3 s in transit: 0.3 s old
    assert scan_time(0.0, 10.3) == 10.3           # no stamp: now
    assert scan_time(10.5, 10.3) == 10.3          # from the future (a clock ahead): now
    assert scan_time(float("nan"), 10.3) == 10.3


def test_late_scan_shortens_the_time_to_collision():
    """A scan that arrives late (a starved CPU) is as old as its stamp says: the robot has been
    moving since, so it is slowed more, and a scan older than source_timeout stops it."""
    fresh = monitor(wall(0.65)).check(0.5, 0.0, 0.0)
    late = monitor(wall(0.65)).check(0.5, 0.0, 0.3)
    assert fresh.state == late.state == APPROACH
    assert late.time_to_collision == pytest.approx(fresh.time_to_collision - 0.3)
    assert late.v < fresh.v - 0.05
    stale = monitor(wall(0.65)).check(0.5, 0.0, 0.55)
    assert stale.state == NO_DATA and stale.v == 0.0


def test_far_obstacle_is_free():
    v = monitor(wall(3.0)).check(0.2, 0.1, 0.0)
    assert v.state == FREE and v.v == 0.2 and v.omega == 0.1


def test_approach_scales_by_time_to_collision():
    # wall 0.5 m beyond the front edge (x = 0.15): at 0.5 m/s contact after ~1.0 s
    v = monitor(wall(0.65)).check(0.5, 0.0, 0.0)
    assert v.state == APPROACH
    assert v.time_to_collision == pytest.approx(1.0, abs=0.1 + 1e-9)
    assert v.v == pytest.approx(0.5 * v.time_to_collision / 1.5)
    # turning at the same time keeps the curvature
    v = monitor(wall(0.65, half_width=2.0)).check(0.5, 0.2, 0.0)
    assert v.omega / v.v == pytest.approx(0.4)


def test_slowdown_zone():
    v = monitor(wall(0.32)).check(0.05, 0.0, 0.0)   # 0.17 m ahead, slowly: no collision within 1.5 s
    assert v.state == SLOWDOWN and v.scale == 0.4 and v.v == pytest.approx(0.02)


def test_stop_zone_and_backing_out():
    m = monitor(wall(0.18))
    assert m.check(0.1, 0.0, 0.0).state == STOP
    assert m.check(0.0, 0.5, 0.0).state == STOP       # the front corners would swing closer
    back = m.check(-0.1, 0.0, 0.0)
    assert back.state == SLOWDOWN and back.v == pytest.approx(-0.04)
    # a single noisy point is ignored (min_points 2)
    assert monitor(np.array([[0.17, 0.0]])).check(0.1, 0.0, 0.0).state != STOP


def test_obstacle_behind_does_not_block_forward():
    v = monitor(wall(-0.5)).check(0.3, 0.0, 0.0)
    assert v.state == FREE and v.v == 0.3


def test_closed_loop_never_touches_an_obstacle():
    """A robot driven at constant commands into random obstacles stops before contact."""
    rng = np.random.default_rng(5)
    cfg = CollisionMonitorConfig()
    footprint = np.asarray(cfg.footprint)
    dt = 0.05
    for trial in range(20):
        obstacle = np.array([rng.uniform(0.3, 1.5), rng.uniform(-0.4, 0.4)]) + rng.normal(0, 0.02, (10, 2))
        cmd = (rng.uniform(0.1, 0.5), rng.uniform(-0.5, 0.5))
        m = CollisionMonitor(cfg)
        x = y = yaw = 0.0
        for step in range(120):
            c, s = math.cos(yaw), math.sin(yaw)
            d = obstacle - np.array([x, y])
            local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
            assert distance_to_polygon(local, footprint).min() > 0.0, f"contact in trial {trial}"
            m.update_points(local, step * dt)
            verdict = m.check(*cmd, step * dt)
            x, y, yaw = integrate_arc(x, y, yaw, verdict.v * dt, verdict.omega * dt)
        assert verdict.v == 0.0 or m.time_to_collision(*cmd) == float("inf")


# --- update_scan: blind scans and the near memory ------------------------------------------------

KINECT = dict(angle_min=-0.497, angle_increment=0.994 / 159, range_min=0.45, range_max=4.0)
LASER_AT = np.array([[1, 0, 0, 0.10], [0, 1, 0, -0.02], [0, 0, 1, 0.375], [0, 0, 0, 1.0]])  # the URDF's Kinect


def kinect_scan(disc_x, disc_y, radius, laser_pose, n=160):
    """Ranges of a Kinect-like scan (NaN closer than range_min, +Inf beyond range_max) seeing one
    disc (centre in the world) from the laser pose (x, y, yaw) in the world."""
    lx, ly, lyaw = laser_pose
    a = lyaw + KINECT["angle_min"] + KINECT["angle_increment"] * np.arange(n)
    dx, dy = disc_x - lx, disc_y - ly
    along = dx * np.cos(a) + dy * np.sin(a)
    off2 = dx * dx + dy * dy - along ** 2
    hit = (off2 <= radius ** 2) & (along > 0)
    r = np.where(hit, along - np.sqrt(np.maximum(radius ** 2 - off2, 0.0)), np.inf)
    r = np.where(r > KINECT["range_max"], np.inf, r)
    r = np.where(r < KINECT["range_min"], np.nan, r)
    r[::23] = np.nan          # depthimage_to_laserscan leaves the odd angular bin empty (NaN)
    return r


def drive_at_disc(cfg, disc=(0.65, 0.0), radius=0.05, v=0.15, steps=200, dt=0.05, remove_at=None, odom_noise=0.0):
    """Closed loop: the robot drives at v towards a post its Kinect loses in the 0.45 m dead zone.
    Returns (smallest gap [m], final verdict, x travelled)."""
    m = CollisionMonitor(cfg)
    rng = np.random.default_rng(3)
    footprint = np.asarray(cfg.footprint)
    x = y = yaw = 0.0
    gap = float("inf")
    ring = radius * np.stack([np.cos(np.linspace(0, 2 * np.pi, 64)), np.sin(np.linspace(0, 2 * np.pi, 64))], 1)
    for step in range(steps):
        present = remove_at is None or step < remove_at
        c, s = math.cos(yaw), math.sin(yaw)
        d = np.array(disc) + ring - np.array([x, y])
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
        if present:
            gap = min(gap, float(distance_to_polygon(local, footprint).min()))
        laser = (x + c * 0.10 + s * 0.02, y + s * 0.10 - c * 0.02, yaw)
        ranges = kinect_scan(*disc, radius, laser) if present else kinect_scan(50.0, 0.0, 0.01, laser)
        odom = np.array([x, y, yaw]) + odom_noise * rng.standard_normal(3) * [1.0, 1.0, 2.0]
        m.update_scan(ranges, KINECT["angle_min"], KINECT["angle_increment"], KINECT["range_min"],
                      KINECT["range_max"], LASER_AT, odom, step * dt)
        verdict = m.check(v, 0.0, step * dt)
        x, y, yaw = integrate_arc(x, y, yaw, verdict.v * dt, verdict.omega * dt)
    return gap, verdict, x


def test_blind_scan_is_no_data():
    m = CollisionMonitor()
    args = (KINECT["angle_min"], KINECT["angle_increment"], KINECT["range_min"], KINECT["range_max"], LASER_AT)
    assert m.update_scan(np.full(160, 2.0), *args, (0, 0, 0), 0.0).accepted
    assert m.check(0.1, 0.0, 0.1).state == FREE
    mostly_nan = np.full(160, np.nan)
    mostly_nan[:10] = 2.0
    r = m.update_scan(mostly_nan, *args, (0, 0, 0), 0.3)
    assert not r.accepted and r.nan_fraction == pytest.approx(150 / 160)
    assert not m.update_scan(np.full(160, np.nan), *args, (0, 0, 0), 0.4).accepted
    assert not m.update_scan(np.zeros(0), *args, (0, 0, 0), 0.45).accepted
    assert m.check(0.1, 0.0, 0.45).state == FREE          # the last trusted scan is still recent
    v = m.check(0.1, 0.0, 0.6)                              # ... then it is not: stop
    assert v.state == NO_DATA and v.v == 0.0
    # blind scans keep coming: turning on the spot and backing away pass, forward does not;
    # a forward arc keeps only its turn
    assert (m.check(0.0, 0.5, 0.6).omega, m.check(-0.1, 0.2, 0.6).v) == (0.5, -0.1)
    arc = m.check(0.05, -0.25, 0.6)
    assert arc.state == NO_DATA and (arc.v, arc.omega) == (0.0, -0.25)
    assert m.check(0.1, 0.0, 0.6).v == 0.0
    # a silent scan (no blind scan either): nothing passes
    assert m.check(0.0, 0.5, 1.2).omega == 0.0 and m.check(-0.1, 0.0, 1.2).v == 0.0
    half = np.full(160, np.nan)
    half[::2] = 3.0
    assert m.update_scan(half, *args, (0, 0, 0), 0.7).accepted      # half NaN: still data
    assert m.check(0.1, 0.0, 0.7).state == FREE
    off = CollisionMonitor(CollisionMonitorConfig(max_nan_fraction=1.0))
    assert off.update_scan(np.full(160, np.nan), *args, (0, 0, 0), 0.0).accepted


def test_near_memory_stops_before_an_obstacle_in_the_dead_zone():
    gap, verdict, _ = drive_at_disc(CollisionMonitorConfig())
    assert gap > 0.0 and verdict.state == STOP and verdict.v == 0.0
    # without the memory the disc vanishes into the Kinect's dead zone and the robot touches it
    gap_off, _, _ = drive_at_disc(CollisionMonitorConfig(near_memory_range=0.0))
    assert gap_off <= 0.0


def test_near_memory_survives_pose_errors_between_scans(monkeypatch):
    # odometry off by ~1 cm / 0.02 rad from scan to scan (a scan matched with a slightly wrong pose)
    gap, verdict, _ = drive_at_disc(CollisionMonitorConfig(), odom_noise=0.01)
    assert gap > 0.0 and verdict.v == 0.0
    # checking only the one beam on each point's bearing erodes the post from its edges
    import diffbot_nav_py.safety.collision_monitor as cm
    monkeypatch.setattr(cm, "MEMORY_BEARING_TOLERANCE", 0.0)
    gap_one_beam, _, _ = drive_at_disc(CollisionMonitorConfig(), odom_noise=0.01)
    assert gap_one_beam <= 0.0


def test_near_memory_ignores_the_odd_empty_bin(monkeypatch):
    # the post is removed: the empty bins of the scan (NaN) must not keep it (a ghost that stops the
    # robot for good); with all beams required to see through, they would
    _, verdict, x = drive_at_disc(CollisionMonitorConfig(), steps=300, remove_at=150)
    assert verdict.state == FREE and x > 1.0
    import diffbot_nav_py.safety.collision_monitor as cm
    monkeypatch.setattr(cm, "MEMORY_SEEN_FRACTION", 1.0)
    _, verdict_all, x_all = drive_at_disc(CollisionMonitorConfig(), steps=300, remove_at=150)
    assert verdict_all.v == 0.0 and x_all < 0.5


def test_near_memory_forgets_what_the_scan_sees_through():
    # the disc is removed while the robot waits in front of it: the beams see free space, it moves on
    _, verdict, x = drive_at_disc(CollisionMonitorConfig(), steps=300, remove_at=150)
    assert verdict.state == FREE and verdict.v == pytest.approx(0.15)
    assert x > 1.0


def test_near_memory_follows_odometry_and_keeps_points_out_of_view():
    m = CollisionMonitor()
    args = (KINECT["angle_min"], KINECT["angle_increment"], KINECT["range_min"], KINECT["range_max"], LASER_AT)
    ranges = kinect_scan(0.6, 0.0, 0.05, (0.1, -0.02, 0.0))
    assert np.isfinite(ranges).sum() >= 2
    m.update_scan(ranges, *args, (0.0, 0.0, 0.0), 0.0)
    # the robot turned by 90 degrees in place: the post is out of view, but 0.6 m ahead of where it was
    m.update_scan(np.full(160, np.inf), *args, (0.0, 0.0, math.pi / 2), 0.1)
    assert len(m.points) >= 2
    assert_allclose(np.median(m.points, axis=0), [0.0, -0.55], atol=0.03)   # now on the right
    # out of view it is kept for near_memory_time (2 s) only
    m.update_scan(np.full(160, np.inf), *args, (0.0, 0.0, math.pi / 2), 1.9)
    assert len(m.points) >= 2
    m.update_scan(np.full(160, np.inf), *args, (0.0, 0.0, math.pi / 2), 2.1)
    assert len(m.points) == 0
    # seen from far away (beyond near_memory_range) it is forgotten
    m.update_scan(ranges, *args, (0.0, 0.0, 0.0), 2.2)
    m.update_scan(np.full(160, np.nan), *args, (0.0, 0.0, 0.0), 2.25)    # blind: ignored
    m.update_scan(np.full(160, np.inf), *args, (-2.0, 0.0, math.pi / 2), 2.3)
    assert len(m.points) == 0
    # no odometry: no memory
    m.update_scan(ranges, *args, (0.0, 0.0, 0.0), 2.4)
    m.update_scan(np.full(160, np.inf), *args, None, 2.5)
    assert len(m.points) == 0 and len(m.memory) == 0


def test_config_validation():
    with pytest.raises(ValueError, match="footprint"):
        CollisionMonitorConfig(footprint=[[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="slowdown_ratio"):
        CollisionMonitorConfig(slowdown_ratio=0.0)
    with pytest.raises(ValueError, match="slowdown_margin"):
        CollisionMonitorConfig(stop_margin=0.3, slowdown_margin=0.1)
    with pytest.raises(ValueError, match="max_nan_fraction"):
        CollisionMonitorConfig(max_nan_fraction=1.5)
    with pytest.raises(ValueError, match="near_memory_range"):
        CollisionMonitorConfig(near_memory_range=-1.0)
    with pytest.raises(ValueError, match="near_memory_time"):
        CollisionMonitorConfig(near_memory_time=-1.0)


# --- seen floor: backing up only onto floor the scan has seen free ---------------------------------

def wall_scan(laser_pose, wall_x=8.0):
    """Kinect-like ranges from the laser pose (x, y, yaw) to the wall x = wall_x (NaN in the dead
    zone, +Inf beyond range_max)."""
    lx, ly, lyaw = laser_pose
    a = lyaw + KINECT["angle_min"] + KINECT["angle_increment"] * np.arange(160)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(np.cos(a) > 0, (wall_x - lx) / np.cos(a), np.inf)
    r = np.where(t > KINECT["range_max"], np.inf, t)
    return np.where(r < KINECT["range_min"], np.nan, r)


def reverse_towards_wall(blind_reverse, turn_first=False, dt=0.1, steps=150):
    """The robot faces away from a wall 2 m behind it (x = 8, it stands at x = 6 facing west) and
    backs up at 0.15 m/s, as the thesis's min_vel_x -0.15 lets a planner do. With turn_first it
    has looked round first (a full turn on the spot). Returns (smallest gap [m], states seen)."""
    cfg = CollisionMonitorConfig(blind_reverse=blind_reverse, near_memory_time=30.0)
    m = CollisionMonitor(cfg)
    footprint = np.asarray(cfg.footprint)
    args = (KINECT["angle_min"], KINECT["angle_increment"], KINECT["range_min"], KINECT["range_max"], LASER_AT)
    x, y, yaw, t = 6.0, 0.0, math.pi, 0.0
    if turn_first:
        for k in range(64):
            a = math.pi + k * 2 * math.pi / 64
            m.update_scan(wall_scan((x + 0.1 * math.cos(a), y + 0.1 * math.sin(a), a)), *args, (x, y, a), t)
            t += dt
    gap, states = float("inf"), set()
    for _ in range(steps):
        c, s = math.cos(yaw), math.sin(yaw)
        wall = np.stack([np.full(50, 8.0), np.linspace(-1, 1, 50)], 1) - [x, y]
        local = np.stack([c * wall[:, 0] + s * wall[:, 1], -s * wall[:, 0] + c * wall[:, 1]], 1)
        gap = min(gap, float(distance_to_polygon(local, footprint).min()))
        m.update_scan(wall_scan((x + 0.1 * c, y + 0.1 * s, yaw)), *args, (x, y, yaw), t)
        verdict = m.check(-0.15, 0.0, t)
        states.add(verdict.state)
        x, y, yaw = integrate_arc(x, y, yaw, verdict.v * dt, verdict.omega * dt)
        t += dt
    return gap, states


def test_backing_up_blind_hits_what_the_kinect_never_saw():
    gap, states = reverse_towards_wall(blind_reverse=True)
    assert gap <= 0.0 and states == {"free"}       # the old rule: nothing known behind, so free


def test_seen_floor_refuses_to_back_onto_unseen_floor():
    gap, states = reverse_towards_wall(blind_reverse=False)
    assert gap > 1.5                              # it backs only over the floor under it, barely
    assert "blind_reverse" in states


def test_seen_floor_lets_the_robot_back_over_floor_it_has_seen():
    # after a look round, the floor up to the wall is seen free: the robot backs up to it and the
    # known points of the wall (near memory) stop it before contact
    gap, states = reverse_towards_wall(blind_reverse=False, turn_first=True)
    assert 0.0 < gap < 0.5, gap


def test_seen_floor_keeps_the_robots_own_trail_and_forgets_it():
    cfg = CollisionMonitorConfig(blind_reverse=False, near_memory_time=5.0)
    m = CollisionMonitor(cfg)
    args = (KINECT["angle_min"], KINECT["angle_increment"], KINECT["range_min"], KINECT["range_max"], LASER_AT)
    blind = np.full(160, 0.3)          # a wall right in front (closer than range_min: no ray marks)
    for k in range(20):                # drove 1 m forward along +x, seeing nothing free
        m.update_scan(blind, *args, (0.05 * k, 0.0, 0.0), 0.1 * k)
    assert m.check(-0.15, 0.0, 2.0).state != "blind_reverse"       # back along its own trail
    assert m.check(-0.15, 0.0, 2.0).v == -0.15
    assert m.check(-0.15, 0.5, 2.0).state == "blind_reverse"       # a reversing arc leaves the trail
    assert m.check(0.0, 0.5, 2.0).state != "blind_reverse"         # turning on the spot is not reversing
    assert m.check(-0.15, 0.0, 7.5).state == "blind_reverse"       # the trail is forgotten after 5 s
    assert m.check(-0.15, 0.0, 7.5).v == 0.0


def test_seen_floor_survives_recentring():
    from diffbot_nav_py.safety.collision_monitor import SeenFloor
    floor = SeenFloor()
    floor.mark_rays(0.0, 0.0, np.array([1.0]), np.array([0.0]), 1.0)
    assert floor.seen(np.array([0.5]), np.array([0.02]), 0.5).all()
    floor.centre(3.0, 2.5)                                                # moved 3.9 m: re-centred
    floor.mark_rays(3.0, 2.5, np.array([3.5]), np.array([2.5]), 2.0)
    assert floor.seen(np.array([0.5, 3.2]), np.array([0.02, 2.52]), 0.5).all()
    assert not floor.seen(np.array([0.5]), np.array([0.02]), 1.5).any()   # older than asked
    floor.centre(30.0, 0.0)                                               # far away: nothing overlaps
    floor.mark_rays(30.0, 0.0, np.array([31.0]), np.array([0.0]), 3.0)
    assert not floor.seen(np.array([0.5]), np.array([0.02]), 0.0).any()


def test_seen_floor_follows_the_costmaps_rule_of_what_a_beam_saw():
    # one notion of "seen" with the costmap (costmap.obstacle.beam_reach): NaN (a depth camera's
    # "no depth") and -Inf saw nothing; +Inf saw free to range_max only with inf_is_valid
    args = (KINECT["angle_min"], KINECT["angle_increment"], KINECT["range_min"], KINECT["range_max"], LASER_AT)
    ahead = np.linspace(0.1 + 0.5, 0.1 + 2.9, 20), np.full(20, -0.02)   # along the laser's axis, 0.5-2.9 m out
    for ranges, inf_is_valid, seen in ((np.full(160, np.nan), True, False),
                                       (np.full(160, -np.inf), True, False),
                                       (np.full(160, np.inf), False, False),
                                       (np.full(160, np.inf), True, True),
                                       (np.full(160, 3.5), False, True)):
        m = CollisionMonitor(CollisionMonitorConfig(blind_reverse=False, near_memory_time=30.0,
                                                    max_nan_fraction=1.0, inf_is_valid=inf_is_valid))
        m.update_scan(ranges, *args, (0.0, 0.0, 0.0), 0.0)
        assert m.seen_floor.seen(*ahead, -1.0).all() == seen, (ranges[0], inf_is_valid)
        assert m.seen_floor.seen(*ahead, -1.0).any() == seen, (ranges[0], inf_is_valid)
    # a reading: free up to SEEN_SHORT before it, not at or beyond it
    m = CollisionMonitor(CollisionMonitorConfig(blind_reverse=False, near_memory_time=30.0))
    m.update_scan(np.full(160, 1.5), *args, (0.0, 0.0, 0.0), 0.0)
    assert m.seen_floor.seen(np.array([0.1 + 1.3]), np.array([-0.02]), -1.0).all()
    assert not m.seen_floor.seen(np.array([0.1 + 1.6, 0.1 + 2.0]), np.array([-0.02, -0.02]), -1.0).any()


def test_seen_floor_counts_only_cells_inside_the_scans_fan():
    # the costmap's in_fan: a cell an edge ray grazes but whose centre lies outside the 57 deg
    # view is not seen (as the obstacle layer does not clear it)
    from diffbot_nav_py.costmap.obstacle import in_fan, scan_fan
    args = (KINECT["angle_min"], KINECT["angle_increment"], KINECT["range_min"], KINECT["range_max"], LASER_AT)
    m = CollisionMonitor(CollisionMonitorConfig(blind_reverse=False, near_memory_time=30.0))
    m.update_scan(np.full(160, 3.5), *args, (0.0, 0.0, 0.0), 0.0)
    floor = m.seen_floor
    rows, cols = np.nonzero(floor.time >= 0.0)
    laser = LASER_AT[:3, 3]
    footprint_cells = set(zip(*polygon_cells(floor.info, place(m._floor_footprint, 0.0, 0.0, 0.0))[::-1]))
    n = 160
    fan = scan_fan(LASER_AT, KINECT["angle_min"], KINECT["angle_min"] + KINECT["angle_increment"] * (n - 1),
                   KINECT["angle_increment"])
    outside = ~in_fan(floor.info, rows, cols, laser[:2], fan)
    stray = [rc for rc, out in zip(zip(rows, cols), outside) if out and rc not in footprint_cells]
    assert not stray
    # and the fan itself is seen: both edges at 2 m
    half = 0.5 * 159 * KINECT["angle_increment"] - 0.01
    mid = KINECT["angle_min"] + 0.5 * 159 * KINECT["angle_increment"]
    for a in (mid - half, mid + half):
        assert floor.seen(np.array([laser[0] + 2.0 * math.cos(a)]), np.array([laser[1] + 2.0 * math.sin(a)]), -1.0).all()
