"""Sensors of the test vehicle (paper Fig. 11): an IMU and a GPS velocity unit, each sampled at
its own rate with seeded white noise and a constant bias. Inputs are the plant's truth (SI)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEG = math.pi / 180.0
G = 9.81


@dataclass(frozen=True)
class SensorParams:
    """Rates [Hz], white-noise standard deviations and biases (SI). Defaults: an automotive MEMS
    IMU, and an RT-class GPS/INS unit (the paper's OxTS RT2500) that outputs the velocities u, v
    and their derivatives u̇, v̇ in the level heading frame at 100 Hz from its own GPS/IMU fusion —
    "GPS or an estimator" in SPEC §3."""

    imu_rate_hz: float = 100.0
    gps_rate_hz: float = 100.0
    accel_noise: float = 0.05           # m/s²
    accel_bias: float = 0.02            # m/s², both axes
    yaw_rate_noise: float = 0.1 * DEG   # rad/s
    yaw_rate_bias: float = 0.05 * DEG
    roll_rate_noise: float = 0.1 * DEG
    roll_rate_bias: float = 0.05 * DEG
    velocity_noise: float = 0.02        # m/s, GPS u and v
    velocity_rate_noise: float = 0.05   # m/s², GPS/INS u̇ and v̇

    def __post_init__(self):
        for name in ("imu_rate_hz", "gps_rate_hz"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"SensorParams.{name} must be > 0, got {v!r}")
        for name in ("accel_noise", "yaw_rate_noise", "roll_rate_noise", "velocity_noise", "velocity_rate_noise"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"SensorParams.{name} must be >= 0, got {v!r}")

    def noiseless(self) -> "SensorParams":
        return SensorParams(self.imu_rate_hz, self.gps_rate_hz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class Sensors:
    """Samples the truth; ``seed`` fixes every noise sample (runs are reproducible bit for bit)."""

    def __init__(self, params: SensorParams | None = None, seed: int = 0):
        self.p = params or SensorParams()
        self.rng = np.random.default_rng(seed)
        self._next_imu = 0.0
        self._next_gps = 0.0

    def imu_due(self, t: float) -> bool:
        return t + 1e-12 >= self._next_imu

    def gps_due(self, t: float) -> bool:
        return t + 1e-12 >= self._next_gps

    def imu(self, truth: dict) -> dict:
        """a_x, a_y [m/s²] of a body-fixed accelerometer (a_y carries g·sin(roll)), yaw and roll
        rates [rad/s] of body-fixed gyros."""
        p, n = self.p, self.rng.standard_normal(4)
        self._next_imu += 1.0 / p.imu_rate_hz
        roll = truth["roll"]
        return dict(
            a_x=truth["a_x"] + p.accel_bias + p.accel_noise * n[0],
            a_y=truth["a_y"] * math.cos(roll) + G * math.sin(roll) + p.accel_bias + p.accel_noise * n[1],
            yaw_rate=truth["yaw_rate"] * math.cos(roll) + p.yaw_rate_bias + p.yaw_rate_noise * n[2],
            roll_rate=truth["roll_rate"] + p.roll_rate_bias + p.roll_rate_noise * n[3],
        )

    def gps(self, truth: dict) -> dict:
        """u, v [m/s] and u̇, v̇ [m/s²] in the vehicle's heading frame."""
        p, n = self.p, self.rng.standard_normal(4)
        self._next_gps += 1.0 / p.gps_rate_hz
        return dict(u=truth["u"] + p.velocity_noise * n[0], v=truth["v"] + p.velocity_noise * n[1],
                    u_dot=truth["u_dot"] + p.velocity_rate_noise * n[2],
                    v_dot=truth["v_dot"] + p.velocity_rate_noise * n[3])
