"""localization.battery: the closed-loop offline harness for global localisation, with stub
controllers on the small test room (short timeouts)."""
import math
import os

import numpy as np
import pytest
from scipy import ndimage

from diffbot_base.geometry import compose, wrap_angle
from diffbot_nav_py.localization import battery
from diffbot_nav_py.localization.battery import (StartResult, format_table, random_starts,
                                                 run_battery, run_start, summarize)
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.sim.robot import RobotConfig, SimulatedRobot
from diffbot_nav_py.sim.world import World

ROOT = os.path.join(os.path.dirname(__file__), "..", "..", "..")
WORLD = os.path.join(ROOT, "maps", "test_room.yaml")
START = (0.5, -0.8, 0.7)


class Stub:
    """Turns on the spot for ``turn`` s, then ends as ``outcome`` ("localized" with ``map_odom``,
    or "failed"); ``turn`` = inf never ends. Records what the harness gave it."""

    def __init__(self, occupancy_map, turn=2.0, outcome="localized", map_odom=(0.0, 0.0, 0.0),
                 rate=0.5, speed=0.0):
        self.map = occupancy_map
        self.turn, self.outcome, self.rate, self.speed = turn, outcome, rate, speed
        self._map_odom = tuple(map_odom)
        self.status, self.message, self.map_odom = "running", "", None
        self.started, self.odom, self.scans, self.commands = None, [], [], []

    def start(self, t):
        assert self.started is None, "start() called twice"
        self.started = t

    def add_odom(self, t, pose):
        self.odom.append((t, tuple(pose)))

    def add_scan(self, t, odom_pose, headings, ranges):
        self.scans.append((t, tuple(odom_pose), np.array(headings), np.array(ranges)))

    def command(self, t):
        assert self.started is not None and self.status == "running"
        self.commands.append(t)
        if t - self.started >= self.turn:
            self.status = self.outcome
            if self.outcome == "localized":
                self.map_odom = self._map_odom
                self.message = "stub localized"
            else:
                self.message = "stub: two places fit equally well, refusing"
            return 0.0, 0.0
        return self.speed, self.rate


def test_a_controller_told_the_true_start_is_localized_with_no_error():
    made = []

    def factory(m):
        made.append(Stub(m, turn=3.0, map_odom=START))   # map -> odom is the start pose
        return made[-1]

    r = run_start(WORLD, START, factory, seed=1, timeout=10.0)
    ctrl = made[0]
    assert ctrl.map.info.width == load_map(WORLD).info.width       # got the world's map
    assert r.status == "localized" and not r.wrong and r.correct
    assert r.position_error < 0.02 and r.heading_error < 0.02
    assert r.time == pytest.approx(3.0, abs=0.11)                  # 3 s after start(0)
    # it turned ~0.5 rad/s from lead_in (0.5 s) on; the accepted pose is map_odom o odometry
    assert wrap_angle(r.true_pose[2] - START[2]) == pytest.approx(0.5 * 2.5, abs=0.12)
    last_odom = ctrl.odom[-1][1]
    assert np.allclose(r.accepted_pose, compose(START, last_odom))
    assert r.collisions == 0 and r.distance < 0.02
    assert r.message == "stub localized"
    assert r.sim_time < 3.15                                       # ends once it has decided
    assert ctrl.started == 0.0 and ctrl.commands[0] == pytest.approx(0.5)
    # scans at 5 Hz, each with the latest odometry pose and base-frame headings over 57 deg
    times = [s[0] for s in ctrl.scans]
    assert np.allclose(np.diff(times), 0.2)
    t, pose, headings, ranges = ctrl.scans[3]
    assert pose == max((o for o in ctrl.odom if o[0] <= t + 1e-9), key=lambda o: o[0])[1]
    assert len(headings) == len(ranges) == 160
    assert headings.max() - headings.min() == pytest.approx(math.radians(57.0), rel=0.03)
    assert abs(headings.mean()) < 0.02                 # camera_depth_frame looks along base x


def test_scan_headings_are_in_the_base_frame():
    """From (0, 0, 0) the beam along base x sees the east wall (inner face x = 4) from the
    camera 0.10 m ahead: 3.9 m; the beams left of it (heading > 0) see further off-axis."""
    made = []
    r = run_start(WORLD, (0.0, -1.0, 0.0), lambda m: made.append(Stub(m, turn=0.5)) or made[-1],
                  seed=2, timeout=5.0)
    assert r.status == "localized"
    _, _, headings, ranges = made[0].scans[0]
    ahead = np.argmin(np.abs(headings))
    assert ranges[ahead] == pytest.approx(3.9, abs=0.06)
    ok = np.isfinite(ranges)
    expected = 3.9 / np.cos(headings[ok])                          # a flat wall
    assert np.median(np.abs(ranges[ok] - expected)) < 0.05


def test_the_sensor_mount_is_offered_and_puts_the_endpoints_on_the_walls():
    class Mounted(Stub):
        mount = None

        def set_sensor_mount(self, pose):
            assert self.started is None            # before start()
            self.mount = pose

    made = []
    start = (1.0, -0.5, 0.3)
    run_start(WORLD, start, lambda m: made.append(Mounted(m, turn=8.0)) or made[-1], seed=2,
              timeout=9.0)
    ctrl = made[0]
    assert np.allclose(ctrl.mount, (0.10, -0.02, 0.0), atol=1e-9)   # camera_depth_frame
    m = load_map(WORLD)
    pts = []
    for _, odom_pose, headings, ranges in ctrl.scans:
        ok = np.isfinite(ranges)
        local = np.stack([ctrl.mount[0] + ranges[ok] * np.cos(headings[ok]),
                          ctrl.mount[1] + ranges[ok] * np.sin(headings[ok]), 0 * ranges[ok]], -1)
        pts.append(compose(compose(start, odom_pose), local)[:, :2])
    pts = np.concatenate(pts)
    cols, rows = m.info.world_to_cell(pts[:, 0], pts[:, 1])
    # each endpoint lies on a wall cell or next to one
    near_wall = ndimage.binary_dilation(m.occupied, iterations=1)
    assert near_wall[rows, cols].mean() > 0.97


def test_a_wrong_pose_is_counted_wrong():
    off = (START[0] + 0.8, START[1], START[2])                    # 0.8 m beside the truth
    r = run_start(WORLD, START, lambda m: Stub(m, turn=1.0, map_odom=off), seed=1, timeout=10.0)
    assert r.status == "localized" and r.wrong and not r.correct
    assert r.position_error == pytest.approx(0.8, abs=0.03)
    turned = (START[0], START[1], START[2] + 0.5)                 # a heading off by 0.5 rad
    r = run_start(WORLD, START, lambda m: Stub(m, turn=1.0, map_odom=turned), seed=1, timeout=10.0)
    assert r.wrong and r.position_error < 0.05 and r.heading_error == pytest.approx(0.5, abs=0.03)
    slightly = (START[0] + 0.2, START[1], START[2] + 0.1)          # within the rule: not wrong
    r = run_start(WORLD, START, lambda m: Stub(m, turn=1.0, map_odom=slightly), seed=1, timeout=10.0)
    assert r.status == "localized" and not r.wrong


def test_a_controller_that_never_decides_times_out():
    r = run_start(WORLD, START, lambda m: Stub(m, turn=math.inf), seed=1, timeout=4.0)
    assert r.status == "timeout" and r.time is None and r.position_error is None
    assert r.sim_time == pytest.approx(4.0)


def test_a_controller_that_fails_is_a_refusal_with_its_message():
    r = run_start(WORLD, START, lambda m: Stub(m, turn=2.0, outcome="failed"), seed=1, timeout=10.0)
    assert r.status == "refused" and not r.wrong
    assert r.message == "stub: two places fit equally well, refusing"
    assert r.time == pytest.approx(2.0, abs=0.11)


def test_a_controller_that_raises_is_an_error_not_the_end_of_the_battery():
    class Broken(Stub):
        def add_scan(self, t, odom_pose, headings, ranges):
            if t > 1.0:
                raise RuntimeError("search blew up")

    r = run_start(WORLD, START, lambda m: Broken(m, turn=math.inf), seed=1, timeout=5.0)
    assert r.status == "error" and "search blew up" in r.message and r.time < 1.5


def test_driving_into_a_wall_counts_collisions_and_distance():
    # facing the east wall (x = 4) from x = 3.0: the footprint's front (0.15 m) hits after ~0.85 m
    r = run_start(WORLD, (3.0, -1.0, 0.0), lambda m: Stub(m, turn=math.inf, rate=0.0, speed=0.15),
                  seed=1, timeout=9.0)
    assert r.status == "timeout"
    assert r.collisions >= 1
    assert r.distance == pytest.approx(0.85, abs=0.05)


def test_random_starts_are_free_and_clear():
    m = load_map(WORLD)
    starts = random_starts(m, 60, seed=5, clearance=0.4)
    assert len(starts) == 60 and len(set(starts)) == 60
    assert starts == random_starts(m, 60, seed=5, clearance=0.4)
    assert starts != random_starts(m, 60, seed=6, clearance=0.4)
    res = m.info.resolution
    cols, rows = np.meshgrid(np.arange(m.info.width), np.arange(m.info.height))
    cx, cy = m.info.cell_to_world(cols, rows)
    world = World.load(WORLD)
    for x, y, yaw in starts:
        # every cell that comes within 0.4 m of the pose (nearest point of its square) is free
        nx = np.clip(x, cx - res / 2, cx + res / 2)
        ny = np.clip(y, cy - res / 2, cy + res / 2)
        near = np.hypot(nx - x, ny - y) < 0.4
        assert near.any() and np.all(m.data[near] == 0)
        assert -math.pi <= yaw < math.pi
        assert not SimulatedRobot(world, RobotConfig(), (x, y, yaw)).state.in_collision
    xs, ys, yaws = np.array(starts).T
    # spread over the room (free and clear: x -1.6..3.6, y -1.6..1.6 minus the pillar)
    assert xs.min() < -0.5 and xs.max() > 2.5 and ys.min() < -0.8 and ys.max() > 0.8
    assert yaws.min() < -2.0 and yaws.max() > 2.0
    # the pillar (2.25..2.75, 0.75..1.25) keeps 0.4 m too
    assert not any(1.85 < x < 3.15 and 0.35 < y < 1.65 for x, y, _ in starts)
    with pytest.raises(ValueError):
        random_starts(m, 3, seed=5, clearance=2.5)                # nothing is 2.5 m clear


def test_run_battery_counts_and_does_not_depend_on_jobs():
    """A stub that always says map -> odom = identity is right only where the start is (0, 0, 0)
    within the rule: the counts must follow the starts' own distance from it."""
    def factory(m):
        return Stub(m, turn=1.0)

    seen = []
    one = run_battery(["test_room"], 6, factory, seed=3, timeout=5.0, progress=seen.append)
    assert len(seen) == 6
    s = one[0]
    assert s.world == "test_room" and s.starts == 6 and len(s.results) == 6
    starts = random_starts(load_map(WORLD), 6, battery.zlib.crc32(b"test_room") ^ 3)
    assert [r.start for r in s.results] == starts
    for r, (x, y, yaw) in zip(s.results, starts):
        assert r.position_error == pytest.approx(math.hypot(x, y), abs=0.05)
        assert r.heading_error == pytest.approx(abs(wrap_angle(yaw)), abs=0.05)
    expected_wrong = sum(math.hypot(x, y) > 0.5 or abs(wrap_angle(yaw)) > 0.35 for x, y, yaw in starts)
    assert s.wrong == expected_wrong and s.localized == 6 - expected_wrong
    assert s.meets_bar == (expected_wrong == 0)
    two = run_battery([WORLD], 6, factory, seed=3, timeout=5.0, jobs=2)
    assert [(r.start, r.seed, r.status, r.position_error) for r in two[0].results] == \
        [(r.start, r.seed, r.status, r.position_error) for r in s.results]
    table = format_table(one)
    assert "test_room" in table and f"{s.wrong}" in table.splitlines()[2]


def test_summary_counts_each_outcome():
    def res(status, wrong=False, time=None, collisions=0):
        return StartResult("w", (0.0, 0.0, 0.0), 0, status, wrong=wrong, time=time,
                           position_error=0.1 if status == "localized" else None,
                           heading_error=0.05 if status == "localized" else None,
                           collisions=collisions)

    results = [res("localized", time=t) for t in (10.0, 20.0, 40.0)] + [
        res("localized", wrong=True, time=5.0), res("refused", time=90.0),
        res("timeout", collisions=2), res("error")]
    s = summarize("w", results)
    assert (s.starts, s.localized, s.wrong, s.refused, s.timeouts, s.errors) == (7, 3, 1, 1, 1, 1)
    assert s.success_rate == pytest.approx(3 / 7)
    assert (s.time_median, s.time_worst) == (20.0, 40.0)
    assert (s.collisions, s.starts_with_collision) == (2, 1) and not s.meets_bar
    good = summarize("w", [res("localized", time=1.0)] * 19 + [res("refused", time=9.0)])
    assert good.meets_bar and good.success_rate == 0.95
    assert not summarize("w", [res("localized", time=1.0)] * 18 + [res("refused")] * 2).meets_bar


# the look-alike worlds (maps/make_worlds.py) ------------------------------------------------------
def region(m, x0, y0, x1, y1):
    """Map cells whose centres lie in [x0, x1) x [y0, y1)."""
    c0, r0 = m.info.world_to_cell(x0 + 1e-6, y0 + 1e-6)
    c1, r1 = m.info.world_to_cell(x1 + 1e-6, y1 + 1e-6)
    return m.data[r0:r1, c0:c1]


def test_twin_rooms_are_identical_and_the_corridor_ends_differ():
    m = load_map(os.path.join(ROOT, "maps", "twin_rooms.yaml"))
    # the rooms with their walls and doors, and the corridor 1.5 m either side of the doors
    a, b = region(m, 0.0, 1.0, 5.5, 6.5), region(m, 6.0, 1.0, 11.5, 6.5)
    assert a.shape == b.shape and (a == 0).sum() > 6000
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(region(m, 1.5, -2.0, 4.5, 1.0), region(m, 7.5, -2.0, 10.5, 1.0))
    # but not the whole world shifted by 6 m, and the two 2.5 m ends of the corridor differ
    assert not np.array_equal(region(m, -2.5, -2.0, 7.5, 6.5), region(m, 3.5, -2.0, 13.5, 6.5))
    west, east = region(m, -2.5, -2.0, 1.0, 1.0), region(m, 10.0, -2.0, 13.5, 1.0)
    assert not np.array_equal(west, east[:, ::-1])


def test_symmetric_hall_is_half_turn_symmetric_but_for_the_recess():
    m = load_map(os.path.join(ROOT, "maps", "symmetric_hall.yaml"))
    assert m.info.origin_x == -m.info.size_x / 2 and m.info.origin_y == -m.info.size_y / 2
    differ = m.data != np.rot90(m.data, 2)
    rows, cols = np.nonzero(differ)
    x, y = m.info.cell_to_world(cols, rows)
    assert differ.sum() == 2 * (region(m, 2.8, 4.0, 4.0, 4.4) == 0).sum() > 0
    assert np.all((np.abs(x) > 2.75) & (np.abs(x) < 4.05) & (np.abs(y) > 3.95) & (np.abs(y) < 4.45))
    assert (m.data != m.data[:, ::-1]).any() and (m.data != m.data[::-1, :]).any()   # no mirror


def test_long_corridor_has_a_bare_stretch_and_unlike_recesses():
    m = load_map(os.path.join(ROOT, "maps", "long_corridor.yaml"))
    assert m.info.size_x <= 20.0 and m.info.size_y <= 20.0
    bare = region(m, 6.6, -2.0, 11.9, 2.0)
    assert np.all(bare == bare[:, :1])                              # every column the same
    free_rows = np.nonzero(bare[:, 0] == 0)[0]
    assert len(free_rows) * m.info.resolution == pytest.approx(2.0, abs=0.06)
    recesses = [region(m, 1.5, 1.0, 2.5, 1.5), region(m, 5.0, -1.6, 6.5, -1.0),
                region(m, 12.0, 1.0, 12.8, 1.5)]
    shapes = {((r == 0).any(axis=0).sum(), (r == 0).any(axis=1).sum()) for r in recesses}
    assert len(shapes) == 3                                         # widths and depths differ
    assert not np.array_equal(m.data, np.rot90(m.data, 2))


def test_every_battery_world_is_within_20_m_and_has_room_for_starts():
    for name in ("twin_rooms", "symmetric_hall", "long_corridor"):
        m = load_map(os.path.join(ROOT, "maps", name + ".yaml"))
        assert m.info.size_x <= 20.0 + 1e-9 and m.info.size_y <= 20.0 + 1e-9, name
        assert m.info.resolution == 0.05
        assert len(set(random_starts(m, 50, seed=1))) == 50
