"""Driver inputs of the standard tests (SPEC §8): handwheel angle and drive torque as functions
of time and of what the driver sees. Angles in the definitions are degrees and speeds mph or
km/h (test-procedure units), converted once, here; everything returned is SI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

MPH = 0.44704          # m/s per mph
KMH = 1.0 / 3.6        # m/s per km/h
DEG = math.pi / 180.0


class SpeedHold:
    """PI speed controller: equal drive torque on the four wheels [N·m] to hold a speed."""

    def __init__(self, target: float, kp: float = 600.0, ki: float = 150.0, limit: float = 1200.0):
        self.target, self.kp, self.ki, self.limit = target, kp, ki, limit
        self.integral = 0.0

    def torque(self, dt: float, u: float) -> float:
        e = self.target - u
        self.integral = min(max(self.integral + e * dt, -self.limit / self.ki), self.limit / self.ki)
        return min(max(self.kp * e + self.ki * self.integral, -self.limit), self.limit)


@dataclass
class Sism:
    """Slowly increasing steer (SPEC §8): hold the speed, then the handwheel rises at 13.5°/s
    from 0 to 270°. direction +1 steers left, −1 right."""

    speed: float = 50.0 * MPH
    direction: int = 1
    rate: float = 13.5 * DEG
    max_angle: float = 270.0 * DEG
    t_start: float = 1.0
    name: str = "sism"

    def __post_init__(self):
        self._hold = SpeedHold(self.speed)

    @property
    def duration(self) -> float:
        return self.t_start + self.max_angle / self.rate

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        """(handwheel [rad], drive torque per wheel [N·m])."""
        hw = self.direction * min(max(t - self.t_start, 0.0) * self.rate, self.max_angle)
        return hw, self._hold.torque(dt, truth["u"]) / 4.0


@dataclass
class Fishhook:
    """NHTSA fishhook with roll-rate feedback (SPEC §8): coast; steer at 720°/s to the amplitude,
    dwell until |roll rate| ≤ 1.5°/s, counter-steer at 720°/s to −amplitude, hold 3 s, return to
    zero at 720°/s. direction +1 steers left first."""

    amplitude: float = 173.1 * DEG
    speed: float = 50.0 * MPH
    direction: int = 1
    rate: float = 720.0 * DEG
    roll_rate_threshold: float = 1.5 * DEG
    hold: float = 3.0
    t_start: float = 0.5
    tail: float = 1.0
    name: str = "fishhook"
    _phase: int = field(default=0, init=False)
    _t_phase: float = field(default=0.0, init=False)
    _angle: float = field(default=0.0, init=False)

    @property
    def duration(self) -> float:
        # dwell is at most ~1 s; the run stops early on roll-over
        return self.t_start + 3 * self.amplitude / self.rate + 1.0 + self.hold + self.tail + self.amplitude / self.rate

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        a, d, step = self.amplitude, self.direction, self.rate * dt
        if self._phase == 0 and t >= self.t_start:
            self._phase = 1
        if self._phase == 1:                       # first steer
            self._angle = min(self._angle + step, a)
            if self._angle >= a:
                self._phase, self._t_phase = 2, t
        elif self._phase == 2:                     # dwell on roll-rate feedback
            if t - self._t_phase > 0.05 and abs(truth["roll_rate"]) <= self.roll_rate_threshold:
                self._phase = 3
        elif self._phase == 3:                     # counter-steer
            self._angle = max(self._angle - step, -a)
            if self._angle <= -a:
                self._phase, self._t_phase = 4, t
        elif self._phase == 4 and t - self._t_phase >= self.hold:
            self._phase = 5
        elif self._phase == 5:                     # return to zero
            self._angle = min(self._angle + step, 0.0)
        return d * self._angle, 0.0


def sism_swa_at(handwheel, a_y, level_g: float = 0.3, lo_g: float = 0.1, hi_g: float = 0.375) -> float:
    """Handwheel angle [rad] at |a_y| = level_g from a straight-line fit of |handwheel| against
    |a_y| over lo_g..hi_g (SPEC §8), using the samples before |a_y| first exceeds hi_g."""
    import numpy as np

    ay = np.abs(np.asarray(a_y)) / 9.81
    hw = np.abs(np.asarray(handwheel))
    above = np.nonzero(ay > hi_g)[0]
    end = above[0] if len(above) else len(ay)
    sel = np.zeros(len(ay), bool)
    sel[:end] = (ay[:end] >= lo_g) & (ay[:end] <= hi_g)
    if sel.sum() < 10:
        raise ValueError(f"SISM never covered {lo_g}-{hi_g} g: only {int(sel.sum())} samples")
    slope, icpt = np.polyfit(ay[sel], hw[sel], 1)
    return float(slope * level_g + icpt)
