#!/usr/bin/python3
"""slam_gmapping as a node over a bag played at 1x: its CPU seconds and peak RSS (by hand, needs ROS).

    source scripts/env.sh
    /usr/bin/python3 bench/slam_node_cpu.py [BAG] [--runs 2] [--port 11344] [-p name=value ...]
                     [--record LABEL]
    /usr/bin/python3 bench/slam_node_cpu.py --resample 640 IN.bag OUT.bag

Each run starts the node (``nodes/slam_gmapping``, every gmapping parameter at its upstream
default unless ``-p`` sets it; ``seed`` 1 so that runs repeat) on its own roscore (``--port``,
``/use_sim_time`` true), waits until it has subscribed ``scan``, plays the bag with
``rosbag play --clock -d 1`` at 1x as the SLAM bag tests do, waits until the node has gone idle
(the bag's clock has stopped, so do its timers) and reads its CPU time (utime + stime of
``/proc/<pid>/stat``, start-up included) and peak RSS (``VmHWM`` of ``/proc/<pid>/status``).
The figure is the best (least CPU) of ``--runs`` runs; the RSS is that run's.

``--record LABEL`` stores the rows under ``slam_node_cpu`` in bench/results.json with the
provenance of bench/run.py (earlier rows of other bags are kept; a row of the same bag and
label is replaced), beside the C++ gmapping figures of the outside check, which this machine
cannot measure (no C++ gmapping package in Debian).

``--resample N`` writes a copy of a bag whose ``/scan`` messages have N beams over the same
field of view (each range linearly interpolated between its two nearest original beams, NaN or
inf where either is): a Kinect-like 640-beam scan from the lobby bag's 160-beam one.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

from node_proc import Graph, cpu_seconds, peak_rss  # bench/ is first on the path: the running script's own directory

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
NODE = os.path.join(ROOT, "src", "diffbot_nav_py", "nodes", "slam_gmapping")
LOBBY = os.path.join(ROOT, "tests", "bags", "amcl_lobby_kinect.bag")
START_LOAD = ""        # the load average when main() started (for the recorded provenance)

# C++ gmapping (slam_gmapping of ros-perception, 30 particles, upstream defaults), figures of an
# outside check on the same machine class: bag -> (CPU s, peak RSS MiB, note)
CXX = {
    "amcl_lobby_kinect.bag": (12.77, 350.0, "same bag and settings, played at 1x"),
    "turtlebot_kinect_640": (7.62, 331.0, "a real TurtleBot Kinect bag (27.5 s, 640 beams), not in "
                             "the repository"),
}
CXX_LABEL = "C++ gmapping, outside check on the same machine class, same bag and settings"


def subscribed(master, topic: str, node: str) -> bool:
    _, subs, _ = master.getSystemState()
    return any(t == topic and node in nodes for t, nodes in subs)


def run_once(bag: str, graph: Graph, params: dict, log) -> dict:
    args = [sys.executable, NODE, "__name:=slam_gmapping"] + [f"_{k}:={v}" for k, v in params.items()]
    node = graph.start("slam_gmapping", args)
    try:
        deadline = time.time() + 60.0
        while not subscribed(graph.master, "/scan", "/slam_gmapping"):
            if node.poll() is not None or time.time() > deadline:
                raise RuntimeError("slam_gmapping did not start (see the log)")
            time.sleep(0.2)
        time.sleep(0.5)
        startup = cpu_seconds(node.pid)
        t0 = time.time()
        subprocess.run(["rosbag", "play", "--clock", "-q", "-d", "1", bag], env=graph.env, check=True,
                       stdout=log, stderr=subprocess.STDOUT)
        played = time.time() - t0
        # the clock has stopped: wait until the node has worked off its queue
        last, quiet = cpu_seconds(node.pid), 0
        for _ in range(240):
            time.sleep(0.5)
            now = cpu_seconds(node.pid)
            quiet = quiet + 1 if now - last < 0.02 else 0
            last = now
            if quiet >= 4:
                break
        result = dict(cpu=cpu_seconds(node.pid), startup=startup, rss=peak_rss(node.pid), wall=played)
    finally:
        graph.stop(node, timeout=15.0)
    return result


def measure(bag: str, runs: int, port: int, params: dict) -> list:
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}",
               ROS_HOME=os.environ.get("ROS_HOME", os.path.join(ROOT, "build", "ros_home")))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    log = open(os.path.join(env["ROS_HOME"], "slam_node_cpu.log"), "ab") \
        if os.path.isdir(env["ROS_HOME"]) else subprocess.DEVNULL
    graph = Graph(port, env=env, log=log, caller="/bench")
    results = []
    try:
        graph.master.setParam("/use_sim_time", True)
        for k in range(runs):
            r = run_once(bag, graph, params, log)
            r["load"] = os.getloadavg()[0]
            print(f"run {k + 1}: {r['cpu']:.2f} CPU s (start-up {r['startup']:.2f}), peak RSS "
                  f"{r['rss']:.0f} MiB, bag played in {r['wall']:.0f} s; load {r['load']:.2f}",
                  flush=True)
            results.append(r)
    finally:
        graph.close()
    return results


def resample(src: str, dst: str, beams: int) -> None:
    """Copy of a bag with every /scan resampled to ``beams`` beams over the same field of view."""
    import numpy as np
    import rosbag
    with rosbag.Bag(src) as inbag, rosbag.Bag(dst, "w", compression=rosbag.Compression.BZ2) as out:
        for topic, msg, t, header in inbag.read_messages(return_connection_header=True):
            if topic in ("/scan", "scan"):
                r = np.asarray(msg.ranges, dtype=float)
                n = len(r)
                span = msg.angle_increment * (n - 1)
                pos = np.linspace(0.0, n - 1, beams)          # new beams on the old index axis
                lo = np.minimum(np.floor(pos).astype(int), n - 2)
                f = pos - lo
                a, b = r[lo], r[lo + 1]
                with np.errstate(invalid="ignore"):
                    value = a + (b - a) * f
                    # a gap (NaN, inf) is not interpolated across: the nearer beam's reading
                    bad = ~(np.isfinite(a) & np.isfinite(b))
                value[bad] = np.where(f[bad] < 0.5, a[bad], b[bad])
                msg.angle_increment = span / (beams - 1)
                msg.angle_max = msg.angle_min + span
                msg.ranges = value.astype(np.float32).tolist()
                if msg.intensities:
                    msg.intensities = []
            out.write(topic, msg, t, connection_header=header)


def record(bag: str, label: str, params: dict, best: dict, runs: list) -> None:
    sys.path.insert(0, HERE)
    import run as bench_run
    results = bench_run.load_results(bench_run.RESULTS)
    entry = results["modules"].setdefault("slam_node_cpu", {"rows": []})
    entry.update(bench_run.provenance())
    entry["load"] = (f"load average {START_LOAD} (1, 5, 15 min) at the start; 1-minute load at the end "
                     "of each run: " + ", ".join(f"{r['load']:.1f}" for r in runs))
    entry["note"] = (f"bench/slam_node_cpu.py: the node's utime+stime and VmHWM, best of {len(runs)} runs "
                     f"of a 1x rosbag play. Rows labelled '{CXX_LABEL}' are not measured here. "
                     "Ratios: half the C++ figure (CPU target) or the C++ figure (RSS target) over ours.")
    name = os.path.basename(bag)
    cxx = CXX.get(label) or CXX.get(name)
    setting = ", ".join(f"{k}={v}" for k, v in params.items() if k != "seed") or "upstream defaults"
    tag = f"{name} ({label}; {setting}, 30 particles)"
    rows = [r for r in entry["rows"] if tag not in r[0]]
    cxx_cpu = cxx[0] if cxx else float("nan")
    cxx_rss = cxx[1] if cxx else float("nan")
    rows.append([f"slam node: CPU over {tag}", round(best["cpu"], 2), "CPU s",
                 round(0.5 * cxx_cpu / best["cpu"], 2), "of the <= 0.5x C++ target (>1 = met)"])
    rows.append([f"slam node: peak RSS over {tag}", round(best["rss"], 1), "MiB",
                 round(cxx_rss / best["rss"], 2), "of the <= C++ RSS target (>1 = met)"])
    if cxx and not any(CXX_LABEL in r[0] and cxx[2] in r[0] for r in rows):
        rows.append([f"{CXX_LABEL}: CPU, {cxx[2]}", cxx[0], "CPU s", 1.0, "reference"])
        rows.append([f"{CXX_LABEL}: peak RSS, {cxx[2]}", cxx[1], "MiB", 1.0, "reference"])
    entry["rows"] = rows
    with open(bench_run.RESULTS, "w") as f:
        json.dump(results, f, indent=1, ensure_ascii=False)
        f.write("\n")
    print(f"recorded in {bench_run.RESULTS}")


def main(argv) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bag", nargs="?", default=LOBBY)
    parser.add_argument("out", nargs="?", help="with --resample: the bag to write")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--port", type=int, default=11344)
    parser.add_argument("-p", "--param", action="append", default=[], help="name=value (private param)")
    parser.add_argument("--record", metavar="LABEL",
                        help="store the rows in bench/results.json under this label "
                             "(e.g. 'lobby', or 'turtlebot_kinect_640' to compare with that C++ figure)")
    parser.add_argument("--resample", type=int, metavar="BEAMS")
    args = parser.parse_args(argv)
    if args.resample:
        if not args.out:
            parser.error("--resample needs IN.bag OUT.bag")
        resample(args.bag, args.out, args.resample)
        return 0
    params = {"seed": 1}
    for item in args.param:
        k, _, v = item.partition("=")
        params[k] = v
    global START_LOAD
    START_LOAD = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"load average at the start: {START_LOAD}")
    runs = measure(os.path.abspath(args.bag), args.runs, args.port, params)
    best = min(runs, key=lambda r: r["cpu"])
    print(f"best: {best['cpu']:.2f} CPU s, peak RSS {best['rss']:.0f} MiB")
    if args.record:
        record(args.bag, args.record, params, best, runs)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
