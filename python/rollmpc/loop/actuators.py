"""Actuator layouts and the hydraulic brakes' dynamics between the controller and the plant.

The layout (``MpcTuning.actuators``) decides what the controller's wheel torques act through; the
QP's bounds follow it in Rust (``crates/rollcore/src/condense.rs``), and :func:`split` here sends
each wheel's torque to its motor and its brake:

- ``"in_wheel_awd"``: the paper's four in-wheel motors take the whole torque;
- ``"in_wheel_awd_brakes"``: the same motors and the car's hydraulic brakes, which take what is
  beyond the motors' braking;
- ``"brakes"``: four hydraulic brakes and no controllable motor — the drivetrain keeps the
  driver's torque, the controller's (negative) adjustment goes to the brakes;
- ``"rear_tv"``: a torque-vectoring rear axle (a motor per rear wheel) and brakes — the rear
  wheels as in-wheel motors (what is beyond the motors' braking goes to the brakes), the front
  wheels as ``"brakes"``;
- ``"front_motor"`` / ``"rear_motor"``: one motor on that axle through an open differential, and
  brakes. The differential gives both wheels the motor's torque alike (an axle motor of twice an
  in-wheel motor's range, ``t_min``..``t_max`` per wheel); only the brakes make them differ, so
  the controller's pair (T_l, T_r) is held to |T_l − T_r| ≤ ``brake_max`` as well as the box
  [t_min − brake_max, t_max] (the QP's differential rows). :func:`split` gives the motor the
  larger of the two torques (or its least, ``motor_min``, when both are below it) and brakes each
  wheel down from there; the other axle as ``"brakes"``.

Hydraulic brakes do not act at once: :class:`BrakeDynamics` is a dead time, a first-order lag and
a rate limit per wheel, with the figures of a production ESC hydraulic unit. Source: an ESC unit
with an active booster "obtains an active brake pressure within 0.1 seconds" (Volvo DSTC service
description, active servo unit, 2002–2009): here 10 ms dead time (valve switching and the
pump's start) and a 30 ms lag, which reach 95 % in 100 ms, and a rate of at most 20 kN·m/s per
wheel (full front brake torque of 2 kN·m in 0.1 s).

Wheel-slip control (:class:`SlipControl`, on by default in :func:`rollmpc.simulate` and
``rollmpc validate``; ``slip_control=None`` and ``--no-slip-control`` give the bare plants): the ABS of the hydraulic unit and the traction control of a motor's inverter, which
every car with brake-based ESC has and neither plant models. A wheel whose longitudinal slip
κ = (ω·R_e − v_x)/|v_x| passes ``kappa_max`` in the direction of its torque has that torque
released (to zero within ``release_s``) and reapplied (within ``reapply_s``) once the slip is
back — the pressure cycling of an ABS, here on the plant's true slip one plant step late (a
production unit estimates it from the wheel-speed sensors). A front wheel the roll controller
brakes with its hydraulic brake, on a wheel with no motor of its own (:func:`brakes_for_roll`),
has the roll intervention's own threshold ``roll_kappa_max`` instead. docs/theory.md §11,
"Wheel-slip control in the actuator path", gives what both change in the validation matrix.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from rollmpc import _core

#: SlipControl.roll_kappa_max's default: the slip a front wheel braked for roll may reach
ROLL_KAPPA_MAX = 0.3
#: the layouts' names and what each commands, from rollcore (``Actuators``), whose QP box they shape:
#: per wheel (fl, fr, rl, rr) whether it has a motor the controller commands, and the wheels an
#: open differential couples
_LAYOUT = {name: _core.actuator_layout(name) for name in
           next(kind for field, kind, *_ in _core.fields("mpc") if field == "actuators")}
LAYOUTS = tuple(_LAYOUT)
DIFFERENTIAL = {name: diff for name, (_, diff, _) in _LAYOUT.items() if diff is not None}


def has_motor(layout: str, wheel: int) -> bool:
    """Whether ``wheel`` (0..3: fl, fr, rl, rr) has a motor the controller commands."""
    if layout not in _LAYOUT:
        raise ValueError(f"actuators must be one of {', '.join(LAYOUTS)}, got {layout!r}")
    return _LAYOUT[layout][0][wheel]


def brakes_for_roll(layout: str) -> np.ndarray:
    """Per wheel whether a roll intervention there is the hydraulic brake's: the wheel has no
    motor of its own (an axle motor's differential gives both wheels one torque, so only the
    brake makes one side differ). Those wheels get :class:`SlipControl`'s ``roll_kappa_max``
    while the controller brakes them; an in-wheel motor's wheel keeps ``kappa_max``: its lever
    is the motors' torque difference, which slip control leaves intact, and a looser slip there
    only let the over-predicting controller take more of the driver's yaw rate (docs/theory.md
    §11, "Wheel-slip control in the actuator path")."""
    own = [has_motor(layout, w) and layout not in DIFFERENTIAL for w in range(4)]
    return ~np.array(own)


def check_realisable(layout: str, plant) -> None:
    """ValueError naming the layout and the plant when the plant cannot carry out the layout: a
    layout with controllable motors (all but ``"brakes"``) on a plant without motors (its
    ``t_min`` = ``t_max`` = 0: a conventional car; give it ``"brakes"``). Called when the loop is
    built (:func:`rollmpc.simulate`), so a vehicle file whose ``[mpc] actuators`` its ``[plant]``
    cannot realise fails before the first step, not in the middle of a run."""
    motors = [w for w in range(4) if has_motor(layout, w)]
    if motors and plant.t_min == 0.0 and plant.t_max == 0.0:
        names = ", ".join(("fl", "fr", "rl", "rr")[w] for w in motors)
        raise ValueError(f"actuators = {layout!r} commands motors at {names}, but the plant {plant.name!r} has none "
                         f"(t_min = t_max = 0): use actuators = 'brakes', or give the plant its motors' limits")


def split(layout: str, driver, torque, motor_min, brake_max: float = float("inf")) -> tuple[np.ndarray, np.ndarray]:
    """(motor command, brake command in [−brake_max, 0]) per wheel for the controller's total
    wheel torques ``torque`` [N·m] and the driver's ``driver``: a wheel without a controllable
    motor keeps the driver's torque on its motor and brakes the rest; a motor wheel takes what its
    motor can (down to ``motor_min``, which a fault may have narrowed) and brakes the rest, as far
    as the brake reaches."""
    driver, torque, motor_min = (np.asarray(x, dtype=float) for x in (driver, torque, motor_min))
    if layout == "in_wheel_awd":
        return torque.copy(), np.zeros(4)
    axle = DIFFERENTIAL.get(layout, ())
    if axle:
        # the open differential: one motor torque for both wheels, the larger wheel's
        shared = max(torque[axle[0]], torque[axle[1]], min(motor_min[axle[0]], motor_min[axle[1]]))
    motor = np.empty(4)
    for w in range(4):
        if w in axle:
            motor[w] = shared
        elif has_motor(layout, w):
            motor[w] = max(torque[w], motor_min[w])
        else:
            motor[w] = driver[w]
    # each brake takes what its motor does not, as far as it reaches
    brake = np.clip(torque - motor, -brake_max, 0.0)
    return motor, brake


def _check_fields(obj, nonnegative=(), positive=()) -> None:
    """ValueError naming ``obj``'s class, the field and its value unless each field is a finite
    number, ≥ 0 (``nonnegative``) or > 0 (``positive``)."""
    for names, ok, rule in ((nonnegative, lambda v: v >= 0.0, ">= 0"), (positive, lambda v: v > 0.0, "> 0")):
        for name in names:
            v = getattr(obj, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (ok(v) and v < float("inf")):
                raise ValueError(f"{type(obj).__name__}.{name} must be a finite number {rule}, got {v!r}")


@dataclass(frozen=True)
class BrakeDynamics:
    """A hydraulic brake per wheel: dead time [s], first-order lag time constant [s] and rate
    limit [N·m/s] (the module's docstring gives the source)."""

    dead_time: float = 0.010
    tau: float = 0.030
    rate: float = 2.0e4

    def __post_init__(self):
        _check_fields(self, nonnegative=("dead_time", "tau"), positive=("rate",))

    @classmethod
    def instant(cls) -> "BrakeDynamics":
        """Brakes that act at once (for comparisons: no hydraulic brake does)."""
        return cls(dead_time=0.0, tau=0.0, rate=1e12)


class BrakeActuator:
    """The four brakes' torque, stepped at the plant's dt."""

    def __init__(self, dyn: BrakeDynamics, dt: float):
        self.dyn, self.dt = dyn, dt
        n = int(round(dyn.dead_time / dt))
        self._queue = deque([np.zeros(4)] * n)
        self.torque = np.zeros(4)

    def step(self, command) -> np.ndarray:
        """Advances one dt toward ``command`` (≤ 0 per wheel); returns the torque now."""
        self._queue.append(np.asarray(command, dtype=float))
        target = self._queue.popleft()
        d = self.dyn
        step = (target - self.torque) if d.tau <= 0 else (target - self.torque) * (1.0 - np.exp(-self.dt / d.tau))
        lim = d.rate * self.dt
        self.torque = np.minimum(self.torque + np.clip(step, -lim, lim), 0.0)
        return self.torque.copy()


@dataclass(frozen=True)
class SlipControl:
    """Wheel-slip control in the actuator path (the module's docstring): slip threshold
    ``kappa_max`` [-], release and reapply times ``release_s``, ``reapply_s`` [s]; and
    ``roll_kappa_max`` [-] (≥ ``kappa_max``), the threshold of a front wheel the roll controller
    brakes with its hydraulic brake (:func:`brakes_for_roll`): the stability layer of an ESC sets the slip target the ABS then tracks, and a
    front wheel braked for roll may slip more, so that it sheds side force where the roll
    moment comes from (a rear wheel keeps ``kappa_max``: its side force holds the car's yaw).
    ``roll_kappa_max = kappa_max`` is the plain ABS. docs/theory.md §11, "Wheel-slip control in
    the actuator path", gives the matrix that chose it."""

    kappa_max: float = 0.12
    release_s: float = 0.02
    reapply_s: float = 0.10
    roll_kappa_max: float = ROLL_KAPPA_MAX

    def __post_init__(self):
        _check_fields(self, positive=("kappa_max", "release_s", "reapply_s", "roll_kappa_max"))
        if self.roll_kappa_max < self.kappa_max:
            raise ValueError(f"SlipControl.roll_kappa_max must be >= kappa_max ({self.kappa_max!r}), "
                             f"got {self.roll_kappa_max!r}")


class SlipModulator:
    """The four wheels' torque factors of :class:`SlipControl`, stepped at the plant's dt."""

    def __init__(self, sc: SlipControl, dt: float):
        self.sc, self.dt = sc, dt
        self.factor = np.ones(4)

    def step(self, kappa, motor, brake, roll=None) -> tuple[np.ndarray, np.ndarray]:
        """(motor, brake) per wheel with each wheel's torque scaled by its factor: a braked
        wheel's brake (and a negative motor torque), a driven wheel's motor torque; ``kappa``
        the wheels' slip now; ``roll`` per wheel whether the roll controller brakes it
        (:func:`rollmpc.simulate`: its adjustment negative, its hydraulic brake on, no motor of
        its own, :func:`brakes_for_roll`): a braked front wheel of those has ``roll_kappa_max``."""
        sc = self.sc
        motor, brake = np.array(motor, dtype=float), np.array(brake, dtype=float)
        for w in range(4):
            total, k = motor[w] + brake[w], float(kappa[w])
            braked_for_roll = roll is not None and w < 2 and bool(roll[w])
            limit = sc.roll_kappa_max if braked_for_roll else sc.kappa_max
            over = (total < 0.0 and k < -limit) or (total > 0.0 and k > sc.kappa_max)
            if over:
                self.factor[w] = max(self.factor[w] - self.dt / sc.release_s, 0.0)
            else:
                self.factor[w] = min(self.factor[w] + self.dt / sc.reapply_s, 1.0)
            if total < 0.0:
                brake[w] *= self.factor[w]
                if motor[w] < 0.0:
                    motor[w] *= self.factor[w]
            elif motor[w] > 0.0:
                motor[w] *= self.factor[w]
        return motor, brake
