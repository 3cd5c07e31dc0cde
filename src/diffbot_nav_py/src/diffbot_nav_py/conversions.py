"""Conversions between ROS messages and the numpy objects of diffbot_nav_py (map side)."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Pose
from nav_msgs.msg import MapMetaData, OccupancyGrid

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion

from .grid import GridInfo
from .mapio import OccupancyMap


def strip_frame(frame_id: str) -> str:
    """tf2 frame id without the leading slash that old bags and drivers carry."""
    return frame_id.lstrip("/")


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


def transform_to_matrix(transform) -> np.ndarray:
    """4x4 homogeneous matrix of a geometry_msgs/Transform (full 3-D: handles upside-down lasers)."""
    q = transform.rotation
    x, y, z, w = q.x, q.y, q.z, q.w
    n = x * x + y * y + z * z + w * w
    s = 2.0 / n if n > 0 else 0.0
    m = np.eye(4)
    m[:3, :3] = [[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
                 [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
                 [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)]]
    m[:3, 3] = [transform.translation.x, transform.translation.y, transform.translation.z]
    return m
