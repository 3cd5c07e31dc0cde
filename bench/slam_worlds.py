#!/usr/bin/python3
"""SLAM on a simulated tour of a world in maps/ (not a bench_* module: run it by hand).

    /usr/bin/python3 bench/slam_worlds.py lobby [--sensor kinect|lidar] [--prior 1.0] [--gate 3]
                                          [--linear 1.0 --angular 0.5] [--plot out.png]

Ray-cast scans (Kinect: 57°, 160 beams, 4 m; lidar: 360°, 360 beams, 8 m) along the tour of
config/experiments.yaml (turning in place at the waypoints), odometry with 2 % noise per step
and 0.01 rad/m drift; prints the SLAM and odometry position RMSE and the map's occupied
precision/recall within 2 cells (docs/slam.md, "Kinect").
"""
import argparse
import os

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))

from diffbot_base.geometry import wrap_angle
from diffbot_nav_py.evaluation import map_precision_recall, rmse
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.slam import GmappingConfig, GridSlam, Scan, laser_geometry
from diffbot_nav_py.slam.offline import plot_map
from diffbot_nav_py.slam.synthetic import World, noisy_odometry, simulate_scans


def tour_poses(waypoints, step=0.03, turn_step=0.05):
    poses, yaw = [], 0.0
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        seg = b - a
        new_yaw = np.arctan2(seg[1], seg[0])
        turn = wrap_angle(new_yaw - yaw)
        n_turn = int(np.ceil(abs(turn) / turn_step))
        poses += [[a[0], a[1], yaw + turn * k / n_turn] for k in range(1, n_turn)]
        yaw = new_yaw
        n = max(int(np.hypot(*seg) / step), 1)
        poses += [[*(a + seg * k / n), yaw] for k in range(n)]
    poses = np.array(poses)
    poses[:, 2] = wrap_angle(poses[:, 2])
    return poses


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("world")
    parser.add_argument("--sensor", choices=("kinect", "lidar"), default="kinect")
    parser.add_argument("--prior", type=float, default=1.0)
    parser.add_argument("--gate", type=float, default=3.0)
    parser.add_argument("--linear", type=float, default=1.0)
    parser.add_argument("--angular", type=float, default=0.5)
    parser.add_argument("--plot")
    args = parser.parse_args()
    grid = load_map(os.path.join(HERE, "..", "maps", args.world + ".yaml"))
    world = World(grid.data == 100, grid.info)
    with open(os.path.join(HERE, "..", "src", "diffbot_bringup", "config", "experiments.yaml")) as f:
        tour = yaml.safe_load(f)["mapping"][args.world]["tour"]
    truth = tour_poses(np.array([[0.0, 0.0]] + tour))
    rng = np.random.default_rng(1)
    odom = noisy_odometry(truth, 0.02, 0.02, rng, drift=0.01)
    fov, beams, max_range = (np.radians(57), 160, 4.0) if args.sensor == "kinect" else (2 * np.pi, 360, 8.0)
    geometry = laser_geometry((0.08, -0.02, 0.43), (0, 0, 0, 1), -fov / 2, fov / (beams - 1), beams)
    ranges = simulate_scans(world, truth, geometry.angles, max_range, (geometry.x, geometry.y), 0.01, rng)
    cfg = GmappingConfig(seed=3, priorWeight=args.prior, priorGate=args.gate, linearUpdate=args.linear,
                         angularUpdate=args.angular, xmin=-10, ymin=-10, xmax=20, ymax=10)
    slam = GridSlam(cfg)
    for k in range(len(truth)):
        slam.process(Scan.from_geometry(geometry, ranges[k], k * 0.1), odom[k], 0.45, max_range)
    stamps, poses = slam.trajectory()
    idx = np.round(stamps / 0.1).astype(int)
    result = slam.occupancy_map()
    score = map_precision_recall(result.data == 100, result.info, world.occupied, world.info, 2.0,
                                 observed=result.data >= 0)
    print(f"{args.world} {args.sensor}: {slam.updates} updates; SLAM RMSE "
          f"{rmse(np.hypot(*(poses[:, :2] - truth[idx, :2]).T)):.3f} m, odometry "
          f"{rmse(np.hypot(*(odom[idx, :2] - truth[idx, :2]).T)):.3f} m; map precision "
          f"{score.precision:.2f} recall {score.recall:.2f}")
    if args.plot:
        plot_map(args.plot, result, {"SLAM": poses, "truth": truth})


if __name__ == "__main__":
    main()
