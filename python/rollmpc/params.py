"""Vehicle and controller parameters (paper Table 1 and Table 2; docs/theory.md §2, §6, §10).

The preset numbers live once, in ``crates/rollcore/src/params.rs`` (each unknown with its
reason); these frozen dataclasses load them from there and validate every field in Rust, so a
bad value raises ``ValueError`` naming the field.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from rollmpc import _core
from rollmpc.files import TomlMixin
from rollmpc.units import G

# The paper's C.G. heights (Table 1: simulations, C.G. raised 10 cm; experiments) [m], from the
# presets in crates/rollcore.
SIM_HCG: float = _core.vehicle_preset("paper_equinox")["h_cg"]
EXP_HCG: float = _core.vehicle_preset("paper_equinox_experiment")["h_cg"]

_TYPES = {"real": float, "int": int, "bool": bool}


def _from_schema(which: str, preset: dict, required: tuple[str, ...]):
    """The frozen dataclass of a parameter set's schema, ``_core.fields(which)`` (one list in
    ``crates/rollcore``: name, kind, unit, group, description per field, in the Rust struct's
    order): a field per entry, typed by its kind (a choice is a str); the groups in ``required``
    have no default, the others default to ``preset``. The docstring gains the list of fields. A
    new field of the Rust struct is thus a new field here, with nothing written in Python."""
    def make(cls):
        annotations, lines, schema = {}, [], _core.fields(which)
        for name, kind, unit, group, desc in schema:
            annotations[name] = _TYPES[kind] if isinstance(kind, str) else str
            if group not in required:
                setattr(cls, name, field(default=preset[name]))
            choices = "" if isinstance(kind, str) else ": " + ", ".join(repr(c) for c in kind)
            lines.append(f"    {name} [{unit or '-'}], {group}: {desc}{choices}")
        cls.__annotations__ = annotations
        cls.__doc__ = f"{cls.__doc__.rstrip()}\n\n    Fields (group: {', '.join(dict.fromkeys(g for *_, g, _ in schema))}):\n" + "\n".join(lines) + "\n"
        return dataclass(frozen=True)(cls)
    return make


@dataclass(frozen=True)
class VehicleParams(TomlMixin):
    """Prediction-model vehicle parameters, all SI.

    m, m_s [kg]; i_z, i_xx [kg·m²] (i_xx about the sprung-mass C.G.); k_phi [N·m/rad];
    b_phi [N·m·s/rad]; l_f, l_r, w_f, w_r, h_cg, h_roll_axis, l_s, r_e [m];
    c_alpha_f, c_alpha_r [N/rad] per axle; t_max, t_min [N·m] motor limits per wheel;
    chi_front [-]: the front axle's share of the lateral load transfer (about its share of the
    roll stiffness; 0.5 unless given), which the axle-wise RI bound uses (docs/theory.md,
    "Wheel lift per axle"); brake_max [N·m]: the largest hydraulic brake torque per wheel (the
    brake layouts' authority); ri_direct_share [-] in [0, 1]: the share λ of the lateral load
    transfer that follows the lateral acceleration at once (roll centres, unsprung masses), which
    ``MpcTuning.ri_output = "load_transfer"`` uses (1, the default of a model built here
    field by field: eq. 16; the presets and the plants' derived models carry their geometry's,
    :meth:`derived_direct_share`; :func:`rollmpc.studies.identify.identify` fits it from logs with
    the true RI; docs/theory.md "Roll-over index"). h_R = h_cg − h_roll_axis is the C.G. height above the roll axis.
    """

    m: float
    m_s: float
    i_z: float
    i_xx: float
    k_phi: float
    b_phi: float
    l_f: float
    l_r: float
    w_f: float
    w_r: float
    h_cg: float
    h_roll_axis: float
    l_s: float
    r_e: float
    c_alpha_f: float
    c_alpha_r: float
    t_max: float
    t_min: float
    chi_front: float = 0.5
    brake_max: float = 3000.0
    ri_direct_share: float = 1.0

    def __post_init__(self) -> None:
        _core.validate_vehicle(self)

    @classmethod
    def paper_equinox(cls) -> "VehicleParams":
        """2010 Chevrolet Equinox EV of the paper, C.G. raised to 0.747 m (simulation)."""
        return cls(**_core.vehicle_preset("paper_equinox"))

    @classmethod
    def paper_equinox_experiment(cls) -> "VehicleParams":
        """The same car with Table 1's C.G. height of the experiments, 0.647 m."""
        return cls(**_core.vehicle_preset("paper_equinox_experiment"))

    def replace(self, **changes: float) -> "VehicleParams":
        """A copy with some fields changed, e.g. ``.replace(h_cg=0.7)``."""
        return dataclasses.replace(self, **changes)

    def derived_direct_share(self) -> float:
        """The direct share λ of the lateral load transfer this model's geometry gives: the
        sprung mass through the roll axis and the unsprung masses against the suspension's roll
        moment (crates/rollcore, ``VehicleParams::derived_direct_share``; docs/theory.md
        "Roll-over index"). What the derived models carry as ``ri_direct_share``."""
        return _core.derived_direct_share(self)

    def derived_spring_spacing(self, h_unsprung: float | None = None) -> float:
        """The spring spacing l_s [m] at which eq. 16 reads this car's quasi-static true RI: eq. 16
        equated with the whole car's moment balance over the mean track, the unsprung masses' C.G.
        at ``h_unsprung`` [m] (default: the wheel centres, ``r_e``) (crates/rollcore,
        ``VehicleParams::derived_spring_spacing``; docs/theory.md "Roll-over index"). What the
        derived models carry as ``l_s``."""
        h = self.r_e if h_unsprung is None else h_unsprung
        if isinstance(h, bool) or not isinstance(h, (int, float)):
            raise TypeError(f"h_unsprung must be a number [m], got {h_unsprung!r}")
        if not math.isfinite(h) or h < 0:
            raise ValueError(f"h_unsprung must be a finite number >= 0 [m], got {h_unsprung!r}")
        return _core.derived_spring_spacing(self, float(h))

    @property
    def h_r(self) -> float:
        """C.G. height above the roll axis h_R [m]."""
        return self.h_cg - self.h_roll_axis


@_from_schema("mpc", _core.mpc_tuning_preset("paper_simulation"), required=("table2",))
class MpcTuning(TomlMixin):
    """MPC tuning (Table 2) and the practicalities of docs/theory.md §5.

    ts [s]; n_p, n_c [steps]; ri_max [-]; r_t, t_t [1/(N·m)²]; r1_eps, r2_eps, t_eps [-];
    min_speed [m/s] below which the controller is inactive; slack_max [-] finite slack bound;
    max_iter: QP iteration cap (of the interior points); solver: "active_set" (a dual active-set
    method hot-started from the previous step's working set, the dense interior point and then
    clarabel re-solving any step it does not finish), "dense" (the dense interior point, clarabel
    re-solving any step it does not finish) or "clarabel".

    tyre_model: the prediction model's lateral tyre, "linear" (default, the paper's eq. 12 as
    printed), "brush" (an axle brush tyre linearised at the current slip angle; the
    validation matrix, docs/validation.md, keeps it an option) or "brush_ax" (the brush at the
    axle loads of the longitudinal load transfer of the measured a_x, ``step(...,
    longitudinal_accel=...)``, which ``simulate`` passes for it; docs/theory.md "The brush tyre
    option"); mu [-]: the road's peak friction
    the brush tyre and the torque bounds assume (1.0, dry asphalt);
    friction_limit [-]: optional clamp of the model's initial slip angles to
    ±friction_limit·F_z,axle/C_α (0, the default, turns it off; kept for comparisons only);
    steer_preview [s]: the driver's last steer rate continued over the horizon, fading with this
    time constant (default 0.1 s; 0: the paper's constant steer); estimate_friction: the brush tyre's friction
    estimated online from the measured lateral acceleration (``step(..., lateral_accel=...)``),
    starting from mu; friction_share_front, friction_share_rear [-]: an option, off (0) by
    default: the share κ of each wheel's friction μ·F_z (F_z from the static load shifted by the
    current RI) its torque may use, e.g. rear 0.5 leaves its tyres √(1 − κ²) = 87 % of their
    lateral grip (0: no cap on that axle; a car's wheel-slip control does this job, docs/theory.md
    §11);
    ri_constraint: what eq. 20 bounds, "car" (default: the whole car's RI, the paper's),
    "axle" (each axle's RI with the torques' longitudinal load transfer) or "axle_measured"
    (each axle's RI with the load transfer of the measured a_x, ``step(...,
    longitudinal_accel=...)``, which ``simulate`` passes; docs/theory.md "Wheel lift per axle"
    says why neither is the default); ri_output: "eq16" (default), "suspension" or
    "load_transfer" (λ·eq. 16 + (1 − λ)·suspension, λ = ``VehicleParams.ri_direct_share``);
    actuators: the layout the torques act through, "in_wheel_awd_brakes" (default: the paper's four
    motors and the car's hydraulic brakes), "in_wheel_awd" (the motors only, the paper's), "brakes" (four hydraulic brakes: the driver's torque stays, the controller only takes
    torque off), "rear_tv" (a torque-vectoring rear axle and brakes), "front_motor" or
    "rear_motor" (one motor on that axle through an open differential, and brakes); see
    :mod:`rollmpc.loop.actuators`; roll_coupling: the lateral and roll equations coupled as in a car
    (an option; False, the default, is the paper's App. B as printed); disturbance_gain [-]: β
    of the disturbance estimate (offset-free MPC: the measured state less the model's one-step
    prediction of it, averaged d ← (1 − β)·d + β·w and added to the model's offset over the
    horizon; 0, the default, turns it off; docs/theory.md §11); rear_roll_braking: on the brake-led layouts
    ("brakes", "rear_tv", "front_motor", "rear_motor"), whether the MPC may take a rear wheel's
    torque below the driver's (False, the default: a rear motor may still drive, the intervention
    brakes the front, as production roll-stability systems do; the in-wheel layouts brake at every
    wheel whatever it says; docs/theory.md §11, "Actuator layouts and the brakes").
    """

    def __post_init__(self) -> None:
        _core.validate_mpc_tuning(self)

    @classmethod
    def paper_simulation(cls) -> "MpcTuning":
        """Table 2, simulation: T_s 20 ms, N_p 13, N_c 3, RI_max 0.80."""
        return cls(**_core.mpc_tuning_preset("paper_simulation"))

    @classmethod
    def paper_double_lane_change(cls) -> "MpcTuning":
        """Table 2, experiment, double lane change: RI_max 0.65."""
        return cls(**_core.mpc_tuning_preset("paper_double_lane_change"))

    @classmethod
    def paper_flick(cls) -> "MpcTuning":
        """Table 2, experiment, flick: RI_max 0.60."""
        return cls(**_core.mpc_tuning_preset("paper_flick"))

    def replace(self, **changes: float) -> "MpcTuning":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    @property
    def uses_longitudinal_accel(self) -> bool:
        """Whether the step reads a measured a_x (``step(..., longitudinal_accel=...)``): the
        axle-wise RI bound on it (``ri_constraint = "axle_measured"``) or the brush at its axle
        loads (``tyre_model = "brush_ax"``)."""
        return self.ri_constraint == "axle_measured" or self.tyre_model == "brush_ax"


# the slowest observer gain for_sensors sets [1/s]: the estimate forgets a wrong start within ~3 s
ETA2_MIN = 0.3


@_from_schema("estimator", _core.estimator_tuning_preset("paper_simulation"), required=("table2", "blend"))
class EstimatorTuning(TomlMixin):
    """Roll-angle estimator tuning (Table 2) and the adaptive-blend constants (docs/theory.md §3).

    f1, f2, eta1, eta2 [1/s]; gamma_u, gamma_l [-] bounds of the roll-dynamics weight Γ₂;
    xi [s⁴/m²] its transition rate with the variance of |a_y|; n_a [samples] the variance window;
    imu_height [m]: the accelerometer's height above the roll axis, imu_x [m]: its distance ahead
    of the C.G. (both compensated from the filtered derivatives of the measured roll and yaw
    rates; 0: on the axis); min_speed [m/s]: below it eq. 3 alone and the estimate reports
    "low_speed" in ``degraded``.
    The chosen blend constants and their reasons are in ``crates/rollcore/src/estimator.rs``.
    """

    def __post_init__(self) -> None:
        _core.validate_estimator_tuning(self)

    @classmethod
    def paper_simulation(cls) -> "EstimatorTuning":
        """Table 2, simulation: f₁ 183, f₂ 152, η₁ 9.4, η₂ 38.5."""
        return cls(**_core.estimator_tuning_preset("paper_simulation"))

    @classmethod
    def paper_experiment(cls) -> "EstimatorTuning":
        """Table 2, experiment: f₁ 218, f₂ 165, η₁ 10.6, η₂ 52."""
        return cls(**_core.estimator_tuning_preset("paper_experiment"))

    def for_sensors(self, vehicle: "VehicleParams", sensors) -> "EstimatorTuning":
        """This tuning told where the accelerometer is mounted (``imu_height``, ``imu_x``) and
        with Γ_l, the steady-driving weight of eq. 3 against eq. 1, from the sensors' error
        budget (docs/theory.md, "Roll estimate with real sensors"): inverse-variance weights of
        the two stationary values' steady errors,

        - eq. 1: σ₁ = √(b_ay² + (u_ref·b_r)² + σ_v̇² + (t_lag·v̈_ref)²)/g — accelerometer and
          yaw-gyro biases (the latter through r·u, u_ref = 20 m/s), the noise of the v̇ the GPS/INS
          gives (its own, or its velocity's differentiated and smoothed, quantisation included),
          and that v̇'s lag t_lag (latency, half a sample, the smoothing's time constant) on a
          lane change's v̈_ref = 10 m/s³ (v̇ swinging 5 m/s² in 0.5 s);
        - eq. 3: σ₃ = √((m_s·h_R/k_φ·b_ay)² + (0.1·φ_ref)²) — the bias through eq. 3 and a 10 %
          error of the roll model on a hard turn's φ_ref = 3° (the vehicle is never known exactly);

        Γ_l = σ₁²/(σ₁² + σ₃²), within [0.05, 0.98]; Γ_u at least Γ_l + 0.02.

        And η₂, the observer's crossover between the integrated roll rate and the stationary
        value, from the same budget: a roll-gyro bias b leaves an offset b/η₂, and the stationary
        value's error in a maneuver (the roll model's 10 % of φ_ref at ω_ref = 2π·1 Hz) passes
        with weight about η₂/ω_ref; their squares' sum is least at η₂ = √(b·ω_ref/(0.1·φ_ref)),
        b = the bias plus half an LSB, with a minute's drift beside it. Within [0.3 1/s, this
        tuning's η₂]: `rt` 0.56 1/s, `consumer` 2.5 1/s (the paper's 38.5 trusts the gyro only
        above 6 Hz, so a roll model unlike the car passed into the estimate). A gyro that fails
        (stuck, a bias step) opens the estimator's gate back to the fast gain
        (``crates/rollcore/src/estimator.rs``, ``GATE_TAU``).
        """
        sp = sensors
        u_ref, phi_ref, model_err, vddot_ref = 20.0, math.radians(3.0), 0.1, 10.0
        h = 1.0 / sp.gps_rate_hz
        if sp.velocity_rate_source == "ins":
            s_vdot = sp.velocity_rate_noise
            lag = sp.gps_latency
        else:
            lag = sp.gps_latency + 0.5 * h + sp.velocity_rate_tau
            if sp.velocity_noise_tau > 0:
                a = math.exp(-h / sp.velocity_noise_tau)
                step_v = sp.velocity_noise * math.sqrt(1 - a * a)   # innovation of the correlated error
            else:
                step_v = sp.velocity_noise * math.sqrt(2.0)
            step_q = sp.velocity_lsb / math.sqrt(12.0) * math.sqrt(2.0)
            k = h / (sp.velocity_rate_tau + h)
            s_vdot = math.hypot(step_v, step_q) / h * math.sqrt(k / (2.0 - k))
        g = G
        s1 = math.sqrt(sp.accel_bias ** 2 + (u_ref * sp.yaw_rate_bias) ** 2 + s_vdot ** 2 + (lag * vddot_ref) ** 2) / g
        k_s2 = vehicle.m_s * vehicle.h_r / vehicle.k_phi
        s3 = math.hypot(k_s2 * sp.accel_bias, model_err * phi_ref)
        gamma_l = min(max(s1 * s1 / (s1 * s1 + s3 * s3), 0.05), 0.98)
        gamma_u = min(max(self.gamma_u, gamma_l + 0.02), 1.0)
        omega_ref, drift_s = 2.0 * math.pi, 60.0
        b_p = math.hypot(sp.roll_rate_bias + 0.5 * sp.gyro_lsb, sp.gyro_drift * math.sqrt(drift_s))
        eta2 = min(max(math.sqrt(b_p * omega_ref / (model_err * phi_ref)), ETA2_MIN), self.eta2)
        return self.replace(imu_height=sp.imu_height, imu_x=sp.imu_x, gamma_l=gamma_l, gamma_u=gamma_u, eta2=eta2)

    def replace(self, **changes: float) -> "EstimatorTuning":
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)
