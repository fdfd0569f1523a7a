"""Sensors of the test vehicle (paper Fig. 11): an IMU and a GPS/INS velocity unit, each sampled
at its own rate. Inputs are the plant's truth (SI); seeded, so runs are reproducible bit for bit.

What a real installation adds to the ideal signals, each switchable in ``SensorParams``:

- the accelerometer at a mounting point ``imu_height`` above the roll axis and ``imu_x`` ahead of
  the C.G.: it measures (a_y + x·ṙ)·cos φ − h·φ̈ + g·sin φ (the lever-arm terms of a body-fixed
  point; h·φ̇² acts along the body's z and is not seen);
- per channel a constant bias, white noise, and an optional slow random-walk drift;
- the GPS/INS velocity at its own rate, ``gps_latency`` late; u̇, v̇ either from the unit's own
  inertial output (``velocity_rate_source = "ins"``) or differentiated from its late velocities and
  smoothed (``"differentiated"``, first order, ``velocity_rate_tau``);
- quantisation to the signals' LSB (``*_lsb``), as a CAN bus carries them.

Presets: ``perfect()`` (the first wave's, for the paper's comparisons), ``rt()`` (an RT3000-class
GPS/INS with its own good IMU), ``consumer()`` (an ESC-grade IMU in the console, a low-cost GNSS).
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from rollmpc.files import TomlMixin

from rollmpc.units import G
from rollmpc.units import DEG_TO_RAD as DEG


@dataclass(frozen=True)
class SensorParams(TomlMixin):
    """Rates [Hz], white-noise standard deviations, biases, drifts (random-walk densities per √s),
    mounting [m], latency [s], LSBs (SI; 0 turns a term off). The defaults are ``perfect()``."""

    imu_rate_hz: float = 100.0
    gps_rate_hz: float = 100.0
    accel_noise: float = 0.05           # m/s²
    accel_bias: float = 0.02            # m/s², both axes
    yaw_rate_noise: float = 0.1 * DEG   # rad/s
    yaw_rate_bias: float = 0.05 * DEG
    roll_rate_noise: float = 0.1 * DEG
    roll_rate_bias: float = 0.05 * DEG
    velocity_noise: float = 0.02        # m/s, GPS u and v
    velocity_rate_noise: float = 0.05   # m/s², GPS/INS u̇ and v̇ ("ins" source)
    imu_height: float = 0.0             # m, accelerometer above the roll axis
    imu_x: float = 0.0                  # m, accelerometer ahead of the C.G.
    accel_drift: float = 0.0            # m/s² per √s
    gyro_drift: float = 0.0             # rad/s per √s
    gps_latency: float = 0.0            # s
    velocity_rate_source: str = "ins"   # "ins" or "differentiated"
    velocity_rate_tau: float = 0.05     # s, smoothing of the differentiated velocity
    accel_lsb: float = 0.0              # m/s²
    gyro_lsb: float = 0.0               # rad/s
    velocity_lsb: float = 0.0           # m/s
    velocity_noise_tau: float = 0.0     # s, correlation time of the velocity error (0: white)
    name: str = "custom"

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name in ("velocity_rate_source", "name"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"SensorParams.{f.name} must be a finite number, got {v!r}")
        for name in ("imu_rate_hz", "gps_rate_hz"):
            v = getattr(self, name)
            if not 0 < v <= 10_000:
                raise ValueError(f"SensorParams.{name} must be in (0, 10000] Hz, got {v!r}")
        for name in ("accel_noise", "yaw_rate_noise", "roll_rate_noise", "velocity_noise", "velocity_rate_noise",
                     "accel_drift", "gyro_drift", "gps_latency", "velocity_rate_tau", "accel_lsb", "gyro_lsb",
                     "velocity_lsb", "velocity_noise_tau"):
            v = getattr(self, name)
            if not v >= 0:
                raise ValueError(f"SensorParams.{name} must be >= 0, got {v!r}")
        if not 0 <= self.gps_latency <= 1.0:
            raise ValueError(f"SensorParams.gps_latency must be in [0, 1] s, got {self.gps_latency!r}")
        for name in ("imu_height", "imu_x"):
            v = getattr(self, name)
            if not -5 <= v <= 5:
                raise ValueError(f"SensorParams.{name} must be in [-5, 5] m, got {v!r}")
        if self.velocity_rate_source not in ("ins", "differentiated"):
            raise ValueError(f"SensorParams.velocity_rate_source must be 'ins' or 'differentiated', "
                             f"got {self.velocity_rate_source!r}")

    # --- presets -------------------------------------------------------------------------
    @classmethod
    def perfect(cls) -> "SensorParams":
        """The first wave's sensors (for the paper's comparisons): an automotive MEMS IMU on the
        roll axis, an RT-class GPS/INS outputting u, v, u̇, v̇ at 100 Hz with no latency, white
        noise and constant biases only."""
        return cls(name="perfect")

    @classmethod
    def rt(cls) -> "SensorParams":
        """An RT3000-class GPS/INS with its own IMU, on the cabin floor over the C.G.

        Sources: OxTS RT3000 user manual — 100 Hz outputs, 3.5 ms output latency (v2; 1 ms
        calculation latency on v3), velocity 0.05 km/h RMS (0.014 m/s); its CAN messages carry
        velocity in 0.01 m/s, acceleration in 0.01 m/s², angular rate in 0.01°/s (the LSBs here).
        IMU (servo-grade MEMS, bias-estimated by the INS's Kalman filter): accelerometer bias
        0.01 m/s² and noise 0.01 m/s²; gyro bias 0.01°/s, noise 0.02°/s at 100 Hz (angular random
        walk 0.2°/√h). Mounted 0.25 m above the roll axis (a floor 0.4 m above the ground, an SUV's
        roll axis at 0.15 m). Its velocity is the INS's integrated one, corrected by the GNSS: its
        error is slow (modelled as first-order Gauss–Markov with a 1 s correlation time), not white
        at 100 Hz. v̇ differentiated from that velocity, smoothed over 50 ms.
        """
        return cls(imu_rate_hz=100.0, gps_rate_hz=100.0, accel_noise=0.01, accel_bias=0.01,
                   yaw_rate_noise=0.02 * DEG, yaw_rate_bias=0.01 * DEG, roll_rate_noise=0.02 * DEG,
                   roll_rate_bias=0.01 * DEG, velocity_noise=0.014, velocity_rate_noise=0.0,
                   imu_height=0.25, imu_x=0.0, gps_latency=0.0035, velocity_rate_source="differentiated",
                   velocity_rate_tau=0.05, accel_lsb=0.01, gyro_lsb=0.01 * DEG, velocity_lsb=0.01,
                   velocity_noise_tau=1.0, name="rt")

    @classmethod
    def consumer(cls) -> "SensorParams":
        """An ESC-grade IMU in the centre console and a low-cost GNSS receiver.

        Sources: ESC inertial sensor class (yaw-rate/acceleration clusters of production ESC, e.g.
        Bosch SMI-series data sheets): accelerometer offset up to ±0.08 m/s² (8 mg) after
        calibration, noise 0.03 m/s²; gyro offset 0.3°/s, noise 0.1°/s; drift with temperature as
        a random walk (0.002 m/s²/√s, 0.005°/s/√s); 100 Hz over CAN with 0.01 m/s² and 0.005°/s
        LSBs. GNSS (u-blox M8 class data sheet): 10 Hz velocity, 0.05 m/s accuracy, about 0.1 s
        latency, no inertial aiding: v̇ only by differentiation (smoothed over 0.1 s). The console
        is 0.4 m above the roll axis and 0.2 m ahead of the C.G.
        """
        return cls(imu_rate_hz=100.0, gps_rate_hz=10.0, accel_noise=0.03, accel_bias=0.08,
                   yaw_rate_noise=0.1 * DEG, yaw_rate_bias=0.3 * DEG, roll_rate_noise=0.1 * DEG,
                   roll_rate_bias=0.3 * DEG, velocity_noise=0.05, velocity_rate_noise=0.0,
                   imu_height=0.4, imu_x=0.2, accel_drift=0.002, gyro_drift=0.005 * DEG, gps_latency=0.1,
                   velocity_rate_source="differentiated", velocity_rate_tau=0.1, accel_lsb=0.01,
                   gyro_lsb=0.005 * DEG, velocity_lsb=0.01, name="consumer")

    @classmethod
    def preset(cls, name: str) -> "SensorParams":
        """perfect, rt or consumer by name."""
        presets = {"perfect": cls.perfect, "rt": cls.rt, "consumer": cls.consumer}
        if name not in presets:
            raise ValueError(f"unknown sensor preset {name!r}; known: {', '.join(presets)}")
        return presets[name]()

    def noiseless(self) -> "SensorParams":
        """The same installation with every random and constant error off (mounting, latency
        and the differentiation kept)."""
        return dataclasses.replace(self, accel_noise=0.0, accel_bias=0.0, yaw_rate_noise=0.0, yaw_rate_bias=0.0,
                                   roll_rate_noise=0.0, roll_rate_bias=0.0, velocity_noise=0.0,
                                   velocity_rate_noise=0.0, accel_drift=0.0, gyro_drift=0.0,
                                   accel_lsb=0.0, gyro_lsb=0.0, velocity_lsb=0.0)

    def replace(self, **changes) -> "SensorParams":
        return dataclasses.replace(self, **changes)


def _q(x: float, lsb: float) -> float:
    return round(x / lsb) * lsb if lsb > 0 else x


class Sensors:
    """Samples the truth; ``seed`` fixes every noise sample (runs are reproducible bit for bit).
    Call ``observe(truth)`` every plant step when the GPS has a latency (it keeps the history)."""

    def __init__(self, params: SensorParams | None = None, seed: int = 0):
        self.p = params or SensorParams()
        self.rng = np.random.default_rng(seed)
        self._next_imu = 0.0
        self._next_gps = 0.0
        self._t_imu = None
        self._drift = np.zeros(4)            # a_x, a_y, yaw rate, roll rate
        self._history: deque = deque()
        self._last_vel = None                 # (t, u, v) of the previous GPS sample
        self._rates = (0.0, 0.0)              # smoothed u̇, v̇
        self._vel_err = np.zeros(2)           # correlated velocity error (Gauss–Markov)
        self._t_gps = None

    def imu_due(self, t: float) -> bool:
        return t + 1e-12 >= self._next_imu

    def gps_due(self, t: float) -> bool:
        return t + 1e-12 >= self._next_gps

    def observe(self, truth: dict) -> None:
        """Remember the truth for the GPS's latency (only what it needs, only as long as needed)."""
        lat = self.p.gps_latency
        if lat <= 0:
            return
        h = self._history
        h.append((truth["t"], truth["u"], truth["v"], truth["u_dot"], truth["v_dot"]))
        while len(h) > 2 and h[1][0] <= truth["t"] - lat - 1e-12:
            h.popleft()

    def imu(self, truth: dict) -> dict:
        """a_x, a_y [m/s²] of a body-fixed accelerometer at the mounting point (a_y carries
        g·sin(roll)), yaw and roll rates [rad/s] of body-fixed gyros."""
        p, n = self.p, self.rng.standard_normal(4)
        t = truth.get("t", 0.0)
        if p.accel_drift > 0 or p.gyro_drift > 0:
            dt = 0.0 if self._t_imu is None else max(t - self._t_imu, 0.0)
            w = self.rng.standard_normal(4) * math.sqrt(dt)
            self._drift += w * np.array([p.accel_drift, p.accel_drift, p.gyro_drift, p.gyro_drift])
        self._t_imu = t
        self._next_imu += 1.0 / p.imu_rate_hz
        roll = truth["roll"]
        r = truth["yaw_rate"]
        phidd = truth.get("roll_accel", 0.0)
        rdot = truth.get("yaw_accel", 0.0)
        a_y = (truth["a_y"] + p.imu_x * rdot) * math.cos(roll) - p.imu_height * phidd + G * math.sin(roll)
        a_x = truth["a_x"] - p.imu_x * r * r
        d = self._drift
        return dict(
            a_x=_q(a_x + p.accel_bias + d[0] + p.accel_noise * n[0], p.accel_lsb),
            a_y=_q(a_y + p.accel_bias + d[1] + p.accel_noise * n[1], p.accel_lsb),
            yaw_rate=_q(r * math.cos(roll) + p.yaw_rate_bias + d[2] + p.yaw_rate_noise * n[2], p.gyro_lsb),
            roll_rate=_q(truth["roll_rate"] + p.roll_rate_bias + d[3] + p.roll_rate_noise * n[3], p.gyro_lsb),
        )

    def _late(self, truth: dict):
        """(t, u, v, u̇, v̇) of the truth ``gps_latency`` ago (the newest sample that old)."""
        lat = self.p.gps_latency
        if lat <= 0 or not self._history:
            return truth["t"] if "t" in truth else 0.0, truth["u"], truth["v"], truth["u_dot"], truth["v_dot"]
        target = truth["t"] - lat
        pick = self._history[0]
        for s in self._history:
            if s[0] <= target + 1e-12:
                pick = s
            else:
                break
        return pick

    def gps(self, truth: dict) -> dict:
        """u, v [m/s] and u̇, v̇ [m/s²] in the vehicle's heading frame, as the unit outputs them."""
        p, n = self.p, self.rng.standard_normal(4)
        self._next_gps += 1.0 / p.gps_rate_hz
        t, u, v, u_dot, v_dot = self._late(truth)
        if p.velocity_noise_tau > 0:
            # stationary std velocity_noise, correlation time velocity_noise_tau
            h = 1.0 / p.gps_rate_hz if self._t_gps is None else max(t - self._t_gps, 0.0)
            a = math.exp(-h / p.velocity_noise_tau)
            if self._t_gps is None:
                self._vel_err = p.velocity_noise * n[:2]
            else:
                self._vel_err = a * self._vel_err + p.velocity_noise * math.sqrt(1 - a * a) * n[:2]
            err = self._vel_err
        else:
            err = p.velocity_noise * n[:2]
        self._t_gps = t
        um = _q(u + err[0], p.velocity_lsb)
        vm = _q(v + err[1], p.velocity_lsb)
        if p.velocity_rate_source == "ins":
            ud, vd = u_dot + p.velocity_rate_noise * n[2], v_dot + p.velocity_rate_noise * n[3]
        else:
            if self._last_vel is not None and t > self._last_vel[0]:
                h = t - self._last_vel[0]
                raw = ((um - self._last_vel[1]) / h, (vm - self._last_vel[2]) / h)
                k = h / (p.velocity_rate_tau + h)
                self._rates = tuple(r0 + k * (r1 - r0) for r0, r1 in zip(self._rates, raw))
            self._last_vel = (t, um, vm)
            ud, vd = self._rates
        return dict(u=um, v=vm, u_dot=ud, v_dot=vd)
