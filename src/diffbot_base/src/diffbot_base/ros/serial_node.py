"""``serial_node``: a pure-Python rosserial host, drop-in for rosserial_python's serial_node.py
(protocol rev 1, version byte 0xFE). The ROS adapter (the port's I/O and the ROS endpoints) of
:mod:`diffbot_base.rosserial_session`, which holds the session itself (sync, silence timers, topic
tables) without ROS.

Private parameters: ``~port`` (/dev/ttyUSB0; a first command-line argument overrides it, as
upstream), ``~baud`` (57600), ``~fix_pyserial_for_test`` (false), and beyond upstream
``~sync_timeout`` (15 s), ``~reset_delay`` (2 s), ``~reopen_interval`` (0.25 s),
``~service_timeout`` (5 s), ``~silence_timeout`` (3 s: a device silent this long after it had
talked has rebooted; topics are requested again at once instead of after ``~sync_timeout``).
Topics, services, parameters and logs are whatever the device negotiates. See docs/hardware.md
for the behaviour and the upstream defects it avoids.
"""
from __future__ import annotations

import io
import queue
import threading
import time
from typing import Any, Dict, Optional

import rospy
import serial
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from .. import protocol as p
from .. import rosserial_session as rs
from ..rosserial_host import SerialNodeConfig, receive_limit
from . import load_config

_LOG_BY_LEVEL = {p.LOG_DEBUG: rospy.logdebug, p.LOG_INFO: rospy.loginfo, p.LOG_WARN: rospy.logwarn,
                 p.LOG_ERROR: rospy.logerr, p.LOG_FATAL: rospy.logfatal}


def _clock_time(t: float) -> str:
    """Wall clock H:M:S of monotonic time ``t``."""
    return time.strftime("%H:%M:%S", time.localtime(time.time() - (time.monotonic() - t)))


class _ServerCall:
    """One ROS call of a device service server at a time, waiting for the device's answer."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.event = threading.Event()
        self.pending: Optional[bytes] = None


class SerialNode:
    """The ROS adapter: the serial port's I/O and the ROS side of a
    :class:`~diffbot_base.rosserial_session.RosserialSession`, whose actions it carries out."""

    def __init__(self, config: SerialNodeConfig) -> None:
        self.config = config
        self.session = rs.RosserialSession(config, time.monotonic())
        self.port: Optional[serial.Serial] = None
        self.write_lock = threading.Lock()
        self.outbox: "queue.Queue[bytes]" = queue.Queue(maxsize=200)
        self.ros_publishers: Dict[Any, Any] = {}       # (name, cls) -> rospy.Publisher
        self.ros_subscribers: Dict[str, Any] = {}      # name -> rospy.Subscriber
        self.ros_services: Dict[str, Any] = {}         # name -> rospy.Service of a device server
        self.server_calls: Dict[str, _ServerCall] = {}
        self.client_locks: Dict[str, threading.Lock] = {}
        self.shutting_down = False
        self.handlers = {rs.Send: lambda a: self.send(a.frame),
                         rs.Log: lambda a: _LOG_BY_LEVEL[a.level](a.text),
                         rs.Diagnose: self.diagnose,
                         rs.AnswerTime: self.answer_time,
                         rs.AnswerParam: self.answer_param,
                         rs.Advertise: self.advertise,
                         rs.Subscribe: self.subscribe,
                         rs.Serve: self.serve,
                         rs.Publish: self.publish,
                         rs.ServiceResponse: self.service_response,
                         rs.DeviceCall: self.device_calls}
        self.diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        rospy.on_shutdown(self.on_shutdown)
        self.writer = threading.Thread(target=self._write_loop, name="serial_writer", daemon=True)
        self.writer.start()

    # -- port handling -----------------------------------------------------------------------
    def open_port(self) -> bool:
        cfg = self.config
        if self.shutting_down:
            return False
        try:
            fix = cfg.fix_pyserial_for_test
            port = serial.Serial(cfg.port, cfg.baud, timeout=0.05, write_timeout=1.0,
                                 rtscts=fix, dsrdtr=fix)
        except (serial.SerialException, OSError, ValueError) as err:
            rospy.logerr_throttle(10.0, "serial_node: error opening serial: %s (retrying every "
                                  "%.2f s)", err, cfg.reopen_interval)
            return False
        try:
            port.reset_input_buffer()
        except (serial.SerialException, OSError):
            pass
        with self.write_lock:
            if self.shutting_down:
                port.close()
                return False
            self.port = port
        self.session.connected(time.monotonic())
        self.carry_out()
        return True

    def close_port(self, reason: str) -> None:
        with self.write_lock:
            port, self.port = self.port, None
        if port is not None:
            if not self.shutting_down:
                rospy.logwarn("serial_node: lost serial port %s (%s); reopening",
                              self.config.port, reason)
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
        self._drain_outbox()

    # -- writing -----------------------------------------------------------------------------
    def send(self, frame: bytes) -> None:
        try:
            self.outbox.put_nowait(frame)
        except queue.Full:
            rospy.logwarn_throttle(5.0, "serial_node: write queue full; dropping a frame")

    def _drain_outbox(self) -> None:
        try:
            while True:
                self.outbox.get_nowait()
        except queue.Empty:
            pass

    def _write_loop(self) -> None:
        while not self.shutting_down:
            try:
                frame = self.outbox.get(timeout=0.1)
            except queue.Empty:
                continue
            with self.write_lock:
                port = self.port
                if port is None:
                    continue
                try:
                    port.write(frame)
                except serial.SerialTimeoutException:
                    rospy.logwarn_throttle(5.0, "serial_node: write timeout; frame dropped")
                except (serial.SerialException, OSError, ValueError, TypeError) as err:
                    rospy.logwarn_throttle(5.0, "serial_node: write failed: %s", err)

    # -- the reader loop ---------------------------------------------------------------------
    def spin(self) -> None:
        while not rospy.is_shutdown() and not self.shutting_down:
            if self.port is None:
                if not self.open_port():
                    time.sleep(self.config.reopen_interval)
                continue
            try:
                data = self.port.read(max(1, self.port.in_waiting))
            except (serial.SerialException, OSError, TypeError, AttributeError) as err:
                self.close_port(str(err))
                continue
            now = time.monotonic()
            self.session.receive(data, now)
            self.session.check_link(now)
            self.carry_out()

    def carry_out(self) -> None:
        """Do what the session asks, in order; device input never kills the node."""
        for action in self.session.take_actions():
            try:
                self.handlers[type(action)](action)
            except Exception as err:  # genpy.DeserializationError, struct.error, ValueError ...
                if isinstance(action, rs.DELIVERIES):
                    rospy.logwarn_throttle(5.0, "serial_node: cannot deserialize frame on topic "
                                           "id %d: %s: %s", action.topic_id, type(err).__name__,
                                           err)
                else:
                    rospy.logerr_throttle(5.0, "serial_node: error handling topic id %d: %s: %s",
                                          getattr(action, "topic_id", -1), type(err).__name__,
                                          err)

    def diagnose(self, action: rs.Diagnose) -> None:
        status = DiagnosticStatus(name="rosserial_python", level=action.level,
                                  message=action.message, hardware_id=self.config.port)
        lost = "never" if action.sync_lost_at is None else _clock_time(action.sync_lost_at)
        status.values = [KeyValue("last sync", _clock_time(action.last_sync)),
                         KeyValue("last sync lost", lost)]
        array = DiagnosticArray(status=[status])
        array.header.stamp = rospy.Time.now()
        self.diag_pub.publish(array)

    # -- what the device asks for ------------------------------------------------------------
    def answer_time(self, _action: rs.AnswerTime) -> None:
        now = rospy.Time.now()
        self.send(p.encode_frame(p.ID_TIME, p.encode_time(now.secs, now.nsecs)))

    def answer_param(self, action: rs.AnswerParam) -> None:
        name = action.name
        try:
            value = rospy.get_param(name)
        except KeyError:
            rospy.logerr("serial_node: parameter %s does not exist", name)
            return
        try:
            response = p.param_response(value)
        except ValueError as err:
            rospy.logerr("serial_node: parameter %s cannot be sent to the device: %s", name, err)
            return
        self.send(p.encode_frame(p.ID_PARAMETER_REQUEST, response.encode()))

    # -- topics ------------------------------------------------------------------------------
    def advertise(self, action: rs.Advertise) -> None:
        key = (action.name, action.cls)
        if key not in self.ros_publishers:   # reused across reconnects and reflashes
            self.ros_publishers[key] = rospy.Publisher(action.name, action.cls, queue_size=10)

    def publish(self, action: rs.Publish) -> None:
        msg = action.cls()
        msg.deserialize(action.payload)
        self.ros_publishers[(action.name, action.cls)].publish(msg)

    def subscribe(self, action: rs.Subscribe) -> None:
        sub = action.sub
        old = self.ros_subscribers.pop(sub.name, None)
        if old is not None:
            old.unregister()
        self.ros_subscribers[sub.name] = rospy.Subscriber(
            sub.name, sub.cls, self._on_ros_message, callback_args=sub, queue_size=10)

    def _serialize(self, msg: Any) -> bytes:
        buf = io.BytesIO()
        msg.serialize(buf)
        return buf.getvalue()

    def _frame_for_device(self, device_id: int, payload: bytes, limit: int,
                          name: str) -> Optional[bytes]:
        try:
            return p.encode_frame(device_id, payload, max_payload=receive_limit(limit))
        except p.OversizeError as err:
            rospy.logerr_throttle(5.0, "serial_node: message from ROS network dropped: message "
                                  "larger than buffer (%s on %s)", err, name)
            return None

    def _on_ros_message(self, msg: Any, sub: rs.DeviceSubscriber) -> None:
        device_id = sub.device_id
        if device_id is None or self.port is None:
            rospy.logdebug_throttle(5.0, "serial_node: %s: device not configured; message dropped",
                                    sub.name)
            return
        frame = self._frame_for_device(device_id, self._serialize(msg), sub.buffer_size, sub.name)
        if frame is not None:
            self.send(frame)

    # -- services ----------------------------------------------------------------------------
    def serve(self, action: rs.Serve) -> None:
        svc, call = action.svc, _ServerCall()
        self.server_calls[svc.name] = call
        self.ros_services[svc.name] = rospy.Service(svc.name, svc.srv,
                                                    lambda req: self._call_device(svc, call, req))

    def service_response(self, action: rs.ServiceResponse) -> None:
        call = self.server_calls[action.svc.name]
        call.pending = action.payload
        call.event.set()

    def _call_device(self, svc: rs.DeviceService, call: _ServerCall, request: Any) -> Any:
        with call.lock:
            if svc.request_id is None or svc.response_id is None:
                raise rospy.ServiceException(f"device service {svc.name} is not negotiated")
            frame = self._frame_for_device(svc.request_id, self._serialize(request),
                                           svc.buffer_size, svc.name)
            if frame is None:
                raise rospy.ServiceException("request larger than the device's buffer")
            call.event.clear()
            call.pending = None
            self.send(frame)
            if not call.event.wait(self.config.service_timeout):
                raise rospy.ServiceException(f"device did not answer {svc.name} within "
                                             f"{self.config.service_timeout} s")
            response = svc.response_cls()
            response.deserialize(call.pending)
            return response

    def device_calls(self, action: rs.DeviceCall) -> None:
        svc = action.svc
        request = svc.request_cls()
        request.deserialize(action.payload)
        lock = self.client_locks.setdefault(svc.name, threading.Lock())
        # never block the reader: the ROS call runs in its own thread
        threading.Thread(target=self._run_device_call, args=(svc, lock, request),
                         daemon=True).start()

    def _run_device_call(self, svc: rs.DeviceService, lock: threading.Lock, request: Any) -> None:
        with lock:
            try:
                rospy.wait_for_service(svc.name, timeout=self.config.service_timeout)
                response = rospy.ServiceProxy(svc.name, svc.srv)(request)
            except (rospy.ROSException, rospy.ServiceException) as err:
                rospy.logerr_throttle(5.0, "serial_node: device call of %s failed: %s", svc.name,
                                      err)
                return
            if svc.response_id is None:
                return
            frame = self._frame_for_device(svc.response_id, self._serialize(response),
                                           svc.buffer_size, svc.name)
            if frame is not None:
                self.send(frame)

    # -- shutdown ----------------------------------------------------------------------------
    def on_shutdown(self) -> None:
        """Tell the device to stop talking (written synchronously, not queued) and close."""
        self.shutting_down = True
        with self.write_lock:
            port, self.port = self.port, None
            if port is None:
                return
            try:
                port.write(p.TX_STOP_FRAME)
                port.flush()
            except (serial.SerialException, OSError):
                pass
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass
        rospy.loginfo("serial_node: sent tx stop, port closed")


def main() -> None:
    rospy.init_node("serial_node")
    params = rospy.get_param("~", {})
    argv = rospy.myargv()
    if len(argv) > 1:
        params["port"] = argv[1]
    # the namespace's other keys are the device's parameters (``~name`` requests): no typo warnings
    config = load_config(SerialNodeConfig, "serial_node", ignore=tuple(params), params=params)
    node = SerialNode(config)
    node.spin()
