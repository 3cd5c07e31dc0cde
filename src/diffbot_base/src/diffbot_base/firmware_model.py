"""Model of the diffbot Arduino firmware and its drive (thesis §3, appendix), minus its defects.

Pure Python, no ROS. Per wheel: a 12 V DC motor (first-order speed response to the PWM duty,
no-load 8100 rpm at the motor), gearbox 64, encoder 12 pulses per motor turn (one edge counted,
direction from channel B, so counts are signed). Every ``loop_time`` (100 ms) the firmware reads
the encoder counts, computes the signed wheel rpm, runs the thesis's PID per wheel (Kp 1.46,
Ki 0.05, Kd 0.02 in the thesis's incremental form: the PWM accumulates P + D + I) with a bounded
integral term and a signed command clamped to [-255, 255] (direction line + 8-bit PWM), and
emits one ``rpm`` sample (left rpm, right rpm, loop dt). ``cmd_vel`` sets the wheel set-points
(the thesis's formula); when none arrives for ``cmd_vel_timeout`` (0.5 s) the motors stop.

Between control ticks the duty is constant, so the motor model is integrated exactly (no step
size): speed relaxes exponentially towards duty × no-load speed × (1 − load).
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

from .params import check_ranges, ranged


@dataclass(frozen=True)
class FirmwareConfig:
    """Private parameters of ``firmware_sim`` (units in brackets)."""

    wheel_diameter: float = ranged(0.1, gt=0)       # [m]
    track_width: float = ranged(0.23, gt=0)         # [m]
    gear_ratio: float = ranged(64.0, gt=0)          # motor turns per wheel turn
    encoder_ppr: float = ranged(12.0, gt=0)         # counted pulses per motor turn
    max_rpm: float = ranged(120.0, gt=0)            # set-point limit [wheel rpm] (both scaled together)
    motor_no_load_rpm: float = ranged(8100.0, gt=0)  # motor speed at full duty, no load [rpm]
    motor_time_constant: float = ranged(0.05, gt=0)  # mechanical time constant incl. the robot's inertia [s]
    kp: float = ranged(1.46, ge=0)                  # thesis PID gains (PWM counts per rpm of error)
    ki: float = ranged(0.05, ge=0)
    kd: float = ranged(0.02, ge=0)
    integral_limit: float = ranged(40.0, ge=0)      # bound of the integral term [PWM counts]
    loop_time: float = ranged(0.1, gt=0)            # LOOPTIME [s]
    cmd_vel_timeout: float = ranged(0.5, gt=0)      # watchdog [s]
    motor_noise: float = ranged(0.0, ge=0)          # std of a per-loop relative gain error of each motor
    encoder_noise: float = ranged(0.0, ge=0)        # std of extra counts per loop on each encoder
    seed: int = 0                                   # RNG seed of the noise

    def __post_init__(self) -> None:
        check_ranges(self)

    @property
    def counts_per_wheel_turn(self) -> float:
        return self.gear_ratio * self.encoder_ppr

    @property
    def wheel_no_load_rpm(self) -> float:
        return self.motor_no_load_rpm / self.gear_ratio


def twist_to_setpoints(v: float, omega: float, cfg: FirmwareConfig) -> Tuple[float, float]:
    """Wheel rpm set-points by the thesis's formula, rpm = v·60/(π·D) ∓ ω·L·60/(2·π·D)
    (minus for the left wheel), scaled together so neither exceeds ``max_rpm``."""
    forward = v * 60.0 / (math.pi * cfg.wheel_diameter)
    turn = omega * cfg.track_width * 60.0 / (2.0 * math.pi * cfg.wheel_diameter)
    left, right = forward - turn, forward + turn
    if not (math.isfinite(left) and math.isfinite(right)):
        return 0.0, 0.0
    biggest = max(abs(left), abs(right))
    if biggest > cfg.max_rpm:
        left, right = left * cfg.max_rpm / biggest, right * cfg.max_rpm / biggest
    return left, right


@dataclass
class WheelPid:
    """The thesis's incremental PID, signed, with a bounded integral and clamped output."""

    kp: float
    ki: float
    kd: float
    integral_limit: float
    command: float = 0.0      # signed duty [-255, 255] (sign = direction line)
    integral: float = 0.0
    last_error: float = 0.0

    def reset(self) -> None:
        self.command = self.integral = self.last_error = 0.0

    def update(self, setpoint: float, actual: float) -> int:
        """New signed 8-bit command from the set-point and the measured rpm (signed)."""
        if setpoint == 0.0:
            self.reset()          # stop: no duty, no wind-up
            return 0
        error = setpoint - actual
        self.integral += self.ki * (error + self.last_error)
        self.integral = max(-self.integral_limit, min(self.integral_limit, self.integral))
        step = self.kp * error + self.kd * (error - self.last_error) + self.integral
        self.command = max(-255.0, min(255.0, self.command + step))
        self.last_error = error
        return int(self.command)


@dataclass
class Wheel:
    """DC motor + gearbox + encoder of one wheel; state in wheel rpm and motor turns."""

    rpm: float = 0.0          # true wheel speed [rpm]
    motor_turns: float = 0.0  # true motor position [turns]
    duty: int = 0             # signed [-255, 255]
    gain: float = 1.0         # motor gain error (noise)
    load: float = 0.0         # fraction of the drive lost to load/slip [0, 1]

    def advance(self, dt: float, cfg: FirmwareConfig) -> None:
        """Exact solution of tau·d(rpm)/dt = target − rpm over dt with a constant duty."""
        if dt <= 0:
            return
        target = self.duty / 255.0 * cfg.wheel_no_load_rpm * self.gain * (1.0 - self.load)
        tau = cfg.motor_time_constant
        decay = math.exp(-dt / tau)
        wheel_turns = (target * dt + (self.rpm - target) * tau * (1.0 - decay)) / 60.0
        self.motor_turns += wheel_turns * cfg.gear_ratio
        self.rpm = target + (self.rpm - target) * decay

    def counts(self, cfg: FirmwareConfig) -> int:
        """Encoder count (one edge per pulse, signed by the direction channel)."""
        return math.floor(self.motor_turns * cfg.encoder_ppr)


@dataclass(frozen=True)
class RpmSample:
    """One ``rpm`` message of the firmware: measured signed wheel rpm and the loop's dt [s]."""

    time: float
    left: float
    right: float
    dt: float


@dataclass
class FirmwareModel:
    config: FirmwareConfig = field(default_factory=FirmwareConfig)
    time: float = 0.0
    setpoints: Tuple[float, float] = (0.0, 0.0)
    last_cmd_time: Optional[float] = None
    watchdog_tripped: bool = False

    def __post_init__(self) -> None:
        cfg = self.config
        self.rng = random.Random(cfg.seed)
        self.wheels = (Wheel(), Wheel())
        self.pids = tuple(WheelPid(cfg.kp, cfg.ki, cfg.kd, cfg.integral_limit) for _ in range(2))
        self.last_counts = [0, 0]
        self.last_tick = self.time
        self.next_tick = self.time + cfg.loop_time

    def set_cmd_vel(self, v: float, omega: float) -> None:
        """A cmd_vel received now (at ``self.time``)."""
        self.setpoints = twist_to_setpoints(v, omega, self.config)
        self.last_cmd_time = self.time
        self.watchdog_tripped = False

    def reset(self, t: float) -> None:
        """The MCU restarts at time ``t`` [s] (reset button, brown-out, watchdog reboot): no
        set-point, no command seen yet, PIDs cleared, motors off, and the encoder counters start
        again at zero; the wheels themselves coast on (their speed is physics, not firmware)."""
        self.advance(t)
        self.setpoints = (0.0, 0.0)
        self.last_cmd_time = None
        self.watchdog_tripped = False
        for wheel, pid in zip(self.wheels, self.pids):
            pid.reset()
            wheel.duty = 0
            wheel.motor_turns = 0.0       # the counter restarts at 0 where the shaft stands
        self.last_counts = [0, 0]
        self.last_tick = self.time
        self.next_tick = self.time + self.config.loop_time

    def set_load(self, left: float, right: float) -> None:
        """Per-wheel load/slip fraction in [0, 1] (0 = free rolling)."""
        for wheel, load in zip(self.wheels, (left, right)):
            wheel.load = min(1.0, max(0.0, float(load))) if math.isfinite(load) else 0.0

    @property
    def true_rpm(self) -> Tuple[float, float]:
        """True wheel speeds [rpm] (before encoder quantisation and noise)."""
        return self.wheels[0].rpm, self.wheels[1].rpm

    def advance(self, t: float) -> List[RpmSample]:
        """Run the model to time ``t`` [s]; return the rpm samples of the control loops passed."""
        samples: List[RpmSample] = []
        if t < self.time:             # clock went back (sim reset): restart the loop timing
            self.time = t
            self.last_tick = t
            self.next_tick = t + self.config.loop_time
            return samples
        while self.next_tick <= t:
            self._advance_wheels(self.next_tick - self.time)
            self.time = self.next_tick
            samples.append(self._control_tick())
            self.next_tick += self.config.loop_time
            if self.next_tick <= self.time:   # guard against float stagnation
                self.next_tick = self.time + self.config.loop_time
        self._advance_wheels(t - self.time)
        self.time = t
        return samples

    def _advance_wheels(self, dt: float) -> None:
        for wheel in self.wheels:
            wheel.advance(dt, self.config)

    def _control_tick(self) -> RpmSample:
        cfg = self.config
        dt = self.time - self.last_tick
        self.last_tick = self.time
        if self.last_cmd_time is not None and self.time - self.last_cmd_time > cfg.cmd_vel_timeout:
            if not self.watchdog_tripped:
                self.watchdog_tripped = True
            self.setpoints = (0.0, 0.0)
        measured = []
        for i, wheel in enumerate(self.wheels):
            counts = wheel.counts(cfg)
            delta = counts - self.last_counts[i]
            self.last_counts[i] = counts
            if cfg.encoder_noise > 0:
                delta += round(self.rng.gauss(0.0, cfg.encoder_noise))
            rpm = delta / cfg.counts_per_wheel_turn / dt * 60.0 if dt > 0 else 0.0
            measured.append(rpm)
            wheel.duty = self.pids[i].update(self.setpoints[i], rpm)
            noise = self.rng.gauss(0.0, cfg.motor_noise) if cfg.motor_noise > 0 else 0.0
            wheel.gain = 1.0 + noise
        return RpmSample(self.time, measured[0], measured[1], dt)
