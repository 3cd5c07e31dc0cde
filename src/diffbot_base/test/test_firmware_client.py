"""Our C++ rosserial client (firmware/diffbot_firmware/rosserial_client.cpp), compiled natively
with g++ and driven through firmware/test/native_client_harness.cpp, against the Python protocol
module: negotiation, time sync, tx-stop, subscriber dispatch through garbage, bounds checks and
the float64 <-> float codec. No skipping: g++ is in build-essential."""
import pathlib
import random
import shutil
import struct
import subprocess
import tempfile

import pytest

from diffbot_base import protocol as p

FIRMWARE = pathlib.Path(__file__).resolve().parents[3] / "firmware"
TWIST_MD5 = "9f195f881246fdfa2798d1d3eebca84a"
V3S_MD5 = "7b324c7325e683bf02a9b14b01090ec7"


_BUILD = {}


def harness():
    """The harness executable, compiled once per test session."""
    if "exe" not in _BUILD:
        assert shutil.which("g++"), "g++ missing (build-essential)"
        _BUILD["dir"] = tempfile.TemporaryDirectory()
        exe = pathlib.Path(_BUILD["dir"].name) / "native_client_harness"
        result = subprocess.run(["g++", "-std=c++11", "-O1", "-Wall", "-Werror",
                                 f"-I{FIRMWARE / 'diffbot_firmware'}",
                                 str(FIRMWARE / "test" / "native_client_harness.cpp"),
                                 str(FIRMWARE / "diffbot_firmware" / "rosserial_client.cpp"),
                                 "-o", str(exe)], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr[-3000:]
        _BUILD["exe"] = exe
    return _BUILD["exe"]


def run(exe, records, duration_ms):
    stdin = b"".join(struct.pack("<IH", ms, len(data)) + data for ms, data in records)
    out = subprocess.run([str(exe), str(duration_ms)], input=stdin, capture_output=True,
                         check=True, timeout=60)
    frames, errors = p.split_stream(out.stdout)
    assert errors == [], errors
    lines = out.stderr.decode().splitlines()
    callbacks = [(int(l.split()[1]), bytes.fromhex(l.split()[2]) if len(l.split()) > 2 else b"")
                 for l in lines if l.startswith("cb ")]
    floats = [l.split()[1:] for l in lines if l.startswith("float ")]
    return frames, callbacks, floats


def twist(vx, wz):
    return struct.pack("<6d", vx, 0, 0, 0, 0, wz)


def test_negotiation_matches_ros_lib_on_a_mega():
    frames, _, _ = run(harness(), [(10, p.REQUEST_TOPICS_FRAME)], 350)
    assert [f.topic_id for f in frames[:3]] == [p.ID_TIME, p.ID_PUBLISHER, p.ID_SUBSCRIBER]
    assert p.decode_time(frames[0].payload) == (0, 0)
    assert p.TopicInfo.decode(frames[1].payload) == p.TopicInfo(
        125, "rpm", "geometry_msgs/Vector3Stamped", V3S_MD5, 512)
    assert p.TopicInfo.decode(frames[2].payload) == p.TopicInfo(
        100, "cmd_vel", "geometry_msgs/Twist", TWIST_MD5, 512)
    rpm = [f for f in frames if f.topic_id == 125]
    assert len(rpm) == 3                                  # t = 100, 200, 300 ms
    _, _, _, _, x, y, z = struct.unpack("<IIII3d", rpm[0].payload)
    assert (x, y) == (1.5, -2.25) and z == pytest.approx(0.1, abs=1e-7)


def test_nothing_published_before_request_topics():
    frames, _, _ = run(harness(), [], 500)
    assert frames == []


def test_time_sync_offset_and_periodic_requests():
    records = [(0, p.REQUEST_TOPICS_FRAME),
               (40, p.encode_frame(p.ID_TIME, p.encode_time(1000, 500_000_000)))]
    frames, _, _ = run(harness(), records, 5300)
    rpm = [struct.unpack("<IIII3d", f.payload) for f in frames if f.topic_id == 125]
    # rpm[0] went out at t=0, before any time reply (stamp 0, as ros_lib)
    assert rpm[0][1:3] == (0, 0)
    # asked at t=0, answered at t=40: host time at 40 ms = 1000.5 s + 20 ms (half the round trip)
    secs, nsecs = rpm[1][1], rpm[1][2]
    assert secs + nsecs * 1e-9 == pytest.approx(1000.5 + 0.020 + 0.060, abs=1e-6)  # at t=100 ms
    requests = [f for f in frames if f.topic_id == p.ID_TIME]
    assert len(requests) == 3                             # t = 0, then every 2.5 s
    # no reply after the first: unconfigured 11 s after it -> publishing stops
    frames, _, _ = run(harness(), records, 12500)
    last_rpm = max(i for i, f in enumerate(frames) if f.topic_id == 125)
    assert len([f for f in frames if f.topic_id == 125]) == 111   # 0 .. 11000 ms
    assert all(f.topic_id != 125 for f in frames[last_rpm + 1:])


def test_tx_stop_silences_and_request_topics_restarts():
    records = [(0, p.REQUEST_TOPICS_FRAME), (250, p.TX_STOP_FRAME), (650, p.REQUEST_TOPICS_FRAME)]
    frames, _, _ = run(harness(), records, 800)
    rpm = [f for f in frames if f.topic_id == 125]
    assert len(rpm) == 3 + 2                              # 0, 100, 200 | (stopped) | 700, 800
    assert [f.topic_id for f in frames].count(p.ID_PUBLISHER) == 2   # negotiated twice


def test_subscriber_frames_survive_garbage_and_bad_frames_are_ignored():
    """Like ros_lib the device parser does not backtrack: a false header in garbage may swallow
    what follows for up to 20 ms; a frame sent after that is received."""
    rng = random.Random(7)
    garbage = bytes(rng.choice((0xFF, 0xFE, rng.randrange(256))) for _ in range(300))
    bad = bytearray(p.encode_frame(100, twist(9.0, 9.0)))
    bad[-1] ^= 1
    oversized = p.encode_frame(100, bytes(600))           # > RS_INPUT_SIZE: dropped, no overrun
    records = [(0, p.REQUEST_TOPICS_FRAME),
               (50, garbage),
               (80, p.encode_frame(100, twist(0.5, -1.0))),
               (90, bytes(bad) + p.encode_frame(101, b"x") + p.encode_frame(99, b"y")),
               (100, b"\x00\xff" + p.encode_frame(100, twist(0.25, 0.0))),  # stray 0xFF first
               (110, oversized),
               (140, p.encode_frame(100, twist(0.1, 0.2)))]
    _, callbacks, _ = run(harness(), records, 200)
    assert [struct.unpack("<6d", c[1])[0::5] for c in callbacks] == [(0.5, -1.0), (0.25, 0.0),
                                                                      (0.1, 0.2)]


def test_partial_frame_times_out_after_20_ms():
    frame = p.encode_frame(100, twist(0.3, 0.0))
    records = [(0, p.REQUEST_TOPICS_FRAME), (50, frame[:20]), (80, frame[20:]),   # 30 ms gap
               (120, frame[:20]), (130, frame[20:])]                             # 10 ms gap
    _, callbacks, _ = run(harness(), records, 200)
    assert [c[0] for c in callbacks] == [130]


def test_float64_codec_matches_ieee():
    _, _, floats = run(harness(), [], 0)
    assert len(floats) == 8
    for text_in, hex8, text_back in floats:
        value = float(text_in)
        f32 = struct.unpack("<f", struct.pack("<f", value))[0]
        assert struct.unpack("<d", bytes.fromhex(hex8))[0] == (f32 if f32 > 1e-38 or f32 == 0
                                                               or f32 < 0 else 0.0)
        assert float(text_back) == pytest.approx(struct.unpack("<d", bytes.fromhex(hex8))[0],
                                                 rel=1e-7)
