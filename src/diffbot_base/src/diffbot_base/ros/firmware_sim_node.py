"""``firmware_sim``: the thesis's Arduino firmware as a rosserial device on a pseudo-terminal.

ROS adapter around :mod:`diffbot_base.firmware_model` (motors, encoders, PID, watchdog) and
:mod:`diffbot_base.rosserial_device` (the device side of the protocol). ``serial_node`` opens
``~port`` (a symlink to the pty this node creates) exactly as it would open /dev/ttyACM0; the
firmware's ``rpm`` and ``cmd_vel`` travel over that link. The model runs on ROS time
(``use_sim_time`` honoured).

Over the link, as the firmware: ``rpm`` and ``rpm_setpoint`` (x, y the wheel set-points [rpm],
z = 1 while the watchdog holds the motors stopped), subscriber ``cmd_vel``.

Directly on ROS (not through the link), for the simulated world:
- pub ``sim/wheel_rpm`` (geometry_msgs/Vector3Stamped, x left, y right: the TRUE wheel speeds
  [rpm] before encoder quantisation and noise; stamp = the model's simulated time they hold
  from, or now on wall time) at ``~wheel_rpm_rate`` (50 Hz): sim_world's clock waits for them;
- sub ``sim/wheel_load`` (geometry_msgs/Vector3, x left, y right: load/slip fraction 0..1);
- srv ``~unplug`` (std_srvs/SetBool): true pulls the "USB cable" (pty and symlink removed, the
  device powers off), false plugs it back (a new pty behind the same symlink, device rebooted);
- srv ``~reset`` (std_srvs/Empty): the MCU reboots with the cable in (reset button, brown-out):
  the port stays, the device forgets its rosserial configuration and waits silently for the
  host's topic request, the encoder counters restart at zero, the motors are off until the next
  cmd_vel.

Private parameters: ``~port`` (/tmp/diffbot_firmware_sim), ``~wheel_rpm_rate`` (50 Hz), and every
field of :class:`~diffbot_base.firmware_model.FirmwareConfig` (noise: ``~motor_noise``,
``~encoder_noise``, ``~seed``).
"""
from __future__ import annotations

import dataclasses
import io
import struct
import threading
import time
from dataclasses import dataclass

import rospy
from geometry_msgs.msg import Twist, Vector3, Vector3Stamped
from std_srvs.srv import Empty, EmptyResponse, SetBool, SetBoolResponse

from ..firmware_model import FirmwareConfig, FirmwareModel
from ..params import check_ranges, param_error, ranged
from ..pty_link import PtyDevice
from ..rosserial_device import DeviceLink, Endpoint
from . import load_config


@dataclass(frozen=True)
class FirmwareSimConfig:
    port: str = "/tmp/diffbot_firmware_sim"   # symlink created for serial_node to open
    wheel_rpm_rate: float = ranged(50.0, gt=0)  # sim/wheel_rpm rate [Hz]

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.port:
            raise param_error("port", "a path", self.port)


def _f32(x: float) -> float:
    """The AVR holds float64 fields as 32-bit floats."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


class FirmwareSimNode:
    def __init__(self, sim: FirmwareSimConfig, firmware: FirmwareConfig) -> None:
        self.sim = sim
        self.lock = threading.Lock()
        # The model (motors, PID, watchdog) runs on ROS time, so use_sim_time is honoured; on wall
        # time it uses the monotonic clock, which a system clock step cannot move. The rosserial
        # link always runs on the monotonic clock, as an MCU's millis() does.
        self.sim_time = bool(rospy.get_param("/use_sim_time", False))
        self.model_clock = rospy.get_time if self.sim_time else time.monotonic
        self.model = FirmwareModel(firmware, time=self.model_clock())
        self.pending = []     # rpm samples of loops the serial thread ran (on a cmd_vel) not yet sent
        self.link = DeviceLink(
            publishers=[Endpoint("rpm", Vector3Stamped._type, Vector3Stamped._md5sum),
                        Endpoint("rpm_setpoint", Vector3Stamped._type, Vector3Stamped._md5sum)],
            subscribers=[Endpoint("cmd_vel", Twist._type, Twist._md5sum)],
            frame_timeout=0.1)
        self.pty = PtyDevice(sim.port)
        self.pty.plug()
        rospy.loginfo("firmware_sim: device on %s -> %s", sim.port, self.pty.slave_name)
        self.wheel_pub = rospy.Publisher("sim/wheel_rpm", Vector3Stamped, queue_size=10)
        rospy.Subscriber("sim/wheel_load", Vector3, self.on_load, queue_size=1)
        rospy.Service("~unplug", SetBool, self.on_unplug)
        rospy.Service("~reset", Empty, self.on_reset)
        rospy.on_shutdown(self.pty.close)
        self.io_thread = threading.Thread(target=self.io_loop, name="firmware_sim_io", daemon=True)
        self.io_thread.start()

    def on_load(self, msg: Vector3) -> None:
        with self.lock:
            self.model.set_load(msg.x, msg.y)

    def on_unplug(self, req) -> SetBoolResponse:
        with self.lock:
            if req.data:
                self.pty.unplug()
                self.link.reset()
                rospy.logwarn("firmware_sim: USB cable pulled (%s removed)", self.sim.port)
                return SetBoolResponse(True, "unplugged")
            name = self.pty.plug()
            self.link.reset()
            rospy.logwarn("firmware_sim: USB cable plugged back (%s -> %s)", self.sim.port, name)
            return SetBoolResponse(True, "plugged")

    def on_reset(self, _req) -> EmptyResponse:
        with self.lock:
            self.model.reset(self.model_clock())
            self.pending = []
            self.link.reset()
        rospy.logwarn("firmware_sim: firmware reset (MCU rebooted, port %s kept): encoder "
                      "counters at zero, waiting for the host's topic request", self.sim.port)
        return EmptyResponse()

    def io_loop(self) -> None:
        """Serial side on wall time: bytes in, protocol duties, bytes out."""
        while not rospy.is_shutdown():
            try:
                data = self.pty.read(0.005)
            except OSError as err:
                rospy.logwarn_throttle(5.0, "firmware_sim: pty read failed: %s", err)
                time.sleep(0.05)
                continue
            with self.lock:
                clock = time.monotonic()
                try:
                    received = self.link.receive(data, clock) if data else []
                    for name, payload in received:
                        if name == "cmd_vel":
                            twist = Twist()
                            twist.deserialize(payload)
                            # run the loops up to now first; their rpm samples go out with the next spin
                            self.pending.extend(self.model.advance(self.model_clock()))
                            self.model.set_cmd_vel(twist.linear.x, twist.angular.z)
                    self.link.spin(clock)
                except Exception as err:  # a malformed message never stops the device
                    rospy.logwarn_throttle(5.0, "firmware_sim: bad input from host: %s", err)
                out = self.link.take_output()
                if out:
                    self.pty.write(out)

    def spin(self) -> None:
        """Model on ROS time; rpm samples go out over the link, true speeds on sim/wheel_rpm."""
        try:
            self._spin()
        finally:
            self.pty.close()      # the symlink must not outlive the device

    def _spin(self) -> None:
        rate = rospy.Rate(self.sim.wheel_rpm_rate) if self.sim_time else None
        period = 1.0 / self.sim.wheel_rpm_rate
        next_wake = time.monotonic()
        while not rospy.is_shutdown():
            with self.lock:
                samples = self.pending + self.model.advance(self.model_clock())
                self.pending = []
                link_clock = time.monotonic()
                true_left, true_right = self.model.true_rpm
                for s in samples:
                    # sim time: the sample's own (simulated) time; wall time: the firmware's
                    # host-synchronised clock
                    age = self.model.time - s.time
                    stamp = rospy.Time.from_sec(max(0.0, s.time if self.sim_time
                                                    else self.link.now(link_clock - age)))
                    setpoint = self.model.setpoints
                    stopped = 1.0 if self.model.watchdog_tripped or self.model.last_cmd_time is None \
                        else 0.0
                    for topic, values in (("rpm", (s.left, s.right, s.dt)),
                                          ("rpm_setpoint", (setpoint[0], setpoint[1], stopped))):
                        msg = Vector3Stamped()
                        msg.header.stamp = stamp
                        msg.vector.x, msg.vector.y, msg.vector.z = (_f32(v) for v in values)
                        buf = io.BytesIO()
                        msg.serialize(buf)
                        self.link.publish(topic, buf.getvalue())
                out = self.link.take_output()
                if out:
                    self.pty.write(out)
                model_time = self.model.time
            truth = Vector3Stamped()
            # sim time: the model's own time (sim_world's clock waits for it, one clock for the
            # wheels and the encoders); wall time: now
            truth.header.stamp = rospy.Time.from_sec(model_time) if self.sim_time else rospy.Time.now()
            truth.vector.x, truth.vector.y = true_left, true_right
            self.wheel_pub.publish(truth)
            if rate is None:
                next_wake += period
                delay = next_wake - time.monotonic()
                if delay < -period:          # fell behind (loaded machine): do not catch up
                    next_wake = time.monotonic()
                time.sleep(max(0.0, delay))
                continue
            try:
                rate.sleep()
            except rospy.ROSTimeMovedBackwardsException:
                continue
            except rospy.ROSInterruptException:
                break


def main() -> None:
    rospy.init_node("firmware_sim")
    # one private namespace, two configs: each ignores the other's keys
    sim = load_config(FirmwareSimConfig, "firmware_sim",
                      ignore=tuple(f.name for f in dataclasses.fields(FirmwareConfig)))
    firmware = load_config(FirmwareConfig, "firmware_sim",
                           ignore=tuple(f.name for f in dataclasses.fields(FirmwareSimConfig)))
    FirmwareSimNode(sim, firmware).spin()
