"""Velocity smoother: limits velocity, acceleration and jerk of the commands sent to the base.

Pure numpy, no ROS. Each axis (linear x, angular z) is limited independently, open loop (the
last output is taken as the current velocity, as Nav2's velocity_smoother does by default):

- the target is clamped to [min_velocity, max_velocity] and zeroed inside the deadband;
- the acceleration is limited to max_accel (speeding up) or max_decel (slowing down), and also to
  what jerk-limited steps can still bring back to zero by the time the target is reached;
- the change of acceleration per step is limited by max_jerk·dt (when max_jerk > 0);
- no command for ``velocity_timeout`` seconds makes the target zero (the robot stops smoothly).
Thesis limits: 0.5 m/s and 1 m/s² (thesis §3.1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from diffbot_base.params import check_ranges, param_error, ranged


@dataclass(frozen=True)
class VelocitySmootherConfig:
    # per axis [linear, angular]
    smoothing_frequency: float = ranged(20.0, gt=0)                       # output rate [Hz]
    max_velocity: List[float] = ranged(default_factory=lambda: [0.5, 2.0], ge=0)    # [m/s, rad/s]
    min_velocity: List[float] = ranged(default_factory=lambda: [-0.5, -2.0], le=0)  # [m/s, rad/s]
    max_accel: List[float] = ranged(default_factory=lambda: [1.0, 3.0], gt=0)  # speeding up [m/s², rad/s²]
    max_decel: List[float] = ranged(default_factory=lambda: [-1.0, -3.0], lt=0)  # slowing down
    max_jerk: List[float] = ranged(default_factory=lambda: [5.0, 15.0], ge=0)  # [m/s³, rad/s³]; 0 = no limit
    deadband_velocity: List[float] = ranged(default_factory=lambda: [0.0, 0.0], ge=0)  # |target| below -> 0
    velocity_timeout: float = ranged(1.0, gt=0)                           # no input for this long -> stop [s]

    def __post_init__(self) -> None:
        for name in ("max_velocity", "min_velocity", "max_accel", "max_decel", "max_jerk", "deadband_velocity"):
            value = getattr(self, name)
            if not (isinstance(value, (list, tuple)) and len(value) == 2 and
                    all(isinstance(v, (int, float)) and math.isfinite(v) for v in value)):
                raise param_error(name, "[linear, angular]", value)
        check_ranges(self)


class VelocitySmoother:
    """Call ``set_target`` on each command and ``step`` at ``smoothing_frequency``."""

    def __init__(self, config: VelocitySmootherConfig = VelocitySmootherConfig()) -> None:
        self.config = config
        self._vmax = np.asarray(config.max_velocity, float)
        self._vmin = np.asarray(config.min_velocity, float)
        self._amax = np.asarray(config.max_accel, float)
        self._dmax = -np.asarray(config.max_decel, float)
        self._jerk = np.asarray(config.max_jerk, float)
        self._deadband = np.asarray(config.deadband_velocity, float)
        self.velocity = np.zeros(2)       # last output (v, omega)
        self.accel = np.zeros(2)          # last output acceleration
        self.target = np.zeros(2)
        self.last_command_time: Optional[float] = None

    def set_target(self, v: float, omega: float, now: float) -> None:
        """A new command (v [m/s], omega [rad/s]) at time ``now`` [s]; non-finite values stop."""
        target = np.array([v, omega], dtype=float)
        if not np.isfinite(target).all():
            target[:] = 0.0
        target = np.clip(target, self._vmin, self._vmax)
        target[np.abs(target) < self._deadband] = 0.0
        self.target = target
        self.last_command_time = now

    def timed_out(self, now: float) -> bool:
        return self.last_command_time is None or now - self.last_command_time > self.config.velocity_timeout

    def step(self, dt: float, now: float) -> Tuple[float, float]:
        """Advance by dt [s]; returns the smoothed (v, omega) to send."""
        if not dt > 0:
            return float(self.velocity[0]), float(self.velocity[1])
        target = np.zeros(2) if self.timed_out(now) else self.target
        delta = target - self.velocity
        # speeding up when the target is further from zero than the current speed in the same direction
        speeding_up = (np.abs(target) > np.abs(self.velocity)) & (target * self.velocity >= 0)
        a_lim = np.where(speeding_up, self._amax, self._dmax)
        # largest acceleration that jerk-limited steps of dt can still bring to zero within |delta|:
        # a²/(2j) + a·dt/2 <= |delta|
        with np.errstate(invalid="ignore", divide="ignore"):
            jerk_lim = np.where(self._jerk > 0, self._jerk * (-0.5 * dt + np.sqrt(
                0.25 * dt * dt + 2.0 * np.abs(delta) / np.where(self._jerk > 0, self._jerk, 1.0))), np.inf)
        a_lim = np.minimum(a_lim, np.maximum(jerk_lim, 0.0))
        a_wanted = np.clip(delta / dt, -a_lim, a_lim)
        if (self._jerk > 0).any():
            max_change = np.where(self._jerk > 0, self._jerk * dt, np.inf)
            a_new = np.clip(a_wanted, self.accel - max_change, self.accel + max_change)
            # never let the jerk limit push past the target: a_wanted already lands exactly on it
            a_new = np.where(np.abs(a_new * dt) > np.abs(delta), a_wanted, a_new)
        else:
            a_new = a_wanted
        self.velocity = self.velocity + a_new * dt
        self.accel = a_new
        # reaching the target exactly (avoid creeping at 1e-17)
        arrived = np.abs(target - self.velocity) < 1e-9
        self.velocity[arrived] = target[arrived]
        self.accel[arrived & (target == 0)] = 0.0
        return float(self.velocity[0]), float(self.velocity[1])

    def reset(self) -> None:
        self.velocity[:] = 0.0
        self.accel[:] = 0.0
        self.target[:] = 0.0
