"""Minimum-jerk joint-space paths between two command vectors, as fast as the limits allow.

All joints share one time scaling s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T, so the
path is a straight line in joint space that starts and ends at rest (zero velocity and
acceleration). For a joint moving by D over duration T:

    velocity     D s'(tau) / T,      peak at tau = 1/2:  s' = 15/8       -> 1.875 |D| / T
    acceleration D s''(tau) / T^2,   peak at tau = 1/2 -+ sqrt(3)/6: s'' = 10 sqrt(3)/3
                                                                         -> 5.7735 |D| / T^2

so the shortest duration meeting velocity limit v and acceleration limit a for every joint is

    T = max_i max(1.875 |D_i| / v_i, sqrt(5.7735 |D_i| / a_i)),

rounded up to whole control steps. Sampling at the control rate cannot exceed the peaks: a
step's displacement is the integral of the velocity over it (<= peak * dt), and the change of
two successive steps is a double integral of the acceleration (<= peak * dt^2), so the samples
pass `SafetyFilter`'s velocity and acceleration checks when both use the same limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from control.safety_filter_config import SafetyFilterConfig
from robots.description import RobotConfig

#: Peak of s'(tau): 15/8.
PEAK_VELOCITY = 1.875
#: Peak of |s''(tau)|: 10 sqrt(3) / 3.
PEAK_ACCELERATION = 10.0 * math.sqrt(3.0) / 3.0


@dataclass(frozen=True)
class PathLimits:
    """Velocity (units/s) and acceleration (units/s^2) limits per command value, and the rate."""

    velocity: np.ndarray
    acceleration: np.ndarray
    dt: float

    @staticmethod
    def from_configs(robot: RobotConfig, controller: SafetyFilterConfig) -> PathLimits:
        """The safety filter's own limits, so that paths pass it unchanged."""
        return PathLimits(
            velocity=controller.command_velocity(robot),
            acceleration=controller.command_acceleration(robot),
            dt=controller.dt,
        )


@dataclass(frozen=True)
class JointPath:
    """A sampled path: row k is the command at time k * dt (row 0 the start, last the goal)."""

    times_s: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    duration_s: float

    @property
    def targets(self) -> np.ndarray:
        """The commands to send after the start, one per control step, ending at the goal."""
        return self.positions[1:]

    def __len__(self) -> int:
        return self.positions.shape[0]


def minimum_jerk_duration(
    start: np.ndarray, goal: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray
) -> float:
    """Shortest duration (s) of a minimum-jerk move from start to goal within both limits."""
    delta = np.abs(np.asarray(goal, float) - np.asarray(start, float))
    moving = delta > 0.0
    if not moving.any():
        return 0.0
    by_velocity = PEAK_VELOCITY * delta[moving] / velocity[moving]
    by_acceleration = np.sqrt(PEAK_ACCELERATION * delta[moving] / acceleration[moving])
    return float(max(by_velocity.max(), by_acceleration.max()))


def minimum_jerk(
    start: np.ndarray, goal: np.ndarray, duration_s: float, times_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, velocities and accelerations (len(times), n) of the path at `times_s`."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    delta = goal - start
    times_s = np.asarray(times_s, float)
    if duration_s <= 0.0:
        n = times_s.size
        return np.tile(goal, (n, 1)), np.zeros((n, goal.size)), np.zeros((n, goal.size))
    tau = np.clip(times_s / duration_s, 0.0, 1.0)[:, None]
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    ds = 30.0 * tau**2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
    return (
        start + s * delta,
        ds * delta / duration_s,
        dds * delta / duration_s**2,
    )


def minimum_jerk_path(start: np.ndarray, goal: np.ndarray, limits: PathLimits) -> JointPath:
    """The fastest minimum-jerk path from `start` to `goal` sampled at the control rate.

    The duration is rounded up to whole steps; the last sample is exactly `goal`. A path of
    no motion has the single sample `start`.
    """
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    if start.shape != goal.shape or start.shape != limits.velocity.shape:
        raise ValueError(
            f"start {start.shape}, goal {goal.shape} and limits {limits.velocity.shape} must "
            "have the same shape"
        )
    if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
        raise ValueError("minimum_jerk_path needs finite start and goal commands")
    shortest = minimum_jerk_duration(start, goal, limits.velocity, limits.acceleration)
    steps = math.ceil(shortest / limits.dt - 1e-9) if shortest > 0.0 else 0
    duration = steps * limits.dt
    times = np.arange(steps + 1) * limits.dt
    positions, velocities, accelerations = minimum_jerk(start, goal, duration, times)
    positions[-1] = goal
    return JointPath(times, positions, velocities, accelerations, duration)
