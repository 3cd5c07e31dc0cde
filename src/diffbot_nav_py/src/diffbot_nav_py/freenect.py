"""The real Kinect through Debian's libfreenect (``libfreenect_sync``) via ctypes. No ROS.

``FreenectSync.get_depth()`` returns one 640x480 depth frame as uint16 millimetres (0 invalid),
the 16UC1 image freenect_camera publishes. Two depth formats:

- ``mm``: libfreenect converts on the device side with its registration tables (FREENECT_DEPTH_MM);
  what the robot uses.
- ``11bit``: raw disparity (FREENECT_DEPTH_11BIT, 2047 = no reading), converted here with the
  usual fit depth = 1 / (3.3309495161 - 0.0030711016 · raw) m (N. Burrus' calibration); the only
  format libfreenect's "fakenect" replay library supports, which is how this path is tested
  without a device (``preload`` = the fakenect libfreenect, ``FAKENECT_PATH`` = a recording).

A missing library or device raises :class:`KinectUnavailable` with a message saying what to do.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
from typing import Tuple

import numpy as np

WIDTH, HEIGHT = 640, 480
FREENECT_RESOLUTION_MEDIUM = 1
FREENECT_DEPTH_11BIT = 0
FREENECT_DEPTH_MM = 5
DEPTH_FORMATS = {"mm": FREENECT_DEPTH_MM, "11bit": FREENECT_DEPTH_11BIT}
RAW_INVALID = 2047
# openni/freenect_camera's default depth camera intrinsics (640x480)
DEFAULT_FX = DEFAULT_FY = 575.8157
DEFAULT_CX, DEFAULT_CY = 314.5, 235.5
SYNC_LIBRARY = "libfreenect_sync.so.0.5"


class KinectUnavailable(RuntimeError):
    """No libfreenect, or no Kinect answering at this index."""


def raw_to_mm(raw: np.ndarray) -> np.ndarray:
    """11-bit disparity -> uint16 depth [mm], 0 where invalid (2047, or outside 0.3..10 m)."""
    raw = np.asarray(raw, dtype=np.float64)
    with np.errstate(divide="ignore"):
        metres = 1.0 / (3.3309495161 - 0.0030711016 * raw)
    valid = (raw < RAW_INVALID) & (metres > 0.3) & (metres < 10.0)
    return np.where(valid, np.rint(metres * 1000.0), 0).astype(np.uint16)


def mm_to_raw(mm: np.ndarray) -> np.ndarray:
    """Inverse of raw_to_mm (for making recordings): uint16 raw disparity, 2047 where mm is 0."""
    mm = np.asarray(mm, dtype=np.float64)
    with np.errstate(divide="ignore"):
        raw = (3.3309495161 - 1000.0 / mm) / 0.0030711016
    return np.where(mm > 0, np.clip(np.rint(raw), 0, RAW_INVALID - 1), RAW_INVALID).astype(np.uint16)


def frame_from_buffer(address: int, depth_format: str) -> np.ndarray:
    """Copy a libfreenect 640x480 uint16 frame at ``address`` into a (480, 640) mm array."""
    if not address:
        raise KinectUnavailable("libfreenect returned no frame buffer")
    buf = (ctypes.c_uint16 * (WIDTH * HEIGHT)).from_address(address)
    frame = np.ctypeslib.as_array(buf).reshape(HEIGHT, WIDTH).copy()
    if depth_format == "11bit":
        return raw_to_mm(frame)
    return frame


class FreenectSync:
    """ctypes binding of the libfreenect sync API for depth frames."""

    def __init__(self, index: int = 0, depth_format: str = "mm", preload: str = "",
                 library: str = SYNC_LIBRARY) -> None:
        if depth_format not in DEPTH_FORMATS:
            raise ValueError(f"depth format must be one of {sorted(DEPTH_FORMATS)}, got {depth_format!r}")
        self.index = int(index)
        self.depth_format = depth_format
        try:
            if preload:
                # e.g. the fakenect libfreenect: loaded first, libfreenect_sync then binds to it
                ctypes.CDLL(preload, mode=ctypes.RTLD_GLOBAL)
            # lazy binding: fakenect lacks freenect_camera_to_world, which we never call
            self.lib = ctypes.CDLL(library, mode=os.RTLD_LAZY)
        except OSError as err:
            raise KinectUnavailable(f"cannot load libfreenect ({err}); install the Debian package "
                                    f"libfreenect0.5") from err
        self.lib.freenect_sync_get_depth_with_res.argtypes = [
            ctypes.POINTER(ctypes.c_void_p), ctypes.POINTER(ctypes.c_uint32), ctypes.c_int,
            ctypes.c_int, ctypes.c_int]
        self.lib.freenect_sync_get_depth_with_res.restype = ctypes.c_int
        self.lib.freenect_sync_stop.argtypes = []
        self.lib.freenect_sync_stop.restype = None

    def get_depth(self) -> Tuple[np.ndarray, int]:
        """The next depth frame (uint16 mm, 0 invalid) and its device timestamp (blocks up to
        one frame time)."""
        data = ctypes.c_void_p()
        timestamp = ctypes.c_uint32()
        rc = self.lib.freenect_sync_get_depth_with_res(
            ctypes.byref(data), ctypes.byref(timestamp), self.index, FREENECT_RESOLUTION_MEDIUM,
            DEPTH_FORMATS[self.depth_format])
        if rc != 0:
            raise KinectUnavailable(f"no Kinect at index {self.index} (libfreenect_sync error {rc}): "
                                    f"is it plugged in (USB 2.0, 12 V adapter) and not used by "
                                    f"another process? On Linux the user needs access to the USB "
                                    f"device (udev rule or the plugdev group)")
        return frame_from_buffer(data.value, self.depth_format), int(timestamp.value)

    def stop(self) -> None:
        self.lib.freenect_sync_stop()


def write_fakenect_recording(directory: str, frames_mm, period: float = 1.0 / 30.0) -> str:
    """Write depth frames (each (480, 640) uint16 mm) as a fakenect recording (INDEX.txt and
    PGM files of raw 11-bit disparity); returns the directory for FAKENECT_PATH."""
    os.makedirs(directory, exist_ok=True)
    names = []
    for i, mm in enumerate(frames_mm):
        raw = mm_to_raw(mm)
        name = f"d-{1.0 + i * period:.6f}-{i * 1000}-0.pgm"
        with open(os.path.join(directory, name), "wb") as f:
            f.write(b"P5 640 480 65535\n")
            f.write(raw.astype("<u2").tobytes())
        names.append(name)
    with open(os.path.join(directory, "INDEX.txt"), "w") as f:
        f.write("\n".join(names) + "\n")
    return directory
