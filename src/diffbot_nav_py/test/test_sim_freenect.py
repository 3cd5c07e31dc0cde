"""freenect: the real-Kinect path without a Kinect: disparity conversion, frame copy from a C
buffer, missing library / device errors, and a replay through libfreenect's fakenect."""
import ctypes
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from diffbot_nav_py import freenect
from diffbot_nav_py.freenect import (HEIGHT, WIDTH, FreenectSync, KinectUnavailable, frame_from_buffer,
                                     mm_to_raw, raw_to_mm, write_fakenect_recording)

SYNC = "/usr/lib/x86_64-linux-gnu/libfreenect_sync.so.0.5"
FAKE = "/usr/lib/x86_64-linux-gnu/fakenect/libfreenect.so.0.5"
SRC = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "src"))


def test_disparity_conversion_known_values_and_round_trip():
    # raw 0 -> 1/3.3309 m = 300 mm (the near end of the fit), raw 2047 invalid
    assert raw_to_mm(np.array([2047, 0])).tolist() == [0, 300]
    metres = 1.0 / (3.3309495161 - 0.0030711016 * 800)
    assert raw_to_mm(np.array([800]))[0] == round(metres * 1000)
    mm = np.array([500, 1000, 2000, 4000, 0], np.uint16)
    back = raw_to_mm(mm_to_raw(mm)).astype(float)
    # one disparity step is 3.07e-3 * z^2 m: 0.8 mm at 0.5 m, 49 mm at 4 m
    step = 3.0711016e-3 * (mm / 1000.0) ** 2 * 1000.0
    assert (np.abs(back - mm) <= 0.5 * step + 1).all()
    assert back[-1] == 0 and mm_to_raw(mm)[-1] == 2047


def test_frame_from_a_c_buffer_is_copied():
    buf = (ctypes.c_uint16 * (WIDTH * HEIGHT))()
    buf[0], buf[WIDTH * HEIGHT - 1] = 1234, 4321
    frame = frame_from_buffer(ctypes.addressof(buf), "mm")
    assert frame.shape == (HEIGHT, WIDTH) and frame[0, 0] == 1234 and frame[-1, -1] == 4321
    buf[0] = 7
    assert frame[0, 0] == 1234                       # a copy, not a view of libfreenect's buffer
    with pytest.raises(KinectUnavailable):
        frame_from_buffer(0, "mm")


def test_missing_library_is_a_clear_error():
    with pytest.raises(KinectUnavailable, match="libfreenect0.5"):
        FreenectSync(library="libfreenect_sync_does_not_exist.so")
    with pytest.raises(ValueError, match="depth format"):
        FreenectSync(depth_format="rgb")


def run_isolated(code):
    """Run code in a fresh interpreter (loading fakenect is process-wide)."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=60, env=dict(os.environ, PYTHONPATH=SRC))


@pytest.mark.skipif(not os.path.exists(SYNC), reason="libfreenect0.5 not installed")
def test_no_device_raises_kinect_unavailable():
    out = run_isolated("""
        from diffbot_nav_py.freenect import FreenectSync, KinectUnavailable
        k = FreenectSync(7)
        try:
            k.get_depth()
            print("GOT A FRAME")
        except KinectUnavailable as err:
            print("UNAVAILABLE", err)
    """)
    assert "UNAVAILABLE no Kinect at index 7" in out.stdout, out.stdout + out.stderr


@pytest.mark.skipif(not os.path.exists(FAKE), reason="libfreenect0.5 (fakenect) not installed")
def test_fakenect_replay_through_the_sync_api(tmp_path):
    frames = []
    for i in range(5):
        mm = np.full((HEIGHT, WIDTH), 1500 + 250 * i, np.uint16)
        mm[:, :50] = 0                                  # an invalid band on the left
        frames.append(mm)
    path = write_fakenect_recording(str(tmp_path / "rec"), frames)
    out = run_isolated(f"""
        import os
        os.environ["FAKENECT_PATH"] = {path!r}
        from diffbot_nav_py.freenect import FreenectSync
        k = FreenectSync(0, "11bit", preload={FAKE!r})
        for _ in range(3):
            mm, ts = k.get_depth()
            print("FRAME", mm.shape[0], mm.shape[1], int(mm[10, 10]), int(mm[240, 320]), ts)
        k.stop()
    """)
    lines = [line.split() for line in out.stdout.splitlines() if line.startswith("FRAME")]
    assert len(lines) == 3, out.stdout + out.stderr
    for i, (_, h, w, left, centre, _ts) in enumerate(lines):
        assert (int(h), int(w), int(left)) == (HEIGHT, WIDTH, 0)
        expected = 1500 + 250 * i
        assert abs(int(centre) - expected) <= 0.5 * 3.0711016e-3 * (expected / 1000) ** 2 * 1000 + 1
