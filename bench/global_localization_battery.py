#!/usr/bin/python3
"""Global localisation battery: the auto-localiser in closed loop on the simulator, many random
unknown starts per world (diffbot_nav_py.localization.battery). Prints one row per world and
writes every start's result as JSON.

    /usr/bin/python3 bench/global_localization_battery.py \\
        --worlds lobby room_corridor twin_rooms symmetric_hall long_corridor \\
        --starts 20 --seed 1 [--timeout 90] [--jobs 2] [--out FILE.json]

The bar: 0 wrong acceptances (accepted more than 0.5 m or 0.35 rad from the truth) and >= 95 %
of the starts localised correctly; the rest refused. Exit status 0 when every world meets it.
"""
from __future__ import annotations

import argparse
import json
import os

# as the nodes run: one OpenBLAS thread (see bench/run.py)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import sys
import time

from diffbot_nav_py.localization.battery import format_table, run_battery  # noqa: E402

DEFAULT_WORLDS = ["lobby", "room_corridor", "twin_rooms", "symmetric_hall", "long_corridor"]


def controller_factory():
    try:
        from diffbot_nav_py.localization.auto_localizer import AutoLocalizer
    except ImportError as exc:
        raise SystemExit("cannot import diffbot_nav_py.localization.auto_localizer.AutoLocalizer "
                         f"({exc}): the auto-localiser is needed for this battery") from exc
    return lambda m: AutoLocalizer(m)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--worlds", nargs="+", default=DEFAULT_WORLDS,
                   help="world names in maps/ or map yaml paths")
    p.add_argument("--starts", type=int, default=20, help="random starts per world")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--timeout", type=float, default=90.0, help="simulated seconds per start")
    p.add_argument("--jobs", type=int, default=1, help="processes (starts run in parallel)")
    p.add_argument("--scan-rate", type=float, default=5.0,
                   help="Kinect scans per simulated second (sim.launch: 30; 5 costs ~2 s a start)")
    p.add_argument("--out", help="write the summaries and every start's result here (JSON)")
    p.add_argument("--quiet", action="store_true", help="no line per start")
    args = p.parse_args(argv)
    factory = controller_factory()

    def progress(r):
        if args.quiet:
            return
        err = ("" if r.position_error is None else
               f" err {r.position_error:.2f} m {r.heading_error:.2f} rad{' WRONG' if r.wrong else ''}")
        when = "" if r.time is None else f" at {r.time:.1f} s"
        print(f"{r.world:15s} ({r.start[0]:6.2f}, {r.start[1]:6.2f}, {r.start[2]:5.2f}) "
              f"{r.status:9s}{when}{err}  [{r.wall_time:.1f} s wall] {r.message}", flush=True)

    t0 = time.perf_counter()
    summaries = run_battery(args.worlds, args.starts, factory, args.seed, args.timeout,
                            jobs=args.jobs, progress=progress, scan_rate=args.scan_rate)
    wall = time.perf_counter() - t0
    print()
    print(format_table(summaries))
    n = sum(s.starts for s in summaries)
    print(f"\n{n} starts in {wall:.0f} s wall ({args.jobs} job(s)); "
          f"{sum(s.wall_time for s in summaries) / max(n, 1):.1f} s per start")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(dict(seed=args.seed, starts=args.starts, timeout=args.timeout,
                           scan_rate=args.scan_rate,
                           wall_time=wall, worlds=[s.to_dict() for s in summaries]), f, indent=1)
        print(f"wrote {args.out}")
    return 0 if all(s.meets_bar for s in summaries) else 1


if __name__ == "__main__":
    sys.exit(main())
