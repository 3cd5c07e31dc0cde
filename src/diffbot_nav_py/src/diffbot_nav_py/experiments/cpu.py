"""Where the CPU goes in a simulated run: the nodes grouped as the real robot would run them.

The thesis's robot splits the stack over two computers: the robot side (the base's
``serial_node`` and ``base_controller``, the Kinect's depth -> scan, the safety layer) and the
laptop side (``amcl``, ``move_base``, SLAM). In the simulator a third group stands in for the
hardware (the world, the Kinect, the Arduino firmware), and everything else (robot_state_publisher,
auto_localizer, map_server, rosout, the experiment's own recorder) is "other".

Simulated time has a price no real robot pays: every rospy node takes the simulator's ``/clock``
(100 Hz) and wakes its timers on it. A node that does nothing else shows that price: in a
navigation run ``map_server`` only serves its latched map, so its CPU is the per-node cost of
simulated time (:func:`clock_cost`), and :func:`side_loads` also gives each side net of it.

Pure Python: node name -> (CPU seconds, wall seconds) in, per-side figures out.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Mapping, Optional, Tuple

ROBOT_SIDE = ("serial_node", "base_controller", "depthimage_to_laserscan", "collision_monitor",
              "velocity_smoother")
LAPTOP_SIDE = ("amcl", "move_base", "slam_gmapping", "slam_karto")
SIMULATOR = ("sim_world", "kinect_sim", "lidar_sim", "firmware_sim")
SIDES = (("robot", ROBOT_SIDE), ("laptop", LAPTOP_SIDE), ("simulator", SIMULATOR))
IDLE_NODE = "map_server"        # idle in a navigation run but for /clock

# the budgets [% of one core]
ROBOT_BUDGET = 15.0
LAPTOP_BUDGET = 35.0


def node_name(name: str) -> str:
    """The node's own name: '/ns/amcl' -> 'amcl'."""
    return name.rstrip("/").rsplit("/", 1)[-1]


def side_of(name: str) -> str:
    """'robot', 'laptop', 'simulator' or 'other' for a node name (namespace ignored)."""
    base = node_name(name)
    for side, nodes in SIDES:
        if base in nodes:
            return side
    return "other"


def percent(cpu_s: float, wall_s: float) -> float:
    """Mean CPU over a run [% of one core]."""
    return 100.0 * cpu_s / wall_s if wall_s > 0 else 0.0


def clock_cost(cpu: Mapping[str, Tuple[float, float]]) -> Optional[float]:
    """The idle node's CPU [% of a core] (the per-node price of simulated time), None without it."""
    for name, (cpu_s, wall_s) in cpu.items():
        if node_name(name) == IDLE_NODE:
            return percent(cpu_s, wall_s)
    return None


@dataclass
class SideLoad:
    side: str
    percent: float            # [% of a core], summed over the side's nodes
    nodes: int                # how many of the side's nodes ran
    net: Optional[float]      # percent less `nodes` x the idle node's (None: no idle node)


def side_loads(cpu: Mapping[str, Tuple[float, float]]) -> Dict[str, SideLoad]:
    """Per side (robot, laptop, simulator, other): the summed CPU of one run's nodes."""
    base = clock_cost(cpu)
    totals: Dict[str, list] = {side: [0.0, 0] for side in ("robot", "laptop", "simulator", "other")}
    for name, (cpu_s, wall_s) in cpu.items():
        entry = totals[side_of(name)]
        entry[0] += percent(cpu_s, wall_s)
        entry[1] += 1
    return {side: SideLoad(side, pct, n, None if base is None else max(0.0, pct - n * base))
            for side, (pct, n) in totals.items()}


def split_runs(cpu: Mapping[str, Tuple[float, float]]) -> Dict[str, Dict[str, Tuple[float, float]]]:
    """The report's keys 'navigation lobby: /amcl' grouped by run: {'navigation lobby': {'/amcl': ...}}."""
    runs: Dict[str, Dict[str, Tuple[float, float]]] = {}
    for key, value in cpu.items():
        run, sep, node = key.partition(": ")
        if not sep:
            run, node = "", key
        runs.setdefault(run, {})[node] = value
    return runs
