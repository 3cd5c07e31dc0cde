"""CPU per node and per side of the robot in the main job (`bash scripts/run.sh`), read from its
own recordings (report/runs/*.json, the table at the end of report/README.md): the robot side
(serial_node, base_controller, depth -> scan, safety layer) against its 15 % of a core, the laptop
side (amcl, move_base, SLAM) against 35 %, move_base alone against 10 %.

Run the main job first, then `bench/run.py --record main_job` (the provenance's load average is
the one when recording; the main job's own is in its report). DIFFBOT_REPORT names another report
directory. Mean CPU over each stage's wall time, both worlds' stages pooled (CPU seconds summed
over wall seconds summed). "Net" figures take off, per node, what the idle map_server costs in
the navigation stages: the simulator's 100 Hz /clock, which the real robot does not have
(diffbot_nav_py.experiments.cpu).
"""
from __future__ import annotations

import glob
import json
import os
import pathlib
import re
import sys

from diffbot_nav_py.experiments.cpu import (LAPTOP_BUDGET, LAPTOP_SIDE, ROBOT_BUDGET, ROBOT_SIDE, clock_cost,
                                            node_name, percent, side_of)

MOVE_BASE_BUDGET = 10.0   # [% of a core]
REPORT = pathlib.Path(os.environ.get("DIFFBOT_REPORT", pathlib.Path(__file__).resolve().parents[1] / "report"))


def stage_cpu(kind: str) -> list[dict]:
    """The 'cpu' tables ({node: [cpu s, wall s]}) of every recorded stage of this kind."""
    tables = []
    for path in sorted(glob.glob(str(REPORT / "runs" / f"{kind}_*.json"))):
        with open(path) as f:
            cpu = json.load(f).get("cpu", {})
        if cpu:
            tables.append(cpu)
    return tables


def pooled(tables: list[dict]) -> dict[str, tuple[float, float]]:
    """Per node name: (CPU s, wall s) summed over the stages."""
    out: dict[str, list] = {}
    for cpu in tables:
        for name, (cpu_s, wall_s) in cpu.items():
            entry = out.setdefault(node_name(name), [0.0, 0.0])
            entry[0] += cpu_s
            entry[1] += wall_s
    return {name: (c, w) for name, (c, w) in out.items()}


def report_load() -> str:
    """The main job's own load statement from its report's first paragraph ('' if absent)."""
    try:
        text = (REPORT / "README.md").read_text()
    except OSError:
        return ""
    m = re.search(r"1-minute load average during the stages [0-9.]+-[0-9.]+ \(median [0-9.]+\)", text)
    return m.group(0) if m else ""


def rows():
    rows = []
    load = report_load()
    for kind in ("mapping", "navigation"):
        tables = stage_cpu(kind)
        if not tables:
            continue
        cpu = pooled(tables)
        idle = clock_cost(cpu)
        label = f"main job, {kind} ({len(tables)} stage(s){'; ' + load if load else ''})"
        for side, nodes, budget in (("robot", ROBOT_SIDE, ROBOT_BUDGET), ("laptop", LAPTOP_SIDE, LAPTOP_BUDGET)):
            present = [n for n in cpu if side_of(n) == side]
            for name in sorted(present, key=lambda n: -cpu[n][0]):
                pct = percent(*cpu[name])
                target = MOVE_BASE_BUDGET if name == "move_base" else budget
                whose = "its own" if name == "move_base" else f"the {side} side's"
                rows.append((f"{label}: {name}", pct, "% of a core", target / max(pct, 1e-9),
                             f"{whose} {target:.0f} % / this node's"))
            total = sum(percent(*cpu[n]) for n in present)
            rows.append((f"{label}: {side} side ({', '.join(n for n in nodes if n in cpu)})", total,
                         "% of a core", budget / max(total, 1e-9), f"its {budget:.0f} % budget / this"))
            if idle is not None:
                net = max(0.0, total - len(present) * idle)
                rows.append((f"{label}: {side} side net of simulated time ({idle:.1f} % per node, the "
                             f"idle map_server)", net, "% of a core", budget / max(net, 1e-9),
                             f"its {budget:.0f} % budget / this"))
    if not rows:
        print(f"bench_main_job_cpu: no main job recordings in {REPORT / 'runs'}; run "
              "`bash scripts/run.sh` first", file=sys.stderr)
    return rows
