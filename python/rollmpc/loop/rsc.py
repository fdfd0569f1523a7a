"""A production-style roll stability control, the baseline the MPC is compared with.

Written from the published descriptions of the systems cars ship (docs/theory.md, "Beside what
cars ship"; Ford's RSC and its patents, Bosch ESP's slip-setpoint structure, Continental ARP): the
ESC's sensors plus a roll-rate gyro, thresholds on the roll state and the lateral acceleration, a
brake-pressure request on the outer front wheel (and a share on the outer rear) from a PD law on
the roll angle with a precharge and a build-rate limit, and a cut of the driver's drive torque
while it acts. It brakes through the car's hydraulic unit (the actuator path's ESC brake dynamics
and wheel-slip control, as the MPC's brake layouts do) and reads the roll angle from the same
estimator as the MPC. No production tuning is public: the numbers below were set once on our
plant (the paper's 50 mph fishhook: peak RI near the MPC's RI_max) and are held for every plant.

Conventions as everywhere (docs/theory.md §1): φ > 0 and a_y > 0 in a left turn; the outer wheels
of a left turn are the right ones (fr, rr).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from rollmpc.units import DEG_TO_RAD, G


@dataclass(frozen=True)
class RscParams:
    """The baseline's thresholds and gains, SI.

    roll_on [rad]: the predicted roll φ + lead·φ̇ (toward the turn) above which pressure builds;
    lead [s]: the roll-rate lead of that prediction; a_y_on [m/s²]: the lateral acceleration below
    which it never acts (the roll alone can be a bank or a bump); kp [N·m/rad]: the PD law's gain
    on the predicted roll's excess; precharge [N·m] and precharge_margin [rad]: the brake torque
    held from roll_on − margin on (the calipers filled before the request); build_rate,
    release_rate [N·m/s]: the request's rate limits; rear_share [-]: the outer rear wheel's share
    of the outer front's torque; inner_share [-]: each inner wheel's share of its axle's outer
    wheel's torque (0, the production pattern: the outer wheels only; 1 with rear_share 1: all
    four alike, speed taken without a yaw moment); torque_cut: the driver's drive torque cut while active;
    period [s]: the ESC's cycle; brake_max [N·m]: the largest request per wheel.
    """

    roll_on: float = 3.0 * DEG_TO_RAD
    lead: float = 0.3
    a_y_on: float = 0.3 * G
    kp: float = 3.0e5
    precharge: float = 200.0
    precharge_margin: float = 1.0 * DEG_TO_RAD
    build_rate: float = 1.0e5
    release_rate: float = 1.0e5
    rear_share: float = 0.5
    inner_share: float = 0.0
    torque_cut: bool = True
    period: float = 0.01
    brake_max: float = 3000.0

    def __post_init__(self):
        for name in ("roll_on", "lead", "a_y_on", "kp", "precharge", "precharge_margin", "rear_share", "inner_share",
                     "brake_max"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"RscParams.{name} must be a finite number >= 0, got {v!r}")
        for name in ("build_rate", "release_rate", "period"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"RscParams.{name} must be a finite number > 0, got {v!r}")
        for name in ("rear_share", "inner_share"):
            if getattr(self, name) > 1.0:
                raise ValueError(f"RscParams.{name} must be <= 1, got {getattr(self, name)!r}")
        if not isinstance(self.torque_cut, bool):
            raise TypeError(f"RscParams.torque_cut must be a bool, got {self.torque_cut!r}")

    def replace(self, **changes) -> "RscParams":
        return replace(self, **changes)


class Rsc:
    """The running baseline: :meth:`step` every ``period`` with the estimator's roll angle, the
    gyro's roll rate and the accelerometer's lateral acceleration; it returns the brake
    adjustment per wheel (fl, fr, rl, rr, ≤ 0) [N·m] and the factor on the driver's drive
    torque (0 while the torque is cut, else 1)."""

    def __init__(self, params: RscParams | None = None):
        self.p = params or RscParams()
        self.torque = 0.0      # the outer front's brake request [N·m], ≥ 0
        self.side = 1          # +1: a left turn (the right wheels outer)
        self.active = False

    def step(self, roll: float, roll_rate: float, a_y: float, dt: float) -> tuple[np.ndarray, float]:
        p = self.p
        finite = math.isfinite(roll) and math.isfinite(roll_rate) and math.isfinite(a_y)
        if finite and abs(a_y) > p.a_y_on:
            self.side = 1 if a_y > 0 else -1
        # the roll toward the turn, led by its rate (a sensor that fails asks for nothing)
        rho = self.side * (roll + p.lead * roll_rate) if finite else -math.inf
        engaged = finite and abs(a_y) > p.a_y_on
        want = p.kp * (rho - p.roll_on) if engaged else 0.0
        if engaged and rho > p.roll_on - p.precharge_margin:
            want = max(want, p.precharge)
        want = min(max(want, 0.0), p.brake_max)
        step = want - self.torque
        self.torque += min(max(step, -p.release_rate * dt), p.build_rate * dt)
        self.active = self.torque > 0.0
        adj = np.zeros(4)
        front, rear = (1, 3) if self.side > 0 else (0, 2)
        adj[front] = -self.torque
        adj[rear] = -p.rear_share * self.torque
        adj[1 - front] = p.inner_share * adj[front]
        adj[5 - rear] = p.inner_share * adj[rear]
        return adj, (0.0 if (self.active and p.torque_cut and self.torque > p.precharge) else 1.0)
