"""Odometry library throughput: WheelOdometry.update calls per second (one rpm message each)."""
from __future__ import annotations

import time

import numpy as np

from diffbot_base.kinematics import integrate_wheels
from diffbot_base.odometry import WheelOdometry

FIRMWARE_RATE = 10.0  # rpm messages per second from the Arduino (LOOPTIME 100 ms)


def _best_rate(fn, n: int, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(n)
        best = min(best, time.perf_counter() - t0)
    return n / best


def _updates(n: int) -> None:
    odom = WheelOdometry()
    rng = np.random.default_rng(0)
    rpm = rng.uniform(-100, 100, size=(n, 2)).tolist()
    for i, (left, right) in enumerate(rpm):
        odom.update(left, right, 0.1, i * 0.1)


def _batch(n: int) -> None:
    rng = np.random.default_rng(0)
    ds = rng.uniform(-0.05, 0.05, size=(2, n))
    integrate_wheels(np.zeros(n), np.zeros(n), np.zeros(n), ds[0], ds[1])


def rows():
    per_message = _best_rate(_updates, 20000)
    batch = _best_rate(_batch, 1_000_000)
    return [
        ("odometry: WheelOdometry.update", per_message, "updates/s", per_message / FIRMWARE_RATE,
         "of the firmware's 10 Hz rpm rate"),
        ("odometry: integrate_wheels, 1e6 poses batched", batch, "poses/s", batch / per_message,
         "of the per-message update rate"),
    ]
