"""``map_saver``: drop-in for map_server's map_saver (wiki.ros.org/map_server).

``map_saver [-f mapname] [--occ 65] [--free 25]``: subscribes to ``map``, writes the first map it
receives as mapname.pgm + mapname.yaml, and exits. Thresholds are integer percent of the cell
value (occ 1..100, free 0..100, free < occ); unlike upstream the yaml records them.
"""
from __future__ import annotations

import argparse
import sys

import rospy
from nav_msgs.msg import OccupancyGrid

from ..conversions import msg_to_occupancy_map
from ..mapio import save_map


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="map_saver", description="Save the map topic as pgm + yaml.")
    parser.add_argument("-f", dest="mapname", default="map", help="output name (without extension)")
    parser.add_argument("--occ", type=int, default=65, help="occupied threshold, percent (1..100)")
    parser.add_argument("--free", type=int, default=25, help="free threshold, percent (0..100)")
    args = parser.parse_args(argv)
    if not 1 <= args.occ <= 100:
        parser.error("--occ must be between 1 and 100")
    if not 0 <= args.free <= 100:
        parser.error("--free must be between 0 and 100")
    if args.free >= args.occ:
        parser.error("--free must be smaller than --occ")
    return args


def main() -> None:
    args = parse_args(rospy.myargv(sys.argv)[1:])
    rospy.init_node("map_saver", anonymous=True)
    done = {}

    def on_map(msg: OccupancyGrid) -> None:
        if done:
            return
        done["yes"] = True
        rospy.loginfo("map_saver: received a %d X %d map @ %.3f m/pix", msg.info.width, msg.info.height,
                      msg.info.resolution)
        try:
            occupancy_map = msg_to_occupancy_map(msg)
            pgm, yaml_path = save_map(occupancy_map, args.mapname, args.occ / 100.0, args.free / 100.0)
        except (ValueError, OSError) as err:
            rospy.logerr("map_saver: cannot save the map: %s", err)
            done["error"] = True
        else:
            rospy.loginfo("map_saver: wrote %s and %s", pgm, yaml_path)
        rospy.signal_shutdown("map saved")

    rospy.Subscriber("map", OccupancyGrid, on_map, queue_size=1)
    rospy.loginfo("map_saver: waiting for the map")
    rospy.spin()
    sys.exit(1 if done.get("error") or not done else 0)
