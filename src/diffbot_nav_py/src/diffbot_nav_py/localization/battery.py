"""Closed-loop offline battery for global localisation: many unknown starts per world. No ROS.

A controller (the auto-localiser's interface, :mod:`.auto_localizer`) drives the simulated robot
of :func:`diffbot_nav_py.sim.recording.record` (firmware model, wheel odometry, the simulated
Kinect through depthimage_to_laserscan as sim.launch runs it) from a start it is not told, until
it accepts a pose, gives up, or time runs out; the accepted pose is scored against the ground
truth. The controller interface (exactly these names):

- ``ctrl = controller_factory(occupancy_map)`` (a :class:`diffbot_nav_py.mapio.OccupancyMap`);
- ``ctrl.start(t)`` once, at t = 0 before any event and before the first command;
- ``ctrl.add_odom(t, (x, y, yaw))`` at each odometry event (odom frame);
- ``ctrl.add_scan(t, odom_pose, headings, ranges)`` at each scan: ``odom_pose`` the latest
  odometry pose, ``headings`` the beam directions in the base frame (the scan's angles plus the
  yaw of the scan frame in base_link, from the URDF), ``ranges`` as in the LaserScan (NaN, +Inf
  kept; Kinect ``use_inf``);
- ``v, w = ctrl.command(t)`` at each command step (10 Hz, after ``lead_in``);
- ``ctrl.status`` ("running" | "localized" | "failed"), ``ctrl.message``, ``ctrl.map_odom``
  ((x, y, yaw) map -> odom once localized);
- optional: ``ctrl.set_sensor_mount((x, y, yaw))``, called once before ``start`` if the controller
  has it, with the scan frame's pose in base_link from the URDF. The headings alone leave out
  where the beams start: the Kinect's scan frame is 0.10 m ahead of and 0.02 m right of
  base_link, and endpoints taken from base_link's origin lie 0.10-0.15 m (median) off the walls
  at the true pose instead of within one cell.

The world map's frame is the world frame, so the accepted pose is
``compose(ctrl.map_odom, latest odometry pose)``, compared with the ground truth interpolated at
that odometry pose's time, at the moment the status turns "localized".

Outcomes of one start (:class:`StartResult`): ``localized``; ``refused`` (the controller said
"failed": it gave up, which is the honest answer in a world it cannot tell apart); ``timeout``
(still running at ``timeout`` simulated seconds); ``error`` (the controller raised; the message
says what). **Wrong acceptance rule**: a localized start is ``wrong`` when its position error is
> :data:`WRONG_POSITION` (0.5 m) or its heading error is > :data:`WRONG_HEADING` (0.35 rad).
A world meets the bar with 0 wrong acceptances and >= 95 % correctly localized.
"""
from __future__ import annotations

import math
import multiprocessing
import os
import time as _time
import zlib
from dataclasses import asdict, dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np
import yaml

from diffbot_base.geometry import compose, matrix_to_yaw, wrap_angle

from ..depth_to_scan import DepthToScanConfig
from ..evaluation import interpolate_poses, path_length
from ..grid import distance_field
from ..mapio import OccupancyMap, load_map
from ..sim.recording import Scenario, fixed_joints, frame_in_base, record

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "..", ".."))
URDF = os.path.join(ROOT, "src", "diffbot_bringup", "urdf", "diffbot.urdf")
MAPS = os.path.join(ROOT, "maps")
SCAN_CONFIG = os.path.join(ROOT, "src", "diffbot_bringup", "config", "depthimage_to_laserscan.yaml")

WRONG_POSITION = 0.5            # [m] an accepted pose further off than this is a wrong acceptance
WRONG_HEADING = 0.35            # [rad] ... or turned by more than this
BAR_SUCCESS = 0.95              # share of starts that must localise correctly
SCAN_RATE = 5.0                 # [Hz] see run_start
STATUSES = ("localized", "refused", "timeout", "error")

Pose = Tuple[float, float, float]


def world_path(world: str) -> str:
    """A world name in maps/ (``twin_rooms``) or the path of any map_server yaml."""
    if world.endswith((".yaml", ".yml")) or os.sep in world:
        return os.path.abspath(world)
    return os.path.join(MAPS, world + ".yaml")


def kinect_scan_config(scan_height: int = 10) -> DepthToScanConfig:
    """depthimage_to_laserscan as sim.launch runs it: config/depthimage_to_laserscan.yaml
    (range_max 4 m, use_inf) with scan_height 10."""
    with open(SCAN_CONFIG) as f:
        params = yaml.safe_load(f)
    return DepthToScanConfig(**{**params, "scan_height": scan_height})


@dataclass
class StartResult:
    """One start. Errors are None unless localized; times in simulated seconds from the start."""

    world: str
    start: Pose
    seed: int
    status: str                                  # localized | refused | timeout | error
    message: str = ""                            # the controller's (or the exception's)
    position_error: Optional[float] = None       # [m] accepted pose vs truth at acceptance
    heading_error: Optional[float] = None        # [rad]
    wrong: bool = False                          # localized beyond WRONG_POSITION / WRONG_HEADING
    time: Optional[float] = None                 # [s] localized or refused at
    accepted_pose: Optional[Pose] = None         # map frame
    true_pose: Optional[Pose] = None             # the truth it is compared with
    collisions: int = 0                          # collision events
    distance: float = 0.0                        # [m] driven (true path length)
    sim_time: float = 0.0                        # [s] simulated until the run ended
    wall_time: float = 0.0                       # [s] this start took offline

    @property
    def correct(self) -> bool:
        return self.status == "localized" and not self.wrong

    def to_dict(self) -> dict:
        return asdict(self)


class _Driver:
    """recording's driver: asks the controller for each command; done once it has decided."""

    def __init__(self, ctrl, on_change: Callable[[float], None]) -> None:
        self.ctrl, self.on_change = ctrl, on_change

    @property
    def done(self) -> bool:
        return self.ctrl.status != "running"

    def __call__(self, t: float) -> Tuple[float, float]:
        v, w = self.ctrl.command(t)
        self.on_change(t)
        return float(v), float(w)


def run_start(world_yaml: str, start_pose: Sequence[float], controller_factory: Callable,
              seed: int, timeout: float = 90.0, urdf: str = URDF, scan_rate: float = SCAN_RATE,
              lead_in: float = 0.5, occupancy_map: Optional[OccupancyMap] = None,
              inspect: Optional[Callable] = None) -> StartResult:
    """Run one start in closed loop: the controller drives from ``start_pose`` (world frame,
    unknown to it) for at most ``timeout`` simulated seconds; see the module docstring for the
    interface and the outcome rules.

    The sensor is the Kinect path as sim.launch runs it (160 x 120 depth, depthimage_to_laserscan
    with scan_height 10, range_max 4 m, use_inf) but at ``scan_rate`` 5 Hz instead of sim.launch's
    30 Hz: 90 simulated seconds cost ~2 s of rendering instead of ~11 s, and the auto-localiser
    keeps a scan every 0.25 s anyway. ``seed`` seeds the sensor noise (and the wheel slip if
    enabled). ``occupancy_map``: the world already loaded (else loaded from ``world_yaml``).
    ``inspect``: called at the end as ``inspect(controller, truth, odom)`` with the ground truth rows
    (t, x, y, yaw) and odometry rows (t, x, y, yaw) as arrays, e.g. to score every search the
    controller made (bench/global_localization_calibrate.py)."""
    wall0 = _time.perf_counter()
    world_yaml = os.path.abspath(world_yaml)
    omap = occupancy_map if occupancy_map is not None else load_map(world_yaml)
    start = tuple(float(v) for v in start_pose)
    result = StartResult(os.path.splitext(os.path.basename(world_yaml))[0], start, int(seed),
                         "timeout")
    scenario = Scenario(f"battery_{result.world}", world_yaml, urdf, start=start, sensor="kinect",
                        scan_rate=scan_rate, depth_to_scan=kinect_scan_config(), lead_in=lead_in,
                        lead_out=0.0, max_duration=timeout, seed=int(seed))
    joints = fixed_joints(urdf)
    frame_yaw: Dict[str, float] = {}
    truth: List[Tuple[float, float, float, float]] = []
    odom_rows: List[Tuple[float, float, float, float]] = []
    odom = dict(time=0.0, pose=(0.0, 0.0, 0.0))
    accepted = dict(odom_time=None)

    def check(t: float) -> None:
        if result.time is not None:
            return
        status = ctrl.status
        if status == "running":
            return
        result.time = t
        result.message = str(ctrl.message)
        if status == "localized":
            result.status = "localized"
            pose = compose(tuple(float(v) for v in ctrl.map_odom), odom["pose"])
            result.accepted_pose = tuple(float(v) for v in pose)
            accepted["odom_time"] = odom["time"]
        elif status == "failed":
            result.status = "refused"
        else:
            raise ValueError(f"controller status {status!r} is none of running, localized, failed")

    ctrl = None
    t = 0.0
    try:
        ctrl = controller_factory(omap)
        if hasattr(ctrl, "set_sensor_mount"):
            m = frame_in_base(joints, scenario.base_frame, scenario.depth_to_scan.output_frame_id)
            ctrl.set_sensor_mount((float(m[0, 3]), float(m[1, 3]), matrix_to_yaw(m)))
        ctrl.start(0.0)
        for event in record(scenario, _Driver(ctrl, check)):
            t = event.time
            if event.topic == "odom":
                d = event.data
                odom["time"], odom["pose"] = t, (d["x"], d["y"], d["yaw"])
                odom_rows.append((t, d["x"], d["y"], d["yaw"]))
                ctrl.add_odom(t, odom["pose"])
            elif event.topic == "scan":
                d = event.data
                if d["frame"] not in frame_yaw:
                    m = frame_in_base(joints, scenario.base_frame, d["frame"])
                    frame_yaw[d["frame"]] = matrix_to_yaw(m)
                ranges = np.asarray(d["ranges"])
                headings = (d["angle_min"] + d["angle_increment"] * np.arange(len(ranges))
                            + frame_yaw[d["frame"]])
                ctrl.add_scan(t, odom["pose"], headings, ranges)
            elif event.topic == "ground_truth":
                d = event.data
                truth.append((t, d["x"], d["y"], d["yaw"]))
            elif event.topic == "collision":
                result.collisions += 1
            else:
                continue
            check(t)
    except Exception as exc:  # noqa: BLE001 - one broken start must not end the battery
        result.status, result.time = "error", t
        result.message = f"{type(exc).__name__}: {exc}"
        if ctrl is not None and getattr(ctrl, "message", ""):
            result.message += f" (controller: {ctrl.message})"
    if result.status == "timeout" and ctrl is not None:
        result.message = str(getattr(ctrl, "message", ""))
    result.sim_time = t
    if truth:
        arr = np.asarray(truth)
        result.distance = path_length(arr[:, 1:])
        if result.status == "localized":
            true = interpolate_poses(arr[:, 0], arr[:, 1:], np.array([accepted["odom_time"]]))[0]
            est = np.asarray(result.accepted_pose)
            result.true_pose = tuple(float(v) for v in true)
            result.position_error = float(math.hypot(est[0] - true[0], est[1] - true[1]))
            result.heading_error = float(abs(wrap_angle(est[2] - true[2])))
            result.wrong = (result.position_error > WRONG_POSITION
                            or result.heading_error > WRONG_HEADING)
    result.wall_time = _time.perf_counter() - wall0
    if inspect is not None and ctrl is not None:
        inspect(ctrl, np.asarray(truth).reshape(-1, 4), np.asarray(odom_rows).reshape(-1, 4))
    return result


def random_starts(occupancy_map: OccupancyMap, n: int, seed: int, clearance: float = 0.4
                  ) -> List[Pose]:
    """``n`` start poses drawn uniformly over the free cells (centres) whose every point is at
    least ``clearance`` [m] from any cell that is not free (occupied, unknown, in between, or
    outside the map), each with a uniform yaw in [-pi, pi). Distinct cells while there are
    enough; ValueError if no cell is that clear."""
    info = occupancy_map.info
    blocked = np.pad(~occupancy_map.free, 1, constant_values=True)     # the outside is a wall
    # distance between cell centres; the blocked cell's nearest point is half a cell closer
    dist = distance_field(blocked, info.resolution)[1:-1, 1:-1] - 0.5 * info.resolution
    rows, cols = np.nonzero(occupancy_map.free & (dist >= clearance))
    if rows.size == 0:
        raise ValueError(f"no free cell is {clearance} m clear of the walls")
    rng = np.random.default_rng(seed)
    pick = rng.choice(rows.size, size=n, replace=n > rows.size)
    x, y = info.cell_to_world(cols[pick], rows[pick])
    yaw = rng.uniform(-math.pi, math.pi, size=n)
    return [(float(a), float(b), float(c)) for a, b, c in zip(x, y, yaw)]


@dataclass
class WorldSummary:
    """A world's battery. Times over the correct localisations; success = correct / starts."""

    world: str
    starts: int
    localized: int                 # correct acceptances
    wrong: int                     # wrong acceptances (see WRONG_POSITION / WRONG_HEADING)
    refused: int
    timeouts: int
    errors: int
    success_rate: float
    time_median: Optional[float]
    time_worst: Optional[float]
    collisions: int                # collision events in all starts
    starts_with_collision: int
    worst_position_error: Optional[float]   # among the correct acceptances [m]
    worst_heading_error: Optional[float]    # [rad]
    meets_bar: bool                # 0 wrong and success_rate >= BAR_SUCCESS
    wall_time: float               # [s] summed over the starts
    results: List[StartResult] = field(default_factory=list)

    def to_dict(self) -> dict:
        d = {k: v for k, v in asdict(self).items() if k != "results"}
        d["results"] = [r.to_dict() for r in self.results]
        return d


def summarize(world: str, results: Sequence[StartResult]) -> WorldSummary:
    """Count the outcomes of one world's starts."""
    n = len(results)
    good = [r for r in results if r.correct]
    wrong = sum(r.status == "localized" and r.wrong for r in results)
    times = [r.time for r in good]
    return WorldSummary(
        world=world, starts=n, localized=len(good), wrong=wrong,
        refused=sum(r.status == "refused" for r in results),
        timeouts=sum(r.status == "timeout" for r in results),
        errors=sum(r.status == "error" for r in results),
        success_rate=len(good) / n if n else 0.0,
        time_median=float(np.median(times)) if times else None,
        time_worst=float(max(times)) if times else None,
        collisions=sum(r.collisions for r in results),
        starts_with_collision=sum(r.collisions > 0 for r in results),
        worst_position_error=max((r.position_error for r in good), default=None),
        worst_heading_error=max((r.heading_error for r in good), default=None),
        meets_bar=n > 0 and wrong == 0 and len(good) >= BAR_SUCCESS * n,
        wall_time=float(sum(r.wall_time for r in results)), results=list(results))


def start_seed(seed: int, world: str, index: int) -> int:
    """The simulation seed of start ``index`` in ``world``: independent of the other worlds and
    of how the starts are spread over processes."""
    return int(np.random.SeedSequence([int(seed), zlib.crc32(world.encode()), index])
               .generate_state(1)[0])


_FACTORY: Optional[Callable] = None      # the controller factory inherited by forked workers


def _run_task(task) -> StartResult:
    world_yaml, start, seed, timeout, kwargs = task
    return run_start(world_yaml, start, _FACTORY, seed, timeout, **kwargs)


def run_battery(worlds: Sequence[str], n_starts: int, controller_factory: Callable, seed: int,
                timeout: float = 90.0, jobs: int = 1, clearance: float = 0.4,
                progress: Optional[Callable[[StartResult], None]] = None, **kwargs
                ) -> List[WorldSummary]:
    """``n_starts`` random starts (:func:`random_starts`, seeded by ``seed`` and the world's name)
    in each world (names in maps/ or yaml paths), each run by :func:`run_start` (``kwargs``
    passed on); one :class:`WorldSummary` per world, in order. ``jobs`` > 1 spreads the starts
    over forked processes (the factory need not pickle: the workers inherit it); the results do
    not depend on ``jobs``. ``progress`` is called with each result as it comes."""
    global _FACTORY
    tasks, names = [], []
    for world in worlds:
        path = world_path(world)
        name = os.path.splitext(os.path.basename(path))[0]
        names.append(name)
        starts = random_starts(load_map(path), n_starts, zlib.crc32(name.encode()) ^ int(seed),
                               clearance)
        tasks += [(path, s, start_seed(seed, name, i), timeout, kwargs) for i, s in enumerate(starts)]
    results: List[StartResult] = []
    _FACTORY = controller_factory
    try:
        if jobs > 1:
            with multiprocessing.get_context("fork").Pool(jobs) as pool:
                for r in pool.imap(_run_task, tasks, chunksize=1):
                    results.append(r)
                    if progress:
                        progress(r)
        else:
            for task in tasks:
                results.append(_run_task(task))
                if progress:
                    progress(results[-1])
    finally:
        _FACTORY = None
    by_world: Dict[str, List[StartResult]] = {n: [] for n in names}
    for r in results:
        by_world[r.world].append(r)
    return [summarize(n, by_world[n]) for n in dict.fromkeys(names)]


def format_table(summaries: Sequence[WorldSummary]) -> str:
    """The battery as a plain-text table, one row per world."""
    def num(v, fmt):
        return "-" if v is None else format(v, fmt)

    header = ("world", "starts", "localized", "wrong", "refused", "timeout", "error", "success",
              "t median [s]", "t worst [s]", "collisions", "worst err [m/rad]", "bar")
    rows = [header]
    for s in summaries:
        err = ("-" if s.worst_position_error is None else
               f"{s.worst_position_error:.2f}/{s.worst_heading_error:.2f}")
        rows.append((s.world, str(s.starts), str(s.localized), str(s.wrong), str(s.refused),
                     str(s.timeouts), str(s.errors), f"{100 * s.success_rate:.0f} %",
                     num(s.time_median, ".1f"), num(s.time_worst, ".1f"),
                     f"{s.collisions} ({s.starts_with_collision} starts)", err,
                     "met" if s.meets_bar else "NOT met"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = []
    for i, row in enumerate(rows):
        lines.append("  ".join(c.ljust(w) if j == 0 else c.rjust(w)
                               for j, (c, w) in enumerate(zip(row, widths))))
        if i == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)
