#!/usr/bin/python3
"""Calibrate the auto-localiser's decision: score every global search of recorded turns against
the ground truth (diffbot_nav_py.localization.battery in closed loop on the simulator).

    /usr/bin/python3 bench/global_localization_calibrate.py \\
        --worlds lobby room_corridor twin_rooms symmetric_hall long_corridor \\
        --starts 10 --seed 7 [--timeout 60] [--jobs 2] [--out FILE.json]

Each start runs an AutoLocalizer that never accepts (min_score above any score), so it turns,
searches, drives its legs and searches again until the timeout; every search is kept. For each
search: whether the best candidate is the true place (within 0.5 m and 0.35 rad, the battery's
rule), the best and the runner-up's scores, their ratio and margin (score difference x points:
how many more readings the best explains), and the true place's own rank. A decision rule is
safe when no search whose best candidate is wrong would pass it; the printout gives, per rule,
the tightest value that refuses every wrong best and how many right bests it then accepts.
"""
from __future__ import annotations

import argparse
import json
import math
import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import pathlib
import sys
from dataclasses import replace

HERE = pathlib.Path(__file__).resolve().parent
for lib in sorted(HERE.parent.glob("src/*/src")):
    sys.path.insert(0, str(lib))

import numpy as np  # noqa: E402

from diffbot_base.geometry import compose, wrap_angle  # noqa: E402
from diffbot_nav_py.evaluation import interpolate_poses, invert  # noqa: E402
from diffbot_nav_py.localization.auto_localizer import AutoLocalizer, AutoLocalizerConfig  # noqa: E402
from diffbot_nav_py.localization.battery import (WRONG_HEADING, WRONG_POSITION, random_starts,  # noqa: E402
                                                 run_start, start_seed, world_path)
from diffbot_nav_py.mapio import load_map  # noqa: E402


def close(c, true_pose) -> bool:
    return (math.hypot(c[0] - true_pose[0], c[1] - true_pose[1]) <= WRONG_POSITION
            and abs(float(wrap_angle(c[2] - true_pose[2]))) <= WRONG_HEADING)


def searches_of(world: str, index: int, start, seed: int, timeout: float) -> list:
    rows = []

    def inspect(ctrl, truth, odom):
        for h in ctrl.history:
            t = h["t"]
            true_base = interpolate_poses(truth[:, 0], truth[:, 1:], np.array([t]))[0]
            odom_t = interpolate_poses(odom[:, 0], odom[:, 1:], np.array([t]))[0]
            # the true pose of the robot at the reference odometry pose of this search
            true_ref = compose(compose(true_base, invert(odom_t)), h["reference"])
            cands = h["candidates"]
            rank = next((i for i, c in enumerate(cands) if close(c, true_ref)), None)
            best = cands[0][3] if cands else 0.0
            second = cands[1][3] if len(cands) > 1 else 0.0
            rows.append(dict(world=world, start=index, t=t, points=h["points"], candidates=len(cands),
                             best=best, second=second, ratio=second / best if best > 0 else 1.0,
                             margin=(best - second) * h["points"], correct=rank == 0, true_rank=rank))

    cfg = replace(AutoLocalizerConfig(), min_score=0.999, timeout=timeout - 1.0)
    run_start(world_path(world), start, lambda m: AutoLocalizer(m, cfg), seed, timeout=timeout, inspect=inspect)
    return rows


def _task(task):
    return searches_of(*task)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--worlds", nargs="+", default=["lobby", "room_corridor", "twin_rooms", "symmetric_hall",
                                                   "long_corridor"])
    p.add_argument("--starts", type=int, default=10)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--timeout", type=float, default=60.0)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out")
    args = p.parse_args(argv)
    tasks = []
    for world in args.worlds:
        omap = load_map(world_path(world))
        for i, start in enumerate(random_starts(omap, args.starts, start_seed(args.seed, world, 0))):
            tasks.append((world, i, tuple(start), start_seed(args.seed, world, i), args.timeout))
    if args.jobs > 1:
        import multiprocessing
        with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
            results = pool.map(_task, tasks)
    else:
        results = [_task(t) for t in tasks]
    rows = [r for rs in results for r in rs]
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)
    right = [r for r in rows if r["correct"]]
    wrong = [r for r in rows if not r["correct"]]
    print(f"{len(rows)} searches in {len(tasks)} starts: best candidate right in {len(right)}, wrong in {len(wrong)}"
          f" (true place not among the candidates in {sum(r['true_rank'] is None for r in wrong)})")
    for world in args.worlds:
        w = [r for r in rows if r["world"] == world]
        if w:
            print(f"  {world:16s} searches {len(w):3d}  right {sum(r['correct'] for r in w):3d}  "
                  f"best score right {np.median([r['best'] for r in w if r['correct']] or [np.nan]):.2f} "
                  f"wrong {np.median([r['best'] for r in w if not r['correct']] or [np.nan]):.2f}")
    if wrong:
        min_ratio = min(r["ratio"] for r in wrong)
        max_margin = max(r["margin"] for r in wrong)
        max_best = max(r["best"] for r in wrong)
        print(f"wrong bests: smallest runner-up ratio {min_ratio:.3f}, largest margin {max_margin:.1f} points, "
              f"highest best score {max_best:.2f}")
        print(f"  ratio < {min_ratio:.3f} accepts {sum(r['ratio'] < min_ratio for r in right)} of {len(right)} right bests")
        print(f"  margin > {max_margin:.1f} accepts {sum(r['margin'] > max_margin for r in right)} of {len(right)} right bests")
        for r in sorted(wrong, key=lambda r: r["ratio"])[:8]:
            print(f"    wrong: {r['world']} start {r['start']} t {r['t']:.0f} s: best {r['best']:.3f} "
                  f"second {r['second']:.3f} ratio {r['ratio']:.3f} margin {r['margin']:.1f} "
                  f"points {r['points']} true rank {r['true_rank']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
