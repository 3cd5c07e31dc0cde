"""visualization_msgs/Marker <-> sim.world.Obstacle (the obstacle topic of sim_world)."""
from __future__ import annotations

from typing import Iterable, List

from visualization_msgs.msg import Marker, MarkerArray

from diffbot_base.conversions import quaternion_to_yaw, yaw_to_quaternion

from ..sim.world import Obstacle

SHAPE_OF_TYPE = {Marker.CYLINDER: "cylinder", Marker.CUBE: "box"}
TYPE_OF_SHAPE = {"cylinder": Marker.CYLINDER, "box": Marker.CUBE}


def obstacle_id(marker: Marker) -> str:
    return f"{marker.ns or 'obstacle'}/{marker.id}"


def marker_to_obstacle(marker: Marker) -> Obstacle:
    """The obstacle a CYLINDER or CUBE marker describes (scale x/y = size, z = height);
    raises ValueError for other types or bad sizes."""
    if marker.type not in SHAPE_OF_TYPE:
        raise ValueError(f"obstacle marker type must be CYLINDER (3) or CUBE (1), got {marker.type}")
    q = marker.pose.orientation
    yaw = quaternion_to_yaw(q) if (q.x, q.y, q.z, q.w) != (0, 0, 0, 0) else 0.0
    return Obstacle(obstacle_id(marker), SHAPE_OF_TYPE[marker.type], marker.pose.position.x,
                    marker.pose.position.y, yaw, marker.scale.x, marker.scale.y, marker.scale.z)


def obstacle_to_marker(obstacle: Obstacle, frame_id: str, stamp, index: int) -> Marker:
    m = Marker()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    ns, _, ident = obstacle.id.rpartition("/")
    m.ns = ns or "obstacle"
    try:
        m.id = int(ident)
    except ValueError:
        m.id = index
    m.type = TYPE_OF_SHAPE[obstacle.shape]
    m.action = Marker.ADD
    m.pose.position.x, m.pose.position.y = obstacle.x, obstacle.y
    m.pose.position.z = 0.5 * obstacle.height
    m.pose.orientation = yaw_to_quaternion(obstacle.yaw)
    m.scale.x, m.scale.y, m.scale.z = obstacle.size_x, obstacle.size_y, obstacle.height
    m.color.r, m.color.g, m.color.b, m.color.a = 0.9, 0.4, 0.1, 0.8
    return m


def obstacles_to_array(obstacles: Iterable[Obstacle], frame_id: str, stamp) -> MarkerArray:
    """The full obstacle set: a DELETEALL marker first, then one marker per obstacle."""
    clear = Marker()
    clear.header.frame_id = frame_id
    clear.header.stamp = stamp
    clear.action = Marker.DELETEALL
    clear.ns = "obstacle"
    clear.pose.orientation.w = 1.0             # RViz warns about an all-zero quaternion
    clear.scale.x = clear.scale.y = clear.scale.z = 1.0
    array = MarkerArray()
    array.markers = [clear] + [obstacle_to_marker(o, frame_id, stamp, i)
                               for i, o in enumerate(obstacles)]
    return array


def array_to_obstacles(array: MarkerArray) -> List[Obstacle]:
    """The obstacles of a full set published by sim_world (markers after the DELETEALL)."""
    out = []
    for m in array.markers:
        if m.action == Marker.ADD and m.type in SHAPE_OF_TYPE:
            out.append(marker_to_obstacle(m))
    return out
