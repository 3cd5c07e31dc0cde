#!/usr/bin/python3
"""Global localisation with amcl at upstream's default parameters, offline (no ROS graph).

    /usr/bin/python3 bench/amcl_defaults_battery.py [--worlds office_loop,lobby,room_corridor]
        [--runs N] [--seeds 1,2] [-p name=value ...] [--variant NAME] [--filter-seed K]
        [--yaml] [--spin RAD] [-v]

Each run records a simulated Kinect drive with diffbot_nav_py.sim.recording (Scenario(sensor=
"kinect"), depthimage_to_laserscan as sim.launch runs it, the scripted operator's waypoint tour at
0.3 m/s from one of the world's start poses; the recording seed is the run's seed) and feeds
every scan, with the odometry at its stamp, to diffbot_nav_py.amcl.localizer.Localizer:
``global_localization`` before the first scan, every parameter at its default (AmclConfig(),
the upstream runtime defaults) except ``seed`` and the -p overrides (``--yaml``: the robot's
config/amcl.yaml first, for comparison). The estimate at each
ground-truth sample is the latest map -> odom correction composed with the odometry there.

Per world: runs converged (final error < 0.3 m and < 0.2 rad), the time from which the error
stayed within those bounds to the end (the convergence time), the final error, the worst final
error. ``--variant`` switches the resampling to upstream's (ParticleFilter.upstream_w_avg,
multinomial_resampling; VARIANTS below): the A/B of docs/amcl.md, "Conformance". ``--filter-seed
K`` runs the filter with seed K + run seed on the same recordings (the recording seed stays).
"""
import argparse
import math
import os
import sys
import time
from typing import Dict, List, Optional

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

from diffbot_base.geometry import compose, matrix_to_yaw, wrap_angle
from diffbot_nav_py.amcl.config import AmclConfig
from diffbot_nav_py.amcl.localizer import Localizer
from diffbot_nav_py.amcl.sensor import beam_bearings, prepare_scan
from diffbot_nav_py.depth_to_scan import DepthToScanConfig
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.sim.recording import Scenario, fixed_joints, frame_in_base, record
from diffbot_nav_py.teleop import OperatorConfig

URDF = os.path.join(ROOT, "src", "diffbot_bringup", "urdf", "diffbot.urdf")
CONFIG = os.path.join(ROOT, "src", "diffbot_bringup", "config")
SPEED = 0.3                    # [m/s] the outside check's driving speed
POS_OK, YAW_OK = 0.3, 0.2      # [m], [rad] converged
# A/B of our two deliberate resampling differences: "" = ours (systematic draws, w_avg the mean
# likelihood); upstream_w_avg (w_avg / N), multinomial (independent draws), upstream_resampling
# (both: pf_update_sensor / pf_update_resample as upstream)
VARIANTS = ("", "upstream_w_avg", "multinomial", "upstream_resampling")

# per world: (start pose, tour) pairs; each tour is a loop or a long leg through the world
WORLDS: Dict[str, List[tuple]] = {
    # corridor loop round the central block (corridor centre line x, y = -0.1 / 16.1, -0.1 / 12.1)
    "office_loop": [
        ((0.0, 0.0, 0.0), [[6.0, 0.1], [10.0, 0.2], [16.0, 0.0], [16.1, 6.0], [16.1, 12.0],
                           [8.0, 12.1], [4.5, 12.1]]),
        ((16.1, 6.0, math.pi / 2), [[16.1, 12.0], [8.0, 12.1], [0.0, 12.1], [-0.1, 6.0],
                                    [-0.1, 0.1], [6.0, 0.1]]),
        ((8.0, 12.1, math.pi), [[0.0, 12.1], [-0.1, 6.0], [0.0, 0.1], [6.0, 0.1], [10.0, 0.2],
                                [16.0, 0.0], [16.1, 4.0]]),
    ],
    "lobby": [
        ((0.0, 0.0, 0.0), [[3.0, -0.5], [6.5, -0.5], [7.0, 1.0], [7.0, 3.5], [3.5, 3.2],
                           [0.5, 3.0], [-1.0, 1.0], [0.0, -1.0]]),
        ((6.5, 3.0, math.pi), [[3.5, 3.2], [0.5, 3.0], [-1.0, 1.0], [0.0, -1.2], [3.0, -0.5],
                               [6.5, -0.5], [9.5, 1.0]]),
    ],
    "room_corridor": [
        ((0.0, 0.0, 0.0), [[2.7, 0.5], [2.5, -0.7], [2.5, -2.0], [2.5, -3.2], [6.5, -3.2],
                           [12.0, -3.3], [13.5, -2.5]]),
        ((10.0, -3.2, math.pi), [[6.5, -3.2], [2.5, -3.1], [2.5, -2.0], [2.5, -0.7], [0.3, 0.4],
                                 [0.0, -0.3]]),
    ],
}


def kinect_scan_config() -> DepthToScanConfig:
    """depthimage_to_laserscan as sim.launch runs it: config yaml + scan_height 10."""
    with open(os.path.join(CONFIG, "depthimage_to_laserscan.yaml")) as f:
        params = yaml.safe_load(f)
    return DepthToScanConfig(**{**params, "scan_height": 10})


def record_drive(world: str, start, tour, seed: int, spin: float = 0.0) -> dict:
    """Scans (with the odometry at their stamps) and ground truth of one simulated drive
    (``spin`` [rad]: first a turn on the spot, as the test bags' global-localisation drives)."""
    scenario = Scenario(f"defaults_{world}_{seed}", os.path.join(ROOT, "maps", world + ".yaml"),
                        URDF, waypoints=tour, start=start, sensor="kinect", scan_rate=5.0, spin=spin,
                        depth_to_scan=kinect_scan_config(),
                        operator=OperatorConfig(waypoints=[[0.0, 0.0]], max_speed=SPEED),
                        max_duration=400.0, seed=seed)
    odom = None
    scans, truth, odoms = [], [], []
    for event in record(scenario):
        if event.topic == "odom":
            d = event.data
            odom = (d["x"], d["y"], d["yaw"])
        elif event.topic == "scan":
            scans.append((event.time, odom, event.data))
        elif event.topic == "ground_truth":
            d = event.data
            truth.append((event.time, (d["x"], d["y"], d["yaw"]), odom))
        elif event.topic == "collision":
            raise RuntimeError(f"{world} start {start}: ran into {event.data} at {event.time:.1f} s")
    frame = scans[0][2]["frame"]
    mount = frame_in_base(fixed_joints(URDF), "base_link", frame)
    laser = (float(mount[0, 3]), float(mount[1, 3]), matrix_to_yaw(mount))
    return dict(scans=scans, truth=truth, laser=laser, rot=mount[:3, :3], world=world)


def localise(drive: dict, seed: int, overrides: Optional[dict] = None, variant: str = "") -> dict:
    """Localizer at defaults over a recorded drive; errors over time and the outcome."""
    cfg = AmclConfig(**{"seed": seed, **(overrides or {})})
    loc = Localizer(cfg)
    loc.set_map(load_map(os.path.join(ROOT, "maps", drive["world"] + ".yaml")))
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r} (known: {', '.join(VARIANTS)})")
    loc.filter.upstream_w_avg = variant in ("upstream_w_avg", "upstream_resampling")
    loc.filter.multinomial_resampling = variant in ("multinomial", "upstream_resampling")
    loc.global_localization()
    errors = []            # (t, position error, yaw error)
    truth, ti = drive["truth"], 0
    cpu = 0.0
    counts = []
    for t, odom, d in drive["scans"]:
        while ti < len(truth) and truth[ti][0] < t:
            ti = _score(loc, truth[ti], errors, ti)
        bearings = beam_bearings(d["angle_min"], d["angle_increment"], len(d["ranges"]), drive["rot"])
        scan = prepare_scan(np.asarray(d["ranges"], dtype=float), bearings, d["range_min"],
                            d["range_max"], cfg.laser_min_range, cfg.laser_max_range, drive["laser"])
        t0 = time.process_time()
        out = loc.process_scan(odom, scan)
        cpu += time.process_time() - t0
        if out.updated:
            counts.append(loc.filter.count)
    while ti < len(truth):
        ti = _score(loc, truth[ti], errors, ti)
    e = np.array(errors)
    ok = (e[:, 1] < POS_OK) & (e[:, 2] < YAW_OK)
    converged = bool(ok[-1])
    since = None
    if converged:
        bad = np.flatnonzero(~ok)
        since = float(e[bad[-1] + 1, 0]) if bad.size else float(e[0, 0])
    return dict(final_pos=float(e[-1, 1]), final_yaw=float(e[-1, 2]), converged=converged,
                since=since, duration=float(e[-1, 0]), cpu=cpu, updates=len(counts),
                mean_particles=float(np.mean(counts)) if counts else 0.0, errors=e)


def _score(loc: Localizer, sample, errors, ti: int) -> int:
    t, true_pose, odom = sample
    if loc.map_odom is not None and odom is not None:
        est = compose(loc.map_odom, odom)
        errors.append((t, math.hypot(est[0] - true_pose[0], est[1] - true_pose[1]),
                       abs(float(wrap_angle(est[2] - true_pose[2])))))
    return ti + 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", default=",".join(WORLDS))
    parser.add_argument("--runs", type=int, default=0,
                        help="starts per world (0: all the world's starts)")
    parser.add_argument("--seeds", default="1,2", help="comma-separated seeds per start")
    parser.add_argument("-p", action="append", default=[], metavar="name=value",
                        help="parameter override (yaml value)")
    parser.add_argument("--variant", default="", choices=VARIANTS)
    parser.add_argument("--filter-seed", type=int, default=0,
                        help="offset of the filter's seed from the recording's")
    parser.add_argument("--yaml", action="store_true",
                        help="start from config/amcl.yaml instead of the defaults (comparison)")
    parser.add_argument("--spin", type=float, default=0.0,
                        help="turn on the spot by this angle [rad] before the tour")
    parser.add_argument("-v", action="store_true", help="print the error every 10 s")
    args = parser.parse_args(argv)
    overrides = {}
    if args.yaml:
        with open(os.path.join(CONFIG, "amcl.yaml")) as f:
            overrides.update(yaml.safe_load(f))
        overrides.pop("seed", None)
    for item in args.p:
        name, _, value = item.partition("=")
        overrides[name] = yaml.safe_load(value)
    seeds = [int(s) for s in args.seeds.split(",") if s]
    given = {k: v for k, v in overrides.items() if any(i.startswith(k + "=") for i in args.p)}
    label = ("config/amcl.yaml" if args.yaml else "defaults") + (f" + {given}" if given else "")
    print(f"amcl defaults battery: parameters {label}, variant "
          f"{args.variant or 'none'}, "
          f"seeds {seeds} (filter +{args.filter_seed}), {SPEED} m/s, spin {args.spin:g} rad, "
          f"converged = final error < "
          f"{POS_OK} m and < {YAW_OK} rad")
    for world in args.worlds.split(","):
        starts = WORLDS[world][:args.runs] if args.runs > 0 else WORLDS[world]
        results = []
        for si, (start, tour) in enumerate(starts):
            for seed in seeds:
                drive = record_drive(world, start, tour, seed, args.spin)
                r = localise(drive, seed + args.filter_seed, overrides, args.variant)
                results.append(r)
                since = f"{r['since']:.0f} s" if r["since"] is not None else "-"
                print(f"  {world} start {si} seed {seed}: {'OK  ' if r['converged'] else 'LOST'} "
                      f"final {r['final_pos']:.2f} m / {r['final_yaw']:.2f} rad, within bounds "
                      f"since {since} of {r['duration']:.0f} s, {r['updates']} updates, mean "
                      f"{r['mean_particles']:.0f} particles, cpu {r['cpu']:.1f} s", flush=True)
                if args.v:
                    e = r["errors"]
                    marks = [f"{e[i, 0]:.0f}:{e[i, 1]:.2f}" for i in range(0, len(e), 100)]
                    print("     ", " ".join(marks))
        ok = [r for r in results if r["converged"]]
        worst = max(results, key=lambda r: r["final_pos"])
        times = [r["since"] for r in ok]
        print(f"{world}: converged {len(ok)}/{len(results)}"
              + (f", converged from {min(times):.0f}-{max(times):.0f} s (median "
                 f"{float(np.median(times)):.0f} s)" if ok else "")
              + f", final error median {float(np.median([r['final_pos'] for r in results])):.2f} m,"
              f" worst {worst['final_pos']:.2f} m / {worst['final_yaw']:.2f} rad", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
