#!/usr/bin/python3
"""SLAM on simulated drives through worlds in maps/ (not a bench_* module: run it by hand).

    /usr/bin/python3 bench/slam_worlds.py lobby [room_corridor office_loop] [--slam gmapping,karto]
        [--tour scripted,smooth,wander] [--seeds 1,2,3] [--sensor kinect|lidar]
        [-p NAME=VALUE (gmapping) | -k NAME=VALUE (karto)] [--plot PREFIX] [--json out.json]

Ray-cast scans (Kinect: 57°, 160 beams, 0.45-4 m, 1 cm noise; lidar: 360°, 360 beams, 8 m),
odometry with 2 % noise per step and 0.01 rad/m drift, one frame per 0.03 m or 0.05 rad
(10 Hz at 0.3 m/s, 0.5 rad/s). Tours (:func:`make_tour`):
  scripted  the waypoints of config/experiments.yaml (office_loop: :data:`OFFICE_TOUR`), turning in
            place to face each leg and a full turn at the waypoints marked with a look angle;
  face      the same without the full turns (this script's tour before karto);
  smooth    the same waypoints with corners rounded (Chaikin), no turn in place;
  wander    teleop-like: speed and turn rate wander (seeded), the driver turns away from walls
            closer than 0.6 m, for as long a drive as the scripted tour.
Each run uses the node's yaml (config/gmapping.yaml, config/slam_karto.yaml) with overrides;
prints per run the SLAM and odometry position RMSE, the map's occupied precision/recall within
2 cells (docs/slam.md, "Kinect") and the CPU time per second of drive, then worst and median
per SLAM and tour over worlds and seeds.
"""
import argparse
import json
import os
import time

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, "..", "src", "diffbot_bringup", "config")

from diffbot_base.geometry import wrap_angle
from diffbot_base.params import config_from_params
from diffbot_nav_py.evaluation import map_precision_recall, rmse
from diffbot_nav_py.grid import distance_field
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.slam import GmappingConfig, GridSlam, Scan, laser_geometry
from diffbot_nav_py.slam.karto import KartoConfig, KartoSlam
from diffbot_nav_py.slam.offline import plot_map
from diffbot_nav_py.slam.synthetic import World, noisy_odometry, simulate_scans

STEP, TURN_STEP, DT = 0.03, 0.05, 0.1
# office_loop: round the corridor loop (back past the start: the loop closes), then into a room
OFFICE_TOUR = [[8.0, 0.1], [16.1, 0.1], [16.1, 12.1, 6.283], [-0.1, 12.1], [-0.1, 0.1],
               [4.5, 0.1], [4.5, 2.9, 6.283], [4.5, 0.1], [8.0, 0.1]]


def tour_poses(waypoints, look=True):
    """Straight legs, turning in place to face each; a full turn where a waypoint has a 3rd value."""
    poses, yaw = [], 0.0
    for k, (a, b) in enumerate(zip(waypoints[:-1], waypoints[1:])):
        a2, b2 = np.asarray(a[:2], float), np.asarray(b[:2], float)
        seg = b2 - a2
        new_yaw = np.arctan2(seg[1], seg[0])
        turn = wrap_angle(new_yaw - yaw)
        if look and len(a) > 2 and k > 0:
            turn += np.sign(turn or 1.0) * abs(a[2])
        n_turn = int(np.ceil(abs(turn) / TURN_STEP))
        poses += [[a2[0], a2[1], yaw + turn * j / n_turn] for j in range(1, n_turn)]
        yaw = new_yaw
        n = max(int(np.hypot(*seg) / STEP), 1)
        poses += [[*(a2 + seg * j / n), yaw] for j in range(n)]
    poses = np.array(poses)
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses


def smooth_poses(waypoints):
    """Corner-cut (3 Chaikin passes) polyline, resampled every STEP, heading along the path."""
    pts = np.array([w[:2] for w in waypoints], float)
    for _ in range(3):
        q = 0.75 * pts[:-1] + 0.25 * pts[1:]
        r = 0.25 * pts[:-1] + 0.75 * pts[1:]
        pts = np.vstack([pts[:1], np.column_stack([q, r]).reshape(-1, 2), pts[-1:]])
    d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    s = np.arange(0.0, d[-1], STEP)
    xy = np.column_stack([np.interp(s, d, pts[:, 0]), np.interp(s, d, pts[:, 1])])
    yaw = np.unwrap(np.arctan2(*np.diff(np.vstack([xy, xy[-1:] + (xy[-1:] - xy[-2:-1])]), axis=0).T[::-1]))
    yaw -= yaw[0]            # the drive starts facing +x like the others (odometry frame = world)
    out = [np.column_stack([xy, yaw])]
    return wrap_angle_rows(np.concatenate(out))


def wrap_angle_rows(poses):
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses


def wander_poses(world, frames, rng):
    """Teleop-like drive: speed and turn rate wander, turning away from walls within 0.6 m."""
    clearance = distance_field(world.occupied, world.info.resolution)
    info = world.info

    def free(x, y, margin):
        c, r = info.world_to_cell(x, y)
        return info.in_bounds(c, r) and clearance[r, c] > margin

    pose = np.zeros(3)
    out = [pose.copy()]
    omega, v = 0.0, 0.25
    blocked = 0
    while len(out) < frames:
        ahead = pose[:2] + 0.6 * np.array([np.cos(pose[2]), np.sin(pose[2])])
        if not free(ahead[0], ahead[1], 0.25):
            side = 1.0 if rng.random() < 0.5 else -1.0
            for _ in range(int(np.pi / TURN_STEP)):        # turn until the way is clear
                pose = pose + [0.0, 0.0, side * TURN_STEP]
                out.append(pose.copy())
                ahead = pose[:2] + 0.6 * np.array([np.cos(pose[2]), np.sin(pose[2])])
                if free(ahead[0], ahead[1], 0.35):
                    break
            continue
        omega = float(np.clip(0.9 * omega + rng.normal(0.0, 0.15), -0.8, 0.8))
        v = float(np.clip(v + rng.normal(0.0, 0.03), 0.1, 0.4))
        nxt = pose + [v * DT * np.cos(pose[2]), v * DT * np.sin(pose[2]), omega * DT]
        if not free(nxt[0], nxt[1], 0.2):
            omega = -omega
            blocked += 1
            if blocked > 20:    # the step's position does not depend on omega: a door post
                pose = pose + [0.0, 0.0, np.sign(omega or 1.0) * TURN_STEP]   # beside the path
                out.append(pose.copy())                                       # held it for ever
            continue
        blocked = 0
        pose = nxt
        out.append(pose.copy())
    return wrap_angle_rows(np.array(out))


def make_tour(world_name, world, kind, rng):
    if world_name == "office_loop":
        wp = OFFICE_TOUR
    else:
        with open(os.path.join(CONFIG, "experiments.yaml")) as f:
            wp = yaml.safe_load(f)["mapping"][world_name]["tour"]
    wp = [[0.0, 0.0]] + wp
    if kind in ("scripted", "face"):
        return tour_poses(wp, look=kind == "scripted")
    if kind == "smooth":
        return smooth_poses(wp)
    if kind == "wander":
        return wander_poses(world, len(tour_poses(wp)), rng)
    raise ValueError(f"unknown tour {kind!r}")


def load_yaml_params(name, overrides):
    with open(os.path.join(CONFIG, name)) as f:
        params = yaml.safe_load(f) or {}
    for item in overrides:
        key, _, value = item.partition("=")
        params[key.strip()] = yaml.safe_load(value)
    return params


def run_one(world_name, tour, slam_name, seed, args):
    grid = load_map(os.path.join(HERE, "..", "maps", world_name + ".yaml"))
    world = World(grid.data == 100, grid.info)
    rng = np.random.default_rng(seed)
    truth = make_tour(world_name, world, tour, rng)
    odom = noisy_odometry(truth, 0.02, 0.02, rng, drift=0.01)
    fov, beams, max_range = (np.radians(57), 160, 4.0) if args.sensor == "kinect" else (2 * np.pi, 360, 8.0)
    range_min = 0.45 if args.sensor == "kinect" else 0.1
    geometry = laser_geometry((0.08, -0.02, 0.43), (0, 0, 0, 1), -fov / 2, fov / (beams - 1), beams)
    ranges = simulate_scans(world, truth, geometry.angles, max_range, (geometry.x, geometry.y), 0.01, rng)
    with np.errstate(invalid="ignore"):
        ranges[ranges < range_min] = np.inf      # the Kinect sees nothing closer
    if slam_name == "gmapping":
        params = load_yaml_params("gmapping.yaml", args.param)
        params.setdefault("seed", seed + 100)
        cfg, _ = config_from_params(GmappingConfig, params)
        slam = GridSlam(cfg)
    else:
        cfg, _ = config_from_params(KartoConfig, load_yaml_params("slam_karto.yaml", args.karto_param))
        slam = KartoSlam(cfg)
    cpu = time.process_time()
    for k in range(len(truth)):
        slam.process(Scan.from_geometry(geometry, ranges[k], k * DT), odom[k], range_min, max_range)
    result = slam.occupancy_map()
    cpu = time.process_time() - cpu
    stamps, poses = slam.trajectory()
    idx = np.round(stamps / DT).astype(int)
    score = map_precision_recall(result.data == 100, result.info, world.occupied, world.info, 2.0,
                                 observed=result.data >= 0)
    row = dict(world=world_name, tour=tour, slam=slam_name, seed=seed, frames=len(truth),
               nodes=int(slam.updates), rmse=float(rmse(np.hypot(*(poses[:, :2] - truth[idx, :2]).T))),
               odom_rmse=float(rmse(np.hypot(*(odom[idx, :2] - truth[idx, :2]).T))),
               precision=score.precision, recall=score.recall, cpu_per_s=cpu / (len(truth) * DT),
               loops=int(getattr(slam, "loop_closures", 0)))
    if args.plot:
        plot_map(f"{args.plot}_{world_name}_{tour}_{slam_name}_{seed}.png", result,
                 {"SLAM": poses, "truth": truth}, f"{world_name} {tour} {slam_name} seed {seed}")
    return row


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("worlds", nargs="+")
    parser.add_argument("--slam", default="gmapping,karto")
    parser.add_argument("--tour", default="scripted")
    parser.add_argument("--seeds", default="1")
    parser.add_argument("--sensor", choices=("kinect", "lidar"), default="kinect")
    parser.add_argument("-p", "--param", action="append", default=[], help="gmapping NAME=VALUE")
    parser.add_argument("-k", "--karto-param", action="append", default=[], help="slam_karto NAME=VALUE")
    parser.add_argument("--plot", help="PNG prefix")
    parser.add_argument("--json", help="append the rows to this JSON-lines file")
    args = parser.parse_args()
    rows = []
    for world_name in args.worlds:
        for tour in args.tour.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                for slam_name in args.slam.split(","):
                    row = run_one(world_name, tour, slam_name, seed, args)
                    rows.append(row)
                    print("{world} {tour} seed {seed} {slam}: {nodes} nodes, {loops} loops; RMSE {rmse:.3f} m "
                          "(odometry {odom_rmse:.3f}); precision {precision:.2f} recall {recall:.2f}; "
                          "CPU {cpu_per_s:.2f} s per s of drive".format(**row), flush=True)
                    if args.json:
                        with open(args.json, "a") as out:
                            out.write(json.dumps(row) + "\n")
    print("\nslam tour: worst / median  precision, recall, RMSE [m], CPU [s/s]")
    for slam_name in args.slam.split(","):
        for tour in args.tour.split(","):
            sel = [r for r in rows if r["slam"] == slam_name and r["tour"] == tour]
            if not sel:
                continue
            p, r, e, c = (np.array([x[k] for x in sel]) for k in ("precision", "recall", "rmse", "cpu_per_s"))
            print(f"{slam_name} {tour} ({len(sel)} runs): worst {p.min():.2f}, {r.min():.2f}, {e.max():.3f}, "
                  f"{c.max():.2f}; median {np.median(p):.2f}, {np.median(r):.2f}, {np.median(e):.3f}, "
                  f"{np.median(c):.2f}")


if __name__ == "__main__":
    main()
