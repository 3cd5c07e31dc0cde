"""Device side of rosserial (ros_lib behaviour) and host helpers, talking through the frame codec."""
import pytest

from diffbot_base import protocol as p
from diffbot_base.rosserial_device import DeviceLink, Endpoint
from diffbot_base.rosserial_host import (SerialNodeConfig, TypeRefused, check_md5, load_class,
                                         receive_limit, split_type)

TWIST_MD5 = "9f195f881246fdfa2798d1d3eebca84a"
V3S_MD5 = "7b324c7325e683bf02a9b14b01090ec7"


def device():
    return DeviceLink(publishers=[Endpoint("rpm", "geometry_msgs/Vector3Stamped", V3S_MD5)],
                      subscribers=[Endpoint("cmd_vel", "geometry_msgs/Twist", TWIST_MD5)])


def frames(data):
    found, errors = p.split_stream(data)
    assert errors == []
    return found


def test_negotiation_like_ros_lib_on_a_mega():
    dev = device()
    assert not dev.publish("rpm", b"x")          # unconfigured: silently nothing
    dev.receive(p.REQUEST_TOPICS_FRAME, 0.0)
    out = frames(dev.take_output())
    assert [f.topic_id for f in out] == [p.ID_TIME, p.ID_PUBLISHER, p.ID_SUBSCRIBER]
    assert p.TopicInfo.decode(out[1].payload) == p.TopicInfo(125, "rpm", "geometry_msgs/Vector3Stamped",
                                                             V3S_MD5, 512)
    assert p.TopicInfo.decode(out[2].payload) == p.TopicInfo(100, "cmd_vel", "geometry_msgs/Twist",
                                                             TWIST_MD5, 512)
    assert dev.configured and dev.publish("rpm", b"abc")
    assert frames(dev.take_output())[0].topic_id == 125


def test_time_sync_requests_offset_and_unconfigure_after_silence():
    dev = device()
    dev.receive(p.REQUEST_TOPICS_FRAME, 10.0)
    dev.take_output()
    dev.receive(p.encode_frame(p.ID_TIME, p.encode_time(1000, 0)), 10.2)
    assert dev.now(10.2) == pytest.approx(1000.1)      # half of the 0.2 s round trip
    dev.spin(12.0)
    assert dev.take_output() == b""
    dev.spin(12.8)                                     # > 2.5 s since the last request
    assert [f.topic_id for f in frames(dev.take_output())] == [p.ID_TIME]
    dev.spin(21.3)                                     # > 11 s without a reply
    assert not dev.configured


def test_tx_stop_and_subscriber_dispatch():
    dev = device()
    dev.receive(p.REQUEST_TOPICS_FRAME, 0.0)
    got = dev.receive(p.encode_frame(100, b"\x01" * 48) + p.TX_STOP_FRAME, 0.1)
    assert got == [("cmd_vel", b"\x01" * 48)] and not dev.configured
    assert dev.receive(p.encode_frame(120, b"zz"), 0.2) == []   # never announced: ignored
    assert dev.stats["errors"] == 1


def test_device_drops_messages_larger_than_its_output_buffer():
    dev = DeviceLink(publishers=[Endpoint("big", "std_msgs/String", "x")], subscribers=[],
                     output_size=80)
    dev.receive(p.REQUEST_TOPICS_FRAME, 0.0)
    dev.take_output()
    assert not dev.publish("big", bytes(73))
    (log,) = frames(dev.take_output())
    assert log.topic_id == p.ID_LOG and "larger than buffer" in p.Log.decode(log.payload).msg
    assert dev.publish("big", bytes(72))


def test_device_refuses_frames_beyond_its_input_buffer():
    dev = device()
    assert dev.receive(p.encode_frame(100, bytes(600)), 0.0) == []
    assert dev.stats["errors"] == 1


def test_host_type_lookup_and_md5_check():
    cls = load_class("geometry_msgs/Twist")
    assert cls._md5sum == TWIST_MD5
    check_md5("geometry_msgs/Twist", cls._md5sum, TWIST_MD5, "x")
    with pytest.raises(TypeRefused, match="md5sum mismatch"):
        check_md5("geometry_msgs/Twist", cls._md5sum, "0" * 32, "x")
    for bad in ("nopkg/Nothing", "geometry_msgs/Nothing", "no_slash", "a/b/c"):
        with pytest.raises(TypeRefused):
            load_class(bad)
    assert split_type("std_msgs/String") == ("std_msgs", "String")
    srv = load_class("std_srvs/SetBool", "srv")
    assert srv._request_class._md5sum != srv._response_class._md5sum


def test_host_config_and_limits():
    assert SerialNodeConfig().port == "/dev/ttyUSB0" and SerialNodeConfig().baud == 57600
    with pytest.raises(ValueError):
        SerialNodeConfig(baud=0)
    assert receive_limit(512) == 512 and receive_limit(None) == p.MAX_PAYLOAD
