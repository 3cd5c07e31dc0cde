"""AutoLocalizer: the decision rule, the free-leg check and the closed loop on a kinematic robot.

The closed loop here is the library alone: a robot that moves exactly as commanded, a 57 deg
depth camera ray-cast on the map (0.45-4 m, NaN too near, +Inf beyond), and odometry that is the
truth seen from an unknown odom frame. The simulator battery (localization/battery.py) does the
same with the simulated Kinect, firmware and wheel odometry.
"""
import math

import numpy as np
import pytest

from diffbot_nav_py.evaluation import compose, invert
from diffbot_nav_py.grid import GridInfo, distance_field, raycast
from diffbot_nav_py.localization.auto_localizer import (FAILED, LOCALIZED, RUNNING, AutoLocalizer,
                                                        AutoLocalizerConfig, decide, free_leg_lengths)
from diffbot_nav_py.localization.candidates import Candidate
from diffbot_nav_py.mapio import OccupancyMap

RES = 0.05
FOV = np.linspace(-math.radians(28.5), math.radians(28.5), 60)


def canvas(w, h):
    info = GridInfo(RES, int(round(w / RES)), int(round(h / RES)), 0.0, 0.0)
    data = np.full(info.shape, 100, dtype=np.int8)
    xs, ys = info.cell_to_world(np.arange(info.width), np.arange(info.height))
    x, y = np.meshgrid(xs, ys)
    return info, data, x, y


def rect(data, x, y, x0, y0, x1, y1, value):
    data[(x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)] = value


def room_with(*boxes):
    """A 6 x 4 m room (free 0.5..6.5 x 0.5..4.5 on a 7 x 5 m map) with solid boxes (x0, y0, x1, y1)."""
    info, data, x, y = canvas(7.0, 5.0)
    rect(data, x, y, 0.5, 0.5, 6.5, 4.5, 0)
    for box in boxes:
        rect(data, x, y, *box, 100)
    return OccupancyMap(data, info)


def asymmetric_room():
    """6 x 4 m room with a pillar off centre and a box in one corner."""
    return room_with((2.0, 3.0, 2.5, 3.5), (5.6, 0.5, 6.5, 1.2))


def symmetric_room():
    """A 6 x 4 m room with two pillars placed 180 deg symmetrically: every pose has a twin."""
    return room_with((2.0, 3.0, 2.5, 3.5), (4.5, 1.5, 5.0, 2.0))


def twin_room_corridor():
    """Two identical 3 x 3 m rooms (same door, same box in the same corner) north of a 1.6 m
    corridor whose ends differ (west plain, east a bench): from inside a room both rooms look
    the same; only the corridor, through the door, tells them apart."""
    info, data, x, y = canvas(12.0, 6.0)
    rect(data, x, y, 0.5, 0.5, 11.5, 2.1, 0)                      # the corridor
    rect(data, x, y, 10.8, 0.5, 11.5, 1.1, 100)                   # bench at its east end
    for x0 in (1.5, 7.0):
        rect(data, x, y, x0, 2.3, x0 + 3.0, 5.3, 0)               # room
        rect(data, x, y, x0 + 1.0, 2.0, x0 + 2.0, 2.4, 0)         # door, 1 m
        rect(data, x, y, x0 + 2.3, 4.5, x0 + 3.0, 5.3, 100)       # cabinet in the NE corner
    return OccupancyMap(data, info)


def scan(omap, pose, rng):
    r = raycast(omap.occupied, omap.info, pose[0], pose[1], pose[2] + FOV, 4.0)
    r = r + rng.normal(0.0, 0.01, r.shape)
    r[r >= 3.99] = np.inf
    r[r < 0.45] = np.nan
    return r


def run(omap, start, config=AutoLocalizerConfig(), seconds=120.0, seed=0):
    """Closed loop: returns (localizer, truth at the end, odom at the end, the true path (N, 3))."""
    rng = np.random.default_rng(seed)
    odom_in_map = (1.3, -0.7, 0.9)                 # unknown to the localiser
    loc = AutoLocalizer(omap, config)
    truth = np.array(start, dtype=float)
    dt, t = 0.1, 0.0
    path = [truth]
    loc.start(t)
    while t < seconds and loc.status == RUNNING:
        odom = tuple(compose(invert(odom_in_map), truth))
        loc.add_odom(t, odom)
        loc.add_scan(t, odom, FOV, scan(omap, truth, rng))
        v, w = loc.command(t)
        truth = np.array(compose(truth, (v * dt, 0.0, w * dt)))
        path.append(truth)
        t += dt
    return loc, truth, tuple(compose(invert(odom_in_map), truth)), np.array(path)


def test_decide_accepts_only_a_clear_winner():
    c = lambda s, x=0.0: Candidate(x, 0.0, 0.0, s, np.eye(3) * 1e-3)   # noqa: E731
    rule = dict(accept_ratio=0.95, min_margin=20.0, min_score=0.5)
    assert decide([c(0.8), c(0.4, 3.0)], 300, **rule).accept
    assert decide([c(0.8)], 300, **rule).accept
    look_alike = decide([c(0.8), c(0.78, 3.0)], 300, **rule)          # ratio 0.975
    assert not look_alike.accept and "look-alike" in look_alike.reason and look_alike.ratio == pytest.approx(0.975)
    # the same ratio 0.9 is enough over 400 readings (32 more explained), not over 100 (8)
    assert decide([c(0.8), c(0.72, 3.0)], 400, **rule).accept
    few = decide([c(0.8), c(0.72, 3.0)], 100, **rule)
    assert not few.accept and few.margin == pytest.approx(8.0)
    assert not decide([c(0.4)], 300, **rule).accept           # fits too poorly, even alone
    assert not decide([], 300, **rule).accept
    # a search stopped by its work budget: places below its last threshold (0.78) were not
    # decided, so the lone candidate is not unique
    unfinished = decide([c(0.8)], 300, **rule, unseen_bound=0.78)
    assert not unfinished.accept and "did not finish" in unfinished.reason
    assert decide([c(0.8)], 300, **rule, unseen_bound=0.5).accept


def test_free_leg_lengths_keep_the_robot_width_clear_and_never_drive_blind():
    # a wall 2 m ahead (x = 2), a post 1 m ahead 0.3 m to the left (just outside the corridor),
    # another 1 m to the left
    wall = np.column_stack([np.full(41, 2.0), np.linspace(-1.0, 1.0, 41)])
    posts = np.array([[1.0, 0.3], [0.1, 1.0]])
    pts = np.vstack([wall, posts])
    headings = np.array([0.0, math.pi / 2, math.pi])
    free = free_leg_lengths(pts, headings, np.array([True, True, False]), half_width=0.225, max_length=3.0)
    assert free[0] == pytest.approx(2.0)             # the post at 0.3 m aside does not block
    assert free[1] == pytest.approx(1.0)             # to the left the second post is in the way
    assert free[2] == 0.0                            # behind: never seen, never driven
    wide = free_leg_lengths(pts, headings[:1], np.array([True]), half_width=0.35, max_length=3.0)
    assert wide[0] == pytest.approx(1.0)             # a wider robot meets the post


@pytest.mark.parametrize("start", [(1.5, 1.5, 0.3), (4.5, 3.5, -2.0), (3.5, 1.2, 2.5)])
def test_localises_in_an_asymmetric_room(start):
    omap = asymmetric_room()
    loc, truth, odom, _ = run(omap, start)
    assert loc.status == LOCALIZED, loc.message
    x, y, yaw = loc.pose_in_map(odom)
    assert math.hypot(x - truth[0], y - truth[1]) < 0.15
    assert abs(math.remainder(yaw - truth[2], 2 * math.pi)) < math.radians(5)
    assert loc.covariance.shape == (3, 3) and np.all(np.linalg.eigvalsh(loc.covariance) > 0)


def test_never_accepts_a_look_alike_place_and_gives_up_clearly():
    """In a room whose every pose has a 180 deg twin no drive can tell them apart: the localiser
    must drive legs, then refuse with a message naming both places - never accept one."""
    omap = symmetric_room()
    cfg = AutoLocalizerConfig(timeout=80.0)
    loc, truth, odom, _ = run(omap, (1.6, 1.4, 0.5), cfg, seconds=100.0)
    assert loc.status == FAILED
    assert "gave up" in loc.message and "look-alike" in loc.message
    assert loc.legs >= 1                             # it tried to tell them apart first
    assert loc.map_odom is None
    # and the two best places it kept are the twins: about 180 deg apart
    a, b = loc.candidates[:2]
    assert abs(abs(math.remainder(a.yaw - b.yaw, 2 * math.pi)) - math.pi) < math.radians(10)


def test_legs_stay_clear_of_what_the_turn_saw():
    omap = asymmetric_room()
    # min_score 0.99: it never accepts, so it keeps driving legs; the robot's centre must have
    # kept more than its half width (0.125 m) from every wall and the furniture all the way (the
    # kinematic robot goes wherever it is told)
    loc, truth, _, path = run(omap, (1.2, 1.2, 0.0), AutoLocalizerConfig(min_score=0.99, timeout=60.0),
                              seconds=70.0)
    assert loc.legs >= 2
    assert np.ptp(path[:, 0]) + np.ptp(path[:, 1]) > 1.0          # it did drive
    clearance = distance_field(omap.occupied, RES)
    col, row = omap.info.world_to_cell(path[:, 0], path[:, 1])
    assert clearance[row, col].min() > 0.125


def test_leaves_a_room_that_only_the_corridor_tells_apart_and_localises():
    """Inside either room every reading fits both: the localiser must plan a route out through
    the door (free under both rooms' hypotheses), see a corridor end and then accept the right
    room."""
    omap = twin_room_corridor()
    start = (2.6, 3.4, 0.7)                          # in the west room, the door behind it
    loc, truth, odom, path = run(omap, start, AutoLocalizerConfig(timeout=110.0), seconds=115.0)
    assert loc.status == LOCALIZED, loc.message
    x, y, yaw = loc.pose_in_map(odom)
    assert math.hypot(x - truth[0], y - truth[1]) < 0.2
    assert abs(math.remainder(yaw - truth[2], 2 * math.pi)) < math.radians(6)
    assert path[:, 1].min() < 2.1                    # it went out into the corridor
    assert any("route" in line for line in loc.log)
    clearance = distance_field(omap.occupied, RES)
    col, row = omap.info.world_to_cell(path[:, 0], path[:, 1])
    assert clearance[row, col].min() > 0.125         # and touched nothing on the way


def test_a_planned_route_stays_free_under_every_hypothesis():
    omap = twin_room_corridor()
    loc = AutoLocalizer(omap)
    cfg = loc.config
    loc._odom = loc.reference = (0.4, -0.2, 0.3)       # some odom frame
    # the robot in the west room, its twin in the east one, and a third fit 5 cm and 5 deg off
    hyps = [(2.6, 3.4, 0.7), (8.1, 3.4, 0.7), (2.6, 3.35, 0.7 + math.radians(5))]
    loc.candidates = [Candidate(*h, 0.9 - 0.01 * i, np.eye(3) * 1e-3) for i, h in enumerate(hyps)]
    route, readings = loc.plan_route()
    assert readings >= cfg.min_view_readings
    way = np.vstack([loc._odom[:2], np.asarray(route)])
    # every point of every straight segment, seen from each hypothesis
    pts = np.vstack([a + t * (b - a) for a, b in zip(way[:-1], way[1:]) for t in np.linspace(0, 1, 50)])
    rel = compose(invert(loc._odom), np.column_stack([pts, np.zeros(len(pts))]))
    clearance = distance_field(~omap.free, RES)
    for h in hyps:
        world = compose(h, rel)
        col, row = omap.info.world_to_cell(world[:, 0], world[:, 1])
        assert omap.info.in_bounds(col, row).all()
        far = np.hypot(rel[:, 0], rel[:, 1]) > 0.5     # near the robot a little less is allowed
        assert clearance[row, col][far].min() >= cfg.half_width + cfg.plan_margin - 1e-9
        assert clearance[row, col].min() >= cfg.plan_clearance
    # and it leads out of the room: under the first hypothesis the goal is in the corridor
    goal = compose(hyps[0], rel[-1])
    assert goal[1] < 2.1


def test_a_candidate_with_the_robot_inside_a_wall_is_no_place():
    omap = asymmetric_room()
    loc = AutoLocalizer(omap)
    loc.reference = (0.0, 0.0, 0.0)
    ok = Candidate(1.5, 1.5, 0.0, 0.9, np.eye(3))
    in_pillar = Candidate(2.25, 3.25, 0.0, 0.95, np.eye(3))      # the pillar's middle
    at_wall = Candidate(0.52, 2.0, 0.0, 0.95, np.eye(3))         # 2 cm from the west wall
    kept = loc._rescore([in_pillar, ok, at_wall], np.zeros((0, 2)), [])
    assert kept == [ok]


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="accept_ratio"):
        AutoLocalizerConfig(accept_ratio=1.2)
    with pytest.raises(ValueError, match="min_margin"):
        AutoLocalizerConfig(min_margin=-1.0)
    with pytest.raises(ValueError, match="turn_rate"):
        AutoLocalizerConfig(turn_rate=0.0)
