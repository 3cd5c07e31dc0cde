"""rosserial frame encoder/parser and message codecs against frames computed by hand."""
import struct

import pytest

from diffbot_base import protocol as p

# frames as rosserial_python and ros_lib put them on the wire
# (wiki.ros.org/rosserial/Overview/Protocol; the payloads serialised by genpy)
REQUEST_TOPICS = bytes.fromhex("ff fe 00 00 ff 00 00 ff")
TX_STOP = bytes.fromhex("ff fe 00 00 ff 0b 00 f4")
TIME_REPLY = bytes.fromhex("ff fe 08 00 f7 0a 00 00 f1 53 65 80 b2 e6 0e 26")
LOG_HI = bytes.fromhex("ff fe 07 00 f8 07 00 01 02 00 00 00 68 69 24")
PARAM_REQUEST = bytes.fromhex("ff fe 07 00 f8 06 00 03 00 00 00 7e 6b 70 9d")


def test_fixed_frames_match_the_reference():
    assert p.REQUEST_TOPICS_FRAME == REQUEST_TOPICS
    assert p.TX_STOP_FRAME == TX_STOP
    assert p.encode_frame(p.ID_TIME, p.encode_time(1700000000, 250000000)) == TIME_REPLY
    assert p.encode_frame(p.ID_LOG, p.Log(p.LOG_INFO, "hi").encode()) == LOG_HI
    assert p.encode_frame(p.ID_PARAMETER_REQUEST, p.encode_param_request("~kp")) == PARAM_REQUEST
    reply = p.encode_frame(p.ID_PARAMETER_REQUEST, p.param_response(2.5).encode())
    assert reply[:7] == bytes.fromhex("ff fe 10 00 ef 06 00") and reply[-1] == 0x98


def test_topic_info_frame_matches_the_reference():
    info = p.TopicInfo(125, "rpm", "geometry_msgs/Vector3Stamped",
                       "7b324c7325e683bf02a9b14b01090ec7", 512)
    frame = p.encode_frame(p.ID_PUBLISHER, info.encode())
    assert frame[:9] == bytes.fromhex("ff fe 51 00 ae 00 00 7d 00")
    assert frame[-5:] == bytes.fromhex("00 02 00 00 78")
    (decoded,) = p.split_stream(frame)[0]
    assert decoded.topic_id == p.ID_PUBLISHER
    assert p.TopicInfo.decode(decoded.payload) == info


def test_reserved_ids_are_the_topic_info_constants():
    assert (p.ID_PUBLISHER, p.ID_SUBSCRIBER, p.ID_SERVICE_SERVER, p.ID_SERVICE_CLIENT,
            p.ID_PARAMETER_REQUEST, p.ID_LOG, p.ID_TIME, p.ID_TX_STOP) == (0, 1, 2, 4, 6, 7, 10, 11)
    assert p.RESERVED_IDS == (0, 1, 2, 3, 4, 5, 6, 7, 10, 11)
    assert all(i < p.FIRST_USER_ID for i in p.RESERVED_IDS)


@pytest.mark.parametrize("topic_id", list(p.RESERVED_IDS) + [100, 125, 0xFFFF])
def test_round_trip_every_reserved_id(topic_id):
    payload = bytes(range(37))
    frames, errors = p.split_stream(p.encode_frame(topic_id, payload))
    assert errors == [] and [(f.topic_id, f.payload) for f in frames] == [(topic_id, payload)]


def test_checksums_are_255_minus_sum():
    frame = p.encode_frame(0x1234, b"\x01\x02\x03")
    assert frame[4] == 255 - ((0x03 + 0x00) % 256)
    assert frame[-1] == 255 - ((0x34 + 0x12 + 1 + 2 + 3) % 256)
    assert (frame[2] + frame[3] + frame[4]) % 256 == 255
    assert sum(frame[5:]) % 256 == 255


def test_bad_length_checksum_is_dropped_and_the_next_frame_recovered():
    bad = bytearray(p.encode_frame(100, b"abc"))
    bad[4] ^= 0x01
    frames, errors = p.split_stream(bytes(bad) + TX_STOP)
    assert [f.topic_id for f in frames] == [p.ID_TX_STOP]
    assert [e.kind for e in errors] == [p.BAD_LENGTH_CHECKSUM]


def test_bad_body_checksum_is_dropped():
    bad = bytearray(p.encode_frame(100, b"abc"))
    bad[8] ^= 0x40
    frames, errors = p.split_stream(bytes(bad) + REQUEST_TOPICS)
    assert [f.topic_id for f in frames] == [0]
    assert [e.kind for e in errors] == [p.BAD_BODY_CHECKSUM]


def test_wrong_version_is_reported_and_ff_version_is_a_new_sync():
    rev0 = bytearray(REQUEST_TOPICS)
    rev0[1] = p.PROTOCOL_VERSION_FUTURE
    frames, errors = p.split_stream(bytes(rev0) + TX_STOP)
    assert [f.topic_id for f in frames] == [p.ID_TX_STOP]
    # the 0xFF at offset 4 followed by 0x00 is a second bad candidate
    assert [(e.kind, e.offset) for e in errors] == [(p.BAD_VERSION, 0), (p.BAD_VERSION, 4)]
    assert "future" in errors[0].detail
    # a payload byte 0xFF just before a real frame (upstream loses the frame here)
    frames, errors = p.split_stream(b"\x00\xff" + LOG_HI)
    assert [f.topic_id for f in frames] == [p.ID_LOG] and errors == []


def test_truncated_frame_times_out_and_the_stream_recovers():
    parser = p.FrameParser(frame_timeout=0.1, byte_time=0.0)
    assert parser.feed(LOG_HI[:9], now=0.0) == []
    assert parser.expire(0.05) == []
    events = parser.expire(0.2)
    assert [e.kind for e in events] == [p.TRUNCATED]
    events = parser.feed(TIME_REPLY, now=0.3)
    assert [(e.topic_id, p.decode_time(e.payload)) for e in events] == \
        [(p.ID_TIME, (1700000000, 250000000))]


def test_truncated_frame_followed_by_a_frame_in_the_same_read():
    parser = p.FrameParser(frame_timeout=0.1, byte_time=0.0)
    parser.feed(LOG_HI[:9], now=0.0)
    events = parser.feed(REQUEST_TOPICS, now=1.0)
    assert [getattr(e, "kind", None) for e in events] == [p.TRUNCATED, None]
    assert events[1].topic_id == 0


def test_false_header_swallowing_a_frame_recovers_it_on_timeout():
    # a garbage header announcing 300 bytes swallows the real frame until it times out
    fake = bytes((0xFF, 0xFE)) + struct.pack("<H", 300) + bytes((p.checksum(struct.pack("<H", 300)),))
    parser = p.FrameParser(frame_timeout=0.1, byte_time=0.0)
    assert parser.feed(fake + REQUEST_TOPICS, now=0.0) == []
    events = parser.expire(1.0)
    assert [getattr(e, "kind", None) for e in events] == [p.TRUNCATED, None]
    assert events[1].topic_id == 0 and events[1].offset == len(fake)


def test_oversized_frames_refused_by_the_parser_limit():
    parser = p.FrameParser(max_payload=16)
    events = parser.feed(p.encode_frame(100, bytes(17)) + REQUEST_TOPICS)
    assert [getattr(e, "kind", None) for e in events] == [p.OVERSIZE, None]
    assert p.split_stream(p.encode_frame(100, bytes(16)))[0][0].payload == bytes(16)


def test_encoder_enforces_the_receiver_buffer():
    assert len(p.encode_frame(100, bytes(512), max_payload=512)) == 520
    with pytest.raises(p.OversizeError):
        p.encode_frame(100, bytes(513), max_payload=512)
    with pytest.raises(p.OversizeError):
        p.encode_frame(100, bytes(p.MAX_PAYLOAD + 1))
    with pytest.raises(ValueError):
        p.encode_frame(-1, b"")
    with pytest.raises(ValueError):
        p.encode_frame(0x10000, b"")


def test_byte_by_byte_feed_gives_the_same_frames():
    stream = REQUEST_TOPICS + b"\x13\x37" + LOG_HI + TIME_REPLY
    parser = p.FrameParser()
    events = []
    for b in stream:
        events += parser.feed(bytes((b,)))
    assert [(f.topic_id, f.offset) for f in events] == [(0, 0), (7, 10), (10, 25)]


def test_codecs_round_trip():
    info = p.TopicInfo(100, "cmd_vel", "geometry_msgs/Twist", "9f195f881246fdfa2798d1d3eebca84a", 512)
    assert p.TopicInfo.decode(info.encode()) == info
    assert p.Log.decode(p.Log(p.LOG_FATAL, "motor driver hot").encode()) == p.Log(4, "motor driver hot")
    assert p.decode_param_request(p.encode_param_request("~wheel/kp")) == "~wheel/kp"
    resp = p.ParamResponse(ints=(1, -2), floats=(0.5,), strings=("a", "bc"))
    assert p.ParamResponse.decode(resp.encode()) == resp


def test_decoders_refuse_short_and_long_payloads():
    info = p.TopicInfo(100, "cmd_vel", "geometry_msgs/Twist", "x" * 32, 512).encode()
    for bad in (info[:-1], info + b"\x00", b"", struct.pack("<HI", 1, 1000)):
        with pytest.raises(p.DecodeError):
            p.TopicInfo.decode(bad)
    with pytest.raises(p.DecodeError):
        p.decode_time(b"\x00" * 7)
    with pytest.raises(p.DecodeError):
        p.Log.decode(b"\x01\x05\x00\x00\x00hi")


def test_param_response_follows_rosserial_python_rules():
    assert p.param_response(3) == p.ParamResponse(ints=(3,))
    assert p.param_response(True) == p.ParamResponse(ints=(1,))
    assert p.param_response([1.5, 2.0]) == p.ParamResponse(floats=(1.5, 2.0))
    assert p.param_response("x") == p.ParamResponse(strings=("x",))
    for bad in (None, {"a": 1}, [1, 2.5], 2**40):
        with pytest.raises(ValueError):
            p.param_response(bad)


def test_split_time():
    assert p.split_time(1.25) == (1, 250000000)
    assert p.split_time(2.9999999999) == (3, 0)
