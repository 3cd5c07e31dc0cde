"""The host side of one rosserial session (protocol rev 1) as a plain object: frames in, actions
out, the clock injected. No ROS; the host-side mirror of :class:`~.rosserial_device.DeviceLink`.

:mod:`diffbot_base.ros.serial_node` is the adapter around it: it calls :meth:`RosserialSession.connected`
when the port opens, feeds the bytes it read to :meth:`~RosserialSession.receive`, calls
:meth:`~RosserialSession.check_link` after every read, and carries out
:meth:`~RosserialSession.take_actions` in order: frames to write (:class:`Send`), log lines
(:class:`Log`, already throttled here), diagnostics (:class:`Diagnose`), ROS endpoints to create
(:class:`Advertise`, :class:`Subscribe`, :class:`Serve`), requests the device made
(:class:`AnswerTime`, :class:`AnswerParam`) and device data to hand over (:class:`Publish`,
:class:`ServiceResponse`, :class:`DeviceCall`). Times are float seconds of a monotonic clock.

The session keeps the sync and silence timers and the topic tables (device id -> endpoint); a
(re)connected device renegotiates its ids while the ROS endpoints stay.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any, Callable, Dict, List, Optional, Tuple

from . import protocol as p
from .rosserial_host import SerialNodeConfig, TypeRefused, message_class, service_classes

UNNEGOTIATED_MAX_PAYLOAD = 8192
# diagnostic_msgs/DiagnosticStatus levels
DIAG_OK, DIAG_WARN, DIAG_ERROR = 0, 1, 2


@dataclass
class DeviceSubscriber:
    """A device subscriber: the ROS topic feeding it and where its frames go (by topic name)."""

    name: str
    cls: Any
    device_id: Optional[int]
    buffer_size: int


@dataclass
class DeviceService:
    """A service the device serves (ROS calls it) or calls (ROS serves it)."""

    name: str
    srv: Any
    request_cls: Any
    response_cls: Any
    request_id: Optional[int] = None    # server: id receiving requests; client: id sending them
    response_id: Optional[int] = None   # server: id the device answers on; client: id to answer to
    buffer_size: int = p.MAX_PAYLOAD


# -- actions -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Send:
    """Write this frame to the device."""

    frame: bytes


@dataclass(frozen=True)
class Log:
    """Log this line (``level`` is a protocol.LOG_* level)."""

    level: int
    text: str


@dataclass(frozen=True)
class Diagnose:
    """Publish a diagnostic status; the times are clock times (``sync_lost_at`` None: never)."""

    level: int
    message: str
    last_sync: float
    sync_lost_at: Optional[float]


@dataclass(frozen=True)
class AnswerTime:
    """The device asked for the time: send it ROS time."""

    topic_id: int = p.ID_TIME


@dataclass(frozen=True)
class AnswerParam:
    """The device asked for parameter ``name``."""

    name: str
    topic_id: int = p.ID_PARAMETER_REQUEST


@dataclass(frozen=True)
class Advertise:
    """Make sure topic ``name`` of ``cls`` is advertised (publishers are reused across reconnects)."""

    topic_id: int
    name: str
    cls: Any


@dataclass(frozen=True)
class Subscribe:
    """Subscribe to ``sub.name`` for the device (replacing a subscriber of another class)."""

    topic_id: int
    sub: DeviceSubscriber


@dataclass(frozen=True)
class Serve:
    """Offer the device's service ``svc`` to ROS."""

    topic_id: int
    svc: DeviceService


@dataclass(frozen=True)
class Publish:
    """Publish the device's ``payload`` (a serialized ``cls``) on topic ``name``."""

    topic_id: int
    payload: bytes
    name: str
    cls: Any


@dataclass(frozen=True)
class ServiceResponse:
    """The device answered a call of its service ``svc``."""

    topic_id: int
    payload: bytes
    svc: DeviceService


@dataclass(frozen=True)
class DeviceCall:
    """The device calls the ROS service ``svc`` with this request."""

    topic_id: int
    payload: bytes
    svc: DeviceService


DELIVERIES = (Publish, ServiceResponse, DeviceCall)
TOPIC_INFO_IDS = (p.ID_PUBLISHER, p.ID_SUBSCRIBER, p.ID_SERVICE_SERVER, p.ID_SERVICE_SERVER + 1,
                  p.ID_SERVICE_CLIENT, p.ID_SERVICE_CLIENT + 1)


class RosserialSession:
    def __init__(self, config: SerialNodeConfig, now: float) -> None:
        self.config = config
        # until the device announces its buffer, frames over 8 kB are taken for false headers
        # (a false 64 kB length would hold the real frames behind it for 11 s at 57600 baud)
        self.parser = p.FrameParser(max_payload=UNNEGOTIATED_MAX_PAYLOAD, frame_timeout=0.5,
                                    byte_time=config.byte_time)
        self.publishers: Dict[int, Tuple[str, Any]] = {}   # device id -> (topic name, class)
        self.subscriptions: Dict[str, DeviceSubscriber] = {}
        self.servers: Dict[str, DeviceService] = {}   # device service servers
        self.clients: Dict[str, DeviceService] = {}   # device service clients
        self.routes: Dict[int, Callable[[int, bytes], Any]] = {}   # device id -> data action
        self.refused: Dict[int, str] = {}              # device id -> why (md5 mismatch ...)
        self.reported: set = set()                     # refusal messages already logged once
        self.buffer_out: Optional[int] = None
        self.publishers_sized = False      # parser limit taken from the device's TopicInfos
        self.buffer_in: Optional[int] = None
        self.last_sync = now
        self.synced = False
        self.open_time: Optional[float] = None
        self.second_request_due: Optional[float] = None
        self.last_unknown_request = 0.0
        self.sync_lost_at: Optional[float] = None
        self.last_frame: Optional[float] = None     # time of the last good frame
        self.silent_since: Optional[float] = None   # device went silent (reset?) at this time
        self.last_silence_request = 0.0
        self.last_silence_log = 0.0
        self._now = now
        self._actions: List[Any] = []
        self._last_logged: Dict[str, float] = {}      # throttled log format -> when it was logged

    # -- output --------------------------------------------------------------------------------
    def take_actions(self) -> List[Any]:
        actions, self._actions = self._actions, []
        return actions

    def _act(self, action: Any) -> None:
        self._actions.append(action)

    def _log(self, level: int, fmt: str, *args: Any, throttle: float = 0.0) -> None:
        """Log ``fmt % args``; with ``throttle`` [s] at most once per period per format."""
        if throttle > 0:
            last = self._last_logged.get(fmt)
            if last is not None and last <= self._now <= last + throttle:
                return
            self._last_logged[fmt] = self._now
        self._act(Log(level, fmt % args if args else fmt))

    def _diagnose(self, level: int, message: str) -> None:
        self._act(Diagnose(level, message, self.last_sync, self.sync_lost_at))

    def request_topics(self) -> None:
        self._log(p.LOG_INFO, "serial_node: requesting topics...")
        self._act(Send(p.REQUEST_TOPICS_FRAME))

    # -- input ---------------------------------------------------------------------------------
    def connected(self, now: float) -> None:
        """The port (re)opened: the device renegotiates; ask for its topics now and after its reset."""
        self._now = now
        self.parser.reset()
        self.parser.max_payload = UNNEGOTIATED_MAX_PAYLOAD
        self.publishers_sized = False
        self._forget_device_ids()
        self._log(p.LOG_INFO, "serial_node: connected to %s at %d baud", self.config.port,
                  self.config.baud)
        self.open_time = now
        self.last_sync = now
        self.last_frame = None
        self.silent_since = None
        self.request_topics()
        # a Mega resets when the port opens (DTR): ask again once its bootloader is done
        self.second_request_due = now + self.config.reset_delay

    def _forget_device_ids(self) -> None:
        """A (re)connected device renegotiates: drop the id tables, keep the ROS endpoints."""
        self.routes.clear()
        self.refused.clear()
        for sub in self.subscriptions.values():
            sub.device_id = None
        for svc in list(self.servers.values()) + list(self.clients.values()):
            svc.request_id = svc.response_id = None
        self.publishers.clear()

    def receive(self, data: bytes, now: float) -> None:
        """Bytes read from the port (empty: nothing came; half-read frames may expire)."""
        self._now = now
        events = self.parser.feed(data, now) if data else self.parser.expire(now)
        for event in events:
            if isinstance(event, p.Frame):
                self.dispatch(event, now)
            else:
                self.on_parse_error(event)

    def check_link(self, now: float) -> None:
        self._now = now
        if self.second_request_due is not None and now >= self.second_request_due:
            self.second_request_due = None
            if not (self.publishers or self.routes):
                self.request_topics()
        self.check_silence(now)
        if now - self.last_sync > self.config.sync_timeout:
            if self.synced:
                self._log(p.LOG_ERROR, "serial_node: lost sync with device, restarting...")
            else:
                self._log(p.LOG_ERROR, "serial_node: unable to sync with device; possible link "
                          "problem or link software version mismatch such as hydro "
                          "rosserial_python with groovy Arduino")
            self.sync_lost_at = now
            self._diagnose(DIAG_ERROR, "no sync with device")
            self.last_sync = now
            self.request_topics()

    def check_silence(self, now: float) -> None:
        """A device that talked and then fell silent has rebooted (ros_lib waits, silent, for a
        topic request after a reset) or hung: say so and request topics every silence_timeout."""
        self._now = now
        timeout = self.config.silence_timeout
        if timeout <= 0 or self.last_frame is None or now - self.last_frame <= timeout:
            return
        if now - self.last_silence_request < timeout:
            return
        self.last_silence_request = now
        if self.silent_since is None:
            self.silent_since = self.last_silence_log = self.last_frame
            self._log(p.LOG_WARN, "serial_node: no data from the device for %.1f s (reset or "
                      "hang?); requesting topics to re-sync", now - self.last_frame)
            self._diagnose(DIAG_WARN, "device silent")
        elif now - self.last_silence_log >= 10.0:
            self.last_silence_log = now
            self._log(p.LOG_WARN, "serial_node: device still silent after %.1f s; requesting "
                      "topics again", now - self.silent_since)
        self.request_topics()

    def on_parse_error(self, err: p.ParseError) -> None:
        if err.kind == p.BAD_VERSION:
            self._log(p.LOG_ERROR, "serial_node: mismatched protocol version in packet (%s): "
                      "lost sync or rosserial_python is from a different ros release than the "
                      "rosserial client", err.detail, throttle=5.0)
            self._diagnose(DIAG_ERROR, "mismatched protocol version")
        elif err.kind == p.TRUNCATED:
            self._log(p.LOG_WARN, "serial_node: packet failed: %s", err, throttle=5.0)
            self._diagnose(DIAG_ERROR, "Packet Failed : Failed to read msg data")
        else:
            self._log(p.LOG_INFO, "serial_node: dropped a frame: %s", err, throttle=5.0)

    # -- device frames -------------------------------------------------------------------------
    def dispatch(self, frame: p.Frame, now: float) -> None:
        self._now = now
        if self.silent_since is not None:
            self._log(p.LOG_WARN, "serial_node: device talks again after %.1f s of silence; "
                      "re-synced", now - self.silent_since)
            self._diagnose(DIAG_OK, "re-synced after device silence")
            self.silent_since = None
        self.last_frame = now
        tid = frame.topic_id
        try:
            if tid == p.ID_TIME:
                self._act(AnswerTime())
                self.last_sync = now
                self.synced = True
            elif tid in TOPIC_INFO_IDS:
                self.on_topic_info(tid, p.TopicInfo.decode(frame.payload))
            elif tid == p.ID_PARAMETER_REQUEST:
                self._act(AnswerParam(p.decode_param_request(frame.payload)))
            elif tid == p.ID_LOG:
                self.on_log(p.Log.decode(frame.payload))
            else:
                self.on_data(tid, frame.payload, now)
        except p.DecodeError as err:
            self._log(p.LOG_WARN, "serial_node: malformed payload on topic id %d: %s", tid, err,
                      throttle=5.0)
        except Exception as err:  # never die on device input
            self._log(p.LOG_ERROR, "serial_node: error handling topic id %d: %s: %s", tid,
                      type(err).__name__, err, throttle=5.0)

    def refuse(self, device_id: int, reason: str) -> None:
        """Log a refused TopicInfo once; frames on its id are then dropped quietly."""
        self.refused[device_id] = reason
        self.routes.pop(device_id, None)
        if reason not in self.reported:
            self.reported.add(reason)
            self._log(p.LOG_ERROR, "serial_node: %s", reason)

    def on_topic_info(self, kind: int, info: p.TopicInfo) -> None:
        name = info.topic_name
        if info.topic_id < p.FIRST_USER_ID:
            self.refuse(info.topic_id, f"device announced '{name}' on reserved topic id "
                        f"{info.topic_id}; ignored")
            return
        what = f"creation of {p.topic_info_kind(kind)} '{name}' refused"
        try:
            if kind == p.ID_PUBLISHER:
                self.setup_publisher(kind, info, message_class(info, what))
            elif kind == p.ID_SUBSCRIBER:
                self.setup_subscriber(kind, info, message_class(info, what))
            elif kind == p.ID_SERVICE_SERVER:      # device answers on this id
                self.setup_service_server(kind, info, service_classes(info, "response", what), False)
            elif kind == p.ID_SERVICE_SERVER + 1:  # device takes requests on this id
                self.setup_service_server(kind, info, service_classes(info, "request", what), True)
            elif kind == p.ID_SERVICE_CLIENT:      # device sends requests on this id
                self.setup_service_client(info, service_classes(info, "request", what), True)
            else:                                  # device takes responses on this id
                self.setup_service_client(info, service_classes(info, "response", what), False)
        except TypeRefused as err:
            self.refuse(info.topic_id, str(err))

    def setup_publisher(self, kind: int, info: p.TopicInfo, cls: Any) -> None:
        name = info.topic_name
        if self.publishers.get(info.topic_id) != (name, cls):
            self._act(Advertise(kind, name, cls))
            self.publishers[info.topic_id] = (name, cls)
            self._log(p.LOG_INFO, "serial_node: setup publisher on %s [%s]", name,
                      info.message_type)
        self.refused.pop(info.topic_id, None)
        self.routes[info.topic_id] = partial(Publish, name=name, cls=cls)
        if self.buffer_out is None and info.buffer_size > 0:
            self.buffer_out = info.buffer_size
            self._log(p.LOG_INFO, "serial_node: note: publish buffer size is %d bytes",
                      info.buffer_size)
        if info.buffer_size > 0:
            # a device frame must fit the device's output buffer: longer lengths are false headers
            self.parser.max_payload = max(self.parser.max_payload if self.publishers_sized else 0,
                                          info.buffer_size)
            self.publishers_sized = True

    def setup_subscriber(self, kind: int, info: p.TopicInfo, cls: Any) -> None:
        sub = self.subscriptions.get(info.topic_name)
        if sub is None or sub.cls is not cls:
            sub = DeviceSubscriber(info.topic_name, cls, info.topic_id, info.buffer_size)
            self._act(Subscribe(kind, sub))
            self.subscriptions[info.topic_name] = sub
            self._log(p.LOG_INFO, "serial_node: setup subscriber on %s [%s]", info.topic_name,
                      info.message_type)
        # a reflashed device may move the topic: always take the newly announced id
        sub.device_id = info.topic_id
        sub.buffer_size = info.buffer_size
        self.refused.pop(info.topic_id, None)
        if self.buffer_in is None and info.buffer_size > 0:
            self.buffer_in = info.buffer_size
            self._log(p.LOG_INFO, "serial_node: note: subscribe buffer size is %d bytes",
                      info.buffer_size)

    def _service(self, table: Dict[str, DeviceService], info: p.TopicInfo, classes,
                 kind_name: str) -> Tuple[DeviceService, bool]:
        """The table's entry for ``info``'s service (a new one when its type changed) and
        whether it is new."""
        srv, req_cls, resp_cls = classes
        svc = table.get(info.topic_name)
        if svc is not None and svc.srv is srv:
            return svc, False
        svc = table[info.topic_name] = DeviceService(info.topic_name, srv, req_cls, resp_cls)
        self._log(p.LOG_INFO, "serial_node: setup service %s on %s [%s]", kind_name,
                  info.topic_name, info.message_type)
        return svc, True

    def setup_service_server(self, kind: int, info: p.TopicInfo, classes,
                             request_side: bool) -> None:
        svc, new = self._service(self.servers, info, classes, "server")
        if new:
            self._act(Serve(kind, svc))
        if request_side:
            svc.request_id = info.topic_id
            svc.buffer_size = info.buffer_size
        else:
            svc.response_id = info.topic_id
            self.routes[info.topic_id] = partial(ServiceResponse, svc=svc)

    def setup_service_client(self, info: p.TopicInfo, classes, request_side: bool) -> None:
        svc, _ = self._service(self.clients, info, classes, "client")
        if request_side:
            svc.request_id = info.topic_id
            self.routes[info.topic_id] = partial(DeviceCall, svc=svc)
        else:
            svc.response_id = info.topic_id
            svc.buffer_size = info.buffer_size

    def on_log(self, log: p.Log) -> None:
        if log.level not in (p.LOG_DEBUG, p.LOG_INFO, p.LOG_WARN, p.LOG_ERROR, p.LOG_FATAL):
            self._log(p.LOG_WARN, "serial_node: device log with unknown level %d: %s",
                      log.level, log.msg, throttle=10.0)
            return
        self._act(Log(log.level, log.msg))

    def on_data(self, topic_id: int, payload: bytes, now: float) -> None:
        route = self.routes.get(topic_id)
        if route is not None:
            self._act(route(topic_id, payload))
            return
        if topic_id in self.refused:
            self._log(p.LOG_DEBUG, "serial_node: dropping data on refused topic id %d",
                      topic_id, throttle=10.0)
            return
        if self.open_time is not None and now - self.open_time < self.config.reset_delay + 1.0:
            # a device still configured from before our (re)connect: its TopicInfos are coming
            self._log(p.LOG_DEBUG, "serial_node: data on topic id %d before its TopicInfo",
                      topic_id, throttle=5.0)
            return
        self._log(p.LOG_ERROR, "serial_node: tried to publish before configured, topic id %d",
                  topic_id, throttle=5.0)
        if now - self.last_unknown_request > 2.0:   # once per 2 s, not once per frame
            self.last_unknown_request = now
            self.request_topics()
