"""amcl filter throughput: time per filter update and CPU seconds over a replayed bag.

A filter update is what amcl does per accepted scan: motion model, laser model, resampling (KLD,
here pinned to N by min = max particles) and the pose estimate (clustering). The scans are the
rostest's Kinect-like scans (57 deg, 160 beams) in the test room; laser_max_beams picks 30/60.
The replay feeds the committed rostest bag spin_loop.bag (global localisation: a turn on the
spot, then a loop through the room) through the node's per-scan work (scan message -> LaserData
-> Localizer.process_scan) with config/amcl.yaml, once as configured (KLD between 500 and 5000
particles) and once pinned at 5000 particles throughout; the bag is read before timing.
Times are CPU time of this process (best of several runs, bench/timing.py), so other users of a
shared machine inflate them less than wall time would. Ratios: the 33 ms a 30 Hz Kinect scan
stream allows per update, and the project targets (5000 particles x 30 beams in <= 5 ms; less
CPU than the C++ amcl's ~5 CPU-s per 238 s drive at 5000 particles).
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "src", "diffbot_nav_py", "test"))

import amcl_fixtures as F  # noqa: E402
from diffbot_nav_py.amcl.config import AmclConfig  # noqa: E402
from diffbot_nav_py.amcl.filter import ParticleFilter  # noqa: E402
from diffbot_nav_py.amcl.localizer import Localizer  # noqa: E402
from diffbot_nav_py.amcl.sensor import LaserModelParams, MapModel, beam_bearings, prepare_scan  # noqa: E402
from diffbot_nav_py.mapio import load_map  # noqa: E402
from timing import best_cpu_time  # noqa: E402

DATA = os.path.join(HERE, "..", "src", "diffbot_nav_py", "test", "amcl_data")
SCAN_BUDGET = 1.0 / 30.0          # [s] per scan at the Kinect's 30 Hz
TARGET = 5e-3                     # [s] issue 6: 5000 particles x 30 beams per update
UPSTREAM_CPU_PER_S = 5.0 / 238.0  # C++ amcl: ~5 CPU-s over a 238 s drive at 5000 particles


def _update_time(n: int, beams: int, model: str, repeats: int) -> float:
    occupancy = F.room_map()
    mm = MapModel.from_map(occupancy, 2.0)
    pf = ParticleFilter(mm, LaserModelParams(model=model, max_beams=beams), np.random.default_rng(0),
                        min_particles=n, max_particles=n, odom_model="diff-corrected",
                        alphas=(0.05, 0.02, 0.02, 0.02, 0.0))
    pose = (3.0, 2.2, 0.3)
    pf.init_gaussian(pose, np.diag([0.3, 0.3, 0.1]))
    angles = F.kinect_angles()
    r = F.simulate_scan(occupancy, pose, angles, 5.0, np.random.default_rng(1), laser_offset=F.LASER_OFFSET)
    r[r > 4.0] = np.nan
    scan = prepare_scan(r, angles, 0.45, 4.0, laser_pose=(F.LASER_OFFSET[0], 0.0, 0.0))

    def update():
        pf.motion_update((0.1, 0.01, 0.05), 0.3)
        pf.sensor_update(scan)
        pf.resample()
        pf.estimate()
    return best_cpu_time(update, repeats)


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _read_bag(path: str):
    """Scans, odom -> base_link by stamp, the laser pose, ground truth and length of a test bag."""
    import rosbag  # only the replay rows need it
    odom, truth, scans, laser = {}, {}, [], (0.0, 0.0, 0.0)
    with rosbag.Bag(path) as bag:
        duration = bag.get_end_time() - bag.get_start_time()
        for topic, msg, _ in bag.read_messages(topics=["/tf", "/scan", "/base_pose_ground_truth"]):
            if topic == "/tf":
                for t in msg.transforms:
                    tr = t.transform.translation
                    if t.child_frame_id == "base_link":
                        odom[t.header.stamp.to_nsec()] = (tr.x, tr.y, _yaw(t.transform.rotation))
                    else:                       # base_link -> the laser frame
                        laser = (tr.x, tr.y, _yaw(t.transform.rotation))
            elif topic == "/scan":
                scans.append(msg)
            else:
                p = msg.pose.pose
                truth[msg.header.stamp.to_nsec()] = (p.position.x, p.position.y, _yaw(p.orientation))
    return scans, odom, laser, truth, duration


def _replay_bag(bag, repeats: int, **overrides):
    """(best CPU s, final position error [m], mean particle count) of replaying a read bag."""
    scans, odom, laser, truth, _ = bag
    with open(os.path.join(HERE, "..", "src", "diffbot_bringup", "config", "amcl.yaml")) as f:
        params = yaml.safe_load(f)
    params.update(seed=2, **overrides)
    cfg = AmclConfig(**params)
    occupancy = load_map(os.path.join(DATA, "room.yaml"))
    result = {}

    def replay():
        loc = Localizer(cfg)
        loc.set_map(occupancy)
        loc.global_localization()
        counts = []
        for msg in scans:   # the node's per-scan work, tf lookups aside
            bearings = beam_bearings(msg.angle_min, msg.angle_increment, len(msg.ranges))
            scan = prepare_scan(np.asarray(msg.ranges, dtype=float), bearings, msg.range_min,
                                msg.range_max, cfg.laser_min_range, cfg.laser_max_range, laser)
            loc.process_scan(odom[msg.header.stamp.to_nsec()], scan)
            counts.append(loc.filter.count)
        stamp = scans[-1].header.stamp.to_nsec()
        pose = loc.pose_in_map(odom[stamp])
        result["error"] = math.hypot(pose[0] - truth[stamp][0], pose[1] - truth[stamp][1])
        result["particles"] = float(np.mean(counts))
    cpu = best_cpu_time(replay, repeats)
    return cpu, result["error"], result["particles"]


def rows():
    out = []
    for model, repeats in (("likelihood_field", 15), ("beam", 1)):
        for n in (500, 2000, 5000):
            for beams in (30, 60):
                t = _update_time(n, beams, model, repeats)
                if model == "likelihood_field" and n == 5000 and beams == 30:
                    out.append((f"amcl: {model} update, {n} particles x {beams} beams (target)", t * 1e3,
                                "ms/update", TARGET / t, "of the <= 5 ms target (>1 = met)"))
                out.append((f"amcl: {model} update, {n} particles x {beams} beams", t * 1e3,
                            "ms/update", SCAN_BUDGET / t, "of real time at 30 Hz scans"))
    bag = _read_bag(os.path.join(DATA, "spin_loop.bag"))
    length = bag[4]
    for label, repeats, overrides in (("config/amcl.yaml, KLD 500-5000 particles", 3, {}),
                                      ("pinned at 5000 particles", 2,
                                       {"min_particles": 5000, "max_particles": 5000})):
        cpu, error, mean_n = _replay_bag(bag, repeats, **overrides)
        out.append((f"amcl: CPU seconds over a replayed bag (spin_loop.bag, {length:.0f} s, global "
                    f"localisation), {label} (mean {mean_n:.0f}; final error {error:.2f} m)", cpu,
                    "CPU s", UPSTREAM_CPU_PER_S / (cpu / length),
                    "C++ amcl's CPU per drive-second (5 CPU-s / 238 s) / ours"))
    return out


if __name__ == "__main__":
    for row in rows():
        print(row)
