"""Parameters of the nonlinear plant (the simulator standing in for CarSim) — the one file of
the vehicle's physical values. Each value the paper does not give has its reason beside it.

``PlantParams.prediction_params()`` is the one function that derives the controller's
``VehicleParams`` from the plant, so the two never silently disagree.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from rollmpc import _core
from rollmpc.params import SIM_HCG, VehicleParams
from rollmpc.plants.ours.tyre import TyreParams, cornering_stiffness
from rollmpc.files import TomlMixin

from rollmpc.units import G as GRAVITY


# the paper's car as the model's preset has it: the plant's defaults share its numbers
_EQ = _core.vehicle_preset("paper_equinox")


@dataclass(frozen=True)
class PlantParams(TomlMixin):
    """Physical vehicle, all SI. Geometry in ISO 8855 axes; wheel order fl, fr, rl, rr."""

    # --- paper Table 1 (the numbers: VehicleParams.paper_equinox, crates/rollcore) --------------
    m: float = _EQ["m"]                 # total mass [kg]
    m_s: float = _EQ["m_s"]             # sprung mass [kg]
    i_z: float = _EQ["i_z"]             # yaw inertia [kg·m²]
    k_phi: float = _EQ["k_phi"]         # roll stiffness, both axles [N·m/rad]
    b_phi: float = _EQ["b_phi"]         # roll damping [N·m·s/rad]
    l_f: float = _EQ["l_f"]             # C.G. to front axle [m]
    l_r: float = _EQ["l_r"]             # C.G. to rear axle [m]
    w_f: float = _EQ["w_f"]             # front track [m]
    w_r: float = _EQ["w_r"]             # rear track [m]
    h_cg: float = _EQ["h_cg"]           # sprung-mass C.G. height [m] (CarSim's "CG height" is the sprung
    #                                     mass's; 0.747 simulation, 0.647 experiment)
    r_e: float = _EQ["r_e"]             # effective wheel radius [m]
    t_max: float = _EQ["t_max"]         # motor torque limits per wheel [N·m]
    t_min: float = _EQ["t_min"]
    # --- not in the paper, inside docs/theory.md §2's ranges -------------------------------------------
    i_xx: float = _EQ["i_xx"]           # sprung roll inertia about its C.G. [kg·m²]: radius of gyration 0.66 m
    h_roll_axis: float = _EQ["h_roll_axis"]  # roll-axis height at the C.G. [m]: SUV roll centres 0.1–0.35 m;
    #                                     the low end gives a 5.2°/g roll gradient, typical of an SUV
    h_unsprung: float = 0.339    # unsprung C.G. height [m]: the wheel centres
    i_unsprung: float = 100.0    # roll inertia of the unsprung frame about its C.G. [kg·m²]:
    #                              210 kg at about ±0.7 m
    chi_front: float = _EQ["chi_front"]  # front share of the lateral load transfer: front-biased roll
    #                                     stiffness, as on most SUVs (understeer)
    steering_ratio: float = 16.5  # handwheel / road wheel [-], docs/theory.md §2: 14–20; puts SWA_0.3g at 26.6°
    wheel_inertia: float = 1.8   # spin inertia per wheel incl. in-wheel motor rotor [kg·m²]
    motor_tau: float = 0.010     # motor torque lag [s] ("short": electric motors respond in ms)
    motor_rate: float = 1.0e6    # motor torque rate limit per wheel [N·m/s]. The default never
    #                              binds (the 10 ms lag's fastest rate, a full ±1800 N·m swing,
    #                              is 3.6e5): the paper's in-wheel motors. An axle e-machine whose
    #                              driveline is protected against shunt and backlash ramps far
    #                              slower — set it (e.g. 2e4: 1800 N·m in 90 ms) to see what that
    #                              costs the controller; a choice, not a sourced figure.
    relax_y: float = 0.40        # lateral relaxation length [m]: ≈ C_α/c_y of a car tyre
    relax_x: float = 0.15        # longitudinal relaxation length [m]
    rolling_resistance: float = 0.012  # f_r [-], radial tyre on asphalt
    cd_a: float = 1.05           # drag area C_d·A [m²]: C_d 0.38 × 2.75 m² frontal area
    air_density: float = 1.2     # [kg/m³]
    tyre: TyreParams = field(default_factory=TyreParams)
    # Axle cornering-stiffness scales (MF λ_Kyα): front softer, rear stiffer, which gives the
    # understeer that puts the SISM handwheel angle at 0.3 g near the paper's 26.6°.
    lambda_ky_front: float = 0.93
    lambda_ky_rear: float = 1.25
    # Peak-friction scales (MF λ_μy). The rear's 15 % lumps the limit understeer a production SUV
    # gets from rear roll and compliance steer, which this plant's suspension does not model;
    # with equal axles the car spins (sideslip > 80°) in the fishhook instead of rolling or
    # drifting. Calibrated with μ_y = 1.07 (tyre.py) against the paper's fishhook pattern.
    lambda_mu_front: float = 1.0
    lambda_mu_rear: float = 1.15
    rollover_limit_deg: float = 60.0   # a run ends when the body passes this roll angle

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"PlantParams.{f.name} must be finite, got {v!r}")
        positive = ("m", "m_s", "i_z", "k_phi", "l_f", "l_r", "w_f", "w_r", "h_cg", "r_e", "i_xx",
                    "steering_ratio", "wheel_inertia", "motor_tau", "motor_rate", "relax_y", "relax_x",
                    "lambda_ky_front", "lambda_ky_rear", "rollover_limit_deg")
        for name in positive:
            v = getattr(self, name)
            if not v > 0:
                raise ValueError(f"PlantParams.{name} must be > 0, got {v!r}")
        if not self.m_s < self.m:
            raise ValueError(f"PlantParams.m_s must be < m, got {self.m_s!r}")
        if not 0 <= self.h_roll_axis < self.h_cg:
            raise ValueError(f"PlantParams.h_roll_axis must be in [0, h_cg), got {self.h_roll_axis!r}")
        if not 0 < self.chi_front < 1:
            raise ValueError(f"PlantParams.chi_front must be in (0, 1), got {self.chi_front!r}")
        if self.t_min > self.t_max:
            raise ValueError(f"PlantParams.t_min must be <= t_max, got {self.t_min!r}")
        if self.b_phi < 0:
            raise ValueError(f"PlantParams.b_phi must be >= 0, got {self.b_phi!r}")

    @classmethod
    def paper_equinox(cls, h_cg: float = SIM_HCG) -> "PlantParams":
        """The paper's Equinox; h_cg 0.747 m (simulation, C.G. raised) or 0.647 m (experiment)."""
        return cls(h_cg=h_cg)

    def replace(self, **changes) -> "PlantParams":
        names = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in names:
                raise ValueError(f"unknown PlantParams field {k!r}")
        return dataclasses.replace(self, **changes)

    # --- the plant spec protocol (rollmpc.plants) ---------------------------------------------
    @property
    def name(self) -> str:
        return "equinox"

    def build(self, speed: float, dt: float = 0.001):
        """Our plant (rollmpc.plants.ours.plant.Plant) at ``speed`` [m/s] with step ``dt`` [s]."""
        from rollmpc.plants.ours.plant import Plant
        return Plant(self, speed, dt)

    # --- derived quantities ----------------------------------------------------------------
    @property
    def m_u(self) -> float:
        return self.m - self.m_s

    @property
    def h_r(self) -> float:
        """Sprung C.G. above the roll axis [m]."""
        return self.h_cg - self.h_roll_axis

    @property
    def wheelbase(self) -> float:
        return self.l_f + self.l_r

    @property
    def track(self) -> float:
        return 0.5 * (self.w_f + self.w_r)

    @property
    def h_total(self) -> float:
        """C.G. height of the whole vehicle [m]."""
        return (self.m_s * self.h_cg + self.m_u * self.h_unsprung) / self.m

    @property
    def static_stability_factor(self) -> float:
        """SSF = track / (2·h) of the whole vehicle [-]."""
        return self.track / (2.0 * self.h_total)

    def static_wheel_loads(self) -> tuple[float, float, float, float]:
        f = 0.5 * self.m * GRAVITY * self.l_r / self.wheelbase
        r = 0.5 * self.m * GRAVITY * self.l_f / self.wheelbase
        return f, f, r, r

    def tyre_front(self) -> TyreParams:
        return self.tyre.with_(lambda_ky=self.lambda_ky_front, lambda_mu_y=self.lambda_mu_front)

    def tyre_rear(self) -> TyreParams:
        return self.tyre.with_(lambda_ky=self.lambda_ky_rear, lambda_mu_y=self.lambda_mu_rear)

    def roll_gain(self) -> float:
        """Steady-state roll per lateral acceleration, m_s·h_R/(k_φ − m_s·g·h_R) [rad/(m/s²)]."""
        return self.m_s * self.h_r / (self.k_phi - self.m_s * GRAVITY * self.h_r)

    def prediction_params(self) -> VehicleParams:
        """The controller's model parameters, derived from this plant (docs/theory.md §2, §10).

        - C_αf, C_αr: the plant's tyres at static load, two per axle.
        - h_roll_axis, i_xx and the Table 1 values: as in the plant.
        - l_s: eq. 16 with h_R is exact for the plant's steady cornering only with an effective
          spring spacing: :meth:`VehicleParams.derived_spring_spacing` at this plant's unsprung
          C.G. height (eq. 16 equated with the quasi-static true RI,
          2/w·(h·a_y/g + (m_s/m)·h_R·φ) with φ = G_φ·a_y). (With l_s = track eq. 16 would read
          about 15 % low and the controller would let the true RI overshoot RI_max.)
        - ri_direct_share: the share λ of the load transfer the model's geometry gives
          (:meth:`VehicleParams.derived_direct_share`).
        """
        sf, _, sr, _ = self.static_wheel_loads()
        v = VehicleParams(
            m=self.m, m_s=self.m_s, i_z=self.i_z, i_xx=self.i_xx, k_phi=self.k_phi, b_phi=self.b_phi,
            l_f=self.l_f, l_r=self.l_r, w_f=self.w_f, w_r=self.w_r, h_cg=self.h_cg,
            h_roll_axis=self.h_roll_axis, l_s=self.track, r_e=self.r_e,
            c_alpha_f=2.0 * cornering_stiffness(self.tyre_front(), sf),
            c_alpha_r=2.0 * cornering_stiffness(self.tyre_rear(), sr),
            t_max=self.t_max, t_min=self.t_min, chi_front=self.chi_front,
        )
        v = v.replace(l_s=v.derived_spring_spacing(self.h_unsprung))
        return v.replace(ri_direct_share=v.derived_direct_share())
