"""Timing helper shared by the bench_*.py modules (bench/run.py puts bench/ on sys.path)."""
from __future__ import annotations

import time


def best_time(fn, repeats: int = 5) -> float:
    """Shortest wall time [s] of ``repeats`` calls of ``fn()`` (the least disturbed run)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best
