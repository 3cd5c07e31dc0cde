#!/usr/bin/python3
"""amcl (the library, no ROS graph) over a recorded simulator drive, scored against ground truth.

Not a bench_* module (run by hand; docs/testing.md "AMCL" quotes its figures):

    /usr/bin/python3 bench/amcl_bag_eval.py tests/bags/amcl_lobby_kinect.bag --world maps/lobby.yaml
                     [--global] [--init X Y A] [-p name=value ...] [--seed N] [--from T]

Every /scan of the bag goes through Localizer.process_scan with the odometry (/tf odom ->
base_link) at its stamp, as the amcl node does when it drops no scan; /odom's covariance feeds
use_odom_covariance. Parameters: src/diffbot_bringup/config/amcl.yaml, then the -p overrides
(values parsed as yaml). --global: global_localization before the first scan. The map pose at
each ground-truth stamp is the latest map -> odom correction composed with the odometry there.
Prints the position / yaw error over time, its maximum from --from seconds of bag time on, and
the CPU time per filter update (time.process_time of this process: KLD lets the particle count
vary, so the mean and the worst update are given).
"""
import argparse
import math
import os
import time

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))

from diffbot_nav_py.amcl.config import AmclConfig
from diffbot_base.geometry import compose, matrix_to_yaw, strip_frame, wrap_angle
from diffbot_nav_py.amcl.localizer import Localizer
from diffbot_nav_py.amcl.sensor import beam_bearings, prepare_scan
from diffbot_nav_py.mapio import load_map

CONFIG = os.path.join(HERE, "..", "src", "diffbot_bringup", "config", "amcl.yaml")


def read_bag(path: str, base: str = "base_link"):
    """Scans, odometry and its covariance by stamp, ground truth, static tf of a recorded drive."""
    import rosbag  # by-hand tool: ROS's Python API only here
    from diffbot_base.conversions import quaternion_to_yaw
    from diffbot_base.ros.tf import transform_to_matrix, transform_to_pose2d
    scans, odom, cov, truth, static = [], {}, [], [], {}
    with rosbag.Bag(path) as bag:
        start = bag.get_start_time()
        for topic, msg, _ in bag.read_messages(topics=["/tf", "/tf_static", "/scan", "/odom",
                                                        "/base_pose_ground_truth"]):
            if topic == "/tf":
                for t in msg.transforms:
                    if strip_frame(t.child_frame_id) == base:
                        odom[t.header.stamp.to_nsec()] = transform_to_pose2d(t)
            elif topic == "/tf_static":
                for t in msg.transforms:
                    static[strip_frame(t.child_frame_id)] = (strip_frame(t.header.frame_id), transform_to_matrix(t))
            elif topic == "/scan":
                scans.append(msg)
            elif topic == "/odom":
                c = msg.pose.covariance
                cov.append((msg.header.stamp.to_nsec(), c[0], c[7]))
            else:
                p = msg.pose.pose
                truth.append((msg.header.stamp.to_sec(), p.position.x, p.position.y, quaternion_to_yaw(p.orientation)))
    return scans, odom, cov, np.array(truth), static, start


def laser_in_base(static, frame: str, base: str = "base_link"):
    """(x, y, yaw) and 3x3 rotation of ``frame`` in ``base`` from the static tree."""
    m = np.eye(4)
    while frame != base:
        parent, t = static[frame]
        m = t @ m
        frame = parent
    return (m[0, 3], m[1, 3], matrix_to_yaw(m)), m[:3, :3]


def run(bag, world: str, overrides=None, global_loc: bool = False, init=None):
    """Errors at the ground-truth stamps: (t [s since start], position [m], yaw [rad]) rows,
    CPU seconds per filter update, particle counts per update."""
    scans, odom, cov, truth, static, start = bag
    with open(CONFIG) as f:
        params = yaml.safe_load(f)
    params.update(overrides or {})
    if init is not None:
        params.update(initial_pose_x=init[0], initial_pose_y=init[1], initial_pose_a=init[2])
    cfg = AmclConfig(**params)
    loc = Localizer(cfg)
    loc.set_map(load_map(world))
    if global_loc:
        loc.global_localization()
    laser, rot = laser_in_base(static, strip_frame(scans[0].header.frame_id))
    corrections, cpu, counts = [], [], []
    ci = 0
    for msg in scans:
        stamp = msg.header.stamp.to_nsec()
        while ci < len(cov) and cov[ci][0] <= stamp:
            loc.set_odometry_covariance(cov[ci][1], cov[ci][2])
            ci += 1
        bearings = beam_bearings(msg.angle_min, msg.angle_increment, len(msg.ranges), rot)
        scan = prepare_scan(np.asarray(msg.ranges, dtype=float), bearings, msg.range_min,
                            msg.range_max, cfg.laser_min_range, cfg.laser_max_range, laser)
        t0 = time.process_time()
        out = loc.process_scan(odom[stamp], scan)
        if out.updated:
            cpu.append(time.process_time() - t0)
            counts.append(loc.filter.count)
        if loc.map_odom is not None:
            corrections.append((stamp * 1e-9, loc.map_odom))
    stamps = np.array([c[0] for c in corrections])
    rows = []
    odom_times = np.array(sorted(odom)) * 1e-9
    odom_poses = [odom[k] for k in sorted(odom)]
    for t, x, y, a in truth:
        i = np.searchsorted(stamps, t + 1e-6) - 1
        j = np.searchsorted(odom_times, t - 1e-6)
        if i < 0 or j >= len(odom_times) or abs(odom_times[j] - t) > 1e-3:
            continue
        px, py, pa = compose(corrections[i][1], odom_poses[j])
        rows.append((t - start, math.hypot(px - x, py - y), abs(wrap_angle(pa - a))))
    return np.array(rows), np.array(cpu), np.array(counts)


def summary(rows, cpu, counts, after: float) -> str:
    late = rows[rows[:, 0] >= after]
    return (f"from {after:.0f} s: position max {late[:, 1].max():.3f} m mean {late[:, 1].mean():.3f} m, "
            f"yaw max {late[:, 2].max():.3f} rad; final {rows[-1, 1]:.3f} m / {rows[-1, 2]:.3f} rad; "
            f"{len(cpu)} updates, CPU {1e3 * cpu.mean():.1f} ms mean / {1e3 * cpu.max():.1f} ms max per "
            f"update, {counts.mean():.0f} particles mean")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag")
    ap.add_argument("--world", required=True)
    ap.add_argument("--global", dest="global_loc", action="store_true")
    ap.add_argument("--init", nargs=3, type=float)
    ap.add_argument("-p", action="append", default=[], help="name=value override")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--from", dest="after", type=float, default=10.0)
    ap.add_argument("--every", type=float, default=10.0, help="print the error every N s")
    args = ap.parse_args()
    overrides = {"seed": args.seed}
    for item in args.p:
        k, v = item.split("=", 1)
        overrides[k] = yaml.safe_load(v)
    rows, cpu, counts = run(read_bag(args.bag), args.world, overrides, args.global_loc, args.init)
    shown, next_t = [], 0.0
    for t, d, a in rows:
        if t >= next_t:
            shown.append(f"{t:.0f}: {d:.2f} {a:.2f}")
            next_t = t + args.every
    print("t [s]: position [m] yaw [rad]  " + ", ".join(shown))
    print(summary(rows, cpu, counts, args.after))


if __name__ == "__main__":
    main()
