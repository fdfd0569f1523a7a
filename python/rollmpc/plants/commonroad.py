"""The CommonRoad multibody vehicle model as a second, independent plant.

The model is ``vehicle_dynamics_mb`` of the PyPI package ``commonroad-vehicle-models`` (TUM,
Althoff et al., "CommonRoad: Vehicle Models", 2020): 29 states — sprung mass with roll and pitch,
front and rear unsprung masses with their own roll and heave, four wheel spins, compliant
roll-axis joints — with its own Magic Formula tyres (pure and combined slip, camber) and the
published parameter sets of three vehicles (1: Ford Escort, 2: BMW 320i, 3: VW Vanagon), and as
vehicle 4 the paper's car in its equations (``_paper_equinox``). Its equations and tyres are
called as published; this adapter only adds what a closed loop needs:

- **Axes**: the model's roll angle and its "left" wheels are mirrored against ISO 8855 (its
  "left" wheels carry the load in a left turn); the adapter maps them (``OURS_TO_MODEL``, roll =
  −x₇), so everything it reports is in this project's conventions.
- **Per-wheel drive torque** into its wheel-spin equations (ω̇_i += T_i / I_y,w), its own
  acceleration input held at zero; hydraulic brake torque the same way.
- **A steering servo**: the model's input is the road-wheel steer rate, limited to 0.4 rad/s in
  the published set, too slow for a 720°/s handwheel; here a first-order servo (20 ms) with a rate
  limit of 20 rad/s drives it (``STEER_TAU``, ``STEER_RATE_MAX``).
- **Unilateral contact**: the published vertical tyre force K_zt·deflection goes negative when a
  wheel lifts (the ground would pull it down). Here a wheel with F_z < 0 carries no tyre force (its
  load is passed to the tyre functions as 0) and the negative part of F_z is taken back out of the
  unsprung masses' heave and roll equations. Its lift is −F_z/K_zt.
- **Verdicts**: the model has no tip-over (its roll equations are not valid on two wheels), so a
  run ends at a two-inch lift (both wheels of one side ≥ 5.08 cm) with ``finished =
  "two_inch_lift"``, or when a state is not finite (``"non_finite"``).

The controller's model of each vehicle (``CommonRoadVehicle.prediction_params``) is derived only
from the published parameters; docs/validation.md writes the mapping down.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from rollmpc.params import VehicleParams

from rollmpc.units import G, TWO_INCH
STEER_TAU = 0.02          # s, steering servo time constant
STEER_RATE_MAX = 20.0     # rad/s at the road wheel
NS = 29
FZ_MIN = 1e-6             # N: the load a lifted wheel's tyre functions see (they divide by it)
# The model's wheel named "left" runs on the outside of a turn with positive yaw rate (its speed is
# u + T/2·r) and takes the load there: it is the right wheel in ISO 8855 axes. Our wheel i is its
# wheel OURS_TO_MODEL[i] (our fl, fr, rl, rr = its RF, LF, RR, LR); the permutation is its own inverse.
OURS_TO_MODEL = np.array([1, 0, 3, 2])
VEHICLES = {1: "ford_escort", 2: "bmw_320i", 3: "vw_vanagon", 4: "paper_equinox"}

# The paper's car (Table 1 and docs/theory.md §2) rebuilt in CommonRoad's multibody equations: a
# car built unlike the controller's model (unsprung masses with the in-wheel motors, tyre vertical
# and lateral compliance, roll-axis joints, camber, the Magic Formula of the published set) whose
# spec sheet is the model's. Numbers not in the paper, and why:
PAPER_K_ZT = 2.6e5        # N/m per tyre: an SUV tyre's vertical rate (the Vanagon's 2.13e5 at 65 % of the load)
_PAPER = VehicleParams.paper_equinox()   # Table 1 and the model's other numbers, once (crates/rollcore)
PAPER_CHI_FRONT = _PAPER.chi_front        # front share of k_φ and b_φ, as the controller's model
PAPER_UNSPRUNG_SCALE = (_PAPER.m - _PAPER.m_s) / (2 * 81.14428941630796)   # unsprung roll inertia, joints: by mass


def _paper_equinox(template):
    """CommonRoad's parameter object with the paper's car: m, m_s, I_z, I_xx, L_f, L_r, the tracks,
    the sprung C.G. at 0.747 m and the roll axis 0.15 m above the ground, R_e; springs that give
    k_φ = 1.44e5 N·m/rad in series with the tyres, dampers b_φ = 4.51e3 N·m·s/rad, both split
    0.55/0.45; the Vanagon's tyre with the lateral slope per axle at static load set to the
    cornering stiffnesses of docs/theory.md §2 (C_αf 1.51e5, C_αr 2.03e5 N/rad; the published
    formula's slope is p_ky1·F_z), the rear axle's copy in ``tire_rear``. Other fields
    (steering, brakes' split, camber coefficients, tyre compliance) as the Vanagon's."""
    p = copy.deepcopy(template)
    q = _PAPER
    m, m_s, l_f, l_r, t_f, t_r = q.m, q.m_s, q.l_f, q.l_r, q.w_f, q.w_r
    k_phi, b_phi, c_f, c_r = q.k_phi, q.b_phi, q.c_alpha_f, q.c_alpha_r
    p.m, p.m_s, p.m_uf, p.m_ur = m, m_s, 0.5 * (m - m_s), 0.5 * (m - m_s)
    p.a, p.b, p.T_f, p.T_r, p.R_w = l_f, l_r, t_f, t_r, q.r_e
    p.I_z, p.I_Phi_s, p.I_y_s = q.i_z, q.i_xx, q.i_z * p.I_y_s / p.I_z
    p.h_s, p.h_raf, p.h_rar = q.h_cg, q.h_roll_axis, q.h_roll_axis
    p.h_cg = (m_s * p.h_s + (m - m_s) * p.R_w) / m
    p.I_uf, p.I_ur = p.I_uf * PAPER_UNSPRUNG_SCALE, p.I_ur * PAPER_UNSPRUNG_SCALE
    p.K_ras, p.K_rad = p.K_ras * m / template.m, p.K_rad * m / template.m
    p.K_zt = PAPER_K_ZT
    for axle, share, track in (("f", PAPER_CHI_FRONT, t_f), ("r", 1.0 - PAPER_CHI_FRONT, t_r)):
        tyre = PAPER_K_ZT * track ** 2 / 2
        susp = 1.0 / (1.0 / (share * k_phi) - 1.0 / tyre)
        setattr(p, "K_s" + axle, 2 * susp / track ** 2)
        setattr(p, "K_ts" + axle, 0.0)
        setattr(p, "K_sd" + axle, 2 * share * b_phi / track ** 2)
    fzf = 0.5 * (m_s * G * l_r / (l_f + l_r)) + p.m_uf * G / 2
    fzr = 0.5 * (m_s * G * l_f / (l_f + l_r)) + p.m_ur * G / 2
    p.tire = copy.deepcopy(template.tire)
    p.tire_rear = copy.deepcopy(template.tire)
    sign = math.copysign(1.0, template.tire.p_ky1)
    p.tire.p_ky1 = sign * c_f / (2 * fzf)
    p.tire_rear.p_ky1 = sign * c_r / (2 * fzr)
    return p


def _models():
    try:
        from vehiclemodels import parameters_vehicle1, parameters_vehicle2, parameters_vehicle3
        from vehiclemodels.init_mb import init_mb
        from vehiclemodels.utils import tire_model
        from vehiclemodels import vehicle_dynamics_mb as mb_module
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError("the CommonRoad plant needs the 'plants' extra: pip install 'rollmpc[plants]' "
                          "(package commonroad-vehicle-models)") from e
    params = {1: parameters_vehicle1.parameters_vehicle1, 2: parameters_vehicle2.parameters_vehicle2,
              3: parameters_vehicle3.parameters_vehicle3,
              4: lambda: _paper_equinox(parameters_vehicle3.parameters_vehicle3())}
    return params, init_mb, tire_model, mb_module


@dataclass(frozen=True)
class CommonRoadVehicle:
    """A published CommonRoad vehicle as a plant spec (see :mod:`rollmpc.plants`).

    vehicle: 1 Ford Escort, 2 BMW 320i, 3 VW Vanagon (the one tall enough to lift a wheel), 4 the
    paper's Equinox rebuilt in the multibody equations (``_paper_equinox``);
    steering_ratio [-]: handwheel to road wheel (the model has no handwheel; 16, a passenger
    car's); t_min, t_max [N·m]: in-wheel motors fitted to the car, the paper's ±1800 N·m.
    """

    vehicle: int = 3
    steering_ratio: float = 16.0
    t_min: float = -1800.0
    t_max: float = 1800.0

    def __post_init__(self):
        if not (isinstance(self.vehicle, int) and not isinstance(self.vehicle, bool)) or self.vehicle not in VEHICLES:
            raise ValueError(f"CommonRoadVehicle.vehicle must be one of {sorted(VEHICLES)} "
                             f"({', '.join(VEHICLES.values())}), got {self.vehicle!r}")
        for name in ("steering_ratio", "t_max"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise ValueError(f"CommonRoadVehicle.{name} must be finite and > 0, got {v!r}")
        if not (isinstance(self.t_min, (int, float)) and math.isfinite(self.t_min) and self.t_min <= self.t_max):
            raise ValueError(f"CommonRoadVehicle.t_min must be finite and <= t_max, got {self.t_min!r}")

    @property
    def name(self) -> str:
        return "commonroad_" + VEHICLES[self.vehicle]

    def published(self):
        """The published parameter object (vehiclemodels' VehicleParameters)."""
        return _models()[0][self.vehicle]()

    @property
    def wheelbase(self) -> float:
        p = self.published()
        return p.a + p.b

    def prediction_params(self) -> VehicleParams:
        """The controller's model from the published parameters only:

        - m, m_s, I_z, I_xx = I_Φ,s, L_f = a, L_r = b, w_f = T_f, w_r = T_r, R_e = R_w as published;
        - h_cg = h_s (the sprung mass's C.G. height), h_roll_axis = the mean of h_raf, h_rar;
        - k_φ: per axle, springs K_s·T²/2 plus the auxiliary roll stiffness −K_ts (the model's
          sign: negative values stiffen), in series with the tyres' vertical stiffness K_zt·T²/2;
          both axles summed. b_φ: the dampers, K_sd·T²/2 per axle;
        - l_s: the spacing at which eq. 16 reads the car's quasi-static RI
          (:meth:`VehicleParams.derived_spring_spacing`, the unsprung masses at the wheel
          centres R_w): 5.6–7.2 % above the mean track, which would read the load transfer that
          much high (the suspension's moment over m_s leaves out the unsprung masses);
        - χ_f: the front axle's share of that roll stiffness (the lateral load transfer's split);
        - C_αf, C_αr: the slope of the model's own lateral tyre at static load, two per axle
          (a central difference of its formula at ±1e-4 rad);
        - ri_direct_share: the share λ of the load transfer this geometry gives
          (:meth:`VehicleParams.derived_direct_share`).

        Vehicle 4, the paper's car, has its spec sheet instead: ``VehicleParams.paper_equinox()``
        (Table 1 and docs/theory.md §2, the controller a user of the paper would configure),
        with this spec's motor limits.
        """
        if self.vehicle == 4:
            return VehicleParams.paper_equinox().replace(t_max=self.t_max, t_min=self.t_min)
        p = self.published()
        _, _, tm, _ = _models()
        fzf = 0.5 * (p.m_s * G * p.b / (p.a + p.b)) + p.m_uf * G / 2
        fzr = 0.5 * (p.m_s * G * p.a / (p.a + p.b)) + p.m_ur * G / 2

        def stiffness(fz, tyre):
            h = 1e-4
            return abs(tm.formula_lateral(h, 0.0, fz, tyre)[0] - tm.formula_lateral(-h, 0.0, fz, tyre)[0]) / (2 * h)

        def roll_stiffness(k_s, k_ts, track):
            susp = k_s * track ** 2 / 2 - k_ts
            tyre = p.K_zt * track ** 2 / 2
            return 1.0 / (1.0 / susp + 1.0 / tyre)

        k_front, k_rear = roll_stiffness(p.K_sf, p.K_tsf, p.T_f), roll_stiffness(p.K_sr, p.K_tsr, p.T_r)
        k_phi = k_front + k_rear
        b_phi = p.K_sdf * p.T_f ** 2 / 2 + p.K_sdr * p.T_r ** 2 / 2
        v = VehicleParams(
            m=p.m, m_s=p.m_s, i_z=p.I_z, i_xx=p.I_Phi_s, k_phi=k_phi, b_phi=b_phi, l_f=p.a, l_r=p.b,
            w_f=p.T_f, w_r=p.T_r, h_cg=p.h_s, h_roll_axis=0.5 * (p.h_raf + p.h_rar),
            l_s=0.5 * (p.T_f + p.T_r), r_e=p.R_w, c_alpha_f=2 * stiffness(fzf, p.tire),
            c_alpha_r=2 * stiffness(fzr, getattr(p, "tire_rear", p.tire)),
            t_max=self.t_max, t_min=self.t_min, chi_front=k_front / k_phi)
        v = v.replace(l_s=v.derived_spring_spacing(p.R_w))
        return v.replace(ri_direct_share=v.derived_direct_share())

    def build(self, speed: float, dt: float = 0.001) -> "CommonRoadPlant":
        return CommonRoadPlant(self, speed, dt)


class CommonRoadPlant:
    """The running CommonRoad multibody model (the :class:`rollmpc.plants.PlantLike` protocol)."""

    def __init__(self, spec: CommonRoadVehicle, speed: float, dt: float = 0.001):
        if not isinstance(spec, CommonRoadVehicle):
            raise TypeError(f"spec must be a CommonRoadVehicle, got {type(spec).__name__}")
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and 0.5 <= speed <= 50.0):
            raise ValueError(f"speed must be in [0.5, 50] m/s, got {speed!r}")
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0.0 < dt <= 0.005):
            raise ValueError(f"dt must be in (0, 0.005] s, got {dt!r}")
        params, init_mb, tm, mb = _models()
        p = copy.deepcopy(params[spec.vehicle]())
        p.steering.v_min, p.steering.v_max = -STEER_RATE_MAX, STEER_RATE_MAX
        self.spec, self.p, self.dt = spec, p, float(dt)
        # the C.G. above the roll axis, as prediction_params derives it (h_cg − h_roll_axis)
        self._h_r = p.h_s - 0.5 * (p.h_raf + p.h_rar)
        self._tm, self._mb = tm, mb
        self.s = np.array(init_mb([0.0, 0.0, 0.0, float(speed), 0.0, 0.0, 0.0], p), dtype=float)
        self.t = 0.0
        self.rolled_over = False   # the model cannot tip over; see ``finished``
        self._finished: str | None = None
        self.handwheel = 0.0
        self.delta_cmd = 0.0
        self.cmd = np.zeros(4)
        self.brake = np.zeros(4)
        self.motor_min = np.full(4, spec.t_min)
        self.motor_max = np.full(4, spec.t_max)

    # --- physics ---------------------------------------------------------------------------
    def _fz(self, s):
        p = self.p
        zf = s[16] + p.R_w * (math.cos(s[13]) - 1)
        zr = s[21] + p.R_w * (math.cos(s[18]) - 1)
        hf, hr = 0.5 * p.T_f * math.sin(s[13]), 0.5 * p.T_r * math.sin(s[18])
        return np.array([zf - hf, zf + hf, zr - hr, zr + hr]) * p.K_zt   # LF, RF, LR, RR

    def _derivative(self, s):
        p, tm = self.p, self._tm
        fz = self._fz(s)
        # the published tyre functions see a lifted wheel's load as zero: no tyre force
        lat, lon, lat_c = tm.formula_lateral, tm.formula_longitudinal, tm.formula_lateral_comb
        # the published model passes one tyre for all four wheels and calls the pure lateral
        # formula once per wheel, LF, RF, LR, RR: a car with its own rear tyre (``tire_rear``)
        # gets it on the third and fourth call
        rear, calls = getattr(p, "tire_rear", None), [0]

        def lateral(alpha, gamma, f_z, tp):
            calls[0] += 1
            if rear is not None and calls[0] > 2:
                tp = rear
            return lat(alpha, gamma, max(f_z, FZ_MIN), tp)

        def longitudinal(kappa, gamma, f_z, tp):
            return lon(kappa, gamma, max(f_z, FZ_MIN), tp)

        def lateral_comb(kappa, alpha, gamma, mu_y, f_z, f0, tp):
            return lat_c(kappa, alpha, gamma, mu_y, max(f_z, FZ_MIN), f0, tp)

        saved = (tm.formula_lateral, tm.formula_longitudinal, tm.formula_lateral_comb)
        tm.formula_lateral, tm.formula_longitudinal, tm.formula_lateral_comb = lateral, longitudinal, lateral_comb
        try:
            steer_rate = (self.delta_cmd - s[2]) / STEER_TAU
            f = np.array(self._mb.vehicle_dynamics_mb(s.tolist(), [steer_rate, 0.0], p), dtype=float)
        except ZeroDivisionError:
            # the published model divides by each wheel centre's longitudinal speed: a car that
            # spun round to a wheel at exactly zero has left it (the state becomes non-finite and
            # the run ends with that verdict)
            f = np.full(len(s), np.nan)
        finally:
            tm.formula_lateral, tm.formula_longitudinal, tm.formula_lateral_comb = saved
        # take the pull of the ground on a lifted wheel back out (heave and roll of each axle)
        neg = np.minimum(fz, 0.0)
        if neg.any():
            for (i, j, roll_i, heave_i, m_u, i_u, track, phi) in (
                    (0, 1, 14, 17, p.m_uf, p.I_uf, p.T_f, s[13]), (2, 3, 19, 22, p.m_ur, p.I_ur, p.T_r, s[18])):
                f[heave_i] += (neg[i] + neg[j]) / m_u
                arm_l = p.R_w * math.sin(phi) + 0.5 * track * math.cos(phi)
                arm_r = -p.R_w * math.sin(phi) + 0.5 * track * math.cos(phi)
                f[roll_i] -= (neg[i] * arm_l - neg[j] * arm_r) / i_u
        # the motors and brakes on the wheel spins; a wheel does not spin backwards
        torque = np.clip(self.cmd, self.motor_min, self.motor_max) + self.brake * (s[23:27][OURS_TO_MODEL] > 0.5)
        f[23:27] += torque[OURS_TO_MODEL] / p.I_y_w
        return f, fz

    # --- the protocol ----------------------------------------------------------------------
    def set_inputs(self, handwheel: float, torque_cmd=(0.0, 0.0, 0.0, 0.0), brake_torque=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Handwheel angle [rad] (positive steers left), motor torques and brake torques (≤ 0)
        per wheel fl, fr, rl, rr [N·m]."""
        hw = float(handwheel)
        if not math.isfinite(hw):
            raise ValueError(f"handwheel must be finite, got {handwheel!r}")
        cmd = np.asarray(torque_cmd, dtype=float)
        brk = np.asarray(brake_torque, dtype=float)
        for name, a in (("torque_cmd", cmd), ("brake_torque", brk)):
            if a.shape != (4,) or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must be 4 finite numbers, got {a.tolist()!r}")
        if np.any(brk > 0):
            raise ValueError(f"brake_torque must be <= 0, got {brk.tolist()!r}")
        self.handwheel, self.delta_cmd = hw, hw / self.spec.steering_ratio
        self.cmd, self.brake = cmd, brk

    def set_motor_limits(self, t_min, t_max) -> None:
        lo, hi = np.asarray(t_min, dtype=float), np.asarray(t_max, dtype=float)
        if lo.shape != (4,) or hi.shape != (4,) or np.any(lo > hi):
            raise ValueError(f"t_min and t_max must be 4 numbers each with t_min <= t_max, got {t_min!r}, {t_max!r}")
        self.motor_min, self.motor_max = lo, hi

    @property
    def finished(self) -> str | None:
        return self._finished

    def step(self) -> None:
        """One RK4 step of dt; then the verdicts."""
        if self._finished:
            return
        s, h = self.s, self.dt
        k1 = self._derivative(s)[0]
        k2 = self._derivative(s + 0.5 * h * k1)[0]
        k3 = self._derivative(s + 0.5 * h * k2)[0]
        k4 = self._derivative(s + h * k3)[0]
        self.s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        self.s[23:27] = np.maximum(self.s[23:27], 0.0)
        self.t += h
        if not np.all(np.isfinite(self.s)):
            self._finished = "non_finite"
            return
        lift = self._lift(self._fz(self.s)[OURS_TO_MODEL])
        if min(lift[0], lift[2]) >= TWO_INCH or min(lift[1], lift[3]) >= TWO_INCH:
            self._finished = "two_inch_lift"

    def _lift(self, fz):
        return np.maximum(-fz, 0.0) / self.p.K_zt

    def truth(self) -> dict:
        s, p = self.s, self.p
        if not np.all(np.isfinite(s)):
            nan = float("nan")
            return dict(t=self.t, x=nan, y=nan, psi=nan, u=nan, v=nan, yaw_rate=nan, phi=nan, theta=0.0, roll=nan,
                        roll_rate=nan, a_x=nan, a_y=nan, v_dot=nan, u_dot=nan, roll_accel=nan, yaw_accel=nan,
                        fz=(nan,) * 4, ri=nan,
                        lift=(nan,) * 4, sideslip=nan, delta=nan, handwheel=self.handwheel, kappa=(0.0,) * 4)
        f, fz = self._derivative(s)
        fz = fz[OURS_TO_MODEL]
        load = np.maximum(fz, 0.0)
        total = load.sum()
        # all four wheels unloaded (airborne): ±1 toward the body's roll, not eq. 15's 0/0
        ri = (load[1] + load[3] - load[0] - load[2]) / total if total > 0 else math.copysign(1.0, -s[6])
        # the model's v is its sprung mass C.G.'s; ours (and every sensor's mounting, rollmpc.loop.sensors)
        # is the point of the roll axis below it, h_R lower: v + h_R·φ̇, a_y + h_R·φ̈ in our axes
        roll_rate, roll_accel = -s[7], -f[7]
        u, v, r = s[3], s[10] + self._h_r * roll_rate, s[5]
        v_dot = f[10] + self._h_r * roll_accel
        # each wheel's longitudinal slip (ω·R_w − v_x)/|v_x|, v_x its centre's speed along it, in
        # our wheel order (fl, fr, rl, rr; left at +y): what an ESC's slip control acts on
        (cd, sd), omega = (math.cos(s[2]), math.sin(s[2])), s[23:27][OURS_TO_MODEL]
        vx = ((u - r * p.T_f / 2) * cd + (s[10] + p.a * r) * sd, (u + r * p.T_f / 2) * cd + (s[10] + p.a * r) * sd,
              u - r * p.T_r / 2, u + r * p.T_r / 2)
        kappa = tuple(float((w * p.R_w - x) / max(abs(x), 1.0)) for w, x in zip(omega, vx))
        return dict(
            t=self.t, x=s[0], y=s[1], psi=s[4], u=u, v=v, yaw_rate=r,
            # the body's roll over the ground: the sprung mass's (the model's x7, mirrored)
            phi=-s[6], theta=0.0, roll=-s[6], roll_rate=roll_rate,
            a_x=f[3] - r * v, a_y=v_dot + r * u, v_dot=v_dot, u_dot=f[3],
            roll_accel=roll_accel, yaw_accel=f[5],
            fz=tuple(load), ri=float(ri), lift=tuple(self._lift(fz)),
            sideslip=math.atan2(v, max(abs(u), 0.5)), delta=s[2], handwheel=self.handwheel,
            side=0, rolled_over=False, kappa=kappa,
        )
