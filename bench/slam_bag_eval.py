#!/usr/bin/python3
"""SLAM on a recorded simulator drive, scored against the world (not a bench_* module: by hand).

    /usr/bin/python3 bench/slam_bag_eval.py drive.bag --world maps/lobby.yaml
                     [--params src/diffbot_bringup/config/gmapping.yaml] [-p name=value ...]
                     [--oracle] [--seeds N] [--plot out.png] [--save basename]

The bag holds /scan, /tf, /tf_static and /base_pose_ground_truth (record the mapping stage with
``rosbag record /scan /tf /tf_static /odom /base_pose_ground_truth``). The scans, the odometry at
each scan and the ground truth are cached beside the bag (``.npz``), so a rerun takes only the
filter's time. Prints the SLAM and odometry trajectory RMSE against the ground truth and the
map's occupied precision/recall within 2 cells (evaluation.map_precision_recall, the map frame
anchored at the start pose as the experiment runner does). ``--oracle`` registers every scan at
the true pose instead (no filter): the best map this sensor and drive can give.
"""
import argparse
import os

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))

from diffbot_base.params import config_from_params
from diffbot_base.geometry import compose, inverse, pose2d_to_matrix, wrap_angle
from diffbot_nav_py.evaluation import interpolate_poses, map_precision_recall, rmse, trajectory_errors
from diffbot_nav_py.mapio import load_map, save_map
from diffbot_nav_py.slam import GmappingConfig, GridSlam, Scan
from diffbot_nav_py.slam.maps import ParticleMaps
from diffbot_nav_py.slam.scan import prepare_scan


def read_bag(path):
    cache = os.path.splitext(path)[0] + ".npz"
    if os.path.exists(cache) and os.path.getmtime(cache) > os.path.getmtime(path):
        d = np.load(cache)
        return {k: d[k] for k in d.files}
    from diffbot_nav_py.ros.slam_offline import open_bag
    import rosbag
    from diffbot_base.conversions import quaternion_to_yaw
    stats = {}
    _, frames = open_bag(path, "scan", GmappingConfig(), stats)
    stamps, ranges, odom = [], [], []
    geometry = limits = None
    for f in frames:
        stamps.append(f.scan.stamp)
        ranges.append(f.scan.ranges)
        odom.append(f.odom)
        if geometry is None:
            geometry = np.array([f.scan.laser_x, f.scan.laser_y])
            angles = f.scan.angles
            limits = np.array([f.range_min, f.range_max])
    truth = []
    for _, msg, _ in rosbag.Bag(path).read_messages(topics=["/base_pose_ground_truth"]):
        p = msg.pose.pose
        truth.append([msg.header.stamp.to_sec(), p.position.x, p.position.y,
                      quaternion_to_yaw(p.orientation)])
    data = dict(stamps=np.array(stamps), ranges=np.array(ranges), odom=np.array(odom),
                laser=geometry, angles=angles, limits=limits, truth=np.array(truth))
    np.savez_compressed(cache, **data)
    return data


# the Kinect's depth optical frame in base_link (urdf/diffbot.urdf): x right, y down, z forward
OPTICAL_IN_BASE = (np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
                   np.array([0.10, -0.02, 0.375]))


def render_scans(d, world_yaml, range_max, every, seed=1):
    """Scans re-rendered at the true poses (kinect_sim + depthimage_to_laserscan, as the launch
    files configure them but with ``range_max``), for every ``every``-th recorded scan."""
    from diffbot_nav_py.depth_to_scan import DepthToScanConfig, depth_to_scan
    from diffbot_nav_py.sim.render import DepthCamera, DepthCameraConfig
    from diffbot_nav_py.sim.world import World
    world = World.load(world_yaml)
    cam_cfg = DepthCameraConfig(max_range=max(5.0, range_max))
    camera = DepthCamera(cam_cfg, np.random.default_rng(seed))
    fx, _, cx, cy = cam_cfg.intrinsics
    scan_cfg = DepthToScanConfig(scan_height=10, range_min=0.45, range_max=range_max, use_inf=True)
    truth = d["truth"]
    keep = np.arange(0, len(d["stamps"]), every)
    poses = interpolate_poses(truth[:, 0], truth[:, 1:], d["stamps"][keep])
    rot0, trans0 = OPTICAL_IN_BASE
    ranges = []
    for x, y, yaw in poses:
        base = pose2d_to_matrix((x, y, yaw))[:3, :3]
        depth = camera.render(world, base @ rot0, base @ trans0 + np.array([x, y, 0.0]))
        geometry, r = depth_to_scan(np.where(np.isfinite(depth), np.round(depth * 1000) / 1000, np.nan),
                                    fx, cx, cy, scan_cfg)
        ranges.append(r)
    out = dict(d)
    out.update(stamps=d["stamps"][keep], odom=d["odom"][keep], ranges=np.array(ranges),
               angles=geometry.angle_min + geometry.angle_increment * np.arange(geometry.count),
               limits=np.array([0.45, range_max]))
    return out


def run_filter(cfg, scans, odom, range_min, range_max, truth):
    """The filter over the drive: (slam, position errors, yaw errors, map in world, map, poses)."""
    slam = GridSlam(cfg)
    for s, o in zip(scans, odom):
        slam.process(s, o, range_min, range_max)
    st, poses = slam.trajectory()
    map_in_world = compose(interpolate_poses(truth[:, 0], truth[:, 1:], st[:1])[0], inverse(poses[0]))
    s_err, s_yaw = trajectory_errors(st, compose(map_in_world, poses), truth[:, 0], truth[:, 1:])
    return slam, s_err, s_yaw, map_in_world, slam.occupancy_map(), poses


def score_map(occ, world, map_in_world=(0.0, 0.0, 0.0)):
    """Occupied precision/recall within 2 cells of the built map against the world."""
    return map_precision_recall(occ.data == 100, occ.info, world.occupied, world.info, 2.0,
                                observed=occ.data >= 0, map_in_truth=tuple(map_in_world))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("bag")
    parser.add_argument("--world", default=os.path.join(HERE, "..", "maps", "lobby.yaml"))
    parser.add_argument("--params", default=os.path.join(HERE, "..", "src", "diffbot_bringup", "config",
                                                         "gmapping.yaml"))
    parser.add_argument("-p", "--param", action="append", default=[])
    parser.add_argument("--oracle", action="store_true", help="register at the true poses (no filter)")
    parser.add_argument("--odom-truth", action="store_true", help="feed the true poses as odometry")
    parser.add_argument("--render", type=float, metavar="RANGE_MAX",
                        help="re-render the scans at the true poses with this range_max [m]")
    parser.add_argument("--every", type=int, default=3, help="with --render: every n-th scan")
    parser.add_argument("--seeds", type=int, default=0,
                        help="run the filter with seeds 1..N and print each score and their mean and worst")
    parser.add_argument("--plot")
    parser.add_argument("--save")
    args = parser.parse_args()
    d = read_bag(args.bag)
    if args.render:
        cache = os.path.splitext(args.bag)[0] + f".render{args.render:g}x{args.every}.npz"
        if os.path.exists(cache):
            d = {k: v for k, v in np.load(cache).items()}
        else:
            d = render_scans(d, args.world, args.render, args.every)
            np.savez_compressed(cache, **d)
    params = yaml.safe_load(open(args.params)) if args.params else {}
    for item in args.param:
        k, _, v = item.partition("=")
        params[k] = yaml.safe_load(v)
    cfg, _ = config_from_params(GmappingConfig, params)
    truth = d["truth"]
    true_at = interpolate_poses(truth[:, 0], truth[:, 1:], d["stamps"])
    odom = true_at if args.odom_truth else d["odom"]
    # odometry frame in the world: anchored at the first scan, as experiments/runner.py anchors
    odom_in_world = compose(true_at[0], inverse(odom[0]))
    ox = compose(odom_in_world, odom)
    o_err, o_yaw = trajectory_errors(d["stamps"], ox, truth[:, 0], truth[:, 1:])
    scans = [Scan(d["angles"], r, float(d["laser"][0]), float(d["laser"][1]), float(t))
             for r, t in zip(d["ranges"], d["stamps"])]
    range_min, range_max = map(float, d["limits"])
    world = load_map(args.world)
    if args.oracle:
        max_range, max_urange = cfg.ranges_for(range_max)
        maps = ParticleMaps(1, cfg.delta, cfg.xmin, cfg.ymin)
        slam = GridSlam(cfg.__class__(**{**cfg.__dict__, "particles": 1}))
        last = None
        for s, pose in zip(scans, true_at):
            if last is not None and np.hypot(*(pose[:2] - last[:2])) < cfg.linearUpdate \
                    and abs(wrap_angle(pose[2] - last[2])) < cfg.angularUpdate:
                continue
            maps.register(pose[None], prepare_scan(s, range_min, max_range, max_urange))
            last = pose
        slam.maps = maps
        occ = slam.occupancy_map(0)
        map_in_world = (0.0, 0.0, 0.0)
        s_err = np.zeros(1)
        s_yaw = np.zeros(1)
        poses = true_at
    else:
        runs = []
        for seed in range(1, args.seeds + 1):
            # the filter's own randomness moves one drive's map score by up to 0.3: compare settings
            # by the mean and the worst over seeds
            slam, s_err, s_yaw, map_in_world, occ, poses = run_filter(
                cfg.__class__(**{**cfg.__dict__, "seed": seed}), scans, odom, range_min, range_max, truth)
            score = score_map(occ, world, map_in_world)
            runs.append((rmse(s_err), score.precision, score.recall))
            print(f"seed {seed}: SLAM RMSE {runs[-1][0]:.3f} m  map P/R {score.precision:.3f}/{score.recall:.3f}")
        if runs:
            r = np.array(runs)
            print(f"over {len(r)} seeds: precision mean {r[:, 1].mean():.3f} min {r[:, 1].min():.3f}, recall "
                  f"mean {r[:, 2].mean():.3f} min {r[:, 2].min():.3f}, SLAM RMSE mean {r[:, 0].mean():.3f} m "
                  f"max {r[:, 0].max():.3f} m")
            return
        slam, s_err, s_yaw, map_in_world, occ, poses = run_filter(cfg, scans, odom, range_min, range_max, truth)
    score = score_map(occ, world, map_in_world)
    score0 = score_map(occ, world)
    print(f"updates {slam.updates}  SLAM RMSE {rmse(s_err):.3f} m (max {s_err.max():.2f}, yaw "
          f"{np.degrees(rmse(s_yaw)):.1f} deg)  odometry {rmse(o_err):.3f} m (yaw "
          f"{np.degrees(rmse(o_yaw)):.1f} deg)  map P/R anchored {score.precision:.3f}/{score.recall:.3f}"
          f"  unanchored {score0.precision:.3f}/{score0.recall:.3f}  ({score.map_cells} cells)  "
          f"anchor {np.round(map_in_world, 3).tolist()}")
    if args.save:
        save_map(occ, args.save)
    if args.plot:
        from diffbot_nav_py.slam.offline import plot_map
        plot_map(args.plot, occ, {"SLAM": poses}, os.path.basename(args.bag))


if __name__ == "__main__":
    main()
