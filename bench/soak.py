#!/usr/bin/python3
"""Soak benchmark (issue 9): random navigation goals on the simulated robot for N minutes.

    source scripts/env.sh && /usr/bin/python3 bench/soak.py [--minutes 30] [--world office_loop]
                                                            [--localize auto] [--no-safety] [--burn N]

Runs experiment_navigation.launch with experiment_stage in its ``soak`` stage on the world's own
map, then prints goals reached, collisions and each node's CPU and resident memory at the start
and the end (memory must stay flat), and writes bench/soak_<world>.md (…_auto with
``--localize auto``, …_nosafety with --no-safety, …_burnN with --burn). Not a CI test.

``--localize auto`` first finds the robot by the auto_localizer's ``localize`` service (global
localisation, as a user without a pose would); the default trusts amcl's initial pose.

``--burn N`` starves the stack: N busy-looping processes at normal priority for the whole run
(N = 2 keeps both cores of the development machine busy), so that scans, odometry and commands
arrive late as on a loaded robot computer. The load average during the run is reported beside
the figures.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

import yaml  # noqa: E402

from diffbot_nav_py.experiments.runner import load_summary, run_stage  # noqa: E402


def _burn() -> None:
    """A busy loop (one core) until killed."""
    x = 0
    while True:
        x = (x + 1) & 0xFFFF


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--world", default="office_loop")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--localize", choices=("initial_pose", "auto"), default="initial_pose",
                        help="initial_pose: amcl starts from the robot's true start; auto: the "
                             "auto_localizer's localize service finds the robot first (global localisation)")
    parser.add_argument("--no-safety", action="store_true",
                        help="move_base drives the base directly (navigation.launch safety:=false)")
    parser.add_argument("--port", type=int, default=11421, help="the ROS master's port of this run")
    parser.add_argument("--burn", type=int, default=0,
                        help="busy-looping processes at normal priority during the run (starved CPU)")
    args = parser.parse_args()
    if args.burn < 0:
        parser.error("--burn must be >= 0")
    work = tempfile.mkdtemp(prefix="diffbot_soak_")
    out = os.path.join(work, "soak.json")
    world_map = os.path.join(ROOT, "maps", f"{args.world}.yaml")
    params = os.path.join(work, "stage.yaml")
    with open(params, "w") as f:
        yaml.safe_dump({"stage": "soak", "output": out, "world_map": world_map, "seed": args.seed,
                        "duration": args.minutes * 60.0, "goal_timeout": 300.0,
                        "localize": args.localize}, f)
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{args.port}")
    burners = [multiprocessing.Process(target=_burn, daemon=True) for _ in range(args.burn)]
    for b in burners:
        b.start()
    try:
        run_stage(f"soak: {args.minutes:.0f} min of random goals in '{args.world}'"
                  + (f", {args.burn} CPU burners" if args.burn else ""), "experiment_navigation.launch",
                  [f"world:={args.world}", f"map:={world_map}", f"stage_params:={params}"]
                  + (["safety:=false"] if args.no_safety else []),
                  os.path.join(work, "soak.log"), args.minutes * 60.0 * 3 + 600.0, env)
    finally:
        for b in burners:
            b.terminate()
            b.join()
    if not os.path.exists(out):
        print(f"soak: no recording (see {work}/soak.log)")
        return 1
    result = json.load(open(out))
    goals = result.get("goals", [])
    reached = sum(g["status"] == "reached" for g in goals)
    start, end = result.get("stats_start", {}), result.get("stats_end", {})
    # memory after the warm-up (the first sample past a tenth of the run): caches, costmaps and
    # the first plans are allocated by then, so growth from there on is what a leak would show
    samples = result.get("stats_samples", [])
    warm_t, warm = next(((t, s) for t, s in samples if t >= 0.1 * result.get("duration", 0.0)),
                        (0.0, start))
    burn = f" --burn {args.burn}" if args.burn else ""
    auto = args.localize == "auto"
    localized = ""
    if auto:
        localized = (f"Localised by `localize` in {result['convergence_time']:.0f} s "
                     f"({result.get('localize_error', '?')}). " if result.get("convergence_time") is not None
                     else f"Not localised: {'; '.join(result.get('localize_messages', []))}. ")
    lines = [f"# Soak: {args.minutes:.0f} min of random goals in `{args.world}` (seed {args.seed})"
             + (", global localisation first" if auto else "")
             + (", without the safety layer" if args.no_safety else "")
             + (f", starved by {args.burn} CPU burners" if args.burn else ""), "",
             f"Command: `/usr/bin/python3 bench/soak.py --minutes {args.minutes:g} --world {args.world} "
             f"--seed {args.seed}{' --localize auto' if auto else ''}{' --no-safety' if args.no_safety else ''}{burn}`", "",
             f"Machine: {load_summary()}.", "",
             f"{localized}Simulated time {result.get('duration', 0.0):.0f} s; goals {len(goals)}, reached {reached}, "
             f"collisions {result.get('collisions', 0)}.", "",
             f"Resident memory of each node at the start, after the warm-up (t = {warm_t:.0f} s) and at "
             "the end; growth is end minus warm-up.", "",
             "| node | CPU s (start → end) | RSS MiB start | RSS MiB warm | RSS MiB end | growth |",
             "| --- | --- | --- | --- | --- | --- |"]
    worst = 0.0
    for node in sorted(end):
        c0, m0 = start.get(node, (float("nan"), float("nan")))
        mw = warm.get(node, (float("nan"), float("nan")))[1]
        c1, m1 = end[node]
        worst = max(worst, m1 - mw)
        lines.append(f"| {node} | {c0:.0f} → {c1:.0f} | {m0:.1f} | {mw:.1f} | {m1:.1f} | {m1 - mw:+.1f} |")
    if len(samples) > 2:
        lines += ["", "Memory over time (MiB, sum over nodes): " + ", ".join(
            f"{t:.0f} s: {sum(v[1] for v in s.values()):.0f}" for t, s in samples[::max(1, len(samples) // 12)])]
    lines += ["", f"Largest growth after the warm-up: {worst:+.1f} MiB."]
    text = "\n".join(lines) + "\n"
    print("\n" + text)
    name = (f"soak_{args.world}{'_auto' if auto else ''}{'_nosafety' if args.no_safety else ''}"
            f"{f'_burn{args.burn}' if args.burn else ''}.md")
    with open(os.path.join(HERE, name), "w") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
