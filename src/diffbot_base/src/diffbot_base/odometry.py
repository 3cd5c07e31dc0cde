"""Wheel odometry of the diffbot base (the thesis's base_controller program), defects corrected.

Pure Python + numpy, no ROS: ``base_controller_node`` feeds it the ``rpm`` messages of the
firmware (left rpm, right rpm, loop dt) and the gyro's yaw rate, and publishes what it returns.

Corrections to the thesis program:
- the heading comes from the wheels when ``use_imu`` is false (the thesis blended it with a gyro
  heading of zero, so with its defaults the heading never changed); with ``use_imu`` true it is
  ``alpha·dθ_wheels + (1 − alpha)·dθ_gyro``;
- the pose follows the exact arc (no lateral term of the wrong sign);
- the twist carries rates (m/s, rad/s), not increments;
- each ``rpm`` message is integrated once, over its own dt (the thesis re-integrated the last
  message at every publish tick).

Beyond the thesis (its future work: IMU fusion), with ``use_imu``: a complementary filter on the
heading (the alpha blend) with the gyro bias tracked while the wheels stand still, a fallback to
the wheels when the gyro goes silent, and slip detection — wheels and gyro disagreeing on the yaw
rate by more than ``slip_threshold`` — which inflates the published x/y covariance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

from .kinematics import DiffDriveGeometry, integrate_arc, rpm_to_speed
from .params import check_ranges, frame_field, ranged

# Diagonals (x, y, z, roll, pitch, yaw) of the pose and twist covariances, thesis values.
COVARIANCE_AT_REST = (1e-9, 1e-3, 1e6, 1e6, 1e6, 1e-9)
COVARIANCE_MOVING = (1e-3, 1e-3, 1e6, 1e6, 1e6, 1e3)


@dataclass(frozen=True)
class OdometryConfig:
    """Private parameters of ``base_controller`` (the thesis program's names, frames, limits)."""

    publish_rate: float = ranged(10.0, gt=0)             # odom / tf publication rate [Hz]
    publish_tf: bool = True               # broadcast odom -> base_frame
    linear_scale_positive: float = ranged(1.0, gt=0)     # factor on forward travel
    linear_scale_negative: float = ranged(1.0, gt=0)     # factor on backward travel
    angular_scale_positive: float = ranged(1.0, gt=0)    # factor on counter-clockwise turns
    angular_scale_negative: float = ranged(1.0, gt=0)    # factor on clockwise turns
    angular_scale_accel: float = 1.0      # declared by the thesis but never used there; accepted, no effect
    alpha: float = ranged(0.0, ge=0, le=1)  # weight of the wheel heading vs the gyro heading (use_imu)
    use_imu: bool = False                 # blend the gyro's yaw rate into the heading
    # tf2 frame ids carry no leading slash (old launch files and the thesis write '/odom')
    odom_frame: str = frame_field("odom")
    base_frame: str = frame_field("base_link")
    wheel_diameter: float = ranged(0.1, gt=0)            # [m]
    track_width: float = ranged(0.23, gt=0)              # [m]
    max_rpm: float = ranged(120.0, gt=0)  # wheel speed limit [rpm]; inputs beyond 2x are rejected
    rpm_timeout: float = ranged(0.5, gt=0)  # no rpm for this long [s] -> zero twist and a warning
    max_dt: float = ranged(1.0, gt=0)     # an rpm message's dt must lie in (0, max_dt] [s]
    gyro_timeout: float = ranged(0.5, gt=0)  # use_imu: no gyro for this long -> heading from the wheels [s]
    gyro_bias_gain: float = ranged(0.02, ge=0, le=1)  # use_imu: low-pass gain of the gyro bias estimate at rest
    slip_threshold: float = ranged(0.3, gt=0)  # use_imu: |wheel yaw rate - gyro yaw rate| beyond this is slip [rad/s]
    slip_covariance_scale: float = ranged(1000.0, ge=1)  # factor on the x/y covariance while slipping

    def __post_init__(self) -> None:
        check_ranges(self)

    @property
    def geometry(self) -> DiffDriveGeometry:
        return DiffDriveGeometry(wheel_diameter=self.wheel_diameter, track_width=self.track_width,
                                 max_rpm=self.max_rpm)


class InvalidInput(ValueError):
    """An input message that the odometry refuses (the pose is left unchanged)."""


@dataclass
class OdometryState:
    """What the node publishes: pose in the odom frame, twist in the base frame."""

    x: float = 0.0        # [m]
    y: float = 0.0        # [m]
    yaw: float = 0.0      # [rad], in [-pi, pi)
    v: float = 0.0        # forward speed [m/s]
    omega: float = 0.0    # yaw rate [rad/s]
    moving: bool = False  # the last accepted rpm was not (0, 0)
    slipping: bool = False   # use_imu: wheels and gyro disagreed beyond slip_threshold on the last update
    slip_rate: float = 0.0   # |wheel yaw rate - gyro yaw rate| on the last update [rad/s]


class WheelOdometry:
    """Integrates ``rpm`` measurements into a pose; times are float seconds of one clock."""

    def __init__(self, config: OdometryConfig = OdometryConfig()) -> None:
        self.config = config
        self.state = OdometryState()
        self.gyro_z = 0.0
        self.gyro_time: Optional[float] = None
        self.gyro_bias = 0.0
        # the gyro's turn integrated over time (raw, bias not removed) up to gyro_time, and the
        # value of that integral the heading has used up to (None: start again from the rate)
        self.gyro_integral = 0.0
        self.gyro_used: Optional[float] = None
        self.gyro_used_time = 0.0
        self.last_update_time: Optional[float] = None
        self._scale_lin = rpm_to_speed(1.0, config.geometry)  # m/s per rpm

    def set_gyro(self, yaw_rate: float, now: float = 0.0) -> None:
        """Latest gyro yaw rate [rad/s] received at ``now`` [s] (used only with ``use_imu``).

        The readings are integrated over time, each over the interval since the previous one
        (within ``gyro_timeout``; after a longer gap or a time jump back the integral starts
        again), and each :meth:`update` takes the mean rate of that integral since the last
        update, extrapolated with the latest rate up to its own time, over its loop's dt. So a
        reading that comes after the rpm message of the same firmware loop (separate subscriber
        threads, a bag replay) corrects the next update instead of being lost: the latest rate
        alone counted one loop twice and dropped the next. When the updates do not come about
        dt apart (a burst of queued messages, a gap), the latest rate is used."""
        if not math.isfinite(yaw_rate):
            raise InvalidInput(f"gyro yaw rate is not finite ({yaw_rate!r}); ignored")
        if self.gyro_time is not None and 0.0 <= now - self.gyro_time <= self.config.gyro_timeout:
            self.gyro_integral += float(yaw_rate) * (now - self.gyro_time)
        else:
            self.gyro_integral, self.gyro_used = 0.0, None
        self.gyro_z = float(yaw_rate)
        self.gyro_time = now

    def gyro_fresh(self, now: float) -> bool:
        """True when a gyro reading arrived within ``gyro_timeout``."""
        return self.gyro_time is not None and now - self.gyro_time <= self.config.gyro_timeout

    def check(self, rpm_left: float, rpm_right: float, dt: float) -> None:
        """Raise InvalidInput if an rpm measurement is unusable."""
        limit = 2.0 * self.config.max_rpm
        for name, value in (("left rpm", rpm_left), ("right rpm", rpm_right)):
            if not math.isfinite(value):
                raise InvalidInput(f"{name} is not finite ({value!r}); message ignored")
            if abs(value) > limit:
                raise InvalidInput(f"{name} {value:.1f} exceeds 2 x max_rpm ({limit:.0f}); message ignored")
        if not (math.isfinite(dt) and 0.0 < dt <= self.config.max_dt):
            raise InvalidInput(f"dt {dt!r} s outside (0, {self.config.max_dt}] s; message ignored")

    def update(self, rpm_left: float, rpm_right: float, dt: float, now: float) -> OdometryState:
        """Integrate one measurement: wheel speeds [rpm] held for dt [s], received at ``now`` [s]."""
        self.check(rpm_left, rpm_right, dt)
        cfg = self.config
        v_left = rpm_left * self._scale_lin
        v_right = rpm_right * self._scale_lin
        ds = 0.5 * (v_left + v_right) * dt
        dyaw = (v_right - v_left) * dt / cfg.track_width
        s = self.state
        s.slipping, s.slip_rate = False, 0.0
        if cfg.use_imu and self.gyro_fresh(now):
            if rpm_left == 0.0 and rpm_right == 0.0:
                # at rest the gyro reads its bias: track it slowly
                self.gyro_bias += cfg.gyro_bias_gain * (self.gyro_z - self.gyro_bias)
            gyro_rate = self.gyro_z - self.gyro_bias
            # wheels and gyro disagree on the turn rate: a wheel slips (or the robot is pushed)
            s.slip_rate = abs(dyaw / dt - gyro_rate)
            s.slipping = s.slip_rate > cfg.slip_threshold
            integral_now = self.gyro_integral + self.gyro_z * (now - self.gyro_time)
            window = now - self.gyro_used_time
            if self.gyro_used is not None and 0.5 * dt <= window <= 1.5 * dt:
                dyaw_gyro = ((integral_now - self.gyro_used) / window - self.gyro_bias) * dt
            else:
                dyaw_gyro = gyro_rate * dt
            self.gyro_used, self.gyro_used_time = integral_now, now
            dyaw = cfg.alpha * dyaw + (1.0 - cfg.alpha) * dyaw_gyro
        else:
            self.gyro_used = None
        ds *= cfg.linear_scale_positive if ds > 0 else cfg.linear_scale_negative
        dyaw *= cfg.angular_scale_positive if dyaw > 0 else cfg.angular_scale_negative
        s.x, s.y, s.yaw = integrate_arc(s.x, s.y, s.yaw, ds, dyaw)
        s.v = ds / dt
        s.omega = dyaw / dt
        s.moving = not (rpm_left == 0.0 and rpm_right == 0.0)
        self.last_update_time = now
        return s

    def is_stale(self, now: float) -> bool:
        """True when no measurement was accepted for longer than ``rpm_timeout`` (or ever)."""
        return self.last_update_time is None or now - self.last_update_time > self.config.rpm_timeout

    def twist(self, now: float) -> Tuple[float, float]:
        """(v, omega) to publish: the last measured rates, or zero when the input is stale."""
        if self.is_stale(now):
            return 0.0, 0.0
        return self.state.v, self.state.omega

    def covariance_diagonal(self) -> Tuple[float, ...]:
        """Thesis covariance diagonal: tight at rest, loose while moving (or never measured),
        with x and y inflated by ``slip_covariance_scale`` while a wheel slips."""
        at_rest = self.last_update_time is not None and not self.state.moving
        if self.state.slipping:
            k = self.config.slip_covariance_scale
            return (COVARIANCE_MOVING[0] * k, COVARIANCE_MOVING[1] * k) + COVARIANCE_MOVING[2:]
        return COVARIANCE_AT_REST if at_rest else COVARIANCE_MOVING

    def reset(self) -> None:
        """Back to the origin, at rest, no measurement yet."""
        self.state = OdometryState()
        self.last_update_time = None
