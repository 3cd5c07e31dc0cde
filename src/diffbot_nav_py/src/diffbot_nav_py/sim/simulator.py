"""The world simulator's clockwork: fixed time steps, wheel speeds held with a timeout. No ROS.

``sim_world`` owns one :class:`Simulator`; each tick of its clock calls :meth:`Simulator.tick`,
which advances the simulated time by ``1/update_rate`` and moves the robot with the newest
wheel speeds from ``firmware_sim``. Wheel speeds older than ``wheel_rpm_timeout`` (firmware
simulator gone) count as zero, so the robot never runs away on a stale command.

One clock for the wheels: firmware_sim's motor model (whose encoder counts become the odometry)
runs on the simulated time this clock publishes, and stamps its wheel speeds with that time. On a
loaded machine firmware_sim can fall behind: the world would then move the robot with old speeds
(or, after ``wheel_rpm_timeout``, not at all) while the model, catching up, counts the wheels
turning at new ones, and odometry and truth part (10-30 deg of heading in a turn). So the clock
waits (:meth:`Simulator.wheels_behind`) while the newest wheel speeds are more than
``wheel_sync`` older than the next tick, for at most ``wheel_sync_timeout`` wall seconds (the
firmware simulator stopped or gone: the clock then runs on, and the stale rule applies).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

from .robot import RobotConfig, RobotState, SimulatedRobot
from .world import World


@dataclass(frozen=True)
class SimWorldConfig:
    """Private parameters of ``sim_world`` (besides the robot's, see RobotConfig)."""

    world: str = ""                    # map_server yaml of the world (required)
    wall_height: float = 2.5           # [m] > 0
    unknown_is_wall: bool = True       # unknown map cells are walls
    initial_pose_x: float = 0.0        # start pose in the world frame [m, m, rad]
    initial_pose_y: float = 0.0
    initial_pose_a: float = 0.0
    update_rate: float = 100.0         # simulation steps per simulated second [Hz] > 0
    real_time_factor: float = 1.0      # simulated seconds per wall second > 0
    ground_truth_rate: float = 50.0    # base_pose_ground_truth rate [Hz] > 0
    wheel_rpm_timeout: float = 0.5     # wheel speeds older than this count as zero [s] > 0
    wheel_sync: float = 0.1            # hold the clock while the wheel speeds are older [s] (0: off)
    wheel_sync_timeout: float = 1.0    # ... for at most this long [wall s] > 0
    start_time: float = 0.0            # simulated time of the first tick [s] >= 0
    global_frame: str = "map"          # frame of the ground truth (the world)
    base_frame: str = "base_link"      # child frame of the ground truth
    seed: int = 0                      # random seed of the slip (and of the gyro noise)
    gyro_bias: float = 0.01            # simulated gyro: constant yaw-rate bias [rad/s]
    gyro_noise: float = 0.005          # simulated gyro: white noise std [rad/s] >= 0

    def __post_init__(self) -> None:
        if not self.world:
            raise ValueError("parameter 'world' (path of the world's map yaml) is required")
        for name in ("wall_height", "update_rate", "real_time_factor", "ground_truth_rate",
                     "wheel_rpm_timeout", "wheel_sync_timeout"):
            if not getattr(self, name) > 0:
                raise ValueError(f"parameter '{name}' must be > 0, got {getattr(self, name)!r}")
        if not (self.gyro_noise >= 0 and math.isfinite(self.gyro_bias)):
            raise ValueError(f"parameters 'gyro_noise' must be >= 0 and 'gyro_bias' finite, got "
                             f"{self.gyro_noise!r}, {self.gyro_bias!r}")
        if not self.wheel_sync >= 0:
            raise ValueError(f"parameter 'wheel_sync' must be >= 0, got {self.wheel_sync!r}")
        if not self.start_time >= 0:
            raise ValueError(f"parameter 'start_time' must be >= 0, got {self.start_time!r}")
        for name in ("global_frame", "base_frame"):
            frame = getattr(self, name).strip("/")
            if not frame:
                raise ValueError(f"parameter '{name}' must be a frame id")
            object.__setattr__(self, name, frame)


class Simulator:
    """World + robot + simulated time."""

    def __init__(self, world: World, robot_config: RobotConfig, config: SimWorldConfig) -> None:
        self.world = world
        self.config = config
        self.robot = SimulatedRobot(world, robot_config,
                                    (config.initial_pose_x, config.initial_pose_y,
                                     config.initial_pose_a),
                                    rng=np.random.default_rng(config.seed))
        self.dt = 1.0 / config.update_rate
        self.steps = 0
        self.rpm: Tuple[float, float] = (0.0, 0.0)
        self.rpm_time: Optional[float] = None      # simulated time the wheel speeds came in

    @property
    def time(self) -> float:
        """Simulated time [s] of the current state."""
        return self.config.start_time + self.steps * self.dt

    @property
    def state(self) -> RobotState:
        return self.robot.state

    def set_wheel_rpm(self, rpm_left: float, rpm_right: float, now: Optional[float] = None) -> None:
        """Newest true wheel speeds [rpm] (raises ValueError on NaN/inf), valid from simulated
        time ``now`` (their stamp; None: the current time)."""
        if not (math.isfinite(rpm_left) and math.isfinite(rpm_right)):
            raise ValueError(f"wheel speeds must be finite, got {rpm_left!r}, {rpm_right!r}")
        self.rpm = (float(rpm_left), float(rpm_right))
        self.rpm_time = self.time if now is None else now

    def wheel_rpm_stale(self) -> bool:
        return self.rpm_time is None or self.time - self.rpm_time > self.config.wheel_rpm_timeout

    def wheels_behind(self) -> bool:
        """True while the next tick would run more than ``wheel_sync`` past the newest wheel
        speeds (never before the first ones: the firmware simulator needs the clock to start)."""
        return (self.config.wheel_sync > 0 and self.rpm_time is not None
                and self.time + self.dt - self.rpm_time > self.config.wheel_sync + 1e-9)

    def tick(self) -> RobotState:
        """Advance one step; returns the robot state at the new time."""
        rpm = (0.0, 0.0) if self.wheel_rpm_stale() else self.rpm
        self.steps += 1
        return self.robot.step(rpm[0], rpm[1], self.dt)
