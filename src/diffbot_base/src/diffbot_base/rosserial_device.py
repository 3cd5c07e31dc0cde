"""Device side of rosserial as ros_lib's ``NodeHandle`` (ros/node_handle.h) behaves. No ROS.

Used by ``firmware_sim`` and by the tests' fake devices. Times are float seconds of the device
clock (``millis()/1000`` on the Arduino). The caller feeds received bytes to :meth:`receive`,
calls :meth:`spin` regularly, and writes :meth:`take_output` to the port.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional, Tuple

from . import protocol as p


@dataclass(frozen=True)
class Endpoint:
    name: str
    message_type: str
    md5sum: str


@dataclass
class DeviceLink:
    """Publishers get ids 100 + max_subscribers + slot, subscribers 100 + slot (as ros_lib)."""

    publishers: List[Endpoint]
    subscribers: List[Endpoint]
    max_subscribers: int = p.MEGA_MAX_SUBSCRIBERS
    input_size: int = p.MEGA_INPUT_SIZE
    output_size: int = p.MEGA_OUTPUT_SIZE
    frame_timeout: float = p.DEVICE_FRAME_TIMEOUT
    sync_interval: float = p.DEVICE_SYNC_INTERVAL
    sync_timeout: float = p.DEVICE_SYNC_TIMEOUT
    # further TopicInfos announced after the publishers and subscribers, as (reserved id, info):
    # service endpoints (ids 2..5); frames arriving on their topic ids are returned as '#<id>'
    extra_infos: List[Tuple[int, p.TopicInfo]] = field(default_factory=list)
    configured: bool = False
    time_offset: float = 0.0        # host time - device clock [s], from the last time reply
    _out: bytearray = field(default_factory=bytearray, repr=False)
    _parser: Optional[p.FrameParser] = None
    _last_sync_request: float = -1e9
    _last_sync_reply: float = -1e9
    _time_requested_at: Optional[float] = None
    stats: dict = field(default_factory=lambda: {"request_topics": 0, "tx_stop": 0,
                                                 "time_replies": 0, "errors": 0, "dropped": 0})

    def __post_init__(self) -> None:
        self._parser = p.FrameParser(max_payload=self.input_size, frame_timeout=self.frame_timeout,
                                     byte_time=0.0)

    def publisher_id(self, name: str) -> int:
        for slot, ep in enumerate(self.publishers):
            if ep.name == name:
                return p.FIRST_USER_ID + self.max_subscribers + slot
        raise KeyError(name)

    def subscriber_id(self, name: str) -> int:
        for slot, ep in enumerate(self.subscribers):
            if ep.name == name:
                return p.FIRST_USER_ID + slot
        raise KeyError(name)

    def now(self, clock: float) -> float:
        """Host-synchronised time [s] at device clock ``clock`` (``nh.now()``)."""
        return clock + self.time_offset

    def take_output(self) -> bytes:
        out = bytes(self._out)
        self._out.clear()
        return out

    def reset(self) -> None:
        """Power cycle: unconfigured, empty buffers."""
        self.configured = False
        self._out.clear()
        self._parser.reset()
        self._time_requested_at = None
        self._last_sync_reply = -1e9

    def _send(self, topic_id: int, payload: bytes) -> bool:
        if len(payload) + p.FRAME_OVERHEAD > self.output_size:
            self.stats["dropped"] += 1
            if topic_id != p.ID_LOG:
                self.log(p.LOG_ERROR, "Message from device dropped: message larger than buffer.")
            return False
        self._out += p.encode_frame(topic_id, payload)
        return True

    def request_time(self, clock: float) -> None:
        self._time_requested_at = clock
        self._last_sync_request = clock
        self._send(p.ID_TIME, p.encode_time(0, 0))

    def log(self, level: int, msg: str) -> None:
        self._send(p.ID_LOG, p.Log(level, msg).encode())

    def request_param(self, name: str) -> None:
        self._send(p.ID_PARAMETER_REQUEST, p.encode_param_request(name))

    def publish_id(self, topic_id: int, payload: bytes) -> bool:
        """Send on a raw topic id (service responses); nothing while unconfigured."""
        return self.configured and self._send(topic_id, payload)

    def publish(self, name: str, payload: bytes) -> bool:
        """Send a user message; silently nothing while unconfigured (as ros_lib)."""
        if not self.configured:
            return False
        return self._send(self.publisher_id(name), payload)

    def _negotiate(self, clock: float) -> None:
        self.request_time(clock)
        for ep in self.publishers:
            info = p.TopicInfo(self.publisher_id(ep.name), ep.name, ep.message_type, ep.md5sum,
                               self.output_size)
            self._send(p.ID_PUBLISHER, info.encode())
        for ep in self.subscribers:
            info = p.TopicInfo(self.subscriber_id(ep.name), ep.name, ep.message_type, ep.md5sum,
                               self.input_size)
            self._send(p.ID_SUBSCRIBER, info.encode())
        for kind, info in self.extra_infos:
            self._send(kind, info.encode())
        self.configured = True
        self._last_sync_reply = clock

    def spin(self, clock: float) -> None:
        """Periodic duties: time requests while configured, unconfigure when the host is silent."""
        for event in self._parser.expire(clock):
            self.stats["errors"] += 1
        if not self.configured:
            return
        if clock - self._last_sync_reply > self.sync_timeout:
            self.configured = False
            return
        if clock - self._last_sync_request > self.sync_interval:
            self.request_time(clock)

    def receive(self, data: bytes, clock: float) -> List[Tuple[str, bytes]]:
        """Feed host bytes; return (subscriber name, payload) of the user messages received,
        plus ('', payload) items for parameter responses (name '~param')."""
        out: List[Tuple[str, bytes]] = []
        for event in self._parser.feed(data, clock):
            if isinstance(event, p.ParseError):
                self.stats["errors"] += 1
                if event.kind == p.BAD_VERSION and not self.configured:
                    self.request_time(clock)   # lets an old host see a packet and complain
                continue
            tid = event.topic_id
            if tid == p.ID_PUBLISHER:
                self.stats["request_topics"] += 1
                self._negotiate(clock)
            elif tid == p.ID_TIME:
                try:
                    secs, nsecs = p.decode_time(event.payload)
                except p.DecodeError:
                    self.stats["errors"] += 1
                    continue
                self.stats["time_replies"] += 1
                asked = self._time_requested_at if self._time_requested_at is not None else clock
                # half the round trip (ros_lib adds all of it)
                self.time_offset = secs + nsecs * 1e-9 + 0.5 * (clock - asked) - clock
                self._last_sync_reply = clock
            elif tid == p.ID_TX_STOP:
                self.stats["tx_stop"] += 1
                self.configured = False
            elif tid == p.ID_PARAMETER_REQUEST:
                out.append(("~param", event.payload))
            elif p.FIRST_USER_ID <= tid < p.FIRST_USER_ID + len(self.subscribers):
                out.append((self.subscribers[tid - p.FIRST_USER_ID].name, event.payload))
            elif any(info.topic_id == tid for _, info in self.extra_infos):
                out.append((f"#{tid}", event.payload))
            else:
                self.stats["errors"] += 1
        return out
