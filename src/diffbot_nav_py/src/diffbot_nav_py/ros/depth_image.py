"""sensor_msgs/Image and CameraInfo <-> numpy for depth images (16UC1 mm, 32FC1 m).

Shared by depthimage_to_laserscan, kinect_sim and kinect_freenect.
"""
from __future__ import annotations

import sys
from typing import Tuple

import numpy as np
from sensor_msgs.msg import CameraInfo, Image

_DTYPES = {"16UC1": np.uint16, "32FC1": np.float32, "mono16": np.uint16}


class ImageFormatError(ValueError):
    """An Image message whose size, step or encoding does not add up."""


def image_to_array(msg: Image) -> np.ndarray:
    """The pixels of a 16UC1 / 32FC1 Image as an array of shape (height, width)."""
    if msg.encoding not in _DTYPES:
        raise ImageFormatError(f"Depth image has unsupported encoding: {msg.encoding!r} "
                               f"(supported: 16UC1, 32FC1)")
    dtype = np.dtype(_DTYPES[msg.encoding]).newbyteorder(">" if msg.is_bigendian else "<")
    if msg.height == 0 or msg.width == 0:
        raise ImageFormatError("depth image is empty (0 x 0)")
    if msg.step < msg.width * dtype.itemsize or msg.step % dtype.itemsize:
        raise ImageFormatError(f"image step {msg.step} does not fit width {msg.width} "
                               f"of {msg.encoding}")
    if len(msg.data) < msg.step * msg.height:
        raise ImageFormatError(f"image data has {len(msg.data)} bytes, expected "
                               f"{msg.step * msg.height} ({msg.height} rows of {msg.step})")
    flat = np.frombuffer(bytes(msg.data[:msg.step * msg.height]), dtype=dtype)
    array = flat.reshape(msg.height, msg.step // dtype.itemsize)[:, :msg.width]
    return array.astype(dtype.newbyteorder("="))


def array_to_image(array: np.ndarray, encoding: str, stamp, frame_id: str) -> Image:
    """An Image message (native byte order) from a (height, width) uint16 or float32 array."""
    dtype = np.dtype(_DTYPES[encoding])
    array = np.ascontiguousarray(array, dtype=dtype)
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = array.shape
    msg.encoding = encoding
    msg.is_bigendian = int(sys.byteorder == "big")
    msg.step = array.shape[1] * dtype.itemsize
    msg.data = array.tobytes()
    return msg


def intrinsics(info: CameraInfo) -> Tuple[float, float, float, float]:
    """(fx, fy, cx, cy) [px] from a CameraInfo's K matrix (row-major 3x3)."""
    k = info.K
    return float(k[0]), float(k[4]), float(k[2]), float(k[5])


def camera_info(width: int, height: int, fx: float, fy: float, cx: float, cy: float,
                stamp, frame_id: str) -> CameraInfo:
    """A CameraInfo for an undistorted pinhole camera (plumb_bob, zero distortion)."""
    info = CameraInfo()
    info.header.stamp = stamp
    info.header.frame_id = frame_id
    info.width, info.height = width, height
    info.distortion_model = "plumb_bob"
    info.D = [0.0] * 5
    info.K = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0]
    info.R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    info.P = [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return info
