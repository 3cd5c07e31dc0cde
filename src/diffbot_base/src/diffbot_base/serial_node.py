"""``serial_node``: a pure-Python rosserial host, drop-in for rosserial_python's serial_node.py
(protocol rev 1, version byte 0xFE). ROS adapter around :mod:`diffbot_base.protocol`.

Private parameters: ``~port`` (/dev/ttyUSB0; a first command-line argument overrides it, as
upstream), ``~baud`` (57600), ``~fix_pyserial_for_test`` (false), and beyond upstream
``~sync_timeout`` (15 s), ``~reset_delay`` (2 s), ``~reopen_interval`` (0.25 s),
``~service_timeout`` (5 s), ``~silence_timeout`` (3 s: a device silent this long after it had
talked has rebooted; topics are requested again at once instead of after ``~sync_timeout``). Topics, services, parameters and logs are whatever the device
negotiates. See docs/hardware.md for the behaviour and the upstream defects it avoids.
"""
from __future__ import annotations

import io
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Optional

import rospy
import serial
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from . import protocol as p
from .params import config_from_params
from .rosserial_host import (SerialNodeConfig, TypeRefused, message_class, receive_limit,
                             service_classes)

UNNEGOTIATED_MAX_PAYLOAD = 8192

_LOG_BY_LEVEL = {p.LOG_DEBUG: rospy.logdebug, p.LOG_INFO: rospy.loginfo, p.LOG_WARN: rospy.logwarn,
                 p.LOG_ERROR: rospy.logerr, p.LOG_FATAL: rospy.logfatal}


@dataclass
class _Subscription:
    """A ROS subscriber feeding one device subscriber (keyed by topic name)."""

    name: str
    cls: Any
    device_id: Optional[int]
    buffer_size: int
    subscriber: Any = None


@dataclass
class _DeviceService:
    """A service the device serves (ROS calls it) or calls (ROS serves it)."""

    name: str
    srv: Any
    request_cls: Any
    response_cls: Any
    request_id: Optional[int] = None    # server: id receiving requests; client: id sending them
    response_id: Optional[int] = None   # server: id the device answers on; client: id to answer to
    buffer_size: int = p.MAX_PAYLOAD
    server: Any = None
    pending: Optional[bytes] = None
    event: Any = None
    lock: Any = None


class SerialNode:
    def __init__(self, config: SerialNodeConfig) -> None:
        self.config = config
        self.port: Optional[serial.Serial] = None
        self.write_lock = threading.Lock()
        self.table_lock = threading.RLock()
        self.outbox: "queue.Queue[bytes]" = queue.Queue(maxsize=200)
        # until the device announces its buffer, frames over 8 kB are taken for false headers
        # (a false 64 kB length would hold the real frames behind it for 11 s at 57600 baud)
        self.parser = p.FrameParser(max_payload=UNNEGOTIATED_MAX_PAYLOAD, frame_timeout=0.5,
                                    byte_time=config.byte_time)
        self.publishers: Dict[int, Any] = {}           # device id -> (rospy.Publisher, cls, name)
        self.ros_publishers: Dict[Any, Any] = {}       # (name, cls) -> rospy.Publisher
        self.subscriptions: Dict[str, _Subscription] = {}
        self.servers: Dict[str, _DeviceService] = {}   # device service servers
        self.clients: Dict[str, _DeviceService] = {}   # device service clients
        self.handlers: Dict[int, Callable[[bytes], None]] = {}
        self.refused: Dict[int, str] = {}              # device id -> why (md5 mismatch ...)
        self.reported: set = set()                     # refusal messages already logged once
        self.buffer_out: Optional[int] = None
        self.publishers_sized = False      # parser limit taken from the device's TopicInfos
        self.buffer_in: Optional[int] = None
        self.last_sync = time.monotonic()
        self.synced = False
        self.good_frames = 0
        self.open_time: Optional[float] = None
        self.second_request_due: Optional[float] = None
        self.last_unknown_request = 0.0
        self.last_sync_lost = "never"
        self.last_frame: Optional[float] = None     # monotonic time of the last good frame
        self.silent_since: Optional[float] = None   # device went silent (reset?) at this time
        self.last_silence_request = 0.0
        self.last_silence_log = 0.0
        self.shutting_down = False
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
        self.parser.reset()
        self.parser.max_payload = UNNEGOTIATED_MAX_PAYLOAD
        self.publishers_sized = False
        self._forget_device_ids()
        rospy.loginfo("serial_node: connected to %s at %d baud", cfg.port, cfg.baud)
        self.open_time = time.monotonic()
        self.last_sync = self.open_time
        self.last_frame = None
        self.silent_since = None
        self.request_topics()
        # a Mega resets when the port opens (DTR): ask again once its bootloader is done
        self.second_request_due = self.open_time + cfg.reset_delay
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

    def _forget_device_ids(self) -> None:
        """A (re)connected device renegotiates: drop the id tables, keep the ROS endpoints."""
        with self.table_lock:
            self.handlers.clear()
            self.refused.clear()
            for sub in self.subscriptions.values():
                sub.device_id = None
            for svc in list(self.servers.values()) + list(self.clients.values()):
                svc.request_id = svc.response_id = None
            self.publishers.clear()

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

    def request_topics(self) -> None:
        rospy.loginfo("serial_node: requesting topics...")
        self.send(p.REQUEST_TOPICS_FRAME)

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
            events = self.parser.feed(data, now) if data else self.parser.expire(now)
            for event in events:
                if isinstance(event, p.Frame):
                    self.dispatch(event)
                else:
                    self.on_parse_error(event)
            self.check_link(now)

    def check_link(self, now: float) -> None:
        if self.second_request_due is not None and now >= self.second_request_due:
            self.second_request_due = None
            with self.table_lock:
                negotiated = bool(self.publishers or self.handlers)
            if not negotiated:
                self.request_topics()
        self.check_silence(now)
        if now - self.last_sync > self.config.sync_timeout:
            if self.synced:
                rospy.logerr("serial_node: lost sync with device, restarting...")
            else:
                rospy.logerr("serial_node: unable to sync with device; possible link problem or "
                             "link software version mismatch such as hydro rosserial_python with "
                             "groovy Arduino")
            self.last_sync_lost = time.strftime("%H:%M:%S")
            self.diagnose(DiagnosticStatus.ERROR, "no sync with device")
            self.last_sync = now
            self.request_topics()

    def check_silence(self, now: float) -> None:
        """A device that talked and then fell silent has rebooted (ros_lib waits, silent, for a
        topic request after a reset) or hung: say so and request topics every silence_timeout."""
        timeout = self.config.silence_timeout
        if timeout <= 0 or self.last_frame is None or now - self.last_frame <= timeout:
            return
        if now - self.last_silence_request < timeout:
            return
        self.last_silence_request = now
        if self.silent_since is None:
            self.silent_since = self.last_silence_log = self.last_frame
            rospy.logwarn("serial_node: no data from the device for %.1f s (reset or hang?); "
                          "requesting topics to re-sync", now - self.last_frame)
            self.diagnose(DiagnosticStatus.WARN, "device silent")
        elif now - self.last_silence_log >= 10.0:
            self.last_silence_log = now
            rospy.logwarn("serial_node: device still silent after %.1f s; requesting topics "
                          "again", now - self.silent_since)
        self.request_topics()

    def on_parse_error(self, err: p.ParseError) -> None:
        if err.kind == p.BAD_VERSION:
            rospy.logerr_throttle(5.0, "serial_node: mismatched protocol version in packet (%s): "
                                  "lost sync or rosserial_python is from a different ros release "
                                  "than the rosserial client", err.detail)
            self.diagnose(DiagnosticStatus.ERROR, "mismatched protocol version")
        elif err.kind == p.TRUNCATED:
            rospy.logwarn_throttle(5.0, "serial_node: packet failed: %s", err)
            self.diagnose(DiagnosticStatus.ERROR, "Packet Failed : Failed to read msg data")
        else:
            rospy.loginfo_throttle(5.0, "serial_node: dropped a frame: %s", err)

    def diagnose(self, level: int, message: str) -> None:
        status = DiagnosticStatus(name="rosserial_python", level=level, message=message,
                                  hardware_id=self.config.port)
        status.values = [KeyValue("last sync", time.strftime("%H:%M:%S", time.localtime(
            time.time() - (time.monotonic() - self.last_sync)))),
            KeyValue("last sync lost", self.last_sync_lost)]
        array = DiagnosticArray(status=[status])
        array.header.stamp = rospy.Time.now()
        self.diag_pub.publish(array)

    # -- device frames -----------------------------------------------------------------------
    def dispatch(self, frame: p.Frame) -> None:
        self.good_frames += 1
        now = time.monotonic()
        if self.silent_since is not None:
            rospy.logwarn("serial_node: device talks again after %.1f s of silence; re-synced",
                          now - self.silent_since)
            self.diagnose(DiagnosticStatus.OK, "re-synced after device silence")
            self.silent_since = None
        self.last_frame = now
        tid = frame.topic_id
        try:
            if tid == p.ID_TIME:
                self.on_time_request()
            elif tid in (p.ID_PUBLISHER, p.ID_SUBSCRIBER, p.ID_SERVICE_SERVER,
                         p.ID_SERVICE_SERVER + 1, p.ID_SERVICE_CLIENT, p.ID_SERVICE_CLIENT + 1):
                self.on_topic_info(tid, p.TopicInfo.decode(frame.payload))
            elif tid == p.ID_PARAMETER_REQUEST:
                self.on_param_request(p.decode_param_request(frame.payload))
            elif tid == p.ID_LOG:
                self.on_log(p.Log.decode(frame.payload))
            else:
                self.on_data(tid, frame.payload)
        except p.DecodeError as err:
            rospy.logwarn_throttle(5.0, "serial_node: malformed payload on topic id %d: %s",
                                   tid, err)
        except Exception as err:  # never die on device input
            rospy.logerr_throttle(5.0, "serial_node: error handling topic id %d: %s: %s", tid,
                                  type(err).__name__, err)

    def on_time_request(self) -> None:
        now = rospy.Time.now()
        self.send(p.encode_frame(p.ID_TIME, p.encode_time(now.secs, now.nsecs)))
        self.last_sync = time.monotonic()
        self.synced = True

    def refuse(self, device_id: int, reason: str) -> None:
        """Log a refused TopicInfo once; frames on its id are then dropped quietly."""
        with self.table_lock:
            self.refused[device_id] = reason
            self.handlers.pop(device_id, None)
        if reason not in self.reported:
            self.reported.add(reason)
            rospy.logerr("serial_node: %s", reason)

    def on_topic_info(self, kind: int, info: p.TopicInfo) -> None:
        name = info.topic_name
        if info.topic_id < p.FIRST_USER_ID:
            self.refuse(info.topic_id, f"device announced '{name}' on reserved topic id "
                        f"{info.topic_id}; ignored")
            return
        what = f"creation of {p.topic_info_kind(kind)} '{name}' refused"
        try:
            if kind == p.ID_PUBLISHER:
                self.setup_publisher(info, message_class(info, what))
            elif kind == p.ID_SUBSCRIBER:
                self.setup_subscriber(info, message_class(info, what))
            elif kind == p.ID_SERVICE_SERVER:      # device answers on this id
                self.setup_service_server(info, service_classes(info, "response", what), False)
            elif kind == p.ID_SERVICE_SERVER + 1:  # device takes requests on this id
                self.setup_service_server(info, service_classes(info, "request", what), True)
            elif kind == p.ID_SERVICE_CLIENT:      # device sends requests on this id
                self.setup_service_client(info, service_classes(info, "request", what), True)
            else:                                  # device takes responses on this id
                self.setup_service_client(info, service_classes(info, "response", what), False)
        except TypeRefused as err:
            self.refuse(info.topic_id, str(err))

    def setup_publisher(self, info: p.TopicInfo, cls: Any) -> None:
        with self.table_lock:
            old = self.publishers.get(info.topic_id)
            if old is None or old[2] != info.topic_name or old[1] is not cls:
                key = (info.topic_name, cls)
                if key not in self.ros_publishers:   # reused across reconnects and reflashes
                    self.ros_publishers[key] = rospy.Publisher(info.topic_name, cls, queue_size=10)
                pub = self.ros_publishers[key]
                self.publishers[info.topic_id] = (pub, cls, info.topic_name)
                rospy.loginfo("serial_node: setup publisher on %s [%s]", info.topic_name,
                              info.message_type)
            pub = self.publishers[info.topic_id][0]
            self.refused.pop(info.topic_id, None)
            self.handlers[info.topic_id] = \
                lambda data, pub=pub, cls=cls: self._publish(pub, cls, data)
        if self.buffer_out is None and info.buffer_size > 0:
            self.buffer_out = info.buffer_size
            rospy.loginfo("serial_node: note: publish buffer size is %d bytes", info.buffer_size)
        if info.buffer_size > 0:
            # a device frame must fit the device's output buffer: longer lengths are false headers
            self.parser.max_payload = max(self.parser.max_payload if self.publishers_sized else 0,
                                          info.buffer_size)
            self.publishers_sized = True

    @staticmethod
    def _publish(pub: Any, cls: Any, data: bytes) -> None:
        msg = cls()
        msg.deserialize(data)
        pub.publish(msg)

    def setup_subscriber(self, info: p.TopicInfo, cls: Any) -> None:
        with self.table_lock:
            sub = self.subscriptions.get(info.topic_name)
            if sub is not None and sub.cls is not cls:
                sub.subscriber.unregister()
                sub = None
            if sub is None:
                sub = _Subscription(info.topic_name, cls, info.topic_id, info.buffer_size)
                sub.subscriber = rospy.Subscriber(info.topic_name, cls, self._on_ros_message,
                                                  callback_args=sub, queue_size=10)
                self.subscriptions[info.topic_name] = sub
                rospy.loginfo("serial_node: setup subscriber on %s [%s]", info.topic_name,
                              info.message_type)
            # a reflashed device may move the topic: always take the newly announced id
            sub.device_id = info.topic_id
            sub.buffer_size = info.buffer_size
            self.refused.pop(info.topic_id, None)
        if self.buffer_in is None and info.buffer_size > 0:
            self.buffer_in = info.buffer_size
            rospy.loginfo("serial_node: note: subscribe buffer size is %d bytes", info.buffer_size)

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

    def _on_ros_message(self, msg: Any, sub: _Subscription) -> None:
        device_id = sub.device_id
        if device_id is None or self.port is None:
            rospy.logdebug_throttle(5.0, "serial_node: %s: device not configured; message dropped",
                                    sub.name)
            return
        frame = self._frame_for_device(device_id, self._serialize(msg), sub.buffer_size, sub.name)
        if frame is not None:
            self.send(frame)

    # -- services ----------------------------------------------------------------------------
    def setup_service_server(self, info: p.TopicInfo, classes, request_side: bool) -> None:
        srv, req_cls, resp_cls = classes
        with self.table_lock:
            svc = self.servers.get(info.topic_name)
            if svc is None or svc.srv is not srv:
                svc = _DeviceService(info.topic_name, srv, req_cls, resp_cls,
                                     event=threading.Event(), lock=threading.Lock())
                svc.server = rospy.Service(info.topic_name, srv,
                                           lambda req, s=svc: self._call_device(s, req))
                self.servers[info.topic_name] = svc
                rospy.loginfo("serial_node: setup service server on %s [%s]", info.topic_name,
                              info.message_type)
            if request_side:
                svc.request_id = info.topic_id
                svc.buffer_size = info.buffer_size
            else:
                svc.response_id = info.topic_id
                self.handlers[info.topic_id] = lambda data, s=svc: self._service_response(s, data)

    @staticmethod
    def _service_response(svc: _DeviceService, data: bytes) -> None:
        svc.pending = data
        svc.event.set()

    def _call_device(self, svc: _DeviceService, request: Any) -> Any:
        with svc.lock:
            if svc.request_id is None or svc.response_id is None:
                raise rospy.ServiceException(f"device service {svc.name} is not negotiated")
            frame = self._frame_for_device(svc.request_id, self._serialize(request),
                                           svc.buffer_size, svc.name)
            if frame is None:
                raise rospy.ServiceException("request larger than the device's buffer")
            svc.event.clear()
            svc.pending = None
            self.send(frame)
            if not svc.event.wait(self.config.service_timeout):
                raise rospy.ServiceException(f"device did not answer {svc.name} within "
                                             f"{self.config.service_timeout} s")
            response = svc.response_cls()
            response.deserialize(svc.pending)
            return response

    def setup_service_client(self, info: p.TopicInfo, classes, request_side: bool) -> None:
        srv, req_cls, resp_cls = classes
        with self.table_lock:
            svc = self.clients.get(info.topic_name)
            if svc is None or svc.srv is not srv:
                svc = _DeviceService(info.topic_name, srv, req_cls, resp_cls,
                                     lock=threading.Lock())
                self.clients[info.topic_name] = svc
                rospy.loginfo("serial_node: setup service client on %s [%s]", info.topic_name,
                              info.message_type)
            if request_side:
                svc.request_id = info.topic_id
                self.handlers[info.topic_id] = lambda data, s=svc: self._device_calls(s, data)
            else:
                svc.response_id = info.topic_id
                svc.buffer_size = info.buffer_size

    def _device_calls(self, svc: _DeviceService, data: bytes) -> None:
        request = svc.request_cls()
        request.deserialize(data)
        # never block the reader: the ROS call runs in its own thread
        threading.Thread(target=self._run_device_call, args=(svc, request), daemon=True).start()

    def _run_device_call(self, svc: _DeviceService, request: Any) -> None:
        with svc.lock:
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

    # -- params, logs, data ------------------------------------------------------------------
    def on_param_request(self, name: str) -> None:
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

    def on_log(self, log: p.Log) -> None:
        log_fn = _LOG_BY_LEVEL.get(log.level)
        if log_fn is None:
            rospy.logwarn_throttle(10.0, "serial_node: device log with unknown level %d: %s",
                                   log.level, log.msg)
            return
        log_fn(log.msg)

    def on_data(self, topic_id: int, payload: bytes) -> None:
        with self.table_lock:
            handler = self.handlers.get(topic_id)
            refused = topic_id in self.refused
        if handler is not None:
            try:
                handler(payload)
            except Exception as err:  # genpy.DeserializationError, struct.error, ValueError ...
                rospy.logwarn_throttle(5.0, "serial_node: cannot deserialize frame on topic id "
                                       "%d: %s: %s", topic_id, type(err).__name__, err)
            return
        if refused:
            rospy.logdebug_throttle(10.0, "serial_node: dropping data on refused topic id %d",
                                    topic_id)
            return
        now = time.monotonic()
        if self.open_time is not None and now - self.open_time < self.config.reset_delay + 1.0:
            # a device still configured from before our (re)connect: its TopicInfos are coming
            rospy.logdebug_throttle(5.0, "serial_node: data on topic id %d before its TopicInfo",
                                    topic_id)
            return
        rospy.logerr_throttle(5.0, "serial_node: tried to publish before configured, topic id %d",
                              topic_id)
        if now - self.last_unknown_request > 2.0:   # once per 2 s, not once per frame
            self.last_unknown_request = now
            self.request_topics()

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
    try:
        # other keys in the private namespace are the device's parameters (``~name`` requests)
        config, _device_params = config_from_params(SerialNodeConfig, params)
    except ValueError as err:
        rospy.logfatal("serial_node: %s", err)
        raise SystemExit(2)
    rospy.loginfo("serial_node: %s", config)
    node = SerialNode(config)
    node.spin()
