"""rosserial wire protocol rev 1 (version byte 0xFE, ROS hydro .. noetic). Pure Python, no ROS.

One frame (wiki.ros.org/rosserial/Overview/Protocol)::

    0xFF  0xFE  len_lo len_hi  len_chk  id_lo id_hi  payload[len]  body_chk
    len_chk  = 255 - ((len_lo + len_hi) % 256)
    body_chk = 255 - ((id_lo + id_hi + sum(payload)) % 256)

The payload is ordinary ROS 1 serialization. This module holds the protocol constants (the
firmware's ``firmware/diffbot_firmware/rosserial_protocol.h`` carries the same values, which a
test checks), :func:`encode_frame`, the resynchronising :class:`FrameParser` used by both the
host (``serial_node``) and the device model (``firmware_sim``), and struct codecs for the
rosserial_msgs messages (TopicInfo, Log, RequestParam) and std_msgs/Time, which Debian does not
package and which never need genpy.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import List, Optional, Tuple, Union

# --- frame layout ---------------------------------------------------------------------------
SYNC_FLAG = 0xFF
PROTOCOL_VERSION = 0xFE          # "rev 1", hydro and later (noetic included)
PROTOCOL_VERSION_REV0 = 0xFF     # groovy and older
PROTOCOL_VERSION_FUTURE = 0xFD   # reserved for a future revision
HEADER_SIZE = 7                  # sync, version, len lo/hi, len checksum, id lo/hi
FRAME_OVERHEAD = 8               # header + body checksum
MAX_PAYLOAD = 0xFFFF             # the length field is an unsigned 16-bit integer
MAX_TOPIC_ID = 0xFFFF

# --- reserved topic ids (rosserial_msgs/TopicInfo.msg) ---------------------------------------
ID_PUBLISHER = 0        # host->dev, empty: request topics; dev->host: TopicInfo of a publisher
ID_SUBSCRIBER = 1       # dev->host: TopicInfo of a subscriber
ID_SERVICE_SERVER = 2   # + ID_PUBLISHER (2): response side, + ID_SUBSCRIBER (3): request side
ID_SERVICE_CLIENT = 4   # + ID_PUBLISHER (4): request side, + ID_SUBSCRIBER (5): response side
ID_PARAMETER_REQUEST = 6
ID_LOG = 7
ID_TIME = 10
ID_TX_STOP = 11
FIRST_USER_ID = 100              # ids 0..99 are reserved
RESERVED_IDS = (ID_PUBLISHER, ID_SUBSCRIBER, ID_SERVICE_SERVER, ID_SERVICE_SERVER + 1,
                ID_SERVICE_CLIENT, ID_SERVICE_CLIENT + 1, ID_PARAMETER_REQUEST, ID_LOG, ID_TIME,
                ID_TX_STOP)

# --- rosserial_msgs/Log levels ----------------------------------------------------------------
LOG_DEBUG, LOG_INFO, LOG_WARN, LOG_ERROR, LOG_FATAL = 0, 1, 2, 3, 4

# --- Arduino Mega ros_lib defaults (NodeHandle template arguments) ---------------------------
MEGA_MAX_SUBSCRIBERS = 25
MEGA_MAX_PUBLISHERS = 25
MEGA_INPUT_SIZE = 512
MEGA_OUTPUT_SIZE = 512

# --- md5sums of the messages the link itself uses (genpy agrees) ------------------------------
MD5_TOPIC_INFO = "0ad51f88fc44892f8c10684077646005"
MD5_LOG = "11abd731c25933261cd6183bd12d6295"
MD5_TIME = "cd7166c74c552c311fbcc2fe5a7bc289"
MD5_REQUEST_PARAM_REQUEST = "c1f3d28f1b044c871e6eff2e9fc3c667"
MD5_REQUEST_PARAM_RESPONSE = "9f0e98bda65981986ddf53afa7a40e49"

# --- device timing (ros_lib) -----------------------------------------------------------------
DEVICE_FRAME_TIMEOUT = 0.020     # a frame must complete 20 ms after its sync byte on the device
DEVICE_SYNC_INTERVAL = 2.5       # device asks for the time this often while configured [s]
DEVICE_SYNC_TIMEOUT = 11.0       # device unconfigures after this long without a time reply [s]
HOST_SYNC_TIMEOUT = 15.0         # host re-requests topics after this long without one [s]


def checksum(data: bytes) -> int:
    """rosserial checksum of ``data``: 255 - (sum of bytes mod 256)."""
    return 255 - (sum(data) & 0xFF)


def encode_frame(topic_id: int, payload: bytes = b"", max_payload: Optional[int] = None) -> bytes:
    """One complete frame carrying ``payload`` on ``topic_id``.

    ``max_payload`` is the receiver's buffer (the ``buffer_size`` a device announced for its
    subscriber); a larger payload raises :class:`OversizeError` instead of overrunning it.
    """
    if not 0 <= topic_id <= MAX_TOPIC_ID:
        raise ValueError(f"topic id {topic_id} outside 0..{MAX_TOPIC_ID}")
    n = len(payload)
    limit = MAX_PAYLOAD if max_payload is None else min(max_payload, MAX_PAYLOAD)
    if n > limit:
        raise OversizeError(f"payload of {n} bytes exceeds the {limit}-byte buffer")
    length = struct.pack("<H", n)
    ident = struct.pack("<H", topic_id)
    return (bytes((SYNC_FLAG, PROTOCOL_VERSION)) + length + bytes((checksum(length),)) + ident
            + bytes(payload) + bytes((checksum(ident + bytes(payload)),)))


REQUEST_TOPICS_FRAME = encode_frame(ID_PUBLISHER)
TX_STOP_FRAME = encode_frame(ID_TX_STOP)


class OversizeError(ValueError):
    """A message does not fit the receiver's announced buffer."""


class DecodeError(ValueError):
    """A payload does not hold the message it should."""


@dataclass(frozen=True)
class Frame:
    """A validated frame; ``offset`` is the stream position of its sync byte."""

    topic_id: int
    payload: bytes
    offset: int = 0

    @property
    def size(self) -> int:
        return len(self.payload) + FRAME_OVERHEAD


# kinds of ParseError
BAD_VERSION = "version"
BAD_LENGTH_CHECKSUM = "length checksum"
BAD_BODY_CHECKSUM = "body checksum"
OVERSIZE = "oversize"
TRUNCATED = "truncated"


@dataclass(frozen=True)
class ParseError:
    """A candidate frame the parser dropped (it then resynchronises one byte after its sync)."""

    kind: str
    offset: int
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.kind} at byte {self.offset}: {self.detail}"


def version_name(version: int) -> str:
    """What a protocol version byte means (as rosserial_python names it)."""
    return {PROTOCOL_VERSION_REV0: "Rev 0 (rosserial 0.4 and earlier)",
            PROTOCOL_VERSION: "Rev 1 (rosserial 0.5+)",
            PROTOCOL_VERSION_FUTURE: "Some future rosserial version"}.get(version, "unrecognized")


@dataclass
class FrameParser:
    """Incremental, resynchronising frame decoder.

    ``feed(data, now)`` returns the frames and errors found, in stream order. On any error the
    candidate's sync byte is dropped and the search restarts at the next byte, so a valid frame
    is recovered from any garbage before it, including a stray 0xFF right in front of it (a
    version byte of 0xFF is taken as a new sync byte, not reported). A candidate whose announced
    length exceeds ``max_payload`` is refused at once; one that does not complete within
    ``frame_timeout`` + its transfer time at ``byte_time`` s/byte after its sync byte was first
    seen is ``truncated``. :meth:`flush` declares a pending frame truncated (end of stream).
    """

    max_payload: int = MAX_PAYLOAD
    frame_timeout: float = 1.0        # [s] beyond the frame's own transfer time
    byte_time: float = 10.0 / 57600   # [s] per byte on the wire
    max_buffer: int = 1 << 20         # bytes kept while waiting; excess garbage is dropped
    _buf: bytearray = field(default_factory=bytearray, repr=False)
    _base: int = 0                    # stream offset of _buf[0]
    _start_time: Optional[float] = None  # when the pending candidate's sync byte was seen
    stats: dict = field(default_factory=lambda: {"frames": 0, "errors": 0, "skipped": 0})

    @property
    def pending(self) -> int:
        """Bytes held, waiting for the rest of a frame."""
        return len(self._buf)

    def reset(self) -> None:
        """Forget buffered bytes (port reopened)."""
        self._base += len(self._buf)
        self._buf.clear()
        self._start_time = None

    def feed(self, data: bytes, now: float = 0.0) -> List[Union[Frame, ParseError]]:
        """Add ``data`` received at time ``now`` [s]; return the frames and errors completed."""
        out: List[Union[Frame, ParseError]] = []
        if self._buf and self._start_time is not None and self._expired(now):
            self._drop_candidate(out, TRUNCATED, "frame incomplete after timeout")
        self._buf += data
        if len(self._buf) > self.max_buffer:
            cut = len(self._buf) - self.max_buffer
            del self._buf[:cut]
            self._base += cut
            self.stats["skipped"] += cut
            self._start_time = None
        self._scan(out, now)
        return out

    def expire(self, now: float) -> List[Union[Frame, ParseError]]:
        """Check the pending frame's deadline without new data."""
        out: List[Union[Frame, ParseError]] = []
        if self._buf and self._start_time is not None and self._expired(now):
            self._drop_candidate(out, TRUNCATED, "frame incomplete after timeout")
            self._scan(out, now)
        return out

    def flush(self) -> List[Union[Frame, ParseError]]:
        """End of stream: drop pending candidates as truncated, recovering frames inside them."""
        out: List[Union[Frame, ParseError]] = []
        while self._buf:
            if self._buf[0] == SYNC_FLAG and len(self._buf) > 1:
                self._drop_candidate(out, TRUNCATED, "stream ended inside a frame")
            else:
                self._skip(1)
            self._scan(out, None)
        self._start_time = None
        return out

    # -- internals ---------------------------------------------------------------------------
    def _expired(self, now: float) -> bool:
        expected = HEADER_SIZE + 1
        if len(self._buf) >= 5:
            expected += self._buf[2] | (self._buf[3] << 8)
        return now - self._start_time > self.frame_timeout + expected * self.byte_time

    def _skip(self, n: int) -> None:
        del self._buf[:n]
        self._base += n

    def _drop_candidate(self, out: list, kind: str, detail: str) -> None:
        out.append(ParseError(kind, self._base, detail))
        self.stats["errors"] += 1
        self._skip(1)
        self._start_time = None

    def _scan(self, out: list, now: Optional[float]) -> None:
        buf = self._buf
        while buf:
            if buf[0] != SYNC_FLAG:
                i = buf.find(SYNC_FLAG)
                n = len(buf) if i < 0 else i
                self.stats["skipped"] += n
                self._skip(n)
                self._start_time = None
                continue
            if self._start_time is None:
                self._start_time = now
            if len(buf) < 2:
                return
            version = buf[1]
            if version != PROTOCOL_VERSION:
                if version == SYNC_FLAG:     # 0xFF 0xFF: the second one may start the real frame
                    self.stats["skipped"] += 1
                    self._skip(1)
                    self._start_time = now
                    continue
                self._drop_candidate(out, BAD_VERSION,
                                     f"0x{version:02x} = {version_name(version)}")
                continue
            if len(buf) < 5:
                return
            if (buf[2] + buf[3] + buf[4]) & 0xFF != 0xFF:
                self._drop_candidate(out, BAD_LENGTH_CHECKSUM, f"length {buf[2] | buf[3] << 8}")
                continue
            length = buf[2] | (buf[3] << 8)
            if length > self.max_payload:
                self._drop_candidate(out, OVERSIZE,
                                     f"length {length} exceeds the {self.max_payload}-byte limit")
                continue
            total = length + FRAME_OVERHEAD
            if len(buf) < total:
                return
            if sum(buf[5:total]) & 0xFF != 0xFF:
                self._drop_candidate(out, BAD_BODY_CHECKSUM,
                                     f"topic id {buf[5] | buf[6] << 8}, length {length}")
                continue
            out.append(Frame(buf[5] | (buf[6] << 8), bytes(buf[7:total - 1]), self._base))
            self.stats["frames"] += 1
            self._skip(total)
            self._start_time = None


# --- payload codecs of the link's own messages -------------------------------------------------
class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 0

    def take(self, fmt: str):
        size = struct.calcsize(fmt)
        if self.pos + size > len(self.data):
            raise DecodeError(f"payload too short ({len(self.data)} bytes)")
        values = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return values

    def string(self) -> str:
        (n,) = self.take("<I")
        if self.pos + n > len(self.data):
            raise DecodeError(f"string of {n} bytes overruns the {len(self.data)}-byte payload")
        raw = self.data[self.pos:self.pos + n]
        self.pos += n
        return raw.decode("utf-8", errors="replace")

    def done(self, what: str) -> None:
        if self.pos != len(self.data):
            raise DecodeError(f"{what}: {len(self.data) - self.pos} unexpected trailing bytes")


def _string(s: str) -> bytes:
    raw = s.encode("utf-8")
    return struct.pack("<I", len(raw)) + raw


@dataclass(frozen=True)
class TopicInfo:
    """rosserial_msgs/TopicInfo: one endpoint the device offers."""

    topic_id: int
    topic_name: str
    message_type: str
    md5sum: str
    buffer_size: int

    def encode(self) -> bytes:
        return (struct.pack("<H", self.topic_id) + _string(self.topic_name)
                + _string(self.message_type) + _string(self.md5sum)
                + struct.pack("<i", self.buffer_size))

    @classmethod
    def decode(cls, data: bytes) -> "TopicInfo":
        r = _Reader(data)
        (topic_id,) = r.take("<H")
        name, mtype, md5 = r.string(), r.string(), r.string()
        (size,) = r.take("<i")
        r.done("TopicInfo")
        return cls(topic_id, name, mtype, md5, size)


@dataclass(frozen=True)
class Log:
    """rosserial_msgs/Log: a device log line at LOG_DEBUG..LOG_FATAL."""

    level: int
    msg: str

    def encode(self) -> bytes:
        return struct.pack("<B", self.level) + _string(self.msg)

    @classmethod
    def decode(cls, data: bytes) -> "Log":
        r = _Reader(data)
        (level,) = r.take("<B")
        msg = r.string()
        r.done("Log")
        return cls(level, msg)


def encode_param_request(name: str) -> bytes:
    """rosserial_msgs/RequestParamRequest."""
    return _string(name)


def decode_param_request(data: bytes) -> str:
    r = _Reader(data)
    name = r.string()
    r.done("RequestParamRequest")
    return name


@dataclass(frozen=True)
class ParamResponse:
    """rosserial_msgs/RequestParamResponse: int32[] ints, float32[] floats, string[] strings."""

    ints: Tuple[int, ...] = ()
    floats: Tuple[float, ...] = ()
    strings: Tuple[str, ...] = ()

    def encode(self) -> bytes:
        out = struct.pack("<I", len(self.ints)) + struct.pack(f"<{len(self.ints)}i", *self.ints)
        out += struct.pack("<I", len(self.floats)) + struct.pack(f"<{len(self.floats)}f",
                                                                 *self.floats)
        out += struct.pack("<I", len(self.strings)) + b"".join(_string(s) for s in self.strings)
        return out

    @classmethod
    def decode(cls, data: bytes) -> "ParamResponse":
        r = _Reader(data)
        (n,) = r.take("<I")
        ints = r.take(f"<{n}i") if n else ()
        (n,) = r.take("<I")
        floats = r.take(f"<{n}f") if n else ()
        (n,) = r.take("<I")
        strings = tuple(r.string() for _ in range(n))
        r.done("RequestParamResponse")
        return cls(tuple(ints), tuple(floats), strings)


def param_response(value) -> ParamResponse:
    """Pack a ROS parameter value the way rosserial_python does, or raise ValueError.

    Scalars become one-element lists; every element must have the same Python type; int and
    bool go to ``ints``, float to ``floats``, str to ``strings``. None and dicts are refused.
    """
    if value is None:
        raise ValueError("parameter does not exist")
    if isinstance(value, dict):
        raise ValueError("dictionaries cannot be sent to the device")
    values = list(value) if isinstance(value, (list, tuple)) else [value]
    if not values:
        return ParamResponse()
    kind = type(values[0])
    if any(type(v) is not kind for v in values):
        raise ValueError("all elements of a list parameter must have the same type")
    if kind in (int, bool):
        ints = tuple(int(v) for v in values)
        if any(not -2**31 <= v < 2**31 for v in ints):
            raise ValueError("integer outside int32")
        return ParamResponse(ints=ints)
    if kind is float:
        return ParamResponse(floats=tuple(values))
    if kind is str:
        return ParamResponse(strings=tuple(values))
    raise ValueError(f"parameters of type {kind.__name__} cannot be sent to the device")


def encode_time(secs: int, nsecs: int) -> bytes:
    """std_msgs/Time payload."""
    return struct.pack("<II", secs & 0xFFFFFFFF, nsecs & 0xFFFFFFFF)


def decode_time(data: bytes) -> Tuple[int, int]:
    r = _Reader(data)
    secs, nsecs = r.take("<II")
    r.done("Time")
    return secs, nsecs


def split_time(t: float) -> Tuple[int, int]:
    """(secs, nsecs) of a float time [s] >= 0."""
    secs = int(t)
    nsecs = int(round((t - secs) * 1e9))
    if nsecs >= 1_000_000_000:
        secs, nsecs = secs + 1, nsecs - 1_000_000_000
    return secs, nsecs


def topic_info_kind(topic_id: int) -> str:
    """Which endpoint a TopicInfo frame on a reserved id describes."""
    return {ID_PUBLISHER: "publisher", ID_SUBSCRIBER: "subscriber",
            ID_SERVICE_SERVER: "service server response",
            ID_SERVICE_SERVER + 1: "service server request",
            ID_SERVICE_CLIENT: "service client request",
            ID_SERVICE_CLIENT + 1: "service client response"}.get(topic_id, "")


def split_stream(data: bytes) -> Tuple[List[Frame], List[ParseError]]:
    """Parse a complete byte string (tests, offline tools): frames and errors."""
    parser = FrameParser()
    events = parser.feed(data) + parser.flush()
    return ([e for e in events if isinstance(e, Frame)],
            [e for e in events if isinstance(e, ParseError)])

