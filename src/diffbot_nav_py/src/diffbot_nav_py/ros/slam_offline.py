"""``slam_offline``: slam_gmapping's filter (or slam_karto's graph SLAM) over a bag or a CARMEN log, without a master.

    rosrun diffbot_nav_py slam_offline in.bag -o map [--slam gmapping|karto] [--scan-topic scan] [--params gmapping.yaml]
                                        [-p name=value ...] [--plot map.png] [--trajectory map.csv]
    rosrun diffbot_nav_py slam_offline aces-corrected.log.gz -o aces [--odom-noise 0.05]

Bags are read with the rosbag Python API: first every ``/tf`` and ``/tf_static`` message into a
tf2 buffer (so transforms that arrive late or out of order are all there), then each scan is
paired with odom_frame → base_frame and base_frame → laser at its stamp (scans without them are
counted and skipped). CARMEN logs (``.log``, ``.log.gz``) use the pose fields of each FLASER
message as odometry (see ``diffbot_nav_py.slam.offline.carmen_frames``). gmapping parameters come
from ``--params`` (a yaml of the node's private parameters, e.g. config/gmapping.yaml, or
config/slam_karto.yaml with ``--slam karto``) and
``-p`` overrides. Writes NAME.pgm + NAME.yaml (map_saver format), NAME.csv (trajectory of the
best particle: stamp, x, y, yaw) and NAME.png (map + trajectory) unless told otherwise.
"""
from __future__ import annotations

import argparse
import logging
import os
import sys
from typing import Iterator, List, Optional

import numpy as np
import yaml

from diffbot_base.geometry import strip_frame
from diffbot_base.params import config_from_params

from ..mapio import save_map
from ..slam import offline
from ..slam.carmen import CarmenFormatError, read_carmen
from ..slam.config import GmappingConfig
from ..slam.karto import KartoConfig, KartoSlam
from ..slam.rbpf import GridSlam
from ..slam.scan import Scan, laser_geometry

log = logging.getLogger("slam_offline")


def parse_args(argv: List[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="slam_offline", description=__doc__.split("\n\n")[0])
    parser.add_argument("input", help="a rosbag (.bag) or a CARMEN log (.log, .log.gz)")
    parser.add_argument("-o", "--output", default="map", help="basename of the map files (default: map)")
    parser.add_argument("--slam", choices=("gmapping", "karto"), default="gmapping",
                        help="gmapping (particle filter, default) or karto (graph SLAM with loop closure)")
    parser.add_argument("--scan-topic", default="scan", help="LaserScan topic in the bag (default: scan)")
    parser.add_argument("--params", help="yaml file of gmapping parameters")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="NAME=VALUE",
                        help="override one gmapping parameter (yaml value)")
    parser.add_argument("--trajectory", help="trajectory CSV path (default: OUTPUT.csv)")
    parser.add_argument("--plot", help="PNG path (default: OUTPUT.png); 'none' to skip")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--max-scans", type=int, default=0, help="stop after this many scans (0: all)")
    carmen = parser.add_argument_group("CARMEN logs")
    carmen.add_argument("--odom-field", choices=("odom", "pose"), default="odom",
                        help="FLASER pose field used as odometry (default: odom)")
    carmen.add_argument("--odom-noise", type=float, default=0.0,
                        help="corrupt the odometry by this fraction of each step (seeded by --seed)")
    carmen.add_argument("--noise-seed", type=int, default=0)
    carmen.add_argument("--carmen-angles", choices=("readme", "gmapping"), default="readme",
                        help="beam angle convention (see slam/offline.py)")
    carmen.add_argument("--carmen-max-range", type=float, default=50.0,
                        help="range_max of the CARMEN laser [m] (readings at it are no-returns)")
    return parser.parse_args(argv)


def load_config(args: argparse.Namespace) -> GmappingConfig:
    params = {}
    if args.params:
        with open(args.params) as stream:
            loaded = yaml.safe_load(stream) or {}
        if not isinstance(loaded, dict):
            raise ValueError(f"{args.params}: expected a mapping of parameters")
        params.update(loaded)
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"-p {item}: expected NAME=VALUE")
        params[name.strip()] = yaml.safe_load(value)
    config, unknown = config_from_params(KartoConfig if args.slam == "karto" else GmappingConfig, params)
    for key in unknown:
        log.warning("unknown parameter '%s' ignored", key)
    return config


def open_bag(path: str, scan_topic: str, config: GmappingConfig, stats: dict):
    """Read the bag's tf into a buffer; return (scan count, generator of frames)."""
    import warnings

    import rosbag
    import rospy
    import tf2_ros
    from diffbot_base.ros.tf import transform_to_pose2d

    bag = rosbag.Bag(path)
    duration = max(bag.get_end_time() - bag.get_start_time(), 1.0)
    buffer = tf2_ros.Buffer(cache_time=rospy.Duration(duration + 60.0), debug=False)
    with warnings.catch_warnings():
        # rosbag's generated message classes are not geometry_msgs' own; tf2 only warns about it
        warnings.filterwarnings("ignore", message=".*should be of type")
        for topic, msg, _ in bag.read_messages(topics=["/tf", "tf", "/tf_static", "tf_static"]):
            static = topic.endswith("tf_static")
            for t in msg.transforms:
                t.header.frame_id = strip_frame(t.header.frame_id)
                t.child_frame_id = strip_frame(t.child_frame_id)
                try:
                    if static:
                        buffer.set_transform_static(t, "bag")
                    else:
                        buffer.set_transform(t, "bag")
                except Exception as err:     # tf2 rejects malformed transforms with several types
                    stats["bad_tf"] = stats.get("bad_tf", 0) + 1
                    log.debug("transform rejected: %s", err)
    topics = sorted({"/" + scan_topic.lstrip("/"), scan_topic.lstrip("/")})
    total = bag.get_message_count(topic_filters=topics)

    def frames() -> Iterator[offline.Frame]:
        geometries = {}
        for _, msg, _ in bag.read_messages(topics=topics):
            frame = strip_frame(msg.header.frame_id)
            stamp = msg.header.stamp
            try:
                key = (frame, msg.angle_min, msg.angle_increment, len(msg.ranges))
                if key not in geometries:
                    try:
                        t = buffer.lookup_transform_core(config.base_frame, frame, stamp)
                    except tf2_ros.TransformException:
                        t = buffer.lookup_transform_core(config.base_frame, frame, rospy.Time(0))
                    tr, q = t.transform.translation, t.transform.rotation
                    geometries[key] = laser_geometry((tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w),
                                                     msg.angle_min, msg.angle_increment, len(msg.ranges))
                t = buffer.lookup_transform_core(config.odom_frame, config.base_frame, stamp)
            except (tf2_ros.TransformException, ValueError) as err:
                stats["no_tf"] = stats.get("no_tf", 0) + 1
                log.debug("scan at %.3f skipped: %s", stamp.to_sec(), err)
                continue
            odom = np.array(transform_to_pose2d(t))
            scan = Scan.from_geometry(geometries[key], np.asarray(msg.ranges, float), stamp.to_sec())
            yield offline.Frame(scan, odom, float(msg.range_min), float(msg.range_max))
        bag.close()

    return total, frames()


class _Throttle:
    def __init__(self, n: int, frames):
        self.n, self.frames = n, frames

    def __iter__(self):
        for i, frame in enumerate(self.frames):
            if i % self.n == 0:
                yield frame


def main(argv: Optional[List[str]] = None) -> int:
    logging.basicConfig(level=logging.INFO, format="slam_offline: %(message)s")
    logging.getLogger("rosout").setLevel(logging.WARNING)   # rospy's import-time chatter
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        config = load_config(args)
    except (OSError, ValueError, yaml.YAMLError) as err:
        log.error("%s", err)
        return 2
    stats: dict = {}
    if args.input.endswith((".log", ".log.gz", ".clf", ".clf.gz")):
        try:
            lasers = read_carmen(args.input)
        except (OSError, CarmenFormatError) as err:
            log.error("%s", err)
            return 1
        frames = offline.carmen_frames(lasers, args.odom_field, args.odom_noise, args.noise_seed,
                                       args.carmen_angles, args.carmen_max_range)
        stats["total"] = len(frames)
    else:
        try:
            stats["total"], frames = open_bag(args.input, args.scan_topic, config, stats)
        except Exception as err:   # rosbag raises its own ROSBagException, OSError, ...
            log.error("cannot read bag %s: %s", args.input, err)
            return 1
    if args.max_scans > 0:
        frames = (f for i, f in zip(range(args.max_scans), frames))
    frames = _Throttle(config.throttle_scans, frames)
    slam = KartoSlam(config) if args.slam == "karto" else GridSlam(config)
    total = stats.get("total")
    if args.max_scans > 0 and total:
        total = min(total, args.max_scans)
    progress = None if args.no_progress else offline.ProgressBar(total)
    result = offline.run(slam, iter(frames), progress)
    if stats.get("no_tf"):
        log.warning("%d scans skipped: no transform at their stamp", stats["no_tf"])
    if stats.get("bad_tf"):
        log.warning("%d malformed transforms in the bag ignored", stats["bad_tf"])
    if slam.updates == 0:
        log.error("no scan could be used: no map written")
        return 1
    occupancy_map = slam.occupancy_map()
    out_dir = os.path.dirname(os.path.abspath(args.output))
    os.makedirs(out_dir, exist_ok=True)
    pgm, yaml_path = save_map(occupancy_map, args.output)
    stamps, poses = slam.trajectory()
    csv_path = args.trajectory or args.output + ".csv"
    offline.write_trajectory_csv(csv_path, stamps, poses)
    log.info("%d scans, %d updates, %d %s in %.1f s (%.1fx real time); wrote %s, %s, %s",
             result.scans, result.updates, getattr(slam, "resamples", getattr(slam, "loop_closures", 0)),
             "resamples" if args.slam == "gmapping" else "loop closures", result.seconds, result.real_time_factor,
             pgm, yaml_path, csv_path)
    plot = args.plot or args.output + ".png"
    if plot != "none":
        offline.plot_map(plot, occupancy_map, {"SLAM trajectory": poses}, os.path.basename(args.input))
        log.info("wrote %s", plot)
    return 0
