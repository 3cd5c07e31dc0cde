"""Differential-drive kinematics of the diffbot base (thesis §2.1; the robot of §3.1–3.4).

Pure numpy, no ROS. Units are SI (metres, seconds, radians) except wheel speeds, which are in
revolutions per minute (rpm) as the firmware reports them, and encoder counts. Signs follow
REP-103: x forward, y left, yaw counter-clockwise; a wheel turning so that the robot moves
forward has a positive rpm.

Every function accepts scalars or numpy arrays (broadcasting), so the same code serves one
odometry update and a batch of trajectories.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from .geometry import wrap_angle
from .params import check_ranges, ranged

@dataclass(frozen=True)
class DiffDriveGeometry:
    """Geometry of the drive; defaults are the thesis robot's.

    wheel_diameter: wheel diameter [m] (> 0).
    track_width: distance between the wheel centres [m] (> 0).
    gear_ratio: motor turns per wheel turn (> 0).
    encoder_ppr: encoder pulses counted per motor turn (> 0).
    max_rpm: wheel speed limit [rpm] (> 0).
    """

    wheel_diameter: float = ranged(0.1, gt=0, finite=True)
    track_width: float = ranged(0.23, gt=0, finite=True)
    gear_ratio: float = ranged(64.0, gt=0, finite=True)
    encoder_ppr: float = ranged(12.0, gt=0, finite=True)
    max_rpm: float = ranged(120.0, gt=0, finite=True)

    def __post_init__(self) -> None:
        check_ranges(self)

    @property
    def counts_per_wheel_turn(self) -> float:
        """Encoder counts per wheel revolution (gear ratio × pulses per motor turn)."""
        return self.gear_ratio * self.encoder_ppr

    @property
    def wheel_circumference(self) -> float:
        """Distance one wheel revolution rolls [m]."""
        return math.pi * self.wheel_diameter


def counts_to_distance(counts, geometry: DiffDriveGeometry = DiffDriveGeometry()):
    """Wheel travel [m] for a number of encoder counts (signed)."""
    return counts * (geometry.wheel_circumference / geometry.counts_per_wheel_turn)


def distance_to_counts(distance, geometry: DiffDriveGeometry = DiffDriveGeometry()):
    """Encoder counts (float, signed) for a wheel travel [m]; inverse of counts_to_distance."""
    return distance * (geometry.counts_per_wheel_turn / geometry.wheel_circumference)


def rpm_to_speed(rpm, geometry: DiffDriveGeometry = DiffDriveGeometry()):
    """Wheel rim speed [m/s] for a wheel speed [rpm]."""
    return rpm * (geometry.wheel_circumference / 60.0)


def speed_to_rpm(speed, geometry: DiffDriveGeometry = DiffDriveGeometry()):
    """Wheel speed [rpm] for a rim speed [m/s]; inverse of rpm_to_speed."""
    return speed * (60.0 / geometry.wheel_circumference)


def twist_to_wheel_rpm(v, omega, geometry: DiffDriveGeometry = DiffDriveGeometry()) -> Tuple:
    """Wheel set-points (left, right) [rpm] for a body twist (v [m/s], omega [rad/s]).

    Thesis eq. 2.11–2.12: v_R = v + (L/2)·ω, v_L = v − (L/2)·ω.
    """
    half = 0.5 * geometry.track_width
    return speed_to_rpm(v - half * omega, geometry), speed_to_rpm(v + half * omega, geometry)


def wheel_rpm_to_twist(rpm_left, rpm_right, geometry: DiffDriveGeometry = DiffDriveGeometry()) -> Tuple:
    """Body twist (v [m/s], omega [rad/s]) for wheel speeds (left, right) [rpm]."""
    v_left = rpm_to_speed(rpm_left, geometry)
    v_right = rpm_to_speed(rpm_right, geometry)
    return 0.5 * (v_left + v_right), (v_right - v_left) / geometry.track_width


def wheel_travel_to_motion(ds_left, ds_right, track_width: float = 0.23) -> Tuple:
    """Arc length travelled by the base centre [m] and heading change [rad] for wheel travels [m]."""
    return 0.5 * (ds_left + ds_right), (ds_right - ds_left) / track_width


def integrate_arc(x, y, yaw, ds, dyaw) -> Tuple:
    """Pose after moving a distance ds [m] along a circular arc that turns the heading by dyaw [rad].

    This is the exact arc of thesis eq. 2.10: with radius r = ds/dyaw the centre moves along
    the chord of length 2·r·sin(dyaw/2) in the direction yaw + dyaw/2. Written as
    ds·sinc(dyaw/2) it has no division, so dyaw → 0 gives the straight line
    (x += ds·cos yaw, y += ds·sin yaw) smoothly and dyaw = 0 exactly is fine.
    A pure spin (ds = 0) leaves the position unchanged. The returned yaw is wrapped to [-pi, pi).
    """
    half = 0.5 * np.asarray(dyaw, dtype=float)
    # numpy's sinc is sin(pi t)/(pi t)
    chord = ds * np.sinc(half / math.pi)
    heading = yaw + half
    new_x = x + chord * np.cos(heading)
    new_y = y + chord * np.sin(heading)
    new_yaw = wrap_angle(yaw + np.asarray(dyaw, dtype=float))
    if np.ndim(new_x) == 0:
        return float(new_x), float(new_y), float(new_yaw)
    return new_x, new_y, new_yaw


def integrate_wheels(x, y, yaw, ds_left, ds_right, track_width: float = 0.23) -> Tuple:
    """Exact-arc pose update from the two wheel travels [m] (see integrate_arc)."""
    ds, dyaw = wheel_travel_to_motion(ds_left, ds_right, track_width)
    return integrate_arc(x, y, yaw, ds, dyaw)
