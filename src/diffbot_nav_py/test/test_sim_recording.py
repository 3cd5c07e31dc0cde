"""sim.recording: the deterministic drive recorder behind tests/record_bags.py."""
import math
import os

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diffbot_base.geometry import wrap_angle
from diffbot_base.odometry import OdometryConfig, WheelOdometry
from diffbot_nav_py.grid import raycast
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.sim.recording import Scenario, Teleport, fixed_joints, frame_in_base, record
from diffbot_nav_py.teleop import OperatorConfig, WaypointTour

ROOT = os.path.join(os.path.dirname(__file__), "..", "..", "..")
WORLD = os.path.join(ROOT, "maps", "test_room.yaml")
URDF = os.path.join(ROOT, "src", "diffbot_bringup", "urdf", "diffbot.urdf")


def short(**kw):
    args = dict(waypoints=[[1.0, 0.0], [1.0, 0.8]], sensor="lidar", scan_rate=5.0,
                operator=OperatorConfig(waypoints=[[0.0, 0.0]]), lead_in=0.5, lead_out=0.5,
                max_duration=30.0, seed=3)
    args.update(kw)
    return Scenario("short", WORLD, URDF, **args)


def by_topic(events, topic):
    return [e for e in events if e.topic == topic]


def test_urdf_sensor_mounts():
    joints = fixed_joints(URDF)
    depth = frame_in_base(joints, "base_link", "camera_depth_frame")
    assert_allclose(depth[:3, 3], [0.10, -0.02, 0.375], atol=1e-12)
    assert_allclose(depth[:3, :3], np.eye(3), atol=1e-12)
    optical = frame_in_base(joints, "base_link", "camera_depth_optical_frame")
    assert_allclose(optical[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)     # optical z looks forward
    laser = frame_in_base(joints, "base_link", "laser")
    assert_allclose(laser[:3, 3], [0.08, 0.0, 0.435], atol=1e-12)
    with pytest.raises(ValueError):
        frame_in_base(joints, "base_link", "no_such_frame")


@pytest.fixture(scope="module")
def drive():
    return list(record(short()))


def test_the_same_seed_gives_the_same_drive(drive):
    again = list(record(short()))
    assert [(e.time, e.topic) for e in again] == [(e.time, e.topic) for e in drive]
    for a, b in zip(by_topic(again, "scan"), by_topic(drive, "scan")):
        np.testing.assert_array_equal(a.data["ranges"], b.data["ranges"])
    other = list(record(short(seed=4)))
    assert not np.array_equal(by_topic(other, "scan")[5].data["ranges"], by_topic(drive, "scan")[5].data["ranges"])


def test_events_are_in_time_order_at_their_rates(drive):
    times = [e.time for e in drive]
    assert times == sorted(times)
    rpm = by_topic(drive, "rpm")
    assert_allclose(np.diff([e.time for e in rpm]), 0.1, atol=1e-6)       # the firmware loop
    assert_allclose([e.data[2] for e in rpm], 0.1, atol=1e-6)
    assert_allclose(np.diff([e.time for e in by_topic(drive, "scan")]), 0.2, atol=1e-9)
    assert_allclose(np.diff([e.time for e in by_topic(drive, "ground_truth")]), 0.1, atol=1e-9)


def test_the_operator_reaches_the_waypoints_without_collision(drive):
    assert not by_topic(drive, "collision")
    last = by_topic(drive, "ground_truth")[-1].data
    assert math.hypot(last["x"] - 1.0, last["y"] - 0.8) < 0.15


def test_odometry_is_base_controllers_on_the_rpm_and_close_to_the_truth(drive):
    odometry = WheelOdometry(OdometryConfig())
    for rpm, odom in zip(by_topic(drive, "rpm"), by_topic(drive, "odom")[1:]):
        state = odometry.update(*rpm.data, rpm.time)
        assert (state.x, state.y, state.yaw) == (odom.data["x"], odom.data["y"], odom.data["yaw"])
    truth = by_topic(drive, "ground_truth")[-1].data
    assert math.hypot(state.x - truth["x"], state.y - truth["y"]) < 0.1


def test_lidar_ranges_match_the_world_from_the_true_pose(drive):
    world = load_map(WORLD)
    truth = {round(e.time, 6): e.data for e in by_topic(drive, "ground_truth")}
    for scan in by_topic(drive, "scan")[::10]:
        pose = truth[round(scan.time, 6)]
        d = scan.data
        angles = d["angle_min"] + d["angle_increment"] * np.arange(len(d["ranges"]))
        lx, ly = pose["x"] + 0.08 * math.cos(pose["yaw"]), pose["y"] + 0.08 * math.sin(pose["yaw"])
        expected = raycast(world.occupied, world.info, lx, ly, pose["yaw"] + angles, 8.0)
        r = d["ranges"]
        ok = np.isfinite(r)
        assert ok.mean() > 0.9 and d["frame"] == "laser"
        assert np.median(np.abs(r[ok] - expected[ok])) < 0.05


def test_kinect_scan_through_depthimage_to_laserscan():
    events = list(record(short(sensor="kinect", waypoints=[[1.0, 0.0]])))
    scan = by_topic(events, "scan")[-1].data
    truth = by_topic(events, "ground_truth")[-1].data
    assert abs(truth["yaw"]) < 0.05
    assert scan["frame"] == "camera_depth_frame"
    assert len(scan["ranges"]) == 160
    assert_allclose(scan["angle_max"] - scan["angle_min"], math.radians(57.0) * 159 / 160, rtol=0.02)
    # facing the east wall of the test room (inner face x = 4.0); the camera is 0.1 m ahead of base_link
    middle = scan["ranges"][75:85]
    assert np.all(np.abs(middle - (4.0 - truth["x"] - 0.1)) < 0.06)


def test_teleport_moves_the_truth_but_not_the_odometry():
    events = list(record(short(sensor="none", teleports=[Teleport(3.0, (2.0, -1.0, 0.0))])))
    assert [e.data for e in by_topic(events, "teleport")] == [(2.0, -1.0, 0.0)]
    truth = [e for e in by_topic(events, "ground_truth") if 2.85 < e.time < 3.2]
    odom = [e for e in by_topic(events, "odom") if 2.85 < e.time < 3.2]
    jump = math.hypot(truth[-1].data["x"] - truth[0].data["x"], truth[-1].data["y"] - truth[0].data["y"])
    step = math.hypot(odom[-1].data["x"] - odom[0].data["x"], odom[-1].data["y"] - odom[0].data["y"])
    assert jump > 1.0 and step < 0.1


def test_spin_turns_on_the_spot_first_and_the_gyro_follows_the_truth():
    events = list(record(short(sensor="none", spin=math.pi, waypoints=[[0.0, 0.3]])))
    truth = by_topic(events, "ground_truth")
    during = [e.data for e in truth if e.time < 0.5 + math.pi / 0.5 - 0.5]
    assert max(math.hypot(d["x"], d["y"]) for d in during) < 0.01
    assert max(abs(d["omega"]) for d in during) > 0.4
    gyro = np.array([(e.time, e.data) for e in by_topic(events, "gyro")])
    omega = np.interp(gyro[:, 0], [e.time for e in truth], [e.data["omega"] for e in truth])
    assert np.median(np.abs(gyro[:, 1] - omega)) < 0.02


def test_bad_scenarios_are_refused():
    with pytest.raises(ValueError):
        short(sensor="sonar")
    with pytest.raises(ValueError):
        short(scan_rate=0.0)
    with pytest.raises(ValueError):
        list(record(short(start=(-2.2, 0.0, 0.0))))     # inside the west wall


# closed loop: record(scenario, driver) ------------------------------------------------------------
class TurnDriver:
    """Turns on the spot at ``rate`` until ``stop`` s; records what it was asked and had seen."""

    def __init__(self, rate, stop=float("inf")):
        self.rate, self.stop, self.done = rate, stop, False
        self.asked, self.seen_truth_at = [], []
        self.last_truth = None

    def __call__(self, t):
        self.asked.append(t)
        self.seen_truth_at.append(self.last_truth)
        if t >= self.stop:
            self.done = True
        return 0.0, self.rate


def drive_closed_loop(scenario, driver):
    events = []
    for e in record(scenario, driver):
        events.append(e)
        if e.topic == "ground_truth":
            driver.last_truth = e.time
    return events


def test_a_driver_turning_on_the_spot_turns_the_robot_by_rate_times_time():
    driver = TurnDriver(0.6)
    # waypoints and spin are the operator's: with a driver they must not act
    events = drive_closed_loop(short(sensor="none", max_duration=6.0, spin=-math.pi,
                                     waypoints=[[1.0, 0.0]]), driver)
    truth = by_topic(events, "ground_truth")
    yaw = np.unwrap([e.data["yaw"] for e in truth])
    turned = yaw[-1] - yaw[0]
    assert abs(turned - 0.6 * (6.0 - 0.5)) < 0.15          # lead_in 0.5 s, then 0.6 rad/s
    assert max(math.hypot(e.data["x"], e.data["y"]) for e in truth) < 0.01
    odom = by_topic(events, "odom")[-1].data
    assert abs(wrap_angle(odom["yaw"] - truth[-1].data["yaw"])) < 0.05
    # asked at the operator's rate from lead_in on, having seen the ground truth of that instant
    assert_allclose(driver.asked[0], 0.5) and assert_allclose(np.diff(driver.asked), 0.1, atol=1e-9)
    assert_allclose(driver.seen_truth_at, driver.asked, atol=1e-9)
    assert truth[-1].time == pytest.approx(6.0)


def test_a_driver_that_is_done_ends_the_drive_after_lead_out():
    driver = TurnDriver(-0.5, stop=2.0)
    events = drive_closed_loop(short(sensor="none", max_duration=30.0, lead_out=0.5), driver)
    assert driver.asked[-1] == pytest.approx(2.0)           # not asked again once done
    assert events[-1].time == pytest.approx(2.5, abs=0.011)
    truth = by_topic(events, "ground_truth")
    yaw = np.unwrap([e.data["yaw"] for e in truth])
    assert yaw[-1] - yaw[0] == pytest.approx(-0.5 * 1.5, abs=0.12)   # turned 0.5..2.0 s, clockwise
    stopped = [e.data["omega"] for e in truth if e.time > 2.3]
    assert stopped and max(abs(w) for w in stopped) < 0.02          # commanded to stand


def test_the_default_drive_is_the_operators_and_a_tour_driver_reproduces_it(drive):
    """The default path (no driver) is WaypointTour on the true pose; a driver running the same
    tour on the ground-truth events the consumer saw must give the identical recording, bit for
    bit: the events reach the consumer before the command of their instant is asked."""

    class TourDriver:
        def __init__(self, scenario):
            self.tour = WaypointTour(scenario.operator)
            self.pose = None

        @property
        def done(self):
            return self.tour.done

        def __call__(self, t):
            return self.tour.command(*self.pose)

    scenario = short()
    driver = TourDriver(scenario)
    closed = []
    for e in record(scenario, driver):
        closed.append(e)
        if e.topic == "ground_truth":
            driver.pose = (e.data["x"], e.data["y"], e.data["yaw"])
    assert driver.done
    assert [(e.time, e.topic) for e in closed] == [(e.time, e.topic) for e in drive]
    for a, b in zip(closed, drive):
        if isinstance(a.data, dict):
            for key in a.data:
                np.testing.assert_array_equal(a.data[key], b.data[key])
        else:
            assert a.data == b.data
    assert list(record(scenario, None))[-1] == drive[-1]
