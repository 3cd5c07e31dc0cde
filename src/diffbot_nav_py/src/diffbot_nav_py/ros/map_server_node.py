"""``map_server``: drop-in for map_server's map_server (wiki.ros.org/map_server).

``map_server map.yaml`` (or the deprecated ``map_server image.pgm resolution``, which reads
``~negate``, ``~occupied_thresh``, ``~free_thresh``). Publishes latched ``map`` and
``map_metadata``; serves ``static_map`` (nav_msgs/GetMap) and ``change_map`` (nav_msgs/LoadMap).
Param ``~frame_id`` ("map"). Unlike upstream, a map that does not load is an error logged with
the field or file at fault, and the node keeps running (``change_map`` can load another one).
"""
from __future__ import annotations

import sys
import threading
from dataclasses import dataclass
from typing import Optional, Union

import rospy
from nav_msgs.msg import MapMetaData, OccupancyGrid
from nav_msgs.srv import GetMap, GetMapResponse, LoadMap, LoadMapResponse

from diffbot_base.params import check_ranges, frame_field, ranged
from diffbot_base.ros import load_config

from ..conversions import occupancy_map_to_msg
from ..mapio import MapLoadError, OccupancyMap, load_image_map, load_map

USAGE = ("usage: map_server <map.yaml>\n"
         "       map_server <map image> <resolution>   (deprecated)")


@dataclass(frozen=True)
class MapServerConfig:
    """Private parameters of map_server; the thresholds serve the deprecated image form only."""

    frame_id: str = frame_field("map", required=False)
    negate: Union[bool, int] = ranged(0, choices=(0, 1))  # 0/1 (upstream's int) or false/true
    occupied_thresh: float = 0.65
    free_thresh: float = 0.196

    def __post_init__(self) -> None:
        check_ranges(self)


class MapServerNode:
    def __init__(self, args) -> None:
        self.config = load_config(MapServerConfig, "map_server")
        self.frame_id = self.config.frame_id
        self.lock = threading.Lock()
        self.map_msg: Optional[OccupancyGrid] = None
        self.load_error = ""
        self.map_pub = rospy.Publisher("map", OccupancyGrid, queue_size=1, latch=True)
        self.meta_pub = rospy.Publisher("map_metadata", MapMetaData, queue_size=1, latch=True)
        self._wait_for_time()
        try:
            self.publish(self._load_from_args(args))
        except MapLoadError as err:
            self.load_error = str(err)
            rospy.logerr("map_server: %s; no map is published until change_map loads one", err)
        rospy.Service("static_map", GetMap, self.on_static_map)
        rospy.Service("change_map", LoadMap, self.on_change_map)

    @staticmethod
    def _wait_for_time() -> None:
        # with use_sim_time the stamps must wait for a /clock message (like upstream)
        while not rospy.is_shutdown() and rospy.Time.now().is_zero():
            rospy.sleep(0.01)

    def _load_from_args(self, args) -> OccupancyMap:
        if len(args) == 1:
            return load_map(args[0])
        if len(args) == 2:
            rospy.logwarn("map_server: the 'image resolution' form is deprecated; use a yaml file")
            try:
                resolution = float(args[1])
            except ValueError:
                raise MapLoadError(f"resolution '{args[1]}' is not a number") from None
            if resolution <= 0:
                raise MapLoadError(f"resolution must be > 0, got {resolution}")
            c = self.config
            return load_image_map(args[0], resolution, (0.0, 0.0, 0.0), c.negate == 1,
                                  c.occupied_thresh, c.free_thresh)
        raise MapLoadError("no map given\n" + USAGE)

    def publish(self, occupancy_map: OccupancyMap) -> None:
        msg = occupancy_map_to_msg(occupancy_map, self.frame_id, rospy.Time.now())
        with self.lock:
            self.map_msg = msg
        info = msg.info
        rospy.loginfo("map_server: read a %d x %d map @ %.3f m/cell from %s", info.width, info.height,
                      info.resolution, occupancy_map.metadata.get("image", "?"))
        self.meta_pub.publish(info)
        self.map_pub.publish(msg)

    def on_static_map(self, _req) -> GetMapResponse:
        with self.lock:
            msg = self.map_msg
        if msg is None:
            rospy.logerr("map_server: static_map requested, but no map is loaded: %s", self.load_error)
            raise rospy.ServiceException(f"map_server has no map loaded: {self.load_error}")
        rospy.loginfo("map_server: sending map")
        return GetMapResponse(map=msg)

    def on_change_map(self, req) -> LoadMapResponse:
        rospy.loginfo("map_server: loading map from %s", req.map_url)
        try:
            occupancy_map = load_map(req.map_url)
        except MapLoadError as err:
            rospy.logerr("map_server: change_map: %s; keeping the current map", err)
            return LoadMapResponse(result=LoadMapResponse.RESULT_UNDEFINED_FAILURE)
        self.publish(occupancy_map)
        with self.lock:
            return LoadMapResponse(map=self.map_msg, result=LoadMapResponse.RESULT_SUCCESS)


def main() -> None:
    rospy.init_node("map_server", anonymous=True)
    MapServerNode(rospy.myargv(sys.argv)[1:])
    rospy.spin()
