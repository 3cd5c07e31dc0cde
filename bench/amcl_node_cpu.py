#!/usr/bin/python3
"""CPU seconds of the amcl *node* (process, all threads) over a bag replayed with ``rosbag play``, against the C++ amcl's on the same bag and settings (by hand, needs ROS).

The filter benchmarks (bench_amcl.py) time the library; this one runs the whole node as a user
does: a roscore on its own port, map_server with the bag's world, the amcl node with the given
parameters, and ``rosbag play -r RATE --clock BAG`` (sim time; before the bag /clock is held
just before its first message until amcl has its map, since map_server waits for a clock). The
figure is the amcl process's utime + stime (/proc/PID/stat) from its start to the end of the
bag (plus a short settling time), start-up (imports, map) included; best (min) of --runs runs,
each with a fresh node. The amcl_pose messages are recorded and compared with the bag's
/base_pose_ground_truth.

    source scripts/env.sh
    /usr/bin/python3 bench/amcl_node_cpu.py tests/bags/amcl_lobby_kinect.bag --map maps/lobby.yaml
        [--runs 3] [--rate 5] [--port 11343] [--particles 5000] [-p name=value ...]
        [--tree DIR ...] [--floor] [--record] [--poses FILE.npz]
        [--wrap 'py-spy record --gil -r 200 -f raw -o prof.txt --']
    /usr/bin/python3 bench/amcl_node_cpu.py --make-drive-bag FILE
        # the synthetic stand-in for the 238 s real drive: 720-beam 360 deg laser at 7 Hz,
        # odom -> base_link on /tf at 90 Hz, in the lobby (simulator + /tf rewritten)

``--tree DIR`` also runs the node of another checkout (``git worktree add DIR COMMIT``: the
before of a before/after), ``--floor`` a rospy node with amcl's subscriptions (/clock, /tf,
/tf_static, scan) that does nothing with them: what rospy alone costs over the replay. The
trees' runs alternate. ``--record`` stores one row per tree under ``amcl_node_cpu`` in
bench/results.json with bench/run.py's provenance, beside the outside check's C++ figure of
the same bag and settings (CXX below), which this machine cannot measure.

Default parameters are the outside check's: upstream defaults except min_particles =
max_particles (--particles), laser_max_beams 30, laser_model_type likelihood_field (and our
``seed``, so that runs draw the same random numbers; the message timing still varies between
runs). --wrap runs the node under a command (a profiler); the CPU is then that of the wrapped
process tree's python child.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from node_proc import Graph, cpu_seconds, python_child  # bench/ is first on the path: the running script's own directory

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
NODES = os.path.join(ROOT, "src", "diffbot_nav_py", "nodes")
SETTLE = 1.5           # [wall s] after rosbag play ends, for the last scan to be processed

# C++ amcl (ros-planning/navigation, noetic) over the same replay (rosbag play -r 5 --clock,
# 5000 particles pinned, 30 beams, likelihood field, other parameters at their defaults):
# figures of an outside check on the same machine class, which this machine cannot measure
# (no C++ amcl package here). bag -> (CPU s, what it is)
CXX = {
    "amcl_lobby_kinect.bag": (2.11, "same bag and settings (maps/lobby.yaml)"),
    "amcl_test_room_kinect.bag": (2.12, "same bag and settings (maps/test_room.yaml)"),
    "real_drive_720": (4.08, "a real 238 s drive (720-beam 360 deg laser at 7 Hz, tf at 90 Hz), "
                       "not in the repository"),
}
CXX_LABEL = "C++ amcl, outside check on the same machine class, 5000 particles x 30 beams"

# the floor: a rospy node with amcl's subscriptions (/clock, /tf, /tf_static, scan) that does
# nothing with them; what rospy alone costs over a replay
FLOOR_NODE = """
import rospy, tf2_ros
from rospy.numpy_msg import numpy_msg
from sensor_msgs.msg import LaserScan
from diffbot_base.ros.tf import OthersTransformListener
rospy.init_node("amcl")
buffer = tf2_ros.Buffer(rospy.Duration(30.0))
listener = OthersTransformListener(buffer)
rospy.Subscriber("scan", numpy_msg(LaserScan), lambda msg: None, queue_size=1, buff_size=1 << 22)
print("floor: received a map (none needed)", flush=True)
rospy.spin()
"""


def outside_check_params(particles: int = 5000) -> dict:
    """The issue's measurement settings: upstream defaults but for these."""
    return {"min_particles": particles, "max_particles": particles, "laser_max_beams": 30,
            "laser_model_type": "likelihood_field", "seed": 1}


# ---------------------------------------------------------------------------- one run
def read_truth(bag_path: str):
    import rosbag
    from diffbot_base.conversions import quaternion_to_yaw
    rows = []
    with rosbag.Bag(bag_path) as bag:
        start, end = bag.get_start_time(), bag.get_end_time()
        for _, msg, _ in bag.read_messages(topics=["/base_pose_ground_truth"]):
            p = msg.pose.pose
            rows.append((msg.header.stamp.to_sec(), p.position.x, p.position.y,
                         quaternion_to_yaw(p.orientation)))
    return np.array(rows), start, end


def pose_errors(poses: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(t, position error, |yaw error|) of each amcl_pose against the truth interpolated at its stamp."""
    from diffbot_base.geometry import wrap_angle
    out = []
    for t, x, y, a in poses[:, :4]:
        if truth.size == 0 or t < truth[0, 0] or t > truth[-1, 0]:
            continue
        tx, ty = np.interp(t, truth[:, 0], truth[:, 1]), np.interp(t, truth[:, 0], truth[:, 2])
        ta = np.interp(t, truth[:, 0], np.unwrap(truth[:, 3]))
        out.append((t, math.hypot(x - tx, y - ty), abs(float(wrap_angle(a - ta)))))
    return np.array(out).reshape(-1, 3)


class Listener:
    """This script's own rospy node: the pre-bag /clock and the amcl_pose recording."""

    def __init__(self) -> None:
        import rospy
        from geometry_msgs.msg import PoseWithCovarianceStamped
        from rosgraph_msgs.msg import Clock
        self.rospy, self.Clock = rospy, Clock
        rospy.init_node("amcl_node_cpu", anonymous=True, disable_signals=True)
        self.clock = rospy.Publisher("/clock", Clock, queue_size=10)
        self.lock = threading.Lock()
        self.poses = []
        rospy.Subscriber("amcl_pose", PoseWithCovarianceStamped, self.on_pose, queue_size=1000)

    def on_pose(self, msg) -> None:
        from diffbot_base.conversions import quaternion_to_yaw
        p = msg.pose.pose
        with self.lock:
            self.poses.append((msg.header.stamp.to_sec(), p.position.x, p.position.y,
                               quaternion_to_yaw(p.orientation), msg.pose.covariance[0]))

    def take_poses(self) -> np.ndarray:
        with self.lock:
            out, self.poses = self.poses, []
        return np.array(out).reshape(-1, 5)

    def publish_clock(self, t: float) -> None:
        self.clock.publish(self.Clock(clock=self.rospy.Time.from_sec(t)))


def log_has(path: str, text: str) -> bool:
    try:
        with open(path, errors="replace") as f:
            return text in f.read()
    except OSError:
        return False


def tree_env(env: dict, tree) -> tuple:
    """(nodes directory, environment) to run the amcl node from checkout ``tree`` (None: this one):
    its packages' sources ahead of this workspace's on PYTHONPATH."""
    if not tree or tree == "floor":
        return NODES, env
    tree = os.path.abspath(tree)
    paths = [os.path.join(tree, "src", pkg, "src") for pkg in ("diffbot_nav_py", "diffbot_base")]
    env = dict(env, PYTHONPATH=os.pathsep.join(paths + [env.get("PYTHONPATH", "")]))
    return os.path.join(tree, "src", "diffbot_nav_py", "nodes"), env


def run_once(graph: Graph, listener: Listener, bag: str, world: str, params: dict, rate: float,
             bag_start: float, wrap=None, tag: str = "run", play_args=(), tree=None) -> dict:
    """Start map_server and amcl, play the bag, return the amcl process's CPU and its poses."""
    m = graph.master
    for name in (m.getParamNames() or []):
        if name.startswith("/amcl/"):
            m.deleteParam(name)
    m.setParam("/use_sim_time", True)
    for k, v in params.items():
        m.setParam(f"/amcl/{k}", v)
    map_server = graph.start(f"{tag}_map_server", [sys.executable, os.path.join(NODES, "map_server"),
                                                   os.path.abspath(world)])
    nodes, env = tree_env(dict(graph.env, PYTHONUNBUFFERED="1"), tree)
    argv = [sys.executable, os.path.join(nodes, "amcl"), "__name:=amcl"]
    if tree == "floor":
        argv = [sys.executable, "-c", FLOOR_NODE, "__name:=amcl"]
    amcl = graph.start(f"{tag}_amcl", (shlex.split(wrap) if wrap else []) + argv, env=env)
    t0 = time.time()
    pid = amcl.pid
    # hold the clock just before the bag until amcl says it has the map
    while not log_has(amcl.log_path, "received a"):
        if time.time() - t0 > 60.0 or amcl.poll() is not None:
            raise RuntimeError(f"amcl did not get its map (log: {amcl.log_path})")
        listener.publish_clock(bag_start - 1.0 + min(0.9, 0.01 * (time.time() - t0)))
        time.sleep(0.05)
    if wrap:
        pid = python_child(amcl.pid, "amcl")
    time.sleep(0.5)
    listener.take_poses()
    cpu_start = cpu_seconds(pid)
    play = subprocess.run(["rosbag", "play", "-q", "--clock", "-r", str(rate), bag, *play_args], env=graph.env,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if play.returncode != 0:
        raise RuntimeError(f"rosbag play failed: {play.stderr[-500:]}")
    time.sleep(SETTLE)
    cpu = cpu_seconds(pid)
    poses = listener.take_poses()
    graph.stop(amcl, timeout=30.0)
    graph.stop(map_server)
    return {"cpu": cpu, "cpu_replay": cpu - cpu_start, "cpu_startup": cpu_start, "poses": poses,
            "log": amcl.log_path}


def summarise(results: list, load, length: float) -> dict:
    """Best (least CPU) of a tree's runs, with every run's CPU and amcl_pose error."""
    best = min(results, key=lambda r: r["cpu"])
    err = best["errors"]

    def median(e):
        return float(np.median(e[:, 1])) if len(e) else float("nan")
    return {"cpu": best["cpu"], "cpu_replay": best["cpu_replay"], "cpu_startup": best["cpu_startup"],
            "runs": [r["cpu"] for r in results], "poses": best["poses"], "errors": err,
            "all_poses": [r["poses"] for r in results],
            "median_errors": [median(r["errors"]) for r in results],
            "final_errors": [float(r["errors"][-1, 1]) if len(r["errors"]) else float("nan")
                             for r in results],
            "final_error": float(err[-1, 1]) if len(err) else float("nan"),
            "final_yaw_error": float(err[-1, 2]) if len(err) else float("nan"),
            "median_error": median(err), "load": load, "length": length}


def measure_many(bag: str, world: str, params: dict, trees, runs: int = 3, rate: float = 5.0,
                 port: int = 11343, wrap=None, verbose: bool = True, play_args=(), keep_logs=None) -> list:
    """For each of ``trees`` (None: this checkout; a path: another checkout; "floor": the rospy
    floor node), the best of ``runs`` runs (summarise); the trees' runs alternate, so that a
    changing load on a shared machine biases none of them."""
    truth, start, end = read_truth(bag)
    load = os.getloadavg()
    results = {i: [] for i in range(len(trees))}
    with tempfile.TemporaryDirectory(prefix="amcl_node_cpu_") as tmp:
        log_dir = keep_logs or tmp
        os.makedirs(log_dir, exist_ok=True)
        graph = Graph(port, log_dir, caller="/amcl_node_cpu")
        try:
            os.environ["ROS_MASTER_URI"] = graph.uri
            graph.master.setParam("/use_sim_time", True)
            listener = Listener()
            for i in range(runs):
                for k, tree in enumerate(trees):
                    r = run_once(graph, listener, bag, world, params, rate, start, wrap,
                                 tag=f"run{i}_{k}", play_args=play_args, tree=tree)
                    r["errors"] = pose_errors(r["poses"], truth)
                    results[k].append(r)
                    if verbose:
                        err = r["errors"]
                        print(f"  run {i + 1} ({tree or 'this checkout'}): {r['cpu']:.2f} CPU-s "
                              f"({r['cpu_startup']:.2f} start-up + {r['cpu_replay']:.2f} replay), "
                              f"{len(r['poses'])} amcl_pose, final error "
                              f"{err[-1, 1] if len(err) else float('nan'):.2f} m", flush=True)
        finally:
            graph.close()
    return [summarise(results[k], load, end - start) for k in range(len(trees))]


def measure(bag: str, world: str, params: dict, runs: int = 3, rate: float = 5.0,
            port: int = 11343, wrap=None, verbose: bool = True, play_args=(), keep_logs=None,
            tree=None) -> dict:
    """Best of ``runs`` of one tree: dict(cpu, cpu_replay, cpu_startup, runs=[cpu...],
    final_error, errors, poses of the best run, load average at the start, bag length)."""
    return measure_many(bag, world, params, [tree], runs, rate, port, wrap, verbose, play_args,
                        keep_logs)[0]


def trajectory_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Largest position difference [m] between two amcl_pose tracks (b interpolated at a's
    stamps, within b's span)."""
    if len(a) < 2 or len(b) < 2:
        return float("nan")
    keep = (a[:, 0] >= b[0, 0]) & (a[:, 0] <= b[-1, 0])
    bx, by = (np.interp(a[keep, 0], b[:, 0], b[:, k]) for k in (1, 2))
    return float(np.max(np.hypot(a[keep, 1] - bx, a[keep, 2] - by))) if keep.any() else float("nan")


def spread(tracks, others=None) -> float:
    """Largest trajectory_difference between two of ``tracks`` (or between one of ``tracks`` and
    one of ``others``)."""
    pairs = ([(a, b) for i, a in enumerate(tracks) for b in tracks[i + 1:]] if others is None
             else [(a, b) for a in tracks for b in others])
    values = [trajectory_difference(a, b) for a, b in pairs]
    return max((v for v in values if v == v), default=float("nan"))


def tree_label(tree) -> str:
    if tree == "floor":
        return "rospy floor (a node with amcl's subscriptions that does nothing with them)"
    where = tree or ROOT
    try:
        commit = subprocess.run(["git", "-C", where, "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", where, "status", "--porcelain", "--untracked-files=no", "--",
                                "src"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return tree or "this checkout"
    return f"commit {commit}{' + uncommitted changes' if dirty else ''}"


def record(bag: str, params: dict, rate: float, trees, results) -> None:
    """Rows in bench/results.json under amcl_node_cpu (bench/run.py's provenance): per tree its
    CPU over the bag, the ratio against the C++ figure of the same bag and settings (0.5x
    target; 5000 particles) or else against the before's (the first --tree); and the
    C++ reference row. Earlier rows of the same bag, settings and tree label are replaced."""
    sys.path.insert(0, HERE)
    import run as bench_run
    results_file = bench_run.load_results(bench_run.RESULTS)
    entry = results_file["modules"].setdefault("amcl_node_cpu", {"rows": []})
    entry.update(bench_run.provenance())
    # the load when this bag's runs began (provenance() reads it now, at their end), kept per
    # bag and setting since the rows of several recordings share one entry
    load = ", ".join(f"{x:.1f}" for x in results[0]["load"])
    entry["load"] = f"load average {load} (1, 5, 15 min) at the start of the last recording"
    loads = entry.setdefault("loads", {})
    entry["note"] = (f"bench/amcl_node_cpu.py: the amcl process's utime+stime from its start to the "
                     f"end of a rosbag play -r {rate:g} --clock (start-up included), best of the runs "
                     "(the trees' runs alternate). Rows labelled '" + CXX_LABEL + "' are not measured "
                     "here. Ratios at 5000 particles: half the C++ figure of the same bag and "
                     "settings over ours (the <= 0.5x target, > 1 = met); at other counts and on bags "
                     "without a C++ figure: the before's (the other checkout's) figure over this "
                     "one's (>= 1: no slower).")
    name = os.path.basename(bag)
    n = params.get("max_particles")
    setting = (f"{n} particles x {params.get('laser_max_beams')} beams, {params.get('laser_model_type')}, "
               f"rosbag play -r {rate:g}")
    loads[f"{name} ({setting})"] = f"{load} at {entry['recorded']}, commit {entry['commit']}"
    entry["note"] += " Load average (1, 5, 15 min) at the start of each recording: " + "; ".join(
        f"{k}: {v}" for k, v in sorted(loads.items())) + "."
    cxx = CXX.get(name) if n == 5000 else None
    # the before of a before/after: the first other checkout (--tree), else the first tree
    before = next((t for t in trees if t not in (None, "floor")), trees[0])
    rows = entry["rows"]
    for tree, r in zip(trees, results):
        tag = f"{name} ({setting}); {tree_label(tree)}"
        rows = [row for row in rows if not row[0].endswith(tag)]
        errors = "" if tree == "floor" else (f", amcl_pose error median {r['median_error']:.2f} m, final "
                                             f"{r['final_error']:.2f} m,")
        if cxx:
            ratio, meaning = 0.5 * cxx[0] / r["cpu"], "of the <= 0.5x C++ target (>1 = met)"
        elif tree == "floor" and None in trees:
            ratio = r["cpu"] / results[trees.index(None)]["cpu"]
            meaning = f"of {tree_label(None)}'s CPU (what rospy alone costs)"
        elif tree == before:
            ratio, meaning = 1.0, "reference (the before)"
        else:
            ratio = results[trees.index(before)]["cpu"] / r["cpu"]
            meaning = f"{tree_label(before)} / this (>= 1: no slower than before)"
        runs = ", ".join(f"{c:.2f}" for c in r["runs"])
        rows.append([f"amcl node: CPU (best of {runs}; start-up {r['cpu_startup']:.2f}){errors} over {tag}",
                     round(r["cpu"], 2), "CPU s", round(ratio, 2), meaning])
    if cxx and not any(row[0].startswith(CXX_LABEL) and cxx[1] in row[0] for row in rows):
        rows.append([f"{CXX_LABEL}: CPU over {name}, {cxx[1]}", cxx[0], "CPU s", 1.0, "reference"])
    entry["rows"] = rows
    with open(bench_run.RESULTS, "w") as f:
        json.dump(results_file, f, indent=1, ensure_ascii=False)
        f.write("\n")
    print(f"recorded in {bench_run.RESULTS}")


# ---------------------------------------------------------------------------- synthetic drive
# the lobby tour of tests/bags/amcl_lobby_kinect.bag, then the same way back
_LOBBY_TOUR = [[3.0, -0.5], [6.5, -0.5], [7.0, 1.0], [7.0, 3.5], [3.5, 3.2], [0.5, 3.0]]
DRIVE_TOUR = _LOBBY_TOUR + _LOBBY_TOUR[-2::-1] + [[0.0, 0.0]]


def make_drive_bag(path: str, duration: float = 238.0, beams: int = 720, scan_rate: float = 7.0,
                   tf_rate: float = 90.0) -> dict:
    """The stand-in for the issue's real drive, from the simulator (tests/record_bags.py's
    recorder): the lobby, the 360 deg lidar with ``beams`` beams at ``scan_rate``, ``duration``
    seconds; then odom -> base_link on /tf resampled at ``tf_rate`` (linear interpolation of the
    10 Hz odometry, one TransformStamped per message, as base_controller sends them)."""
    sys.path.insert(0, os.path.join(ROOT, "tests"))
    import rosbag
    import rospy
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage
    import record_bags as R
    from diffbot_base.conversions import yaw_to_quaternion
    from diffbot_nav_py.sim.recording import Scenario
    from diffbot_nav_py.sim.render import LidarConfig
    scenario = Scenario("amcl_drive_lidar", R.world("lobby"), R.URDF, sensor="lidar",
                        scan_rate=scan_rate, update_rate=10.0 * scan_rate * 2.0,
                        lidar=LidarConfig(beams=beams), waypoints=DRIVE_TOUR,
                        operator=R.OPERATOR, max_duration=duration, lead_out=duration, seed=81)
    tmp = path + ".sim.bag"
    counts, last = R.write_bag(scenario, tmp)
    odom = []
    out = []     # (time, topic, msg, connection header): written in time order at the end
    with rosbag.Bag(tmp) as src:
        for topic, msg, t, header in src.read_messages(return_connection_header=True):
            if topic == "/tf":
                tr = msg.transforms[0]
                q = tr.transform.rotation
                odom.append((tr.header.stamp.to_sec(), tr.transform.translation.x,
                             tr.transform.translation.y, 2.0 * math.atan2(q.z, q.w)))
                continue
            out.append((t, topic, msg, header if topic == "/tf_static" else None))
    o = np.array(odom)
    o[:, 3] = np.unwrap(o[:, 3])
    n_tf = 0
    for ts in np.arange(o[0, 0], o[-1, 0], 1.0 / tf_rate):
        ts = round(float(ts), 6)
        x, y, a = (float(np.interp(ts, o[:, 0], o[:, k])) for k in (1, 2, 3))
        tr = TransformStamped()
        tr.header.stamp = rospy.Time.from_sec(ts)
        tr.header.frame_id, tr.child_frame_id = "odom", "base_link"
        tr.transform.translation.x, tr.transform.translation.y = x, y
        tr.transform.rotation = yaw_to_quaternion(a)
        out.append((tr.header.stamp, "/tf", TFMessage([tr]), None))
        n_tf += 1
    # in time order and uncompressed: rosbag play reads a bag by time, and with the 90 Hz tf
    # in chunks of their own it would decompress a chunk for nearly every message
    out.sort(key=lambda m: m[0])
    with rosbag.Bag(path, "w") as dst:
        for t, topic, msg, header in out:
            dst.write(topic, msg, t, connection_header=header)
    os.remove(tmp)
    counts["tf"] = n_tf
    return {"duration": last, "counts": counts}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bag", nargs="?")
    ap.add_argument("--map")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--rate", type=float, default=5.0)
    ap.add_argument("--port", type=int, default=11343)
    ap.add_argument("--particles", type=int, default=5000)
    ap.add_argument("-p", action="append", default=[], help="name=value: an amcl parameter")
    ap.add_argument("--poses", help="save every run's amcl_pose rows (t, x, y, yaw, cov_xx) in this "
                                    ".npz (arrays tree<k>_run<i>, trees in the order run)")
    ap.add_argument("--wrap", help="run the node under this command (e.g. a profiler)")
    ap.add_argument("--play-args", default="", help="more rosbag play arguments (e.g. '--topics /tf')")
    ap.add_argument("--logs", help="keep the nodes' logs in this directory")
    ap.add_argument("--tree", action="append", default=[],
                    help="also run the amcl node of another checkout (e.g. a git worktree of an "
                         "earlier commit; repeatable), alternating with this one's runs")
    ap.add_argument("--floor", action="store_true",
                    help="also run the rospy floor: a node with amcl's subscriptions doing nothing")
    ap.add_argument("--only-trees", action="store_true", help="not this checkout's node")
    ap.add_argument("--record", action="store_true",
                    help="store the rows in bench/results.json (module amcl_node_cpu)")
    ap.add_argument("--make-drive-bag", metavar="FILE")
    args = ap.parse_args()
    if args.make_drive_bag:
        print(make_drive_bag(args.make_drive_bag))
        return
    if not args.bag or not args.map:
        ap.error("a bag and --map are needed")
    import yaml
    params = outside_check_params(args.particles)
    for item in args.p:
        k, v = item.split("=", 1)
        params[k] = yaml.safe_load(v)
    trees = ([] if args.only_trees else [None]) + args.tree + (["floor"] if args.floor else [])
    results = measure_many(args.bag, args.map, params, trees, args.runs, args.rate, args.port, args.wrap,
                           play_args=shlex.split(args.play_args), keep_logs=args.logs)
    for k, (tree, r) in enumerate(zip(trees, results)):
        print(f"{os.path.basename(args.bag)} at {args.rate:g}x ({r['length']:.0f} s), {params}, "
              f"{tree_label(tree)}: best {r['cpu']:.2f} CPU-s of {', '.join(f'{c:.2f}' for c in r['runs'])} "
              f"(start-up {r['cpu_startup']:.2f}, replay {r['cpu_replay']:.2f}); amcl_pose error median "
              f"{r['median_error']:.2f} m (runs: {', '.join(f'{e:.2f}' for e in r['median_errors'])}), "
              f"final {r['final_error']:.2f} m / {r['final_yaw_error']:.2f} rad; load average "
              f"{', '.join(f'{x:.1f}' for x in r['load'])} at the start")
        if tree != "floor":
            print(f"  largest position difference between this tree's runs' amcl_pose tracks: "
                  f"{spread(r['all_poses']):.3f} m", end="")
            if k and trees[0] != "floor":
                print(f"; between its runs and the first tree's: "
                      f"{spread(r['all_poses'], results[0]['all_poses']):.3f} m", end="")
            print()
    if args.poses:
        np.savez(args.poses, **{f"tree{k}_run{i}": p for k, r in enumerate(results)
                                for i, p in enumerate(r["all_poses"])})
    if args.record:
        record(args.bag, params, args.rate, trees, results)


if __name__ == "__main__":
    main()
