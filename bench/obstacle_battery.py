#!/usr/bin/python3
"""Battery of unknown obstacles for move_base, offline: worlds x scenarios x seeds, with and
without the collision monitor.

The library stack, closed loop, no ROS: move_base (``planning.move_base.MoveBase`` with navfn,
TrajectoryPlannerROS and the recoveries) built from the project's own yaml
(src/diffbot_bringup/config: costmap_common, global_costmap, local_costmap,
base_local_planner_params, move_base), the two layered costmaps (the global one with the world's
map as its static map), the simulated robot of sim_world (``sim.robot.SimulatedRobot``: traction
limit, contacts refused and counted) in the world of ``sim.world`` with the battery's obstacles,
and a Kinect-like scan: 57 deg, ``BEAMS`` beams ray-cast (``sim.render.cast_rays``, walls and
obstacles) from the depth camera's pose (0.10 m ahead of the base centre, 0.375 m up); depth
along the optical axis below 0.45 m is NaN (the Kinect's "no depth"), ranges beyond 4 m +Inf
(depthimage_to_laserscan use_inf). Localisation is perfect (map = odom = truth): the figures
are about move_base's own decisions, not amcl's (the rostest slice runs the real stack).
With ``--monitor`` the command passes the collision monitor (``safety.collision_monitor``,
config/collision_monitor.yaml) before the base.

Scenarios (obstacles unknown to the map; boxes 1.0 m high, above the scan line):

- ``box<S>@<D>``: a box of side S m placed on the planned path D m (arc length) ahead of the
  moving robot;
- ``person``: a person (cylinder r 0.2 m) crossing the path 1.8 m ahead of the robot's front at
  0.6 m/s, from 1.2 m beside it (it stays 8 s, walking off to 1.6 m on the other side);
- ``turn``: the goal lies behind the robot (108 deg off its heading); while it turns (in place or on
  an arc) a 0.4 m box appears on the plan 0.9 m away once that point comes into the Kinect's fan
  (within 26 deg of its axis, at least 0.7 m from the camera: one appearing in the 0.45 m dead zone beside the robot is invisible to
  any planner on this sensor); the turn goes on past it and it leaves the view;
- ``gap``: two 1.2 x 0.2 m boards across the path leave a gap 0.1 m wider than the robot
  (0.35 m), a 0.4 m box 1.2 m behind it, offset 0.3 m (present from the start).

Per run: contacts (the simulator's refused moves), outcome (succeeded / aborted / timeout),
closest approach (footprint edge to the nearest battery obstacle, ground truth), time.

    source scripts/env.sh
    /usr/bin/python3 bench/obstacle_battery.py                 # the whole battery, both modes
    /usr/bin/python3 bench/obstacle_battery.py --worlds test_room --scenarios box0.4@2.3 --modes bare
    /usr/bin/python3 bench/obstacle_battery.py --markdown      # the table as markdown
    /usr/bin/python3 bench/obstacle_battery.py --json runs.jsonl; ... --table runs.jsonl
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time
import zlib
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np
import yaml

from diffbot_base.geometry import inverse, transform_points, wrap_angle
from diffbot_nav_py.costmap.layered import build_costmap
from diffbot_nav_py.mapio import load_map
from diffbot_nav_py.planning.config import load_move_base
from diffbot_nav_py.planning.local_planner import LocalPlanner, limit_acceleration
from diffbot_nav_py.planning.move_base import CycleInput, MoveBase
from diffbot_nav_py.planning.navfn import NavfnPlanner
from diffbot_nav_py.safety.collision_monitor import CollisionMonitor, CollisionMonitorConfig, distance_to_polygon
from diffbot_nav_py.sim.render import cast_rays
from diffbot_nav_py.sim.robot import RobotConfig, SimulatedRobot
from diffbot_nav_py.sim.world import Obstacle, World

ROOT = pathlib.Path(__file__).resolve().parents[1]
CONFIG = ROOT / "src/diffbot_bringup/config"
MAPS = ROOT / "maps"
BEAMS = 320
FOV = math.radians(57.0)
RANGE_MIN, RANGE_MAX = 0.45, 4.0
CAMERA = (0.10, -0.02, 0.375)          # depth camera in base_link (urdf)
DT_SIM = 0.01                          # robot steps [s]
CONTROL_HZ = 10.0                      # move_base.yaml controller_frequency
LOCAL_HZ, GLOBAL_HZ = 5.0, 2.0         # costmap update_frequency
SCAN_HZ = 10.0
WORLDS = ("test_room", "office_loop", "lobby", "twin_rooms")
SCENARIOS = ("box0.2@1", "box0.4@2.3", "box0.6@3", "box0.4@1.5", "person", "turn", "gap")


# ----------------------------------------------------------------------------------------------
def params() -> Tuple[dict, dict, dict]:
    """(move_base ~ params, global costmap params, local costmap params) from the yaml files."""
    common = yaml.safe_load((CONFIG / "costmap_common_params.yaml").read_text())
    gcm = dict(common, **yaml.safe_load((CONFIG / "global_costmap_params.yaml").read_text())["global_costmap"])
    lcm = dict(common, **yaml.safe_load((CONFIG / "local_costmap_params.yaml").read_text())["local_costmap"])
    mb = yaml.safe_load((CONFIG / "move_base.yaml").read_text())
    mb.update(yaml.safe_load((CONFIG / "base_local_planner_params.yaml").read_text()))
    return mb, gcm, lcm


def wheel_rpm(v: float, w: float, rc: RobotConfig) -> Tuple[float, float]:
    half = 0.5 * rc.track_width
    k = 60.0 / (math.pi * rc.wheel_diameter)
    return (v - w * half) * k, (v + w * half) * k


def free_distance(world: World) -> np.ndarray:
    from diffbot_nav_py.grid import distance_field
    return distance_field(world.walls, world.info.resolution)


def pick_route(world: World, rng: np.random.Generator, length: Tuple[float, float] = (4.5, 7.0),
               clearance: float = 0.7) -> Tuple[Tuple[float, float, float], Tuple[float, float]]:
    """A start pose and a goal in open floor (``clearance`` from walls along the straight line
    between them, which is ``length`` long): the planned path is then mostly that line."""
    dist = free_distance(world)
    info = world.info
    rows, cols = np.nonzero(dist > clearance)
    for _ in range(20000):
        i = int(rng.integers(len(rows)))
        sx, sy = info.cell_to_world(cols[i], rows[i])
        ang = rng.uniform(-math.pi, math.pi)
        L = rng.uniform(*length)
        gx, gy = sx + L * math.cos(ang), sy + L * math.sin(ang)
        t = np.linspace(0.0, 1.0, int(L / 0.05) + 1)
        c, r = info.world_to_cell(sx + t * (gx - sx), sy + t * (gy - sy))
        if not info.in_bounds(c, r).all() or (dist[r, c] <= clearance).any():
            continue
        return (float(sx), float(sy), float(ang)), (float(gx), float(gy))
    raise RuntimeError("no route found")


@dataclass
class Result:
    world: str
    scenario: str
    seed: int
    mode: str
    outcome: str
    contacts: int
    closest: float
    seconds: float
    wall: float
    note: str = ""
    events: list = field(default_factory=list)


class Battery:
    def __init__(self, world_name: str, scenario: str, seed: int, monitor: bool, timeout: float = 150.0,
                 beams: int = BEAMS, verbose: bool = False) -> None:
        self.world_name, self.scenario, self.seed, self.monitor_on = world_name, scenario, seed, monitor
        self.rng = np.random.default_rng([seed, zlib.crc32(world_name.encode()), zlib.crc32(scenario.encode())])
        occ = load_map(str(MAPS / f"{world_name}.yaml"))
        self.world = World.from_map(occ)
        self.map = occ
        self.timeout = timeout
        self.verbose = verbose
        self.angles = np.linspace(-FOV / 2, FOV / 2, beams)
        mbp, gp, lp = params()
        self.gcm, _ = build_costmap(gp)
        self.gcm.set_static_map(occ.data, occ.info)
        self.lcm, _ = build_costmap(lp)
        p = load_move_base(mbp)
        self.lp_config = p.local_planner
        self.lp = LocalPlanner(p.local_planner, self.lcm.footprint, self.lcm.inscribed_radius, self.lcm.circumscribed_radius)
        self.mb = MoveBase(p.move_base, NavfnPlanner(p.navfn), self.lp, p.recoveries, p.clearing_radius)
        self.rc = RobotConfig()
        self.footprint = np.asarray(self.rc.footprint, dtype=float)
        cm = yaml.safe_load((CONFIG / "collision_monitor.yaml").read_text())
        keys = CollisionMonitorConfig.__dataclass_fields__
        self.monitor = CollisionMonitor(CollisionMonitorConfig(**{k: v for k, v in cm.items() if k in keys})) \
            if monitor else None
        self.t = 0.0
        self.battery_ids: List[str] = []
        self.closest = math.inf
        self.note = ""
        self.person = None
        start, goal = self.route()
        self.robot = SimulatedRobot(self.world, self.rc, start, rng=np.random.default_rng(seed))
        self.goal = goal

    # scenario set-up --------------------------------------------------------------------------
    def route(self):
        start, (gx, gy) = pick_route(self.world, self.rng)
        sx, sy, ang = start
        if self.scenario == "turn":          # the goal behind the robot: it turns in place first
            start = (sx, sy, float(wrap_angle(ang + math.pi * self.rng.choice([0.6, -0.6]))))
        else:
            start = (sx, sy, ang)
        gyaw = math.atan2(gy - sy, gx - sx)
        if self.scenario == "gap":
            self.place_gap(sx, sy, gx, gy)
        return start, (gx, gy, gyaw)

    def add(self, ob: Obstacle) -> None:
        self.world.add(ob)
        if ob.id not in self.battery_ids:
            self.battery_ids.append(ob.id)

    def place_gap(self, sx, sy, gx, gy) -> None:
        L = math.hypot(gx - sx, gy - sy)
        ux, uy = (gx - sx) / L, (gy - sy) / L
        d = min(2.5, 0.45 * L)
        cx, cy = sx + d * ux, sy + d * uy
        yaw = math.atan2(uy, ux)
        gap = 2 * 0.125 + 0.1               # the robot's width + 0.1 m
        board = 1.2
        off = 0.5 * gap + 0.5 * board
        for k, s in (("gap/left", 1.0), ("gap/right", -1.0)):
            self.add(Obstacle(k, "box", cx - s * off * uy, cy + s * off * ux, yaw, 0.2, board, 1.0))
        bx, by = cx + 1.2 * ux - 0.3 * uy, cy + 1.2 * uy + 0.3 * ux
        self.add(Obstacle("gap/box", "box", bx, by, yaw, 0.4, 0.4, 1.0))

    def plan_point_ahead(self, dist: float) -> Optional[Tuple[float, float, float]]:
        plan = self.mb.plan
        if plan is None or len(plan) < 2:
            return None
        s = self.robot.state
        i0 = int(np.argmin(np.hypot(plan[:, 0] - s.x, plan[:, 1] - s.y)))
        seg = np.hypot(*np.diff(plan[i0:, :2], axis=0).T)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        j = int(np.searchsorted(arc, dist))
        if j >= len(arc) - 1:
            return None
        k = min(i0 + j + 3, len(plan) - 1)
        yaw = math.atan2(plan[k, 1] - plan[i0 + j, 1], plan[k, 0] - plan[i0 + j, 0])
        return float(plan[i0 + j, 0]), float(plan[i0 + j, 1]), yaw

    def scenario_step(self) -> None:
        s = self.robot.state
        sc = self.scenario
        if sc.startswith("box") and not self.battery_ids:
            size, dist = (float(v) for v in sc[3:].split("@"))
            if abs(s.v) > 0.1 and abs(s.omega) < 0.15 and self.t > 1.0:
                p = self.plan_point_ahead(dist + 0.15 + 0.5 * size)   # D from the footprint's front
                if p is not None:
                    self.add(Obstacle("battery/box", "box", p[0], p[1], p[2], size, size, 1.0))
                    self.note = f"box at ({p[0]:.2f}, {p[1]:.2f}) t={self.t:.1f}"
        elif sc == "turn" and not self.battery_ids:
            if abs(s.omega) > 0.1 and self.t > 1.0:
                p = self.plan_point_ahead(0.9)
                cam = transform_points(np.array([CAMERA[:2]]), (s.x, s.y, s.yaw))[0]
                # it appears where the turning Kinect sees it: in its fan, beyond its 0.45 m (one
                # appearing in the dead zone beside the robot is invisible to any planner on it)
                if p is not None and (abs(wrap_angle(math.atan2(p[1] - cam[1], p[0] - cam[0]) - s.yaw)) > 0.45
                                      or math.hypot(p[0] - cam[0], p[1] - cam[1]) < 0.7):
                    p = None
                if p is not None:
                    self.add(Obstacle("battery/box", "box", p[0], p[1], p[2], 0.4, 0.4, 1.0))
                    self.note = f"box at ({p[0]:.2f}, {p[1]:.2f}) t={self.t:.1f}"
        elif sc == "person":
            if not self.battery_ids:
                if abs(s.v) > 0.1 and self.t > 1.0:
                    p = self.plan_point_ahead(1.8 + 0.15)
                    if p is not None:
                        side = float(self.rng.choice([-1.0, 1.0]))
                        self.person = (p[0], p[1], p[2] + side * math.pi / 2, self.t)
                        self.add(self.person_at(self.t))
                        self.note = f"person crossing at ({p[0]:.2f}, {p[1]:.2f}) t={self.t:.1f}"
            elif self.person is not None:
                self.world.add(self.person_at(self.t))

    def person_at(self, t: float) -> Obstacle:
        cx, cy, heading, t0 = self.person
        d = -1.2 + 0.6 * (t - t0)
        d = min(d, 1.6)
        return Obstacle("battery/person", "cylinder", cx + d * math.cos(heading), cy + d * math.sin(heading),
                        0.0, 0.4, 0.4, 1.7)

    # sensing ----------------------------------------------------------------------------------
    def scan(self):
        s = self.robot.state
        cx, cy = transform_points(np.array([CAMERA[:2]]), (s.x, s.y, s.yaw))[0]
        a = s.yaw + self.angles
        dirs = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
        r = cast_rays(self.world, np.array([[cx, cy, CAMERA[2]]]), dirs, RANGE_MAX + 1.0)
        depth = r * np.cos(self.angles)
        r = np.where(np.isfinite(r) & (depth < RANGE_MIN), np.nan, r)
        r = np.where(~np.isfinite(r) & ~np.isnan(r), np.inf, r)
        r = np.where(np.isfinite(r) & (r > RANGE_MAX), np.inf, r)
        return r, (cx, cy, s.yaw)

    def feed(self, r, cam) -> None:
        m = np.eye(4)
        c, s = math.cos(cam[2]), math.sin(cam[2])
        m[:2, :2] = [[c, -s], [s, c]]
        m[:3, 3] = [cam[0], cam[1], CAMERA[2]]
        inc = float(self.angles[1] - self.angles[0])
        for cm in (self.gcm, self.lcm):
            for layer in cm.layers_of("obstacle"):
                for src in layer.config.sources:
                    layer.add_scan(src.name, r, float(self.angles[0]), inc, RANGE_MIN, RANGE_MAX, m, self.t, self.t,
                                   angle_max=float(self.angles[-1]))
        if self.monitor is not None:
            lb = np.eye(4)
            lb[:3, 3] = CAMERA
            st = self.robot.state
            self.monitor.update_scan(r, float(self.angles[0]), inc, RANGE_MIN, RANGE_MAX, lb, (st.x, st.y, st.yaw),
                                     self.t)

    def approach(self) -> float:
        ids = [i for i in self.battery_ids if i in self.world.obstacles]
        if not ids:
            return math.inf
        s = self.robot.state
        best = math.inf
        for i in ids:
            ob = self.world.obstacles[i]
            if ob.shape == "cylinder":
                pts = np.array([[ob.x, ob.y]])
                pad = ob.radius
            else:
                hx, hy = 0.5 * ob.size_x, 0.5 * ob.size_y
                u = np.linspace(-1, 1, 9)
                edge = np.concatenate([np.column_stack([u * hx, np.full(9, hy)]), np.column_stack([u * hx, np.full(9, -hy)]),
                                       np.column_stack([np.full(9, hx), u * hy]), np.column_stack([np.full(9, -hx), u * hy])])
                pts = transform_points(edge, (ob.x, ob.y, ob.yaw))
                pad = 0.0
            rel = transform_points(pts, inverse((s.x, s.y, s.yaw)))     # in the robot's frame
            best = min(best, float(distance_to_polygon(rel, self.footprint).min()) - pad)
        return best

    def dump(self, cmd, sent) -> None:
        """On a contact: the pose, the command, and the local costmap round the robot (# lethal,
        + inscribed, o seen but free, . unseen free; X the true obstacles; R the footprint)."""
        s = self.robot.state
        print(f"CONTACT t={self.t:.1f} pose ({s.x:.3f}, {s.y:.3f}, {s.yaw:.3f}) planner cmd {cmd} sent {sent} "
              f"pressed {None if self.lp.planner.pressed is None else len(self.lp.planner.pressed)}")
        m = self.lcm.master
        seen = self.lcm.seen()
        c0, r0 = m.info.world_to_cell(s.x, s.y)
        fp = transform_points(self.footprint, (s.x, s.y, s.yaw))
        from diffbot_nav_py.costmap.footprint import points_in_polygon
        for r in range(int(r0) + 12, int(r0) - 13, -1):
            line = ""
            for c in range(int(c0) - 12, int(c0) + 13):
                x, y = m.info.cell_to_world(c, r)
                v = m.data[r, c]
                ch = "#" if v == 254 else "+" if v == 253 else ("o" if seen is not None and seen[r, c] else ".")
                if self.world.obstacle_at(np.array([x]), np.array([y])) is not None:
                    ch = "X" if ch in ".o" else ch.lower() if ch != "#" else "@"
                if points_in_polygon(np.array([x]), np.array([y]), fp)[0]:
                    ch = "R" if ch in ".o+" else "!"
                line += ch
            print("   " + line)

    # the loop ---------------------------------------------------------------------------------
    def run(self) -> Result:
        wall0 = time.process_time()
        self.mb.set_goal(self.goal, 0.0)
        cmd_prev = (0.0, 0.0, 0.0)
        cmd = (0.0, 0.0, 0.0)
        steps_per_control = int(round(1.0 / (CONTROL_HZ * DT_SIM)))
        k = 0
        outcome = "timeout"
        last_local = last_global = last_scan = -math.inf
        while self.t < self.timeout:
            s = self.robot.state
            self.scenario_step()
            if self.t - last_scan >= 1.0 / SCAN_HZ - 1e-9:
                r, cam = self.scan()
                self.feed(r, cam)
                last_scan = self.t
            pose = (s.x, s.y, s.yaw)
            if self.t - last_local >= 1.0 / LOCAL_HZ - 1e-9:
                self.lcm.update_map(*pose, self.t)
                last_local = self.t
            if self.t - last_global >= 1.0 / GLOBAL_HZ - 1e-9:
                self.gcm.update_map(*pose, self.t)
                last_global = self.t
            out = self.mb.cycle(CycleInput(self.t, pose, pose, (s.v, 0.0, s.omega), (0.0, 0.0, 0.0),
                                           self.gcm, self.lcm, True))
            if self.verbose and (out.warnings or out.errors or out.recovery):
                print(f"t={self.t:6.1f} ({s.x:.2f},{s.y:.2f},{s.yaw:.2f}) {out.recovery or ''} "
                      f"{'; '.join(out.warnings + out.errors)[:160]}")
            if out.outcome:
                outcome = out.outcome
                break
            dt = 1.0 / CONTROL_HZ
            cmd = out.cmd if out.cmd == (0.0, 0.0, 0.0) else limit_acceleration(cmd_prev, out.cmd, self.lp_config, dt)
            cmd_prev = cmd
            v, w = cmd[0], cmd[2]
            if self.monitor is not None:
                verdict = self.monitor.check(v, w, self.t)
                v, w = verdict.v, verdict.omega
            rpm = wheel_rpm(v, w, self.rc)
            before = self.robot.state.collisions
            for _ in range(steps_per_control):
                self.robot.step(rpm[0], rpm[1], DT_SIM)
                self.t += DT_SIM
                self.closest = min(self.closest, self.approach())
            if self.verbose and self.robot.state.collisions > before:
                self.dump(cmd, (v, w))
            k += 1
            if self.scenario == "person" and self.person is not None and self.t - self.person[3] > 8.0:
                self.world.remove("battery/person")
        s = self.robot.state
        gdist = math.hypot(s.x - self.goal[0], s.y - self.goal[1])
        return Result(self.world_name, self.scenario, self.seed, "monitor" if self.monitor_on else "bare", outcome,
                      s.collisions, round(self.closest, 3), round(self.t, 1), round(time.process_time() - wall0, 1),
                      f"{self.note}; end ({s.x:.2f}, {s.y:.2f}) {gdist:.2f} m from the goal",
                      [(round(x, 2), round(y, 2), w) for x, y, w in self.robot.events])


def markdown(results: List[Result]) -> str:
    """One row per route (world, scenario, seed): outcome, contacts and closest approach [m]
    without and with the safety layer; then the totals per mode."""
    def cell(r: Optional[Result]) -> str:
        return "–" if r is None else f"{r.outcome}, {r.contacts}, {r.closest:.3f}"
    keys = []
    by = {}
    for r in results:
        k = (r.world, r.scenario, r.seed)
        if k not in by:
            keys.append(k)
            by[k] = {}
        by[k][r.mode] = r
    lines = ["| world | scenario | seed | without the safety layer: outcome, contacts, closest [m] | with it |",
             "| --- | --- | ---: | --- | --- |"]
    for k in keys:
        lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {cell(by[k].get('bare'))} | {cell(by[k].get('monitor'))} |")
    lines.append("")
    for mode, name in (("bare", "without the safety layer"), ("monitor", "with it")):
        rs = [r for r in results if r.mode == mode]
        if not rs:
            continue
        ok = sum(r.outcome == "succeeded" for r in rs)
        lines.append(f"- {name}: {len(rs)} runs, {ok} goals reached ({100.0 * ok / len(rs):.0f} %), "
                     f"{sum(r.contacts for r in rs)} contacts in {sum(r.contacts > 0 for r in rs)} runs, "
                     f"closest approach {min(r.closest for r in rs):.3f} m")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", nargs="*", default=list(WORLDS[:3]))
    ap.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--seeds", nargs="*", type=int, default=[0])
    ap.add_argument("--modes", nargs="*", default=["bare", "monitor"], choices=["bare", "monitor"])
    ap.add_argument("--timeout", type=float, default=150.0)
    ap.add_argument("--json", help="append each result as a JSON line to this file")
    ap.add_argument("--verbose", action="store_true")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--table", metavar="JSONL", help="print the markdown table of recorded results (runs nothing)")
    a = ap.parse_args(argv)
    if a.table:
        rows = [Result(**json.loads(line)) for line in open(a.table) if line.strip()]
        print(markdown(rows))
        return 0
    results = []
    for world in a.worlds:
        for sc in a.scenarios:
            for seed in a.seeds:
                for mode in a.modes:
                    r = Battery(world, sc, seed, mode == "monitor", a.timeout, verbose=a.verbose).run()
                    results.append(r)
                    print(f"{r.world:12s} {r.scenario:11s} seed {r.seed} {r.mode:7s} {r.outcome:9s} "
                          f"contacts {r.contacts} closest {r.closest:.3f} m  sim {r.seconds:.0f} s cpu {r.wall:.0f} s  "
                          f"{r.note} {r.events[:3]}", flush=True)
                    if a.json:
                        with open(a.json, "a") as f:
                            f.write(json.dumps(r.__dict__) + "\n")
    if a.markdown:
        print(markdown(results))
    return 0 if all(r.contacts == 0 for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
