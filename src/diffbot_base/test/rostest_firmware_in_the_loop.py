#!/usr/bin/python3
"""rostest: serial_node against the real firmware (firmware/) running in simavr on a pty.

Builds the firmware and the harness (make -C firmware) into a temporary directory, starts
simavr_uart_pty at ~port, and checks: negotiation and rpm on ROS, a cmd_vel reaching the
firmware (its rpm_setpoint echo), the 0.5 s watchdog, re-sync after the MCU is reset, and that
the device falls silent after serial_node's tx-stop. Tests run in name order.
"""
import math
import pathlib
import signal
import subprocess
import tempfile
import threading
import time
import unittest

import rosnode
import rospkg
import rospy
import rostest
import serial
from geometry_msgs.msg import Twist, Vector3Stamped

from diffbot_base import protocol as p

PKG = "diffbot_base"
FIRMWARE = pathlib.Path(rospkg.RosPack().get_path(PKG)).resolve().parents[1] / "firmware"


def expected_setpoints(v, w, d=0.1, track=0.23):
    forward = v * 60 / (math.pi * d)
    turn = w * track * 60 / (2 * math.pi * d)
    return forward - turn, forward + turn


class FirmwareInTheLoopTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("firmware_in_the_loop_test")
        cls.port = rospy.get_param("~port")
        cls.build = tempfile.TemporaryDirectory()
        make = subprocess.run(["make", "-C", str(FIRMWARE), f"BUILD={cls.build.name}", "all", "sim"],
                              capture_output=True, text=True, timeout=600)
        if make.returncode != 0:
            raise RuntimeError("firmware build failed:\n" + make.stdout[-2000:] + make.stderr[-2000:])
        build = pathlib.Path(cls.build.name)
        cls.sim = subprocess.Popen([str(build / "simavr_uart_pty"), str(build / "diffbot_firmware.elf"),
                                    cls.port], stderr=subprocess.PIPE, text=True)
        cls.lock = threading.Lock()
        cls.rpm, cls.setpoints = [], []
        rospy.Subscriber("rpm", Vector3Stamped, cls.on_rpm, queue_size=100)
        rospy.Subscriber("rpm_setpoint", Vector3Stamped, cls.on_setpoint, queue_size=100)
        cls.cmd_pub = rospy.Publisher("cmd_vel", Twist, queue_size=10)

    @classmethod
    def tearDownClass(cls):
        cls.sim.send_signal(signal.SIGTERM)
        try:
            cls.sim.wait(5.0)
        except subprocess.TimeoutExpired:
            cls.sim.kill()
        cls.build.cleanup()

    @classmethod
    def on_rpm(cls, msg):
        with cls.lock:
            cls.rpm.append((time.monotonic(), msg))

    @classmethod
    def on_setpoint(cls, msg):
        with cls.lock:
            cls.setpoints.append((time.monotonic(), msg))

    def wait_for(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.05)
        self.fail(f"timed out after {timeout} s waiting for {what}")

    def command(self, v, w, duration):
        twist = Twist()
        twist.linear.x, twist.angular.z = v, w
        end = time.monotonic() + duration
        while time.monotonic() < end:
            self.cmd_pub.publish(twist)
            time.sleep(0.1)

    def test_1_negotiation_and_rpm(self):
        self.wait_for(lambda: len(self.rpm) >= 5, 30.0, "rpm from the firmware")
        _, msg = self.rpm[-1]
        self.assertAlmostEqual(msg.vector.z, 0.1, delta=0.02)        # LOOPTIME 100 ms
        self.assertEqual((msg.vector.x, msg.vector.y), (0.0, 0.0))    # no motors in simavr
        # stamps come from the host-synchronised device clock
        self.assertAlmostEqual(msg.header.stamp.to_sec(), rospy.get_time(), delta=2.0)

    def test_2_cmd_vel_reaches_the_firmware(self):
        self.wait_for(lambda: self.cmd_pub.get_num_connections() > 0, 10.0, "serial_node on cmd_vel")
        left, right = expected_setpoints(0.2, 0.5)
        start = time.monotonic()
        self.command(0.2, 0.5, 1.5)
        with self.lock:
            seen = [m.vector for t, m in self.setpoints if t > start]
        self.assertTrue(any(abs(v.x - left) < 1e-3 and abs(v.y - right) < 1e-3 and v.z == 0.0
                            for v in seen), [(v.x, v.y, v.z) for v in seen[-3:]])

    def test_3_watchdog_stops_the_motors(self):
        self.command(0.1, 0.0, 0.5)
        stopped_cmds = time.monotonic()
        self.wait_for(lambda: any(t > stopped_cmds and m.vector.z == 1.0 and m.vector.x == 0.0
                                  and m.vector.y == 0.0 for t, m in self.setpoints), 10.0,
                      "the watchdog to zero the set-points")

    def test_4_resync_after_device_restart(self):
        self.sim.send_signal(signal.SIGUSR1)          # MCU reset: the firmware starts unconfigured
        reset = time.monotonic()
        time.sleep(1.0)
        with self.lock:
            n = len(self.rpm)
        time.sleep(1.0)
        with self.lock:
            self.assertEqual(len(self.rpm), n, "rpm kept coming from a reset device")
        # serial_node's sync watchdog (3 s here, 15 s by default) re-requests the topics
        self.wait_for(lambda: len(self.rpm) > n + 3, 30.0, "rpm after the device restart")
        rospy.loginfo("re-synchronised %.1f s after the reset", self.rpm[n][0] - reset)

    def test_5_tx_stop_silences_the_device(self):
        rosnode.kill_nodes(["/serial_node"])
        deadline = time.monotonic() + 10.0
        while rosnode.rosnode_ping("/serial_node", max_count=1) and time.monotonic() < deadline:
            time.sleep(0.2)                           # gone: it no longer reads the port
        # without the tx-stop the device would go on publishing for 11 s (its sync timeout)
        port = None
        while port is None and time.monotonic() < deadline:
            try:
                port = serial.Serial(self.port, 57600, timeout=0.1)
            except serial.SerialException:
                time.sleep(0.2)
        self.assertIsNotNone(port, "could not open the port after serial_node stopped")
        try:
            time.sleep(0.3)
            port.reset_input_buffer()
            parser = p.FrameParser()
            frames = []
            end = time.monotonic() + 1.5
            while time.monotonic() < end:
                frames += [f for f in parser.feed(port.read(512)) if isinstance(f, p.Frame)]
            self.assertEqual([f.topic_id for f in frames if f.topic_id >= 100], [],
                             "the device kept publishing after tx-stop")
            # still alive: a new request-topics configures it again
            port.write(p.REQUEST_TOPICS_FRAME)
            end = time.monotonic() + 3.0
            ids = []
            while time.monotonic() < end and 125 not in ids:
                ids += [f.topic_id for f in parser.feed(port.read(512)) if isinstance(f, p.Frame)]
            self.assertIn(p.ID_PUBLISHER, ids)
            self.assertIn(125, ids)
        finally:
            port.close()


if __name__ == "__main__":
    rostest.rosrun(PKG, "firmware_in_the_loop", FirmwareInTheLoopTest)
