"""move_base benchmarks: global plan time, local planner cycle at the thesis sampling, costmap updates.

Figures are the best CPU time of a few runs (ms); ratios compare them with what the configuration
needs: the local controller period (thesis config 10 Hz, upstream default 20 Hz), the costmaps'
update periods (local 5 Hz, global 2 Hz) and the targets of issue 19 (global plan on 1000x1000
<= 0.1 s, local cycle <= 5 ms; the earlier ones were 0.5 s and 10 ms).

The local cycle is timed twice: as before, without a global costmap, and as the node runs it
with the thesis config (wavefront_global_obstacles: the local planner also looks up the global
costmap's walls every cycle).
"""
from __future__ import annotations

import numpy as np
import yaml

from diffbot_base.params import config_from_params
from diffbot_nav_py.costmap.costmap2d import LETHAL_OBSTACLE, Costmap2D
from diffbot_nav_py.costmap.layered import build_costmap
from diffbot_nav_py.grid import GridInfo
from diffbot_nav_py.planning.navfn import NavfnConfig, NavfnPlanner
from diffbot_nav_py.planning.local_planner import LocalPlanner
from diffbot_nav_py.planning.trajectory_config import TrajectoryPlannerConfig
from timing import best_cpu_time

FOOTPRINT = [[-0.15, -0.125], [-0.15, 0.125], [0.15, 0.125], [0.15, -0.125]]


def _best(fn, repeats=5) -> float:
    """Best of ``repeats`` CPU times [ms] (bench/timing.py: the least disturbed run)."""
    return best_cpu_time(fn, repeats) * 1000.0


def _office(n: int) -> Costmap2D:
    """An n x n costmap at 0.05 m with walls, doors and inflation, like a global costmap."""
    costmap, _ = build_costmap({"static_map": True, "footprint": FOOTPRINT, "obstacle_range": 1.5,
                                "observation_sources": "scan",
                                "scan": {"data_type": "LaserScan", "clearing": True, "min_obstacle_height": 0.1}})
    data = np.zeros((n, n), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    for k in range(1, 4):
        data[k * n // 4, :] = 100
        data[k * n // 4, (k * n // 7) % (n - 40) + 10:(k * n // 7) % (n - 40) + 30] = 0   # a door
    costmap.set_static_map(data, GridInfo(0.05, n, n))
    costmap.update_map(1.0, 1.0, 0.0, 0.0)
    return costmap


def _plan_rows():
    out = []
    for n in (400, 1000):
        cm = _office(n)
        start, goal = (1.0, 1.0), (n * 0.05 - 1.0, n * 0.05 - 1.0, 0.0)
        for dijkstra in (True, False):
            planner = NavfnPlanner(NavfnConfig(use_dijkstra=dijkstra))
            assert planner.make_plan(cm.master, start, goal).ok
            ms = _best(lambda: planner.make_plan(cm.master, start, goal), 3)
            name = "Dijkstra" if dijkstra else "A*"
            out.append((f"move_base: navfn {name} plan corner to corner, {n}x{n}", ms, "ms",
                        100.0 / ms, "of the 0.1 s target (>1: faster)"))
    return out


def _thesis_local_config() -> TrajectoryPlannerConfig:
    import pathlib
    path = pathlib.Path(__file__).resolve().parents[1] / "src/diffbot_bringup/config/base_local_planner_params.yaml"
    params = yaml.safe_load(path.read_text())["TrajectoryPlannerROS"]
    params["controller_frequency"] = 10.0
    config, _ = config_from_params(TrajectoryPlannerConfig, params)
    return config


def _local_rows():
    config = _thesis_local_config()
    lcm, _ = build_costmap({"footprint": FOOTPRINT, "global_frame": "odom", "rolling_window": True,
                            "width": 10.0, "height": 10.0, "resolution": 0.05, "obstacle_range": 1.5,
                            "observation_sources": "scan",
                            "scan": {"data_type": "LaserScan", "clearing": True, "min_obstacle_height": 0.1}})
    rng = np.random.default_rng(0)
    angles = np.linspace(-0.5, 0.5, 640)                     # a Kinect-wide scan, 640 beams
    ranges = rng.uniform(0.8, 4.0, angles.size)
    pts = np.column_stack([ranges * np.cos(angles), ranges * np.sin(angles), np.full(angles.size, 0.3)])
    layer = lcm.layers_of("obstacle")[0]

    def update():
        layer.add_observation("scan", (0.0, 0.0, 0.3), pts, 0.0, 0.0)
        lcm.update_map(0.0, 0.0, 0.0, 0.0)

    update_ms = _best(update)
    lp = LocalPlanner(config, lcm.footprint, lcm.inscribed_radius, lcm.circumscribed_radius)
    plan = np.column_stack([np.linspace(0, 4.0, 81), 0.3 * np.sin(np.linspace(0, 3, 81)), np.zeros(81)])

    def cycle():
        lp.set_plan(plan)
        lp.compute_velocity_commands(lcm.master, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0, 0.0, 0.0),
                                     None, lcm.seen())

    cycle_ms = _best(cycle, 10)
    samples = config.vx_samples * config.vtheta_samples + config.vtheta_samples + 1
    gcm = _office(400)
    # the robot at (5.0, 2.5) of the global office map, its local costmap centred on it
    global_to_local = (-5.0, -2.5, 0.0)

    def node_cycle():
        lp.set_plan(plan)
        lp.compute_velocity_commands(lcm.master, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), global_to_local,
                                     gcm.master, lcm.seen())

    node_ms = _best(node_cycle, 10)
    glayer = gcm.layers_of("obstacle")[0]

    def global_update():
        glayer.add_observation("scan", (5.0, 5.0, 0.3), pts + [5.0, 5.0, 0.0], 0.0, 0.0)
        gcm.update_map(5.0, 5.0, 0.0, 0.0)

    global_ms = _best(global_update)
    return [
        (f"move_base: local planner cycle, thesis sampling ({samples} rollouts, sim_time 3.0)", cycle_ms,
         "ms", 100.0 / cycle_ms, "of the 10 Hz controller period (thesis config)"),
        ("move_base: local planner cycle vs upstream 20 Hz", cycle_ms, "ms", 50.0 / cycle_ms,
         "of the 20 Hz controller period (move_base default)"),
        ("move_base: local planner cycle vs the 5 ms target", cycle_ms, "ms", 5.0 / cycle_ms,
         "of the 5 ms target (>1: faster)"),
        (f"move_base: local planner cycle as in the node (+ global costmap walls, {samples} rollouts)",
         node_ms, "ms", 100.0 / node_ms, "of the 10 Hz controller period (thesis config)"),
        ("move_base: local costmap update 200x200 + 640-beam scan + inflation", update_ms, "ms",
         200.0 / update_ms, "of the 5 Hz update period"),
        ("move_base: global costmap update 400x400 + scan + inflation", global_ms, "ms",
         500.0 / global_ms, "of the 2 Hz update period"),
    ]


def rows():
    return _local_rows() + _plan_rows()


if __name__ == "__main__":
    for row in rows():
        print(f"{row[0]:<75} {row[1]:10.1f} {row[2]:<3} {row[3]:8.1f}x  {row[4]}")
