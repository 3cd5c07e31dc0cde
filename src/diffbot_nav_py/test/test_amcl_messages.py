"""amcl node helpers (no master): the packed particle cloud's wire format and the scan watchdog."""
import io
import math

import numpy as np
import pytest
from geometry_msgs.msg import Pose, PoseArray

from diffbot_nav_py.ros import amcl_node
from diffbot_nav_py.ros.amcl_node import NO_SCAN_WARNING, AmclNode, PackedPoseArray


def genpy_pose_array(particles: np.ndarray) -> PoseArray:
    """The cloud as upstream builds it: one Pose per particle, yaw as (0, 0, sin(a/2), cos(a/2))
    (numpy's sin and cos, which may differ from math's in the last bit)."""
    ref = PoseArray()
    qz, qw = np.sin(particles[:, 2] / 2), np.cos(particles[:, 2] / 2)
    for (x, y, a), z, w in zip(particles, qz, qw):
        assert abs(z - math.sin(a / 2)) < 1e-15 and abs(w - math.cos(a / 2)) < 1e-15
        p = Pose()
        p.position.x, p.position.y = float(x), float(y)
        p.orientation.z, p.orientation.w = float(z), float(w)
        ref.poses.append(p)
    return ref


@pytest.mark.parametrize("n", [0, 1, 7, 5000])
def test_packed_pose_array_is_byte_identical_to_genpy(n):
    rng = np.random.default_rng(n)
    particles = np.column_stack([rng.uniform(-5, 5, (n, 2)), rng.uniform(-math.pi, math.pi, n)])
    fast, ref = PackedPoseArray(particles), genpy_pose_array(particles)
    for msg in (fast, ref):
        msg.header.frame_id, msg.header.seq = "map", 42
        msg.header.stamp.secs, msg.header.stamp.nsecs = 17, 5
    a, b = io.BytesIO(), io.BytesIO()
    fast.serialize(a)
    ref.serialize(b)
    assert a.getvalue() == b.getvalue()
    back = PoseArray().deserialize(a.getvalue())
    assert len(back.poses) == n and back.header.frame_id == "map"
    if n:
        assert back.poses[-1].position.y == particles[-1, 1]


class FakeClock:
    """ROS time that advances only by the watchdog's own (patched) sleeps; a wall-clock sleep
    of 1 s moves ROS time by ``rate`` s (a bag played at that rate)."""

    def __init__(self, start: float, rate: float, stop_after: float) -> None:
        self.t, self.rate, self.stop_after, self.slept = start, rate, stop_after, 0.0

    def sleep(self, wall: float) -> None:
        self.slept += wall
        self.t += wall * self.rate

    def shutdown(self) -> bool:
        return self.slept >= self.stop_after


def run_watchdog(monkeypatch, clock: FakeClock, last_scan: float):
    node = AmclNode.__new__(AmclNode)            # no master: only what the watchdog reads
    node.config = type("Cfg", (), {"use_odom_covariance": False})()
    node.last_scan_wall = amcl_node.rospy.Time.from_sec(last_scan)
    warnings = []
    monkeypatch.setattr(amcl_node.time, "sleep", clock.sleep)
    monkeypatch.setattr(amcl_node.rospy, "get_time", lambda: clock.t)
    monkeypatch.setattr(amcl_node.rospy.Time, "now", staticmethod(lambda: amcl_node.rospy.Time.from_sec(clock.t)))
    monkeypatch.setattr(amcl_node.rospy, "is_shutdown", clock.shutdown)
    monkeypatch.setattr(amcl_node.rospy, "logwarn", lambda fmt, *a: warnings.append((clock.t, fmt % a)))
    node.watch_scans()
    return warnings


def test_scan_watchdog_warns_every_15_s_of_ros_time_without_scans(monkeypatch):
    warnings = run_watchdog(monkeypatch, FakeClock(100.0, 1.0, 50.0), last_scan=99.0)
    assert [round(t) for t, _ in warnings] == [115, 130, 145]
    assert "no laser scan received" in warnings[0][1] and "16.0 seconds" in warnings[0][1]


def test_scan_watchdog_follows_ros_time_not_wall_time(monkeypatch):
    # a bag at 5x: 15 s of ROS time pass in 3 wall seconds
    warnings = run_watchdog(monkeypatch, FakeClock(100.0, 5.0, 10.0), last_scan=99.0)
    assert [round(t) for t, _ in warnings] == [115, 130, 145]


def test_scan_watchdog_is_quiet_while_scans_arrive(monkeypatch):
    clock = FakeClock(100.0, 1.0, 50.0)
    node_scan = 149.5                             # a scan just before the last check
    warnings = run_watchdog(monkeypatch, clock, last_scan=node_scan)
    assert warnings == []


def test_scan_watchdog_survives_time_jumping_back(monkeypatch):
    clock = FakeClock(100.0, 1.0, 40.0)
    sleep = clock.sleep

    def jumpy_sleep(wall):                        # a bag loop at 110 s: back to 50 s
        sleep(wall)
        if abs(clock.t - 110.0) < 1e-9:
            clock.t = 50.0
    clock.sleep = jumpy_sleep
    warnings = run_watchdog(monkeypatch, clock, last_scan=30.0)
    assert [round(t) for t, _ in warnings] == [65, 80]
