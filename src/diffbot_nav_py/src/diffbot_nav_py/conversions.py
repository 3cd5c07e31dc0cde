"""Conversions between ROS messages and the numpy objects of diffbot_nav_py (map side)."""
from __future__ import annotations

import struct

import numpy as np
from geometry_msgs.msg import Pose
from nav_msgs.msg import MapMetaData, OccupancyGrid

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion
from diffbot_base.geometry import strip_frame

from .grid import GridInfo
from .mapio import OccupancyMap


def grid_info_to_metadata(info: GridInfo, map_load_time=None) -> MapMetaData:
    meta = MapMetaData()
    if map_load_time is not None:
        meta.map_load_time = map_load_time
    meta.resolution = float(info.resolution)
    meta.width, meta.height = info.width, info.height
    meta.origin = Pose()
    meta.origin.position.x, meta.origin.position.y = float(info.origin_x), float(info.origin_y)
    meta.origin.orientation = yaw_to_quaternion(info.origin_yaw)
    return meta


class OccupancyGridArray(OccupancyGrid):
    """nav_msgs/OccupancyGrid whose ``data`` may be an int8 numpy array, serialised as its bytes.

    genpy serialises ``data`` by packing a list of Python ints one by one (and the list has to be
    made first); the wire bytes here are the same (header, info, length, the int8 values), so
    subscribers see an ordinary OccupancyGrid. Any other ``data`` (a list) goes through genpy.
    """

    def serialize(self, buff) -> None:
        data = self.data
        if not isinstance(data, np.ndarray):
            super().serialize(buff)
            return
        values = np.ascontiguousarray(data, dtype=np.int8).ravel()
        self.header.serialize(buff)
        self.info.serialize(buff)
        buff.write(struct.pack("<I", values.size))
        buff.write(values.tobytes())


def metadata_to_grid_info(meta: MapMetaData) -> GridInfo:
    return GridInfo(meta.resolution, meta.width, meta.height, meta.origin.position.x,
                    meta.origin.position.y, quaternion_to_yaw(meta.origin.orientation))


def occupancy_map_to_msg(occupancy_map: OccupancyMap, frame_id: str = "map", stamp=None) -> OccupancyGrid:
    """nav_msgs/OccupancyGrid of a map (row-major, row 0 at the origin); stamp also sets map_load_time."""
    msg = OccupancyGrid()
    msg.header.frame_id = strip_frame(frame_id)
    if stamp is not None:
        msg.header.stamp = stamp
    msg.info = grid_info_to_metadata(occupancy_map.info, stamp)
    msg.data = np.ascontiguousarray(occupancy_map.data, dtype=np.int8).ravel().tolist()
    return msg


def msg_to_occupancy_map(msg: OccupancyGrid) -> OccupancyMap:
    """OccupancyMap of a nav_msgs/OccupancyGrid; raises ValueError if data and size disagree."""
    info = metadata_to_grid_info(msg.info)
    data = np.asarray(msg.data, dtype=np.int8)
    if data.size != info.width * info.height:
        raise ValueError(f"OccupancyGrid has {data.size} cells for {info.width} x {info.height}")
    return OccupancyMap(data.reshape(info.shape), info)
