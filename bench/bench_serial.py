"""rosserial link throughput: frames parsed per second, and the host bridge's CPU per frame at
the thesis rates (10 Hz rpm in, 10 Hz cmd_vel out).

The CPU figure is the library pipeline serial_node runs per frame (parse + genpy deserialize of
an rpm frame; genpy serialize + frame encode of a cmd_vel), measured here without a master, so it
excludes rospy's own publish/subscribe cost.
"""
from __future__ import annotations

import io
import os
import random
import signal
import subprocess
import time

from diffbot_base import protocol as p

THESIS_FRAMES_PER_S = 20.0   # 10 Hz rpm + 10 Hz cmd_vel


from timing import best_time as _best  # bench/ is first on the path: the running script's own directory


def _rpm_stream(n: int) -> bytes:
    from geometry_msgs.msg import Vector3Stamped
    msg = Vector3Stamped()
    msg.vector.x, msg.vector.y, msg.vector.z = 14.84, 24.22, 0.1
    buf = io.BytesIO()
    msg.serialize(buf)
    frame = p.encode_frame(125, buf.getvalue())
    return frame * n


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bridge_cpu(seconds: float = 10.0) -> float:
    """CPU share [%] of a real serial_node process bridging firmware_sim's 10 Hz rpm and a 10 Hz
    cmd_vel, on its own master (started and ended here by pid)."""
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{_free_port()}")
    link = f"/tmp/diffbot_bench_{os.getpid()}"
    procs = []
    try:
        port = env["ROS_MASTER_URI"].rsplit(":", 1)[1]
        procs.append(subprocess.Popen(["rosmaster", "--core", "-p", port], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        time.sleep(1.5)
        common = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs.append(subprocess.Popen(["rosrun", "diffbot_base", "firmware_sim", f"_port:={link}"],
                                      **common))
        time.sleep(1.5)
        serial_node = subprocess.Popen(["rosrun", "diffbot_base", "serial_node", f"_port:={link}"],
                                       **common)
        procs.append(serial_node)
        procs.append(subprocess.Popen(["rostopic", "pub", "-r", "10", "cmd_vel", "geometry_msgs/Twist",
                                       "{linear: {x: 0.1}, angular: {z: 0.2}}"], **common))
        time.sleep(5.0)                                   # start-up and negotiation
        pid = serial_node.pid
        # rosrun execs the node (same pid) on Debian's rosrun; follow a child if it forks
        children = open(f"/proc/{pid}/task/{pid}/children").read().split()
        if children:
            pid = int(children[0])
        c0, t0 = _cpu_seconds(pid), time.monotonic()
        time.sleep(seconds)
        return 100.0 * (_cpu_seconds(pid) - c0) / (time.monotonic() - t0)
    finally:
        for proc in reversed(procs):
            proc.send_signal(signal.SIGINT)
        for proc in reversed(procs):
            try:
                proc.wait(10.0)
            except subprocess.TimeoutExpired:
                proc.kill()


def rows():
    n = 20000
    stream = _rpm_stream(n)
    chunks = [stream[i:i + 64] for i in range(0, len(stream), 64)]   # USB-serial sized reads

    def parse():
        parser = p.FrameParser()
        for c in chunks:
            parser.feed(c, 0.0)

    parse_rate = n / _best(parse)

    rng = random.Random(0)
    noisy = bytearray(stream[: 48 * 2000])
    for _ in range(2000):
        noisy[rng.randrange(len(noisy))] = rng.randrange(256)
    noisy = bytes(noisy)

    def parse_noisy():
        parser = p.FrameParser()
        parser.feed(noisy, 0.0)
        parser.flush()

    noisy_rate = len(noisy) / _best(parse_noisy)

    from geometry_msgs.msg import Twist, Vector3Stamped
    frames = p.split_stream(stream[: 48 * 1000])[0]
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.1, 0.2

    def bridge():
        parser = p.FrameParser()
        for c in chunks[: len(chunks) // 20]:
            for f in parser.feed(c, 0.0):
                Vector3Stamped().deserialize(f.payload)
        for _ in range(1000):
            buf = io.BytesIO()
            twist.serialize(buf)
            p.encode_frame(100, buf.getvalue(), max_payload=512)

    frames_in_bridge = len(chunks) // 20 * 64 // 48 + 1000
    per_frame = _best(bridge) / frames_in_bridge
    cpu_percent = per_frame * THESIS_FRAMES_PER_S * 100.0
    try:
        cpu = bridge_cpu()
        cpu_row = ("serial: serial_node process CPU, 10 Hz rpm + 10 Hz cmd_vel", cpu,
                   "% of a core", 100.0 / cpu if cpu > 0 else float("inf"),
                   "headroom: one core / measured share")
    except (OSError, ValueError, IndexError) as err:   # no ROS tools on PATH
        cpu_row = ("serial: serial_node process CPU (not measured)", float("nan"), "% of a core",
                   float("nan"), f"failed: {err}")
    return [
        ("serial: FrameParser, rpm frames in 64-byte reads", parse_rate, "frames/s",
         parse_rate / THESIS_FRAMES_PER_S, "of the thesis link's 20 frames/s"),
        ("serial: FrameParser, stream with 1 corrupt byte/48", noisy_rate / 1e6, "MB/s",
         noisy_rate / 5760.0, "of 57600 baud (5760 B/s)"),
        ("serial: bridge pipeline per frame (no rospy)", per_frame * 1e6, "us/frame",
         1.0 / per_frame / THESIS_FRAMES_PER_S,
         f"of 20 frames/s (= {cpu_percent:.3f} % of a core at the thesis rates)"),
        cpu_row,
    ]
