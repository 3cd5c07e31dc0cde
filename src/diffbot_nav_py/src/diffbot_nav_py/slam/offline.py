"""Offline SLAM over recorded data (no ROS): the run loop, CARMEN logs, outputs.

A run is a sequence of :class:`Frame` (one scan in the base frame with the odometry pose at its
stamp). Sources: a bag (``diffbot_nav_py.ros.slam_offline`` reads it with rosbag) or a CARMEN
log (:func:`carmen_frames`). Outputs: the map (``mapio.save_map``), the trajectory as CSV and a
PNG plot of map and trajectory (matplotlib, Agg backend).
"""
from __future__ import annotations

import csv
import sys
import time
from dataclasses import dataclass
from typing import Callable, Dict, Iterable, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.geometry import compose, relative

from ..mapio import OccupancyMap
from .carmen import CarmenLaser, front_laser_angles
from .scan import Scan


@dataclass
class Frame:
    scan: Scan
    odom: np.ndarray          # (3,) base pose in the odometry frame at the scan's stamp
    range_min: float = 0.0
    range_max: float = np.inf


@dataclass
class RunStats:
    scans: int = 0
    updates: int = 0
    skipped: int = 0          # frames the filter rejected (bad odometry, ...)
    seconds: float = 0.0      # wall time of the run
    data_seconds: float = 0.0  # span of the scan stamps

    @property
    def real_time_factor(self) -> float:
        return self.data_seconds / self.seconds if self.seconds > 0 else float("inf")


class ProgressBar:
    """A one-line text progress bar on a stream (stderr by default), redrawn at most 10 times/s."""

    def __init__(self, total: Optional[int], stream=sys.stderr, width: int = 30) -> None:
        self.total, self.stream, self.width = total, stream, width
        self.last = 0.0
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.decile = -1

    def __call__(self, done: int, updates: int, final: bool = False) -> None:
        now = time.monotonic()
        if not self.tty:   # a log file: one line per 10 %
            decile = int(10 * done / self.total) if self.total else done // 100
            if decile == self.decile and not final:
                return
            self.decile = decile
        elif not final and now - self.last < 0.2:
            return
        self.last = now
        if self.total:
            filled = int(self.width * done / self.total)
            bar = "#" * filled + "-" * (self.width - filled)
            text = f"\r[{bar}] {100.0 * done / self.total:5.1f}% {done}/{self.total} scans, {updates} updates"
        else:
            text = f"\r{done} scans, {updates} updates"
        self.stream.write((text + "\n") if final or not self.tty else text)
        self.stream.flush()


def run(slam, frames: Iterable[Frame], progress: Optional[Callable] = None) -> RunStats:
    """Feed every frame to the SLAM (a GridSlam or a KartoSlam); ``progress(done, updates)`` is
    called after each one."""
    stats = RunStats()
    first = last = None
    start = time.perf_counter()
    for frame in frames:
        try:
            slam.process(frame.scan, frame.odom, frame.range_min, frame.range_max)
        except ValueError:
            stats.skipped += 1
        stats.scans += 1
        first = frame.scan.stamp if first is None else first
        last = frame.scan.stamp
        if progress is not None:
            progress(stats.scans, slam.updates)
    stats.seconds = time.perf_counter() - start
    stats.updates = slam.updates
    stats.data_seconds = (last - first) if first is not None else 0.0
    if progress is not None:
        progress(stats.scans, slam.updates, final=True)
    return stats


# CARMEN -------------------------------------------------------------------------------------
def noisy_steps(poses: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """Odometry from a reference trajectory: each step's (dx, dy, dyaw) perturbed by Gaussian
    noise of std ``fraction`` times the step's translation (x, y) and rotation (yaw)."""
    odom = [np.asarray(poses[0], float)]
    for a, b in zip(poses[:-1], poses[1:]):
        step = relative(a, b)
        trans = float(np.hypot(step[0], step[1]))
        noisy = step + rng.standard_normal(3) * fraction * np.array([trans, trans, abs(step[2])])
        odom.append(compose(odom[-1], noisy))
    return np.array(odom)


def carmen_frames(lasers: Sequence[CarmenLaser], odometry: str = "odom", noise: float = 0.0,
                  seed: int = 0, angles: str = "readme", max_range: float = np.inf) -> list:
    """Frames of a CARMEN log. ``odometry``: which pose field drives the filter ("odom" or
    "pose"); ``noise`` > 0 corrupts it step by step (see :func:`noisy_steps`). ``angles``:
    "readme" (n beams over −90°…+90° both included, the data README) or "gmapping" (start −90°,
    step 180°/n, openslam's CARMEN reader). The laser sits at the robot centre. Stamps that do
    not increase (some logs carry 0) are replaced by the scan index (s)."""
    if odometry not in ("odom", "pose"):
        raise ValueError("odometry must be 'odom' or 'pose'")
    poses = np.array([getattr(laser, odometry) for laser in lasers]) if lasers else np.zeros((0, 3))
    if noise > 0 and len(poses):
        poses = noisy_steps(poses, noise, np.random.default_rng(seed))
    stamps = np.array([laser.stamp for laser in lasers], dtype=float)
    if len(stamps) > 1 and not np.all(np.diff(stamps) > 0):
        stamps = np.arange(len(stamps), dtype=float)
    frames = []
    for laser, pose, stamp in zip(lasers, poses, stamps):
        n = len(laser.ranges)
        if angles == "gmapping":
            beam = -np.pi / 2 + np.arange(n) * np.pi / max(n, 1)
        else:
            beam = front_laser_angles(n)
        frames.append(Frame(Scan(beam, laser.ranges, 0.0, 0.0, float(stamp)), pose, 0.0, max_range))
    return frames


def relative_pose_errors(estimate: np.ndarray, reference: np.ndarray, segment: float) -> np.ndarray:
    """Translational relative pose errors [m] over segments of ``segment`` m of reference travel.

    For each pose i, j is the first later pose with ≥ ``segment`` m of path between them; the
    error is |(ref_i⁻¹ ref_j).xy − (est_i⁻¹ est_j).xy| — independent of where each trajectory
    starts and of a global rotation, so it measures local consistency, as map quality needs.
    """
    estimate, reference = np.asarray(estimate, float), np.asarray(reference, float)
    travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(reference[:, :2], axis=0).T))])
    i = np.arange(len(reference))
    j = np.searchsorted(travelled, travelled + segment)
    ok = j < len(reference)
    i, j = i[ok], j[ok]
    ref = relative(reference[i], reference[j])
    est = relative(estimate[i], estimate[j])
    return np.hypot(ref[:, 0] - est[:, 0], ref[:, 1] - est[:, 1])


# outputs ------------------------------------------------------------------------------------
def write_trajectory_csv(path: str, stamps: np.ndarray, poses: np.ndarray) -> None:
    """CSV with a header: stamp [s], x [m], y [m], yaw [rad] (map frame)."""
    with open(path, "w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow(["stamp", "x", "y", "yaw"])
        for t, (x, y, yaw) in zip(stamps, poses):
            writer.writerow([f"{t:.6f}", f"{x:.4f}", f"{y:.4f}", f"{yaw:.5f}"])


def read_trajectory_csv(path: str) -> Tuple[np.ndarray, np.ndarray]:
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 0], data[:, 1:4]


def crop_to_known(occupancy_map: OccupancyMap, margin: int = 10) -> OccupancyMap:
    """The map cut down to its known cells plus ``margin`` cells (for plots)."""
    from ..grid import GridInfo
    known = occupancy_map.data >= 0
    if not known.any():
        return occupancy_map
    rows, cols = np.nonzero(known)
    r0, r1 = max(rows.min() - margin, 0), min(rows.max() + margin + 1, known.shape[0])
    c0, c1 = max(cols.min() - margin, 0), min(cols.max() + margin + 1, known.shape[1])
    info = occupancy_map.info
    cropped = GridInfo(info.resolution, c1 - c0, r1 - r0, info.origin_x + c0 * info.resolution,
                       info.origin_y + r0 * info.resolution, info.origin_yaw)
    return OccupancyMap(occupancy_map.data[r0:r1, c0:c1].copy(), cropped)


def plot_map(path: str, occupancy_map: OccupancyMap, trajectories: Dict[str, np.ndarray],
             title: str = "") -> None:
    """PNG of the map (white free, grey unknown, black occupied) with trajectories (x, y) on it."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    shown = crop_to_known(occupancy_map)
    info = shown.info
    image = np.full(shown.data.shape, 0.8)
    image[shown.data == 0] = 1.0
    image[shown.data >= 65] = 0.0
    # more cells than pixels: keep thin walls visible (min-pool: black wins)
    factor = int(np.ceil(max(image.shape) / 800))
    if factor > 1:
        h, w = (image.shape[0] // factor) * factor, (image.shape[1] // factor) * factor
        image = image[:h, :w].reshape(h // factor, factor, w // factor, factor).min(axis=(1, 3))
    extent = (info.origin_x, info.origin_x + info.size_x, info.origin_y, info.origin_y + info.size_y)
    aspect = info.size_y / max(info.size_x, 1e-9)
    fig, ax = plt.subplots(figsize=(8, max(3.0, min(12.0, 8 * aspect))), dpi=100)
    ax.imshow(image, cmap="gray", vmin=0, vmax=1, origin="lower", extent=extent, interpolation="nearest")
    for (name, poses), colour in zip(trajectories.items(), ("tab:red", "tab:blue", "tab:green", "tab:orange")):
        poses = np.asarray(poses)
        if len(poses):
            ax.plot(poses[:, 0], poses[:, 1], "-", color=colour, linewidth=1.0, label=name)
    if trajectories:
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
