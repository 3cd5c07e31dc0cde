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
from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np

from diffbot_base.params import check_ranges, frame_field, param_error, ranged

from .robot import RobotConfig, RobotState, SimulatedRobot
from .world import World


@dataclass(frozen=True)
class SimWorldConfig:
    """Private parameters of ``sim_world`` (besides the robot's, see RobotConfig)."""

    world: str = ""                    # map_server yaml of the world (required)
    wall_height: float = ranged(2.5, gt=0)          # [m]
    unknown_is_wall: bool = True       # unknown map cells are walls
    initial_pose_x: float = 0.0        # start pose in the world frame [m, m, rad]
    initial_pose_y: float = 0.0
    initial_pose_a: float = 0.0
    update_rate: float = ranged(100.0, gt=0)        # simulation steps per simulated second [Hz]
    real_time_factor: float = ranged(1.0, gt=0)     # simulated seconds per wall second
    ground_truth_rate: float = ranged(50.0, gt=0)   # base_pose_ground_truth rate [Hz]
    wheel_rpm_timeout: float = ranged(0.5, gt=0)    # wheel speeds older than this count as zero [s]
    wheel_sync: float = ranged(0.1, ge=0)  # hold the clock while the wheel speeds are older [s] (0: off)
    wheel_sync_timeout: float = ranged(1.0, gt=0)   # ... for at most this long [wall s]
    start_time: float = ranged(0.0, ge=0)           # simulated time of the first tick [s]
    global_frame: str = frame_field("map")          # frame of the ground truth (the world)
    base_frame: str = frame_field("base_link")      # child frame of the ground truth
    seed: int = 0                      # random seed of the slip (and of the gyro noise)
    gyro_bias: float = ranged(0.01, finite=True)    # simulated gyro: constant yaw-rate bias [rad/s]
    gyro_noise: float = ranged(0.005, ge=0)         # simulated gyro: white noise std [rad/s]
    obstacles: list = field(default_factory=list)   # placed at start: [{id, shape, x, y, ...}] (Obstacle)

    def __post_init__(self) -> None:
        check_ranges(self)
        if not self.world:
            raise param_error("world", "the path of the world's map yaml (required)", self.world)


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
