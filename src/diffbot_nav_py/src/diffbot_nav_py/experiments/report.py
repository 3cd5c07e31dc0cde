"""The thesis experiments' report: Markdown + PNG plots from recorded runs (no ROS).

Every number in the report is computed here from the recorded data (evaluation.py), never typed
in. The recorder (the experiments node) fills the dataclasses below; ``write_report`` turns them
into ``report/README.md`` and its pictures.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..evaluation import (MapScore, map_precision_recall, path_length, rmse, trajectory_errors)
from ..mapio import OccupancyMap
from .cpu import (IDLE_NODE, LAPTOP_BUDGET, LAPTOP_SIDE, ROBOT_BUDGET, ROBOT_SIDE, SIMULATOR, clock_cost,
                  side_loads, split_runs)


@dataclass
class Track:
    """A trajectory: times [s] (N,) and poses (N, 3) [x, y, yaw] in the world (map) frame."""

    name: str
    times: np.ndarray
    poses: np.ndarray

    @classmethod
    def from_rows(cls, name: str, rows: List[Tuple[float, float, float, float]]) -> "Track":
        a = np.asarray(rows, dtype=float).reshape(-1, 4)
        return cls(name, a[:, 0], a[:, 1:])


@dataclass
class MappingRun:
    world_name: str
    world: OccupancyMap            # the ground-truth world
    saved_map: Optional[OccupancyMap]
    saved_map_path: str
    ground_truth: Track
    estimates: List[Track]         # odometry, SLAM
    duration: float                # [s] of simulated time
    notes: List[str] = field(default_factory=list)

    def score(self) -> Optional[MapScore]:
        if self.saved_map is None:
            return None
        return map_precision_recall(self.saved_map.occupied, self.saved_map.info, self.world.occupied,
                                    self.world.info, tolerance_cells=2.0, observed=~self.saved_map.unknown)


@dataclass
class GoalOutcome:
    name: str
    goal: Tuple[float, float, float]
    status: str                    # reached | aborted | timeout | rejected
    duration: float                # [s]
    path_length: float             # [m], ground truth
    final_error: float             # [m] between the goal and the true final position
    collisions: int = 0
    note: str = ""


@dataclass
class NavigationRun:
    world_name: str
    world: OccupancyMap
    nav_map: OccupancyMap          # the map navigation ran on (the saved SLAM map)
    ground_truth: Track
    estimates: List[Track]         # odometry, AMCL
    cloud_snapshots: List[Tuple[float, np.ndarray]]   # (t, particles (N, 3))
    convergence_time: Optional[float]                  # [s] from the localize call to the accepted place
    goals: List[GoalOutcome]
    obstacle: Optional[Tuple[float, float, float]] = None   # (x, y, radius) of the unknown obstacle
    notes: List[str] = field(default_factory=list)
    localize_messages: List[str] = field(default_factory=list)   # auto_localizer's answer per attempt
    localize_error: str = ""       # the accepted place against the truth, 2 s later


def _convergence_details(run: NavigationRun) -> str:
    """How global localisation went: the auto_localizer's answers (refusals first), and how far
    from the truth amcl was 2 s after taking the place."""
    converged = run.convergence_time is not None
    refused = run.localize_messages[:-1] if converged else run.localize_messages
    text = "".join(f"; refused first: {m}" for m in refused)
    if converged and run.localize_messages:
        text += f"; {run.localize_messages[-1]}"
    if converged and run.localize_error:
        text += f"; amcl then {run.localize_error}"
    return text


def _extent(info) -> List[float]:
    return [info.origin_x, info.origin_x + info.size_x, info.origin_y, info.origin_y + info.size_y]


def _show_map(ax, m: OccupancyMap) -> None:
    """Draw a map, zoomed to its known cells (a SLAM map spans gmapping's 200 m default area)."""
    ax.imshow(_map_image(m), cmap="gray", origin="lower", extent=_extent(m.info), vmin=0, vmax=1)
    rows, cols = np.nonzero(~m.unknown)
    if rows.size:
        x, y = m.info.cell_to_world(cols, rows)
        ax.set_xlim(x.min() - 0.5, x.max() + 0.5)
        ax.set_ylim(y.min() - 0.5, y.max() + 0.5)


def _map_image(m: OccupancyMap) -> np.ndarray:
    img = np.full(m.data.shape, 0.75)
    img[m.data == 0] = 1.0
    img[m.data >= 65] = 0.0
    return img


COLOURS = {"ground truth": "tab:green", "odometry": "tab:red", "slam": "tab:blue", "amcl": "tab:blue"}


def _plot_tracks(ax, tracks: List[Track]) -> None:
    for track in tracks:
        if len(track.times):
            ax.plot(track.poses[:, 0], track.poses[:, 1], lw=1.2, label=track.name,
                    color=COLOURS.get(track.name.lower()))


def plot_mapping(run: MappingRun, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    _show_map(axes[0], run.world)
    axes[0].set_title(f"world '{run.world_name}' (ground truth)")
    _plot_tracks(axes[0], [run.ground_truth] + run.estimates)
    if run.saved_map is not None:
        _show_map(axes[1], run.saved_map)
        axes[1].set_title("saved SLAM map")
        _plot_tracks(axes[1], [t for t in run.estimates if t.name.lower() == "slam"])
    for ax in axes:
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
    axes[0].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_navigation(run: NavigationRun, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 6))
    _show_map(ax, run.nav_map)
    _plot_tracks(ax, [run.ground_truth] + run.estimates)
    for goal in run.goals:
        marker = "*" if goal.status == "reached" else "x"
        ax.plot(goal.goal[0], goal.goal[1], marker, ms=12, color="gold" if goal.status == "reached" else "red")
        ax.annotate(goal.name, goal.goal[:2], fontsize=8)
    if run.obstacle is not None:
        ax.add_patch(plt.Circle(run.obstacle[:2], run.obstacle[2], color="tab:purple", alpha=0.6,
                                label="unknown obstacle"))
    ax.set_title(f"navigation in '{run.world_name}' on the saved map")
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_cloud(run: NavigationRun, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    snaps = run.cloud_snapshots[:4]
    fig, axes = plt.subplots(1, max(1, len(snaps)), figsize=(4 * max(1, len(snaps)), 4), squeeze=False)
    for ax, (t, particles) in zip(axes[0], snaps):
        _show_map(ax, run.nav_map)
        if len(particles):
            ax.plot(particles[:, 0], particles[:, 1], ".", ms=1.5, color="tab:red")
        truth = _truth_at(run.ground_truth, t)
        if truth is not None:
            ax.plot(truth[0], truth[1], "o", ms=8, mfc="none", mec="tab:green", mew=2)
        ax.set_title(f"t = {t:.1f} s, {len(particles)} particles")
        ax.set_aspect("equal")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _truth_at(track: Track, t: float) -> Optional[np.ndarray]:
    if not len(track.times):
        return None
    i = int(np.clip(np.searchsorted(track.times, t), 0, len(track.times) - 1))
    return track.poses[i]


def plot_errors(run: NavigationRun, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for track in run.estimates:
        if len(track.times) < 2:
            continue
        pos, _ = trajectory_errors(track.times, track.poses, run.ground_truth.times, run.ground_truth.poses)
        times = track.times[(track.times >= run.ground_truth.times[0]) & (track.times <= run.ground_truth.times[-1])]
        ax.plot(times - run.ground_truth.times[0], pos, label=track.name, color=COLOURS.get(track.name.lower()))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [m]")
    ax.set_yscale("symlog", linthresh=0.05)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _error_row(track: Track, truth: Track) -> str:
    if len(track.times) < 2 or len(truth.times) < 2:
        return f"| {track.name} | – | – | – |"
    pos, yaw = trajectory_errors(track.times, track.poses, truth.times, truth.poses)
    if not pos.size:
        return f"| {track.name} | – | – | – |"
    return f"| {track.name} | {rmse(pos):.3f} | {pos.max():.3f} | {np.degrees(rmse(yaw)):.1f} |"


def cpu_side_lines(cpu: Dict[str, Tuple[float, float]]) -> List[str]:
    """The CPU table summed per side of the robot (diffbot_nav_py.experiments.cpu), one row per run."""
    lines = ["### CPU per side", "",
             f"Robot side: {', '.join(ROBOT_SIDE)} (budget {ROBOT_BUDGET:.0f} % of a core); laptop "
             f"side: {', '.join(LAPTOP_SIDE)} ({LAPTOP_BUDGET:.0f} %); the simulator: "
             f"{', '.join(SIMULATOR)}. *Net* takes off, per node, what the idle `{IDLE_NODE}` costs "
             "(the simulator's 100 Hz /clock, which a real robot does not have).", "",
             "| run | robot side [%] | net | laptop side [%] | net | simulator [%] | other [%] | "
             f"idle `{IDLE_NODE}` [%] |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]

    def net(load) -> str:
        return "–" if load.net is None else f"{load.net:.1f}"

    for run, nodes in split_runs(cpu).items():
        loads, idle = side_loads(nodes), clock_cost(nodes)
        lines.append(f"| {run} | {loads['robot'].percent:.1f} | {net(loads['robot'])} | "
                     f"{loads['laptop'].percent:.1f} | {net(loads['laptop'])} | "
                     f"{loads['simulator'].percent:.1f} | {loads['other'].percent:.1f} | "
                     f"{'–' if idle is None else f'{idle:.1f}'} |")
    return lines


def write_report(out_dir: str, mapping: List[MappingRun], navigation: List[NavigationRun],
                 cpu: Dict[str, Tuple[float, float]], title: str = "diffbot: the thesis experiments",
                 preamble: str = "") -> str:
    """Write ``out_dir``/README.md and its PNGs; returns the Markdown path.

    ``cpu`` maps node name -> (cpu seconds, wall seconds) over the run.
    """
    os.makedirs(out_dir, exist_ok=True)
    lines = [f"# {title}", ""]
    if preamble:
        lines += [preamble, ""]
    lines += ["## Experiment 1: mapping", ""]
    for run in mapping:
        png = f"mapping_{run.world_name}.png"
        plot_mapping(run, os.path.join(out_dir, png))
        score = run.score()
        lines += [f"### World `{run.world_name}`", "",
                  f"Driven for {run.duration:.0f} s over {path_length(run.ground_truth.poses):.1f} m "
                  f"(ground truth). Saved map: `{run.saved_map_path}`.", ""]
        if score is not None:
            lines += [f"Map against the world (occupied cells within 2 cells, walls the robot saw): "
                      f"precision **{score.precision:.3f}**, recall **{score.recall:.3f}** "
                      f"({score.map_cells} map cells, {score.truth_cells} world cells).", ""]
        else:
            lines += ["**No map was saved.**", ""]
        lines += ["| trajectory | RMSE [m] | max error [m] | yaw RMSE [deg] |", "| --- | --- | --- | --- |"]
        lines += [_error_row(t, run.ground_truth) for t in run.estimates]
        lines += ["", f"![mapping {run.world_name}]({png})", ""] + [f"- {n}" for n in run.notes] + [""]
    lines += ["## Experiments 2 and 3: localisation and navigation on the saved map", ""]
    for run in navigation:
        png, cloud_png, err_png = (f"navigation_{run.world_name}.png", f"cloud_{run.world_name}.png",
                                   f"localisation_error_{run.world_name}.png")
        plot_navigation(run, os.path.join(out_dir, png))
        plot_cloud(run, os.path.join(out_dir, cloud_png))
        plot_errors(run, os.path.join(out_dir, err_png))
        conv = (f"after {run.convergence_time:.1f} s" if run.convergence_time is not None else "**not localised**")
        conv += _convergence_details(run)
        lines += [f"### World `{run.world_name}`", "",
                  f"Global localisation (auto_localizer: turns, global search, legs): localised {conv}. "
                  "AMCL's errors below count from then on, against the ground truth carried into the saved "
                  "map's frame, so they include the SLAM map's own distortion.", "",
                  f"![particle cloud]({cloud_png})", "",
                  "| trajectory | RMSE [m] | max error [m] | yaw RMSE [deg] |", "| --- | --- | --- | --- |"]
        lines += [_error_row(t, run.ground_truth) for t in run.estimates]
        lines += ["", f"![localisation error]({err_png})", "",
                  "| goal | target (x, y, yaw) | outcome | time [s] | path [m] | final error [m] | collisions | note |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for g in run.goals:
            lines.append(f"| {g.name} | ({g.goal[0]:.2f}, {g.goal[1]:.2f}, {np.degrees(g.goal[2]):.0f}°) | "
                         f"{g.status} | {g.duration:.1f} | {g.path_length:.2f} | {g.final_error:.2f} | "
                         f"{g.collisions} | {g.note} |")
        reached = sum(g.status == "reached" for g in run.goals)
        lines += ["", f"{reached} of {len(run.goals)} goals reached.", "", f"![navigation]({png})", ""]
        lines += [f"- {n}" for n in run.notes] + [""]
    lines += ["## CPU use per node", "", "| node | CPU time [s] | wall time [s] | mean CPU [%] |",
              "| --- | --- | --- | --- |"]
    for node, (cpu_s, wall_s) in sorted(cpu.items(), key=lambda kv: -kv[1][0]):
        pct = 100.0 * cpu_s / wall_s if wall_s > 0 else 0.0
        lines.append(f"| {node} | {cpu_s:.1f} | {wall_s:.1f} | {pct:.1f} |")
    lines += [""] + cpu_side_lines(cpu)
    path = os.path.join(out_dir, "README.md")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path
