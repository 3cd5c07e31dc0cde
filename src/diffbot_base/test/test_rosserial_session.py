"""The host's rosserial session without ROS: a DeviceLink (ros_lib's behaviour) negotiates with it
byte for byte; what the session asks its adapter to do is checked action by action."""
import dataclasses

from geometry_msgs.msg import Twist, Vector3Stamped

from diffbot_base import protocol as p
from diffbot_base import rosserial_session as rs
from diffbot_base.rosserial_device import DeviceLink, Endpoint
from diffbot_base.rosserial_host import SerialNodeConfig

CONFIG = SerialNodeConfig(port="/nonexistent/diffbot_test", sync_timeout=3.0, reset_delay=2.0)


def device(rpm_md5=Vector3Stamped._md5sum):
    return DeviceLink(publishers=[Endpoint("rpm", "geometry_msgs/Vector3Stamped", rpm_md5)],
                      subscribers=[Endpoint("cmd_vel", "geometry_msgs/Twist", Twist._md5sum)])


def of(actions, kind):
    return [a for a in actions if isinstance(a, kind)]


def logs(actions, level=None):
    return [a.text for a in of(actions, rs.Log) if level is None or a.level == level]


def negotiate(session, dev, now=10.0):
    session.connected(now)
    actions = session.take_actions()
    assert [a.frame for a in of(actions, rs.Send)] == [p.REQUEST_TOPICS_FRAME]
    dev.receive(p.REQUEST_TOPICS_FRAME, now)
    session.receive(dev.take_output(), now + 0.1)
    return actions + session.take_actions()


def test_negotiation_creates_the_ros_endpoints_and_routes_the_data():
    session, dev = rs.RosserialSession(CONFIG, 0.0), device()
    actions = negotiate(session, dev)
    assert of(actions, rs.AnswerTime) == [rs.AnswerTime()]
    assert of(actions, rs.Advertise) == [rs.Advertise(p.ID_PUBLISHER, "rpm", Vector3Stamped)]
    (sub,) = of(actions, rs.Subscribe)
    assert (sub.sub.name, sub.sub.cls, sub.sub.device_id, sub.sub.buffer_size) == \
        ("cmd_vel", Twist, 100, 512)
    assert "serial_node: connected to /nonexistent/diffbot_test at 57600 baud" in logs(actions)
    assert "serial_node: setup publisher on rpm [geometry_msgs/Vector3Stamped]" in logs(actions)
    assert session.parser.max_payload == 512 and session.synced and session.last_sync == 10.1
    dev.publish("rpm", b"abc")
    session.receive(dev.take_output(), 10.2)
    assert session.take_actions() == [rs.Publish(dev.publisher_id("rpm"), b"abc", "rpm",
                                                 Vector3Stamped)]
    # a reconnect renegotiates the ids but does not advertise again
    actions = negotiate(session, dev, 20.0)
    assert of(actions, rs.Advertise) == [rs.Advertise(p.ID_PUBLISHER, "rpm", Vector3Stamped)]
    assert of(actions, rs.Subscribe) == []
    assert session.subscriptions["cmd_vel"].device_id == 100


def test_md5_mismatch_is_refused_once_and_its_data_dropped_quietly():
    session, dev = rs.RosserialSession(CONFIG, 0.0), device(rpm_md5="0" * 32)
    actions = negotiate(session, dev)
    errors = logs(actions, p.LOG_ERROR)
    assert len(errors) == 1 and "md5sum mismatch" in errors[0] and "rpm" in errors[0]
    assert of(actions, rs.Advertise) == []
    for t in (15.0, 16.0, 30.0):              # long after the reset delay: still no complaint
        dev.publish("rpm", b"abc")
        session.receive(dev.take_output(), t)
        assert logs(session.take_actions(), p.LOG_ERROR) == []
    dev.receive(p.REQUEST_TOPICS_FRAME, 31.0)  # the same refusal again: not logged again
    session.receive(dev.take_output(), 31.0)
    assert logs(session.take_actions(), p.LOG_ERROR) == []


def test_sync_loss_is_diagnosed_with_the_last_sync_and_topics_requested():
    quiet = dataclasses.replace(CONFIG, silence_timeout=0.0)     # the silence watch aside
    session, dev = rs.RosserialSession(quiet, 0.0), device()
    negotiate(session, dev)
    session.check_link(13.0)
    assert session.take_actions() == []
    session.check_link(13.2)                  # 3.1 s after the last time request
    actions = session.take_actions()
    assert logs(actions) == ["serial_node: lost sync with device, restarting...",
                             "serial_node: requesting topics..."]
    assert of(actions, rs.Diagnose) == [rs.Diagnose(rs.DIAG_ERROR, "no sync with device", 10.1, 13.2)]
    assert [a.frame for a in of(actions, rs.Send)] == [p.REQUEST_TOPICS_FRAME]


def test_unknown_data_asks_for_topics_at_most_every_two_seconds_and_logs_are_throttled():
    session = rs.RosserialSession(CONFIG, 0.0)
    session.connected(0.0)
    session.take_actions()
    frame = p.encode_frame(130, b"x")
    session.receive(frame, 1.0)               # within the reset delay: a device from before
    assert logs(session.take_actions(), p.LOG_ERROR) == []
    sent = []
    for t in (4.0, 4.5, 6.5, 9.5):
        session.receive(frame, t)
        actions = session.take_actions()
        sent.append(len(of(actions, rs.Send)))
        if t == 4.5:
            assert logs(actions, p.LOG_ERROR) == []   # once per 5 s
    assert sent == [1, 0, 1, 1]


def test_device_logs_and_param_requests_go_to_the_adapter():
    session, dev = rs.RosserialSession(CONFIG, 0.0), device()
    negotiate(session, dev)
    dev.log(p.LOG_WARN, "motor driver hot")
    dev.request_param("~gains")
    session.receive(dev.take_output(), 11.0)
    assert session.take_actions() == [rs.Log(p.LOG_WARN, "motor driver hot"),
                                      rs.AnswerParam("~gains")]
