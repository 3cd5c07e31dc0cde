#!/usr/bin/python3
"""Benchmark runner: imports every bench/bench_*.py, runs its ``rows()`` and prints one table.

Each row is (name, figure, unit, ratio, ratio meaning). Usage:
    /usr/bin/python3 bench/run.py [substring ...]     # only benchmarks whose module name matches
"""
from __future__ import annotations

import importlib.util
import os

# as the nodes run (nodes/amcl): one OpenBLAS thread. With two, every small matrix product of
# amcl's update waits for the second thread (5000 x 30: 5.5 ms instead of 2.6 ms here).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import pathlib
import platform
import sys

HERE = pathlib.Path(__file__).resolve().parent


def machine() -> str:
    cpu = "unknown cpu"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def main(argv: list[str]) -> int:
    rows = []
    for path in sorted(HERE.glob("bench_*.py")):
        if argv and not any(a in path.stem for a in argv):
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        rows.extend(module.rows())
    print(f"machine: {machine()}")
    header = ("benchmark", "figure", "unit", "ratio", "ratio is")
    table = [header] + [(n, f"{f:,.1f}", u, f"{r:,.1f}x", m) for n, f, u, r, m in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(header))]
    for i, row in enumerate(table):
        print("  ".join(cell.ljust(w) if j in (0, 2, 4) else cell.rjust(w)
                        for j, (cell, w) in enumerate(zip(row, widths))))
        if i == 0:
            print("  ".join("-" * w for w in widths))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
