"""``thesis_experiments``: the main job. Runs the thesis's chapter-4 experiments on the
simulated robot, one roslaunch per stage, and writes the report (no rospy here: each stage is a
launch with its own master and clock; ``experiment_stage`` records it).

    rosrun diffbot_nav_py thesis_experiments [--config experiments.yaml] [--report report]
                                             [--maps maps] [--only mapping|navigation]

1. mapping, in each world of the config: the scripted operator drives the tour, slam_gmapping
   builds the map, map_saver saves it as maps/<world>_slam.{pgm,yaml};
2. navigation on the saved map of the navigation world: global localisation by the
   auto_localizer node (``localize``: turns, global search, legs while ambiguous), the goals;
3. the unknown obstacle: a person steps onto the planned path ahead of the robot.
Progress lines ("experiment: ...") are shown while it runs; each stage's full log is kept
beside the report.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import Dict, List, Optional, Tuple

import numpy as np
import yaml

from diffbot_base.geometry import compose, inverse

from ..evaluation import interpolate_poses
from ..mapio import MapLoadError, load_map
from .report import GoalOutcome, MappingRun, NavigationRun, Track, write_report


def workspace_root() -> str:
    here = os.path.dirname(os.path.abspath(__file__))
    # src/diffbot_nav_py/src/diffbot_nav_py/experiments -> repository root
    return os.path.abspath(os.path.join(here, "..", "..", "..", "..", ".."))


def anchor(truth: np.ndarray, track: np.ndarray) -> Tuple[float, float, float]:
    """Pose of a track's frame in the world: the truth at the track's first sample composed with
    the inverse of that sample (odometry and a SLAM map both start where the robot stood)."""
    t0 = track[0, 0]
    start = interpolate_poses(truth[:, 0], truth[:, 1:], np.array([t0]))[0]
    return tuple(compose(start, inverse(track[0, 1:])))


def to_world(frame_in_world, track: np.ndarray) -> np.ndarray:
    out = track.copy()
    out[:, 1:] = compose(frame_in_world, track[:, 1:])
    return out


def rows(result: dict, key: str) -> np.ndarray:
    return np.asarray(result.get(key) or [], dtype=float).reshape(-1, 4)


def read_recording(label: str, out: str) -> Optional[Tuple[dict, np.ndarray, list]]:
    """A stage's recording: (result, ground truth rows, [odometry track in the world]) or None."""
    if not os.path.exists(out):
        print(f"[{label}] no recording: the stage failed (see its log)")
        return None
    result = json.load(open(out))
    truth, odom = rows(result, "truth"), rows(result, "odom")
    if len(truth) < 2:
        print(f"[{label}] no ground truth recorded")
        return None
    estimates = []
    if len(odom):
        o = to_world(anchor(truth, odom), odom)
        estimates.append(Track("odometry", o[:, 0], o[:, 1:]))
    return result, truth, estimates


LOAD_SAMPLES: List[float] = []    # the 1-minute load average, sampled every ~10 s during the stages


def load_summary() -> str:
    """The load during the stages run so far, for a report: 'min-max (median m) on N cores'."""
    if not LOAD_SAMPLES:
        return f"{os.cpu_count()} cores"
    s = sorted(LOAD_SAMPLES)
    return (f"1-minute load average during the stages {s[0]:.1f}-{s[-1]:.1f} (median {s[len(s) // 2]:.1f}) "
            f"on {os.cpu_count()} cores")


def run_stage(name: str, launch: str, args: List[str], log_path: str, timeout: float, env: dict) -> int:
    """roslaunch diffbot_bringup <launch> <args>; experiment lines echoed, everything logged; the
    machine's load average sampled into LOAD_SAMPLES (the report states it beside the CPU figures)."""
    cmd = ["roslaunch", "--screen", "diffbot_bringup", launch] + args
    print(f"\n=== {name} ===\n$ {' '.join(cmd)}\n(full log: {log_path})", flush=True)
    start = time.time()
    sampled = 0.0
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                                stdin=subprocess.DEVNULL)
        try:
            for line in proc.stdout:
                log.write(line)
                if time.time() - sampled >= 10.0:
                    sampled = time.time()
                    LOAD_SAMPLES.append(os.getloadavg()[0])
                if "experiment:" in line or "ERROR" in line or "FATAL" in line or "COLLISION" in line:
                    print(f"[{time.time() - start:6.0f} s] {line.rstrip()}", flush=True)
                if time.time() - start > timeout:
                    print(f"[{name}] timed out after {timeout:.0f} s; stopping", flush=True)
                    proc.terminate()
                    break
        finally:
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    print(f"=== {name}: done in {time.time() - start:.0f} s (exit {proc.returncode}) ===", flush=True)
    return proc.returncode


def write_params(path: str, params: dict) -> str:
    with open(path, "w") as f:
        yaml.safe_dump(params, f)
    return path


def mapping_stage(world: str, cfg: dict, maps_dir: str, work: str, env: dict) -> Optional[MappingRun]:
    out = os.path.join(work, f"mapping_{world}.json")
    map_name = os.path.join(maps_dir, f"{world}_slam")
    operator = write_params(os.path.join(work, f"operator_{world}.yaml"),
                            {"waypoints": cfg["tour"], "exit_when_done": False})
    stage = write_params(os.path.join(work, f"stage_mapping_{world}.yaml"),
                         {"stage": "mapping", "output": out, "map_name": map_name,
                          "tour_timeout": float(cfg.get("tour_timeout", 900.0))})
    run_stage(f"experiment 1: mapping '{world}'", "experiment_mapping.launch",
              [f"world:={world}", f"operator_params:={operator}", f"stage_params:={stage}"],
              os.path.join(work, f"mapping_{world}.log"), float(cfg.get("stage_timeout", 1500.0)), env)
    return load_mapping(world, out, maps_dir)


def load_mapping(world: str, out: str, maps_dir: str) -> Optional[MappingRun]:
    recording = read_recording(f"mapping {world}", out)
    if recording is None:
        return None
    result, truth, estimates = recording
    est = rows(result, "estimate")
    map_in_world = (0.0, 0.0, 0.0)
    if len(est):
        map_in_world = anchor(truth, est)
        e = to_world(map_in_world, est)
        estimates.append(Track("SLAM", e[:, 0], e[:, 1:]))
    saved, notes = None, list(result.get("notes", []))
    try:
        saved = load_map(result.get("map_yaml", ""))
    except MapLoadError as err:
        notes.append(f"the saved map does not load: {err}")
    world_map = load_map(os.path.join(maps_dir, f"{world}.yaml"))
    run = MappingRun(world, world_map, saved, os.path.relpath(result.get("map_yaml", "?"), workspace_root()),
                     Track("ground truth", truth[:, 0], truth[:, 1:]), estimates,
                     float(result.get("duration", truth[-1, 0] - truth[0, 0])), notes)
    run.map_in_world = map_in_world
    run.collisions = int(result.get("collisions", 0))
    run.cpu = result.get("cpu", {})
    if run.collisions:
        notes.append(f"{run.collisions} collision(s) with the world while mapping")
    return run


def navigation_stage(world: str, cfg: dict, map_in_world, maps_dir: str, work: str, env: dict) -> Optional[NavigationRun]:
    out = os.path.join(work, f"navigation_{world}.json")
    nav_map = os.path.join(maps_dir, f"{world}_slam.yaml")
    stage = write_params(os.path.join(work, f"stage_navigation_{world}.yaml"),
                         {"stage": "navigation", "output": out, "map_in_world": [float(v) for v in map_in_world],
                          "goals": cfg.get("goals", []), "obstacle_goal": cfg.get("obstacle_goal", {}),
                          "goal_timeout": float(cfg.get("goal_timeout", 400.0)),
                          "localize_attempts": int(cfg.get("localize_attempts", 2))})
    run_stage(f"experiments 2 and 3: navigation in '{world}'", "experiment_navigation.launch",
              [f"world:={world}", f"map:={nav_map}", f"stage_params:={stage}"],
              os.path.join(work, f"navigation_{world}.log"), float(cfg.get("stage_timeout", 2400.0)), env)
    recording = read_recording(f"navigation {world}", out)
    if recording is None:
        return None
    result, truth, estimates = recording
    est = rows(result, "estimate")
    if len(est):
        # before the robot is localised the estimate is a guess: score AMCL from then on
        converged = result.get("converged_stamp")
        e = to_world(map_in_world, est if converged is None else est[est[:, 0] >= converged])
        estimates.append(Track("AMCL", e[:, 0], e[:, 1:]))
    clouds = []
    for t, particles in result.get("clouds", []):
        p = np.asarray(particles, float).reshape(-1, 3)
        clouds.append((float(t) - truth[0, 0], compose(map_in_world, p) if len(p) else p))
    goals = [GoalOutcome(g["name"], tuple(g["goal"]), g["status"], g["duration"], g["path_length"],
                         g["final_error"], g.get("collisions", 0), g.get("note", "")) for g in result.get("goals", [])]
    obstacle = next((tuple(g["obstacle"]) for g in result.get("goals", []) if "obstacle" in g), None)
    try:
        saved = load_map(nav_map)
    except MapLoadError:
        saved = load_map(os.path.join(maps_dir, f"{world}.yaml"))
    truth_track = Track("ground truth", truth[:, 0], truth[:, 1:])
    run = NavigationRun(world, load_map(os.path.join(maps_dir, f"{world}.yaml")), saved, truth_track,
                        estimates, [(t + truth[0, 0], c) for t, c in clouds], result.get("convergence_time"),
                        goals, obstacle, list(result.get("notes", [])),
                        [str(m) for m in result.get("localize_messages", [])], str(result.get("localize_error", "")))
    run.cpu = result.get("cpu", {})
    return run


def main(argv=None) -> int:
    root = workspace_root()
    parser = argparse.ArgumentParser(prog="thesis_experiments", description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default=os.path.join(root, "src", "diffbot_bringup", "config", "experiments.yaml"))
    parser.add_argument("--report", default=os.path.join(root, "report"))
    parser.add_argument("--maps", default=os.path.join(root, "maps"))
    parser.add_argument("--only", choices=("mapping", "navigation"))
    args = parser.parse_args(argv)
    cfg = yaml.safe_load(open(args.config))
    work = os.path.join(args.report, "runs")
    os.makedirs(work, exist_ok=True)
    env = dict(os.environ)
    env["ROS_MASTER_URI"] = env.get("DIFFBOT_EXPERIMENT_MASTER", "http://localhost:11411")
    t0 = time.time()
    mapping: Dict[str, MappingRun] = {}
    if args.only != "navigation":
        for world, wcfg in cfg["mapping"].items():
            run = mapping_stage(world, wcfg, args.maps, work, env)
            if run is not None:
                mapping[world] = run
    else:
        for world in cfg["mapping"]:
            run = load_mapping(world, os.path.join(work, f"mapping_{world}.json"), args.maps)
            if run is not None:
                mapping[world] = run
    navigation: List[NavigationRun] = []
    if args.only != "mapping":
        for world, wcfg in cfg.get("navigation", {}).items():
            anchor_pose = getattr(mapping.get(world), "map_in_world", (0.0, 0.0, 0.0))
            run = navigation_stage(world, wcfg, anchor_pose, args.maps, work, env)
            if run is not None:
                navigation.append(run)
    cpu = {}
    for label, runs in (("mapping", mapping.values()), ("navigation", navigation)):
        for run in runs:
            for node, (cpu_s, wall_s) in getattr(run, "cpu", {}).items():
                cpu[f"{label} {run.world_name}: {node}"] = (cpu_s, wall_s)
    preamble = (f"Simulated robot, {len(mapping)} mapping run(s) and {len(navigation)} navigation run(s), "
                f"{time.time() - t0:.0f} s of wall time; {load_summary()}. Generated by `thesis_experiments` "
                f"(config `{os.path.relpath(args.config, root)}`); stage logs in `runs/`.")
    path = write_report(args.report, list(mapping.values()), navigation, cpu, preamble=preamble)
    print(f"\nreport written: {path}")
    reached = sum(g.status == "reached" for run in navigation for g in run.goals)
    total = sum(len(run.goals) for run in navigation)
    print(f"mapping runs: {len(mapping)}/{len(cfg['mapping'])}; goals reached: {reached}/{total}")
    ok = len(mapping) == len(cfg["mapping"]) and len(navigation) == len(cfg.get("navigation", {}))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
