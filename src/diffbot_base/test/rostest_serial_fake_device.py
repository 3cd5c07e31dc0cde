#!/usr/bin/python3
"""rostest: serial_node against a fake rosserial device (diffbot_base.rosserial_device on a pty).

The device offers: publisher 'chatter' (std_msgs/String), publisher 'bad_md5' (std_msgs/String
announced with a wrong md5), subscriber 'small' (std_msgs/String, 40-byte input buffer), a
service server 'device_echo' (std_srvs/SetBool). Tests run in name order; the last one stops
serial_node and checks the tx-stop frame.
"""
import io
import random
import threading
import time
import unittest

import rosnode
import rospy
import rostest
from rosgraph_msgs.msg import Log
from std_msgs.msg import String
from std_srvs.srv import SetBool

from diffbot_base import protocol as p
from diffbot_base.pty_link import PtyDevice
from diffbot_base.rosserial_device import DeviceLink, Endpoint

PKG = "diffbot_base"
STRING_MD5 = String._md5sum
REQ_ID, RESP_ID = 101, 127   # the service server's subscriber and publisher slots
CLIENT_REQ_ID, CLIENT_RESP_ID = 128, 102   # the device's service client: publisher / subscriber


def ser(msg):
    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


class FakeDevice:
    def __init__(self, port):
        srv = SetBool
        self.link = DeviceLink(
            publishers=[Endpoint("chatter", "std_msgs/String", STRING_MD5),
                        Endpoint("bad_md5", "std_msgs/String", "0" * 32)],
            subscribers=[Endpoint("small", "std_msgs/String", STRING_MD5)],
            input_size=40, frame_timeout=0.2,
            extra_infos=[(p.ID_SERVICE_SERVER + 1, p.TopicInfo(REQ_ID, "device_echo", srv._type,
                                                               srv._request_class._md5sum, 40)),
                         (p.ID_SERVICE_SERVER, p.TopicInfo(RESP_ID, "device_echo", srv._type,
                                                           srv._response_class._md5sum, 512)),
                         (p.ID_SERVICE_CLIENT, p.TopicInfo(CLIENT_REQ_ID, "ros_toggle", srv._type,
                                                           srv._request_class._md5sum, 512)),
                         (p.ID_SERVICE_CLIENT + 1, p.TopicInfo(CLIENT_RESP_ID, "ros_toggle",
                                                               srv._type,
                                                               srv._response_class._md5sum, 40))])
        self.pty = PtyDevice(port)
        self.pty.plug()
        self.lock = threading.RLock()
        self.received = []          # (name, payload)
        self.mute_time = False      # stop time requests (sync loss)
        self.raw = []               # raw bytes to inject
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def inject(self, data):
        with self.lock:
            self.raw.append(data)

    def run(self):
        next_pub = 0.0
        while not rospy.is_shutdown():
            data = self.pty.read(0.005)
            clock = time.monotonic()
            with self.lock:
                for name, payload in self.link.receive(data, clock) if data else []:
                    self.received.append((name, payload))
                    if name == f"#{REQ_ID}":     # SetBool request: bool data
                        resp = SetBool._response_class(success=bool(payload[0]), message="echo")
                        self.link.publish_id(RESP_ID, ser(resp))
                if not self.mute_time:
                    self.link.spin(clock)
                if clock >= next_pub:
                    next_pub = clock + 0.1
                    self.link.publish("chatter", ser(String("hello from the device")))
                    self.link.publish("bad_md5", ser(String("never published")))
                out = self.link.take_output() + b"".join(self.raw)
                self.raw.clear()
            if out:
                self.pty.write(out)


class SerialNodeFakeDeviceTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("serial_fake_device_test")
        cls.lock = threading.RLock()
        cls.chatter = []
        cls.logs = []
        rospy.Subscriber("chatter", String, cls.on_chatter, queue_size=100)
        log_sub = rospy.Subscriber("/rosout", Log, cls.on_log, queue_size=500)
        cls.small_pub = rospy.Publisher("small", String, queue_size=10)
        # serial_node negotiates as soon as the device exists: listen to its log first
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and log_sub.get_num_connections() < 2:
            time.sleep(0.05)   # connections from serial_node and this node itself
        cls.device = FakeDevice(rospy.get_param("~port"))
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (cls.chatter and
                                                   cls.small_pub.get_num_connections()):
            time.sleep(0.05)

    @classmethod
    def tearDownClass(cls):
        cls.device.pty.close()

    @classmethod
    def on_chatter(cls, msg):
        with cls.lock:
            cls.chatter.append(msg.data)

    @classmethod
    def on_log(cls, msg):
        if msg.name.endswith("serial_node"):
            with cls.lock:
                cls.logs.append((msg.level, msg.msg))

    def wait_for(self, predicate, timeout, what):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self.lock, self.device.lock:
                if predicate():
                    return
            time.sleep(0.05)
        self.fail(f"timed out after {timeout} s waiting for {what}")

    def logs_with(self, text, level=None):
        with self.lock:
            return [m for lv, m in self.logs if text in m and (level is None or lv == level)]

    def test_1_negotiation_and_publish(self):
        self.wait_for(lambda: len(self.chatter) >= 3, 10.0, "chatter from the device")
        self.assertEqual(self.chatter[0], "hello from the device")
        self.assertGreater(self.device.link.stats["time_replies"], 0)
        # the device clock is synchronised to ROS time
        self.assertAlmostEqual(self.device.link.now(time.monotonic()), rospy.get_time(), delta=1.0)

    def test_2_md5_mismatch_refused_with_one_error(self):
        n = self.device.link.stats["request_topics"]
        time.sleep(3.0)                        # ~30 frames on the refused id
        errors = self.logs_with("md5sum mismatch", Log.ERROR)
        self.assertEqual(len(errors), 1, errors)
        self.assertIn("bad_md5", errors[0])
        self.assertIn("0" * 32, errors[0])
        # no "tried to publish before configured" loop
        self.assertLessEqual(self.device.link.stats["request_topics"] - n, 1)
        self.assertEqual(self.logs_with("before configured"), [])

    def test_3_oversized_message_refused(self):
        self.small_pub.publish(String("x" * 100))          # 104-byte payload > 40-byte buffer
        self.wait_for(lambda: self.logs_with("larger than buffer"), 10.0, "the oversize error")
        self.small_pub.publish(String("ok"))
        self.wait_for(lambda: any(n == "small" for n, _ in self.device.received), 10.0,
                      "the small message on the device")
        payloads = [d for n, d in self.device.received if n == "small"]
        self.assertEqual(payloads, [ser(String("ok"))])

    def test_4_parameters_and_logs(self):
        with self.device.lock:
            self.device.link.request_param("~gains")
            self.device.link.request_param("~does_not_exist")
            self.device.link.log(p.LOG_WARN, "motor driver hot")
        self.wait_for(lambda: any(n == "~param" for n, _ in self.device.received), 10.0,
                      "the parameter response")
        (resp,) = [p.ParamResponse.decode(d) for n, d in self.device.received if n == "~param"]
        self.assertEqual(resp, p.ParamResponse(floats=(1.5, 0.5)))
        self.wait_for(lambda: self.logs_with("does_not_exist", Log.ERROR), 10.0, "missing param error")
        self.wait_for(lambda: self.logs_with("motor driver hot", Log.WARN), 10.0, "the device log")

    def test_5_device_service_server(self):
        rospy.wait_for_service("device_echo", 10.0)
        resp = rospy.ServiceProxy("device_echo", SetBool)(True)
        self.assertTrue(resp.success)
        self.assertEqual(resp.message, "echo")
        self.assertFalse(rospy.ServiceProxy("device_echo", SetBool)(False).success)

    def test_5b_device_service_client(self):
        calls = []

        def handle(req):
            calls.append(req.data)
            return SetBool._response_class(success=not req.data, message="from ROS")

        service = rospy.Service("ros_toggle", SetBool, handle)
        try:
            with self.device.lock:
                self.device.link.publish_id(CLIENT_REQ_ID, ser(SetBool._request_class(data=True)))
            self.wait_for(lambda: any(n == f"#{CLIENT_RESP_ID}" for n, _ in self.device.received),
                          10.0, "the service response on the device")
            (payload,) = [d for n, d in self.device.received if n == f"#{CLIENT_RESP_ID}"]
            resp = SetBool._response_class()
            resp.deserialize(payload)
            self.assertEqual((calls, resp.success, resp.message), ([True], False, "from ROS"))
        finally:
            service.shutdown()

    def test_6_bad_input_does_not_kill_the_link(self):
        rng = random.Random(1)
        garbage = bytes(rng.randrange(256) for _ in range(3000))
        bad = bytearray(p.encode_frame(125, ser(String("corrupt"))))
        bad[-1] ^= 0xFF
        self.device.inject(garbage + bytes(bad) + p.encode_frame(p.ID_PUBLISHER, b"\x01\x02")
                           + p.encode_frame(125, b"\xff\xff\xff\xff") + b"\xff\xfd\x00\x00\xff"
                           # larger than the 512-byte buffer the device announced: refused
                           + p.encode_frame(125, ser(String("B" * 596))))
        with self.lock:
            n = len(self.chatter)
        self.wait_for(lambda: len(self.chatter) > n + 5, 10.0, "chatter after garbage")
        self.assertNotIn("corrupt", self.chatter)
        self.assertNotIn("B" * 596, self.chatter)
        self.assertTrue(rosnode.rosnode_ping("/serial_node", max_count=1))

    def test_7_sync_loss_rerequests_topics(self):
        n = self.device.link.stats["request_topics"]
        with self.device.lock:
            self.device.mute_time = True       # no more time requests (sync_timeout is 3 s here)
        self.wait_for(lambda: self.device.link.stats["request_topics"] > n, 15.0,
                      "request topics after sync loss")
        self.assertTrue(self.logs_with("lost sync with device", Log.ERROR))
        with self.device.lock:
            self.device.mute_time = False

    def test_8_tx_stop_on_shutdown(self):
        n = self.device.link.stats["tx_stop"]
        rosnode.kill_nodes(["/serial_node"])
        self.wait_for(lambda: self.device.link.stats["tx_stop"] > n, 10.0, "tx stop frame")
        self.assertFalse(self.device.link.configured)


if __name__ == "__main__":
    rostest.rosrun(PKG, "serial_node_fake_device", SerialNodeFakeDeviceTest)
