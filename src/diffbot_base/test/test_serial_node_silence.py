"""serial_node's silence detection (~silence_timeout), on the rosserial session with a fake clock:
a device that talked and then fell silent (rebooted ros_lib waits silently for a topic request)
is asked for its topics at once and every silence_timeout, and the re-sync is noticed on its next
frame."""
import pytest

from diffbot_base import protocol as p
from diffbot_base.rosserial_host import SerialNodeConfig
from diffbot_base.rosserial_session import RosserialSession, Send


def drain(session):
    return [a.frame for a in session.take_actions() if isinstance(a, Send)]


@pytest.fixture
def session():
    return RosserialSession(SerialNodeConfig(port="/nonexistent/diffbot_test", silence_timeout=3.0),
                            now=50.0)


def test_silent_device_is_asked_for_its_topics_then_resynced(session):
    session.check_silence(100.0)
    assert drain(session) == []                   # never talked: sync_timeout's business
    session.dispatch(p.Frame(p.ID_LOG, p.Log(p.LOG_INFO, "hello").encode()), 101.0)  # the device talks
    drain(session)
    t0 = session.last_frame
    session.check_silence(t0 + 2.9)
    assert drain(session) == []                   # within one ros_lib sync interval: fine
    session.check_silence(t0 + 3.1)
    assert drain(session) == [p.REQUEST_TOPICS_FRAME]
    assert session.silent_since == t0
    session.check_silence(t0 + 4.0)
    assert drain(session) == []                   # not once per loop
    session.check_silence(t0 + 6.2)
    assert drain(session) == [p.REQUEST_TOPICS_FRAME]  # again every silence_timeout
    session.dispatch(p.Frame(p.ID_LOG, p.Log(p.LOG_INFO, "hello").encode()), t0 + 7.0)  # the rebooted device answers
    assert session.silent_since is None
    drain(session)
    session.check_silence(session.last_frame + 1.0)
    assert drain(session) == []


def test_zero_disables_and_negative_is_refused():
    s = RosserialSession(SerialNodeConfig(port="/nonexistent/diffbot_test", silence_timeout=0.0), 0.0)
    s.last_frame = 0.0
    s.check_silence(1000.0)
    assert drain(s) == []
    with pytest.raises(ValueError, match="silence_timeout"):
        SerialNodeConfig(silence_timeout=-1.0)
