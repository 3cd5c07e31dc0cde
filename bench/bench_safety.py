"""Safety layer cost per command: collision monitor check on a 640-beam scan, velocity smoother step."""
from __future__ import annotations

import math
import time

import numpy as np

from diffbot_nav_py.safety.collision_monitor import CollisionMonitor
from diffbot_nav_py.safety.velocity_smoother import VelocitySmoother

CONTROLLER_RATE = 20.0  # move_base's controller_frequency default [Hz]


def _rate(fn, n: int) -> float:
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for i in range(n):
            fn(i)
        best = min(best, time.perf_counter() - t0)
    return n / best


def rows():
    rng = np.random.default_rng(0)
    angles = np.linspace(-math.radians(28.5), math.radians(28.5), 640)
    ranges = rng.uniform(0.5, 4.0, 640)
    monitor = CollisionMonitor()
    monitor.update_points(np.stack([ranges * np.cos(angles), ranges * np.sin(angles)], 1), 0.0)
    checks = _rate(lambda i: monitor.check(0.3, 0.2, 0.0), 300)
    smoother = VelocitySmoother()
    steps = _rate(lambda i: (smoother.set_target(0.4, 0.1, i * 0.05), smoother.step(0.05, i * 0.05)), 3000)
    return [
        ("safety: collision_monitor check, 640-beam scan", checks, "checks/s", checks / CONTROLLER_RATE,
         "of a 20 Hz controller"),
        ("safety: velocity_smoother step", steps, "steps/s", steps / CONTROLLER_RATE, "of its 20 Hz rate"),
    ]
