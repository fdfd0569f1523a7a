"""Driver inputs of the standard tests (docs/theory.md §8): handwheel angle and drive torque as functions
of time and of what the driver sees. Angles in the definitions are degrees and speeds mph or
km/h (test-procedure units), converted once, here; everything returned is SI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rollmpc.units import G, KMH, MPH
from rollmpc.units import DEG_TO_RAD as DEG   # kept: `from rollmpc.studies.maneuvers import DEG` (degrees → rad)


class SpeedHold:
    """PI speed controller: equal drive torque on the four wheels [N·m] to hold a speed."""

    def __init__(self, target: float, kp: float = 600.0, ki: float = 150.0, limit: float = 1200.0):
        self.target, self.kp, self.ki, self.limit = target, kp, ki, limit
        self.integral = 0.0

    def torque(self, dt: float, u: float) -> float:
        e = self.target - u
        self.integral = min(max(self.integral + e * dt, -self.limit / self.ki), self.limit / self.ki)
        return min(max(self.kp * e + self.ki * self.integral, -self.limit), self.limit)


class _SpeedHeld:
    """A maneuver whose driver holds the entry speed (a dataclass's __post_init__ makes the hold)."""

    def __post_init__(self):
        self._hold = SpeedHold(self.speed)

    def _drive(self, dt: float, truth: dict) -> float:
        """Drive torque per wheel [N·m] that holds the speed."""
        return self._hold.torque(dt, truth["u"]) / 4.0


@dataclass
class Sism(_SpeedHeld):
    """Slowly increasing steer (docs/theory.md §8): hold the speed, then the handwheel rises at 13.5°/s
    from 0 to 270°. direction +1 steers left, −1 right."""

    speed: float = 50.0 * MPH
    direction: int = 1
    rate: float = 13.5 * DEG
    max_angle: float = 270.0 * DEG
    t_start: float = 1.0
    name: str = "sism"

    @property
    def duration(self) -> float:
        return self.t_start + self.max_angle / self.rate

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        """(handwheel [rad], drive torque per wheel [N·m])."""
        hw = self.direction * min(max(t - self.t_start, 0.0) * self.rate, self.max_angle)
        return hw, self._drive(dt, truth)


def check_direction(direction) -> int:
    """+1 (left first) or −1 (right first); "left"/"right" are accepted too."""
    named = {"left": 1, "right": -1}
    if isinstance(direction, str) and direction in named:
        return named[direction]
    if isinstance(direction, bool) or direction not in (1, -1):
        raise ValueError(f"direction must be 1 or 'left' (left first), -1 or 'right', got {direction!r}")
    return int(direction)


def check_amplitude(amplitude) -> float:
    """A handwheel amplitude in (0, 720°], in rad."""
    if isinstance(amplitude, bool) or not isinstance(amplitude, (int, float)) or not (
            math.isfinite(amplitude) and 0.0 < amplitude <= 720.0 * DEG):
        raise ValueError(f"amplitude must be in (0, 720] deg as rad (0, {720 * DEG:.2f}], got {amplitude!r}")
    return float(amplitude)


class _SteerChecks:
    """The argument checks of the handwheel maneuvers (a dataclass's __post_init__)."""

    def __post_init__(self):
        self.direction = check_direction(self.direction)
        self.amplitude = check_amplitude(self.amplitude)


@dataclass
class Fishhook(_SteerChecks):
    """NHTSA fishhook with roll-rate feedback (docs/theory.md §8): coast; steer at 720°/s to the amplitude,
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
    |a_y| over lo_g..hi_g (docs/theory.md §8), using the samples before |a_y| first exceeds hi_g."""
    ay = np.abs(np.asarray(a_y)) / G
    hw = np.abs(np.asarray(handwheel))
    above = np.nonzero(ay > hi_g)[0]
    end = above[0] if len(above) else len(ay)
    sel = np.zeros(len(ay), bool)
    sel[:end] = (ay[:end] >= lo_g) & (ay[:end] <= hi_g)
    if sel.sum() < 10:
        raise ValueError(f"SISM never covered {lo_g}-{hi_g} g: only {int(sel.sum())} samples")
    slope, icpt = np.polyfit(ay[sel], hw[sel], 1)
    return float(slope * level_g + icpt)


def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


@dataclass
class DoubleLaneChange(_SpeedHeld):
    """ISO 3888-1 double lane change with a pure-pursuit driver (docs/theory.md §8).

    Sections 15, 30, 25, 25, 30 m; lane widths 1.1·W+0.25, 1.2·W+0.25, 1.3·W+0.25 m (W the
    vehicle width); the side lane's centre 3.5 m to the left. The driver holds the entry speed
    and steers at a preview point ``preview`` seconds ahead on a reference line that moves across
    within the middle ``sharpness`` share of each transition section (1: the whole section; smaller
    is a later, harsher lane change), through a first-order neuromuscular lag and a handwheel
    rate limit. ``steering_ratio`` and ``wheelbase`` are the vehicle's.
    """

    speed: float = 55.0 * KMH
    vehicle_width: float = 1.85          # Equinox body width [m]
    steering_ratio: float = 16.5
    wheelbase: float = 3.177
    preview: float = 0.45                # s
    sharpness: float = 0.45              # a harsh lane change, as the paper's driver's
    driver_lag: float = 0.08             # s
    max_rate: float = 1000.0 * DEG       # rad/s at the handwheel
    run_up: float = 20.0                 # m of straight road before the first gate
    tail: float = 1.5                    # s after the last section
    offset: float = 3.5                  # m
    name: str = "dlc"

    def __post_init__(self):
        w = self.vehicle_width
        x = [0.0]
        for L in (15.0, 30.0, 25.0, 25.0, 30.0):
            x.append(x[-1] + L)
        self.x_sections = x                                  # section boundaries [m]
        self.lane_widths = (1.1 * w + 0.25, 1.2 * w + 0.25, 1.3 * w + 0.25)
        self._hw = 0.0
        super().__post_init__()

    @property
    def duration(self) -> float:
        return (self.run_up + self.x_sections[-1]) / self.speed + self.tail

    def x0(self) -> float:
        """Start position [m] relative to the first gate (the plant starts at x = 0)."""
        return -self.run_up

    def reference(self, x: float) -> float:
        """Reference lateral position [m] at distance x past the first gate."""
        xs, s = self.x_sections, self.sharpness

        def move(a, b):
            mid, half = 0.5 * (a + b), 0.5 * s * (b - a)
            return _smoothstep((x - (mid - half)) / (2 * half))

        return self.offset * (move(xs[1], xs[2]) - move(xs[3], xs[4]))

    def lane(self, x: float):
        """(centre, width) of the lane the cones mark at x, or None in a transition."""
        xs = self.x_sections
        if xs[0] <= x <= xs[1]:
            return 0.0, self.lane_widths[0]
        if xs[2] <= x <= xs[3]:
            return self.offset, self.lane_widths[1]
        if xs[4] <= x <= xs[5]:
            return 0.0, self.lane_widths[2]
        return None

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        X, Y, psi = truth["x"] + self.x0(), truth["y"], truth["psi"]
        ld = max(4.0, self.preview * max(truth["u"], 1.0))
        xt = X + ld
        yt = self.reference(xt)
        dx, dy = xt - X, yt - Y
        eta = math.atan2(-math.sin(psi) * dx + math.cos(psi) * dy, math.cos(psi) * dx + math.sin(psi) * dy)
        delta = math.atan2(2.0 * self.wheelbase * math.sin(eta), ld)
        target = delta * self.steering_ratio
        rate = (target - self._hw) / self.driver_lag
        rate = min(max(rate, -self.max_rate), self.max_rate)
        self._hw += rate * dt
        return self._hw, self._drive(dt, truth)

    def cone_hits(self, x, y, psi, l_front: float = 1.6 + 0.95, l_rear: float = 1.577 + 1.05) -> int:
        """Number of (section, side) boundaries that a body corner crossed."""
        return len(self.cone_crossings(x, y, psi, l_front, l_rear))

    def cone_crossings(self, x, y, psi, l_front: float = 1.6 + 0.95, l_rear: float = 1.577 + 1.05) -> dict:
        """The (section, side) boundaries a body corner crossed, each with the first point of the
        crossing (course x past the first gate, y) [m]; side +1 the left boundary, −1 the right."""
        x = np.asarray(x) + self.x0()
        hits: dict = {}
        hw = 0.5 * self.vehicle_width
        for lx in (l_front, -l_rear):
            for ly in (hw, -hw):
                cx = x + lx * np.cos(psi) - ly * np.sin(psi)
                cy = np.asarray(y) + lx * np.sin(psi) + ly * np.cos(psi)
                for xi, yi in zip(cx, cy):
                    lane = self.lane(xi)
                    if lane is None:
                        continue
                    c, w = lane
                    if abs(yi - c) > 0.5 * w:
                        sec = 0 if xi <= self.x_sections[1] else (2 if xi <= self.x_sections[3] else 4)
                        key = (sec, 1 if yi > c else -1)
                        if key not in hits or xi < hits[key][0]:
                            hits[key] = (float(xi), float(yi))
        return hits


@dataclass
class Flick(_SpeedHeld):
    """Scandinavian flick (the paper's own test, docs/theory.md §8): from 45 km/h, steer right, then
    counter-steer left and hold, with a little drive torque to hold the speed.
    Profile (handwheel): at t_start steer to −first at `rate`, hold `pause`, steer to +second
    at `rate`, hold `hold`, return to zero."""

    speed: float = 45.0 * KMH
    first: float = 120.0 * DEG
    second: float = 260.0 * DEG
    rate: float = 600.0 * DEG
    pause: float = 0.35
    hold: float = 2.5
    t_start: float = 1.0
    tail: float = 1.0
    name: str = "flick"

    @property
    def duration(self) -> float:
        return self.t_start + (self.first * 2 + self.second * 2) / self.rate + self.pause + self.hold + self.tail

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        t1 = self.t_start + self.first / self.rate
        t2 = t1 + self.pause
        t3 = t2 + (self.first + self.second) / self.rate
        t4 = t3 + self.hold
        t5 = t4 + self.second / self.rate
        if t < self.t_start:
            hw = 0.0
        elif t < t1:
            hw = -self.rate * (t - self.t_start)
        elif t < t2:
            hw = -self.first
        elif t < t3:
            hw = -self.first + self.rate * (t - t2)
        elif t < t4:
            hw = self.second
        elif t < t5:
            hw = self.second - self.rate * (t - t4)
        else:
            hw = 0.0
        return hw, self._drive(dt, truth)


@dataclass
class JTurn(_SteerChecks):
    """NHTSA J-turn: coast from the entry speed; steer at ``rate`` (1000°/s) to the amplitude
    (8 × SWA_0.3g) and hold it for ``hold`` s, then return to zero. direction +1 steers left."""

    amplitude: float = 200.0 * DEG
    speed: float = 50.0 * MPH
    direction: int = 1
    rate: float = 1000.0 * DEG
    hold: float = 3.0
    t_start: float = 0.5
    tail: float = 0.5
    name: str = "j_turn"

    @property
    def duration(self) -> float:
        return self.t_start + 2 * self.amplitude / self.rate + self.hold + self.tail

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        a, r = self.amplitude, self.rate
        t1 = self.t_start + a / r
        t2 = t1 + self.hold
        if t < self.t_start:
            angle = 0.0
        elif t < t1:
            angle = r * (t - self.t_start)
        elif t < t2:
            angle = a
        else:
            angle = max(a - r * (t - t2), 0.0)
        return self.direction * angle, 0.0


@dataclass
class SineWithDwell(_SteerChecks):
    """Sine with dwell of FMVSS 126 / UN R140: a 0.7 Hz sine of the handwheel; after its first
    three quarters (at the second peak) the angle dwells ``dwell`` (500 ms), then the last quarter
    returns it to zero. Coasting. direction +1 steers left first."""

    amplitude: float = 150.0 * DEG
    speed: float = 50.0 * MPH
    direction: int = 1
    frequency: float = 0.7
    dwell: float = 0.5
    t_start: float = 0.5
    tail: float = 2.0
    name: str = "sine_with_dwell"

    @property
    def duration(self) -> float:
        return self.t_start + 1.0 / self.frequency + self.dwell + self.tail

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        w = 2 * math.pi * self.frequency
        tau = t - self.t_start
        t34 = 0.75 / self.frequency
        if tau < 0:
            angle = 0.0
        elif tau < t34:
            angle = math.sin(w * tau)
        elif tau < t34 + self.dwell:
            angle = -1.0
        elif tau < t34 + self.dwell + 0.25 / self.frequency:
            angle = math.sin(w * (tau - self.dwell))
        else:
            angle = 0.0
        return self.direction * self.amplitude * angle, 0.0


class _HeldSpeedSteer(_SteerChecks, _SpeedHeld):
    """The identification maneuvers' checks, and their speed held by the driver."""

    def __post_init__(self):
        _SteerChecks.__post_init__(self)
        _SpeedHeld.__post_init__(self)


@dataclass
class SineSweep(_HeldSpeedSteer):
    """Sine sweep of the handwheel (ISO 7401's frequency response test, as a chirp): after
    ``t_start`` of straight driving, amplitude ``amplitude`` at a frequency rising linearly from
    ``f_start`` to ``f_end`` over ``sweep_time``; the speed held. For identification logs."""

    amplitude: float = 25.0 * DEG
    speed: float = 50.0 * MPH
    f_start: float = 0.2          # Hz
    f_end: float = 2.0            # Hz
    sweep_time: float = 20.0      # s
    t_start: float = 1.0
    tail: float = 1.0
    direction: int = 1
    name: str = "sweep"


    @property
    def duration(self) -> float:
        return self.t_start + self.sweep_time + self.tail

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        tau = t - self.t_start
        hw = 0.0
        if 0.0 <= tau <= self.sweep_time:
            k = (self.f_end - self.f_start) / self.sweep_time
            hw = self.direction * self.amplitude * math.sin(2 * math.pi * (self.f_start * tau + 0.5 * k * tau * tau))
        return hw, self._drive(dt, truth)


@dataclass
class StepSteer(_HeldSpeedSteer):
    """Step steer (ISO 7401): straight, then the handwheel ramps at ``rate`` to ``amplitude`` and
    holds for ``hold``; the speed held. For identification logs (the default amplitude stays in the
    tyres' linear range on the paper's car, about 0.3 g at 50 mph)."""

    amplitude: float = 25.0 * DEG
    speed: float = 50.0 * MPH
    rate: float = 500.0 * DEG
    hold: float = 4.0
    t_start: float = 1.0
    direction: int = 1
    name: str = "step"


    @property
    def duration(self) -> float:
        return self.t_start + self.amplitude / self.rate + self.hold

    def inputs(self, t: float, dt: float, truth: dict) -> tuple[float, float]:
        hw = self.direction * min(max(t - self.t_start, 0.0) * self.rate, self.amplitude)
        return hw, self._drive(dt, truth)
