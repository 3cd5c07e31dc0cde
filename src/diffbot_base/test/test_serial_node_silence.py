"""serial_node's silence detection (~silence_timeout), without a master: a device that talked and
then fell silent (rebooted ros_lib waits silently for a topic request) is asked for its topics at
once and every silence_timeout, and the re-sync is noticed on its next frame."""
import queue

import pytest

from diffbot_base import protocol as p
from diffbot_base.rosserial_host import SerialNodeConfig
from diffbot_base.serial_node import SerialNode


def drain(node):
    frames = []
    try:
        while True:
            frames.append(node.outbox.get_nowait())
    except queue.Empty:
        return frames


@pytest.fixture
def node():
    n = SerialNode(SerialNodeConfig(port="/nonexistent/diffbot_test", silence_timeout=3.0))
    n.diagnose = lambda level, message: None      # no /diagnostics publication without a master
    yield n
    n.shutting_down = True
    n.writer.join(1.0)


def test_silent_device_is_asked_for_its_topics_then_resynced(node):
    node.check_silence(100.0)
    assert drain(node) == []                      # never talked: sync_timeout's business
    node.dispatch(p.Frame(p.ID_LOG, p.Log(p.LOG_INFO, "hello").encode()))        # a time request: the device talks
    drain(node)
    t0 = node.last_frame
    node.check_silence(t0 + 2.9)
    assert drain(node) == []                      # within one ros_lib sync interval: fine
    node.check_silence(t0 + 3.1)
    assert drain(node) == [p.REQUEST_TOPICS_FRAME]
    assert node.silent_since == t0
    node.check_silence(t0 + 4.0)
    assert drain(node) == []                      # not once per loop
    node.check_silence(t0 + 6.2)
    assert drain(node) == [p.REQUEST_TOPICS_FRAME]  # again every silence_timeout
    node.dispatch(p.Frame(p.ID_LOG, p.Log(p.LOG_INFO, "hello").encode()))        # the rebooted device answers
    assert node.silent_since is None
    drain(node)
    node.check_silence(node.last_frame + 1.0)
    assert drain(node) == []


def test_zero_disables_and_negative_is_refused():
    n = SerialNode(SerialNodeConfig(port="/nonexistent/diffbot_test", silence_timeout=0.0))
    n.last_frame = 0.0
    n.check_silence(1000.0)
    assert drain(n) == []
    n.shutting_down = True
    with pytest.raises(ValueError, match="silence_timeout"):
        SerialNodeConfig(silence_timeout=-1.0)
