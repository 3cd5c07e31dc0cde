"""The simulated robot's body: wheel-ground traction (acceleration limit, slip) and collisions.

No ROS. The firmware simulator reports the true wheel speeds (rpm, what the encoders see); the
ground under each wheel follows its rim speed only as fast as traction allows
(``max_accel`` [m/s²], the thesis robot's a_max, §3.1) and, with slip on, loses a slowly varying
fraction of it
(an Ornstein–Uhlenbeck process per wheel, mean ``slip_mean``, spread ``slip_std``, correlation
time ``slip_time``). The body moves along the exact arc of the two ground speeds (thesis
eq. 2.10, diffbot_base.kinematics). Odometry integrates the wheel speeds, so it drifts from this
ground truth exactly by the slip and the acceleration lag.

A step whose end pose puts the footprint into a wall or an obstacle is refused: the robot
stops at the contact (ground speeds zero, wheels free to spin) and the collision is counted.
A robot already overlapping something (an obstacle dropped on it) may move freely to get out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

from diffbot_base.geometry import transform_points, wrap_angle
from diffbot_base.kinematics import DiffDriveGeometry, integrate_arc, rpm_to_speed
from diffbot_base.params import check_ranges, param_error, ranged

from .world import World

THESIS_FOOTPRINT = ((-0.15, -0.125), (-0.15, 0.125), (0.15, 0.125), (0.15, -0.125))


@dataclass(frozen=True)
class RobotConfig:
    """Body of the simulated robot (the thesis robot's defaults)."""

    wheel_diameter: float = ranged(0.1, gt=0)    # [m]
    track_width: float = ranged(0.23, gt=0)      # [m]
    max_accel: float = ranged(1.0, gt=0)         # traction limit of each wheel's ground speed [m/s²]
    slip: bool = False                           # random longitudinal wheel slip on/off
    slip_mean: float = ranged(0.03, ge=0, lt=1)  # mean slip fraction of the rim speed lost
    slip_std: float = ranged(0.03, ge=0)         # stationary spread of the slip fraction
    slip_time: float = ranged(2.0, gt=0)         # correlation time of the slip [s]
    footprint: Sequence[Sequence[float]] = THESIS_FOOTPRINT  # polygon [m], base frame, x forward
    collision_spacing: float = ranged(0.02, gt=0)  # footprint sample spacing [m]

    def __post_init__(self) -> None:
        check_ranges(self)
        polygon = np.asarray(self.footprint, dtype=float)
        if polygon.ndim != 2 or polygon.shape[1] != 2 or polygon.shape[0] < 3:
            raise param_error("footprint", "a list of >= 3 [x, y] points", self.footprint)

    @property
    def geometry(self) -> DiffDriveGeometry:
        return DiffDriveGeometry(wheel_diameter=self.wheel_diameter, track_width=self.track_width)


def footprint_samples(polygon: Sequence[Sequence[float]], spacing: float) -> np.ndarray:
    """Points (N, 2) covering a polygon (base frame): its outline every ``spacing`` plus an
    interior grid at that spacing, so any wall cell overlapping it is found."""
    poly = np.asarray(polygon, dtype=float)
    edges = np.roll(poly, -1, axis=0) - poly
    outline = []
    for start, edge in zip(poly, edges):
        n = max(1, int(math.ceil(np.hypot(*edge) / spacing)))
        t = np.arange(n)[:, None] / n
        outline.append(start + t * edge)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + 1e-12, spacing),
                         np.arange(lo[1], hi[1] + 1e-12, spacing))
    grid = np.column_stack([gx.ravel(), gy.ravel()])
    # even-odd point-in-polygon test, vectorised over points and edges
    x, y = grid[:, :1], grid[:, 1:]
    x0, y0 = poly[:, 0][None], poly[:, 1][None]
    x1, y1 = np.roll(poly[:, 0], -1)[None], np.roll(poly[:, 1], -1)[None]
    with np.errstate(divide="ignore", invalid="ignore"):
        crosses = ((y0 > y) != (y1 > y)) & (x < (x1 - x0) * (y - y0) / (y1 - y0) + x0)
    inside = crosses.sum(axis=1) % 2 == 1
    return np.vstack(outline + [grid[inside]])


@dataclass
class RobotState:
    x: float = 0.0            # world frame [m]
    y: float = 0.0
    yaw: float = 0.0          # [rad]
    v: float = 0.0            # body speed over ground [m/s]
    omega: float = 0.0        # yaw rate over ground [rad/s]
    ground_left: float = 0.0  # ground speed under each wheel [m/s]
    ground_right: float = 0.0
    in_collision: bool = False
    collisions: int = 0       # number of contacts so far
    contact: Optional[str] = None   # 'wall' or the obstacle id of the last contact
    slip_left: float = 0.0
    slip_right: float = 0.0


class SimulatedRobot:
    """Moves the robot through a World from the true wheel speeds."""

    def __init__(self, world: World, config: RobotConfig = RobotConfig(),
                 pose: Tuple[float, float, float] = (0.0, 0.0, 0.0),
                 rng: Optional[np.random.Generator] = None) -> None:
        self.world = world
        self.config = config
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.samples = footprint_samples(config.footprint, config.collision_spacing)
        self.state = RobotState()
        self.state.slip_left = self.state.slip_right = config.slip_mean if config.slip else 0.0
        self.events: List[Tuple[float, float, str]] = []   # (x, y, what) of each contact
        self.forced_slip: Optional[Tuple[float, float]] = None  # set_slip(): overrides the model
        self.reset(pose)

    def set_slip(self, left: Optional[float], right: Optional[float] = None) -> None:
        """Force the wheels' slip fractions (a wet or loose patch, for fault tests) from now on;
        ``set_slip(None)`` returns to the configured model (random with ``slip``, else none)."""
        if left is None:
            self.forced_slip = None
            return
        values = (float(left), float(left if right is None else right))
        if not all(math.isfinite(v) and 0.0 <= v <= 0.95 for v in values):
            raise ValueError(f"slip fractions must lie in [0, 0.95], got {values!r}")
        self.forced_slip = values

    def reset(self, pose: Tuple[float, float, float]) -> None:
        """Teleport the robot (it stops)."""
        s = self.state
        s.x, s.y, s.yaw = float(pose[0]), float(pose[1]), float(wrap_angle(pose[2]))
        s.v = s.omega = s.ground_left = s.ground_right = 0.0
        s.in_collision = self.contact_at(s.x, s.y, s.yaw) is not None

    def footprint_world(self, x: float, y: float, yaw: float) -> Tuple[np.ndarray, np.ndarray]:
        world = transform_points(self.samples, (x, y, yaw))
        return world[:, 0], world[:, 1]

    def contact_at(self, x: float, y: float, yaw: float) -> Optional[str]:
        """'wall', an obstacle id, or None: what the footprint at this pose overlaps."""
        wx, wy = self.footprint_world(x, y, yaw)
        if self.world.wall_at(wx, wy).any():
            return "wall"
        return self.world.obstacle_at(wx, wy)

    def _update_slip(self, dt: float) -> None:
        cfg, s = self.config, self.state
        if self.forced_slip is not None:
            s.slip_left, s.slip_right = self.forced_slip
            return
        if not cfg.slip:
            s.slip_left = s.slip_right = 0.0
            return
        a = math.exp(-dt / cfg.slip_time)
        noise = cfg.slip_std * math.sqrt(1.0 - a * a) * self.rng.standard_normal(2)
        s.slip_left = cfg.slip_mean + a * (s.slip_left - cfg.slip_mean) + noise[0]
        s.slip_right = cfg.slip_mean + a * (s.slip_right - cfg.slip_mean) + noise[1]
        s.slip_left = min(max(s.slip_left, 0.0), 0.95)
        s.slip_right = min(max(s.slip_right, 0.0), 0.95)

    def step(self, rpm_left: float, rpm_right: float, dt: float) -> RobotState:
        """Advance by dt [s] with the wheels turning at these speeds [rpm]."""
        cfg, s = self.config, self.state
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a finite number > 0, got {dt!r}")
        if not (math.isfinite(rpm_left) and math.isfinite(rpm_right)):
            raise ValueError(f"wheel speeds must be finite, got {rpm_left!r}, {rpm_right!r}")
        self._update_slip(dt)
        geometry = cfg.geometry
        target_l = rpm_to_speed(rpm_left, geometry) * (1.0 - s.slip_left)
        target_r = rpm_to_speed(rpm_right, geometry) * (1.0 - s.slip_right)
        dv = cfg.max_accel * dt
        s.ground_left += min(max(target_l - s.ground_left, -dv), dv)
        s.ground_right += min(max(target_r - s.ground_right, -dv), dv)
        v = 0.5 * (s.ground_left + s.ground_right)
        omega = (s.ground_right - s.ground_left) / cfg.track_width
        if v == 0.0 and omega == 0.0:
            s.v = s.omega = 0.0
            return s
        x, y, yaw = integrate_arc(s.x, s.y, s.yaw, v * dt, omega * dt)
        contact = self.contact_at(x, y, yaw)
        if contact is not None and self.contact_at(s.x, s.y, s.yaw) is None:
            # refused: the robot stops at the contact (its wheels may go on spinning)
            if not s.in_collision:
                s.collisions += 1
                s.contact = contact
                self.events.append((s.x, s.y, contact))
            s.in_collision = True
            s.v = s.omega = s.ground_left = s.ground_right = 0.0
            return s
        s.x, s.y, s.yaw, s.v, s.omega = x, y, yaw, v, omega
        s.in_collision = contact is not None
        return s
