//! Vehicle and controller parameters with the paper's presets (Table 1, Table 2).
//!
//! This file is the single source of the preset numbers: the Python dataclasses load them from
//! here. Values the paper does not give are chosen inside the ranges of docs/theory.md §2, each with its
//! reason next to it.

use crate::error::{check_param, Result};
use crate::schema::{choices, fields};
pub use crate::tyre::TyreModel;

/// Gravitational acceleration used throughout (paper nomenclature: 9.81 m/s²).
pub const G: f64 = 9.81;

/// Vehicle parameters of the prediction model (docs/theory.md §2, §10). All SI. `#[repr(C)]`:
/// the C API passes this struct itself (`RollmpcVehicleParams` in `rollmpc.h`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct VehicleParams {
    /// Total mass m [kg].
    pub m: f64,
    /// Sprung mass m_s [kg].
    pub m_s: f64,
    /// Yaw moment of inertia I_z [kg·m²].
    pub i_z: f64,
    /// Sprung-mass roll inertia about its own C.G., I_xx [kg·m²].
    pub i_xx: f64,
    /// Roll stiffness k_φ [N·m/rad].
    pub k_phi: f64,
    /// Roll damping b_φ [N·m·s/rad].
    pub b_phi: f64,
    /// C.G. to front axle L_f [m].
    pub l_f: f64,
    /// C.G. to rear axle L_r [m].
    pub l_r: f64,
    /// Front track w_f [m].
    pub w_f: f64,
    /// Rear track w_r [m].
    pub w_r: f64,
    /// C.G. height above ground [m].
    pub h_cg: f64,
    /// Roll-axis height above ground below the C.G. [m]; h_R = h_cg − h_roll_axis.
    pub h_roll_axis: f64,
    /// Spring spacing l_s used by the RI approximation (eq. 16) [m].
    pub l_s: f64,
    /// Effective wheel radius R_e [m].
    pub r_e: f64,
    /// Front axle cornering stiffness C_αf [N/rad].
    pub c_alpha_f: f64,
    /// Rear axle cornering stiffness C_αr [N/rad].
    pub c_alpha_r: f64,
    /// Maximum motor torque per wheel [N·m].
    pub t_max: f64,
    /// Minimum (most negative) motor torque per wheel [N·m].
    pub t_min: f64,
    /// Front axle's share χ_f of the lateral load transfer [-] (the rear carries 1 − χ_f): about
    /// the front's share of the roll stiffness. The axle-wise RI bound uses it
    /// (`RiConstraint::Axle`, docs/theory.md "Wheel lift per axle").
    pub chi_front: f64,
    /// Largest hydraulic brake torque per wheel [N·m] (> 0): the authority of the brake layouts
    /// (`Actuators::Brakes`, `Actuators::RearTv`).
    pub brake_max: f64,
    /// Share λ of the lateral load transfer that follows the lateral acceleration at once (roll
    /// centres, unsprung masses) rather than through the suspension's springs and dampers [-],
    /// in [0, 1]. `RiOutput::LoadTransfer` predicts RI as λ·(eq. 16) + (1 − λ)·(the suspension's
    /// share), which agree in steady state; 1 is eq. 16. From the geometry
    /// (`derived_direct_share`: the presets, the derived models) or fitted from logs with
    /// wheel-force transducers (`rollmpc identify`, docs/theory.md "Roll-over index").
    pub ri_direct_share: f64,
}

fields!(VehicleParams {
    m: "table1", "kg", "total mass";
    m_s: "table1", "kg", "sprung mass";
    i_z: "table1", "kg.m2", "yaw moment of inertia";
    i_xx: "model", "kg.m2", "sprung-mass roll inertia about its C.G.";
    k_phi: "table1", "N.m/rad", "roll stiffness";
    b_phi: "table1", "N.m.s/rad", "roll damping";
    l_f: "table1", "m", "C.G. to front axle";
    l_r: "table1", "m", "C.G. to rear axle";
    w_f: "table1", "m", "front track";
    w_r: "table1", "m", "rear track";
    h_cg: "table1", "m", "C.G. height above ground";
    h_roll_axis: "model", "m", "roll-axis height below the C.G.";
    l_s: "model", "m", "spring spacing of the RI approximation (eq. 16)";
    r_e: "table1", "m", "effective wheel radius";
    c_alpha_f: "model", "N/rad", "front axle cornering stiffness";
    c_alpha_r: "model", "N/rad", "rear axle cornering stiffness";
    t_max: "table1", "N.m", "largest motor torque per wheel";
    t_min: "table1", "N.m", "most negative motor torque per wheel";
    chi_front: "model", "", "front axle's share of the lateral load transfer";
    brake_max: "actuators", "N.m", "largest hydraulic brake torque per wheel";
    ri_direct_share: "model", "", "share of the load transfer that follows a_y at once";
});

impl VehicleParams {
    /// The same car as in the paper's experiments: Table 1's C.G. height there, 0.647 m.
    pub fn paper_equinox_experiment() -> Self {
        Self { h_cg: 0.647, ..Self::paper_equinox() }
    }

    /// 2010 Chevrolet Equinox EV of the paper's simulations (Table 1, C.G. raised to 0.747 m).
    pub fn paper_equinox() -> Self {
        let p = Self {
            m: 2270.0,
            m_s: 2060.0,
            i_z: 4690.0,
            // Not in the paper: docs/theory.md §2 nominal, radius of gyration sqrt(900/2060) = 0.66 m.
            i_xx: 900.0,
            k_phi: 1.44e5,
            b_phi: 4.51e3,
            l_f: 1.600,
            l_r: 1.577,
            w_f: 1.586,
            w_r: 1.584,
            h_cg: 0.747,
            // Not in the paper: roll axis 0.15 m above ground at the C.G. (SUV roll centres lie
            // 0.1–0.35 m up; the low end gives the plant a 5.2°/g roll gradient), h_R = 0.597 m.
            h_roll_axis: 0.15,
            // Effective spring spacing of eq. 16, derived from the plant so that eq. 16 equals
            // the plant's quasi-static true RI (python/rollmpc/plant_params.py,
            // PlantParams.prediction_params; a test keeps the two equal). 86 % of the track.
            l_s: 1.361066,
            r_e: 0.339,
            // Not in the paper: the plant's Magic Formula tyres at static load, two per axle,
            // inside docs/theory.md §2's 1.5e5–2.5e5 N/rad; rear stiffer (understeer, SISM calibration).
            c_alpha_f: 1.505618e5,
            c_alpha_r: 2.028626e5,
            t_max: 1800.0,
            t_min: -1800.0,
            // Not in the paper: front-biased roll stiffness, as on most SUVs (understeer); the
            // plant's value (python/rollmpc/plant_params.py, chi_front).
            chi_front: 0.55,
            // Not in the paper (its car brakes only through the driver): an SUV's disc brakes
            // reach 3–4 kN·m per front wheel at full pressure, more than a 6 kN wheel load can
            // carry (μ·F_z·R_e ≈ 2 kN·m); the friction bounds act first.
            brake_max: 3000.0,
            // set below from the geometry above
            ri_direct_share: 1.0,
        };
        // Not in the paper (eq. 16 is λ = 1): the share of the load transfer that this car's
        // roll axis and unsprung masses carry at once, 0.22 (a car's logs give it too: our
        // plant's 0.23, `rollmpc identify`)
        Self { ri_direct_share: p.derived_direct_share(), ..p }
    }

    /// Height of the sprung-mass C.G. above the roll axis, h_R [m].
    pub fn h_r(&self) -> f64 {
        self.h_cg - self.h_roll_axis
    }

    /// Wheelbase L_f + L_r [m].
    pub fn wheelbase(&self) -> f64 {
        self.l_f + self.l_r
    }

    /// The direct share λ of the steady lateral load transfer that this model's own geometry
    /// gives (docs/theory.md "Roll-over index"): the part that follows a_y at once — the sprung
    /// mass through the roll axis, m_s·h_ra, and the unsprung masses at the wheel centres,
    /// (m − m_s)·R_e — against it plus the suspension's, m_s·h_R/(1 − m_s·g·h_R/k_φ) (the roll
    /// moment of the steady roll angle): λ = direct/(direct + suspension), in [0, 1). The
    /// paper's car 0.22; within 0.05 of the share fitted from the true RI on every plant of the
    /// validation matrix (0.05–0.22 derived against 0.07–0.26 fitted).
    pub fn derived_direct_share(&self) -> f64 {
        let direct = self.m_s * self.h_roll_axis.max(0.0) + (self.m - self.m_s) * self.r_e;
        let stiff = 1.0 - self.m_s * G * self.h_r() / self.k_phi;
        let suspension = if stiff > 0.0 { self.m_s * self.h_r().max(0.0) / stiff } else { f64::INFINITY };
        let lam = direct / (direct + suspension);
        if lam.is_finite() { lam.clamp(0.0, 1.0) } else { 1.0 }
    }

    /// The spring spacing l_s [m] at which eq. 16 (and the load-transfer output, which agrees
    /// with it in steady state) reads a car's quasi-static true RI (docs/theory.md "Roll-over
    /// index"): equating 2·h_R·(a_y/g + φ)/l_s with the whole car's moment balance over the mean
    /// track w, 2/w·(h·a_y/g + (m_s/m)·h_R·φ), at the steady roll φ = G_φ·a_y,
    /// G_φ = m_s·h_R/(k_φ − m_s·g·h_R), gives l_s = w·h_R·(G_φ + 1/g)/(h/g + (m_s/m)·h_R·G_φ),
    /// h = (m_s·h_cg + (m − m_s)·h_unsprung)/m the whole car's C.G. height, `h_unsprung` [m] the
    /// unsprung masses' (their wheel centres: R_e). The mean track (w) reads 6–7 % high on the
    /// CommonRoad cars, whose unsprung masses and low roll axes the suspension's moment leaves out.
    pub fn derived_spring_spacing(&self, h_unsprung: f64) -> f64 {
        let w = 0.5 * (self.w_f + self.w_r);
        let h_r = self.h_r();
        let g_phi = self.m_s * h_r / (self.k_phi - self.m_s * G * h_r);
        let h_total = (self.m_s * self.h_cg + (self.m - self.m_s) * h_unsprung) / self.m;
        w * h_r * (g_phi + 1.0 / G) / (h_total / G + (self.m_s / self.m) * h_r * g_phi)
    }

    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<()> {
        let p = self;
        check_param("m", p.m, p.m > 0.0, "must be > 0")?;
        check_param("m_s", p.m_s, p.m_s > 0.0 && p.m_s <= p.m, "must be > 0 and <= m")?;
        check_param("i_z", p.i_z, p.i_z > 0.0, "must be > 0")?;
        check_param("i_xx", p.i_xx, p.i_xx > 0.0, "must be > 0")?;
        check_param("b_phi", p.b_phi, p.b_phi >= 0.0, "must be >= 0")?;
        check_param("l_f", p.l_f, p.l_f > 0.0, "must be > 0")?;
        check_param("l_r", p.l_r, p.l_r > 0.0, "must be > 0")?;
        check_param("w_f", p.w_f, p.w_f > 0.0, "must be > 0")?;
        check_param("w_r", p.w_r, p.w_r > 0.0, "must be > 0")?;
        check_param("h_cg", p.h_cg, p.h_cg > 0.0, "must be > 0")?;
        check_param(
            "h_roll_axis",
            p.h_roll_axis,
            p.h_roll_axis < p.h_cg,
            "must be below h_cg (h_R = h_cg - h_roll_axis > 0)",
        )?;
        // Eq. 3 needs a positive net roll stiffness, otherwise the body is statically unstable.
        check_param(
            "k_phi",
            p.k_phi,
            p.k_phi > p.m_s * G * p.h_r(),
            "must exceed m_s*g*h_R with h_R = h_cg - h_roll_axis (statically stable roll)",
        )?;
        check_param("l_s", p.l_s, p.l_s > 0.0, "must be > 0")?;
        check_param("r_e", p.r_e, p.r_e > 0.0, "must be > 0")?;
        check_param("c_alpha_f", p.c_alpha_f, p.c_alpha_f > 0.0, "must be > 0")?;
        check_param("c_alpha_r", p.c_alpha_r, p.c_alpha_r > 0.0, "must be > 0")?;
        check_param("t_max", p.t_max, true, "")?;
        check_param("t_min", p.t_min, p.t_min <= p.t_max, "must be <= t_max")?;
        check_param("chi_front", p.chi_front, p.chi_front > 0.0 && p.chi_front < 1.0, "must be in (0, 1)")?;
        check_param("brake_max", p.brake_max, p.brake_max > 0.0 && p.brake_max <= 1e5, "must be in (0, 1e5] N·m")?;
        check_param("ri_direct_share", p.ri_direct_share, (0.0..=1.0).contains(&p.ri_direct_share), "must be in [0, 1]")?;
        Ok(())
    }
}

/// Which QP solver the MPC uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum SolverKind {
    /// The dense interior-point solver of `qp::dense`, with clarabel as its fallback.
    Dense,
    /// clarabel alone.
    Clarabel,
    /// The dual active-set solver of `qp::active_set`, hot-started from the previous step's
    /// working set; the dense interior point and then clarabel take a step it does not finish.
    ActiveSet,
}

choices!(SolverKind {
    Dense = "dense",
    Clarabel = "clarabel",
    ActiveSet = "active_set",
});

/// What the soft RI bound of eq. 20 constrains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum RiConstraint {
    /// The paper's eq. 20 as printed: the whole car's RI (eq. 15), |y_k| ≤ RI_max.
    Car,
    /// Each axle's own RI, ΔF_z,axle / F_z,axle, with the axle loads shifted by the longitudinal
    /// load transfer of the wheel torques: |RI_f|, |RI_r| ≤ RI_max. A wheel lifts when its axle's
    /// RI reaches 1, which the whole car's RI does not see when braking unloads the rear.
    Axle,
    /// Each axle's own RI as `Axle`, the axle loads shifted by the longitudinal load transfer of
    /// the *measured* longitudinal acceleration (`MpcInput::longitudinal_accel`: the torques',
    /// the tyres' cornering drag, the grade), held over the horizon; the torques do not enter
    /// the rows, so the QP cannot buy rear-axle load with drive torque. Without a measured a_x:
    /// the static axle loads.
    AxleMeasured,
}

choices!(RiConstraint {
    Car = "car",
    Axle = "axle",
    AxleMeasured = "axle_measured",
});

/// What the controller's torques act through (its actuator layout).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Actuators {
    /// The paper's four in-wheel motors: each wheel's torque within the motor limits.
    InWheelAwd,
    /// The paper's four in-wheel motors and the car's hydraulic brakes: each wheel from
    /// t_min − brake_max to t_max.
    InWheelAwdBrakes,
    /// Four hydraulic brakes and no controllable motor: the driver's torque stays, the
    /// controller can only take torque off, down to `brake_max` below it.
    Brakes,
    /// A torque-vectoring rear axle (a motor per rear wheel) and brakes: the rear wheels as in
    /// `InWheelAwd` (and braked down to `brake_max` more), the front wheels as in `Brakes`.
    RearTv,
    /// One motor on the front axle through an open differential, and brakes: the motor gives
    /// both front wheels the same torque, in [t_min, t_max] each (an axle motor of twice the
    /// in-wheel motor's range), and each wheel's brake takes up to brake_max off its own wheel.
    /// The front wheels' torques (T_l, T_r) that this reaches are exactly the box
    /// [t_min − brake_max, t_max]² cut by |T_l − T_r| ≤ brake_max (the QP's differential
    /// rows); the rear wheels as in `Brakes`.
    FrontMotor,
    /// As `FrontMotor` with the motor on the rear axle.
    RearMotor,
}

choices!(Actuators {
    InWheelAwd = "in_wheel_awd",
    InWheelAwdBrakes = "in_wheel_awd_brakes",
    Brakes = "brakes",
    RearTv = "rear_tv",
    FrontMotor = "front_motor",
    RearMotor = "rear_motor",
});

impl Actuators {
    /// The layouts without a motor at every wheel: `brakes`, `rear_tv`, `front_motor`,
    /// `rear_motor` (their roll intervention is led by the brakes).
    pub fn brake_led(&self) -> bool {
        !matches!(self, Actuators::InWheelAwd | Actuators::InWheelAwdBrakes)
    }

    /// Whether wheel w (fl, fr, rl, rr) has a controllable motor.
    pub fn has_motor(&self, w: usize) -> bool {
        match self {
            Actuators::InWheelAwd | Actuators::InWheelAwdBrakes => true,
            Actuators::Brakes => false,
            Actuators::RearTv | Actuators::RearMotor => w >= 2,
            Actuators::FrontMotor => w < 2,
        }
    }

    /// The wheels (left, right) an open differential couples: their torques differ by at most
    /// brake_max (the differential rows of `CondensedQp`).
    pub fn differential(&self) -> Option<[usize; 2]> {
        match self {
            Actuators::FrontMotor => Some([0, 1]),
            Actuators::RearMotor => Some([2, 3]),
            _ => None,
        }
    }
}

/// The prediction model's roll-over index (the output y of eq. 17).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum RiOutput {
    /// Eq. 16 as printed: from the lateral force and the roll angle (Rajamani's approximation).
    Eq16,
    /// The load transfer the suspension carries, 2·(k_φ·φ + b_φ·φ̇)/(m_s·g·l_s): eq. 16 less
    /// the sprung mass's roll inertia term (the same in steady state), so that it follows the
    /// damper's share and the roll overshoot of a fast transient (docs/theory.md).
    Suspension,
    /// The load transfer as the car carries it: λ·(eq. 16) + (1 − λ)·(the suspension's share),
    /// λ = `VehicleParams::ri_direct_share` (the share that follows the lateral acceleration at
    /// once). On a car whose roll centres sit above the ground eq. 16 leads the true RI in a
    /// transient and the suspension's share lags it; the blend follows it (docs/theory.md).
    LoadTransfer,
}

choices!(RiOutput {
    Eq16 = "eq16",
    Suspension = "suspension",
    LoadTransfer = "load_transfer",
});

/// Controller tuning (docs/theory.md §6, Table 2) plus the practicalities of docs/theory.md §5,
/// in groups (`FIELDS`' `group`): the paper's Table 2, then the options of the prediction model,
/// the RI bound, the actuators and the QP solver. `#[repr(C)]`: the C API passes this struct
/// itself (`RollmpcMpcTuning` in `rollmpc.h`; the choices are `#[repr(i32)]` codes, checked
/// before they are read).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct MpcTuning {
    // table2: The paper's Table 2.
    /// Controller sample time T_s [s].
    pub ts: f64,
    /// Prediction horizon N_p [steps].
    pub n_p: usize,
    /// Control window N_c [steps]; moves after it repeat the last one (eq. 19).
    pub n_c: usize,
    /// Soft bound on |RI| (eq. 20) [-].
    pub ri_max: f64,
    /// Weight on (T − T_drv)² [1/(N·m)²].
    pub r_t: f64,
    /// Linear slack weight r₁ε [-].
    pub r1_eps: f64,
    /// Quadratic slack weight r₂ε [-].
    pub r2_eps: f64,
    /// Weight on (T − T_prev)² [1/(N·m)²].
    pub t_t: f64,
    /// Weight on (ε − ε_prev)² [-].
    pub t_eps: f64,
    // model: The prediction model.
    /// Below this longitudinal speed the model is not valid and the controller is inactive [m/s].
    pub min_speed: f64,
    /// Lateral tyre of the prediction model: `Linear` (default, the paper's eq. 12), `Brush`
    /// (an axle brush tyre linearised at the current slip) or `BrushAx` (the brush at the axle
    /// loads of the longitudinal load transfer, `tyre::axle_loads`). The validation matrix chose the
    /// linear one: the brush under-predicts the RI where the road gives more than μ·F_z
    /// (docs/theory.md, docs/validation.md).
    pub tyre_model: TyreModel,
    /// Road peak friction μ of the brush tyre [-] (dry asphalt about 1.0); unused by `Linear`.
    pub mu: f64,
    /// Optional clamp of the model's initial slip angles to ±friction_limit·F_z,axle/C_α, the end
    /// of the linear tyre range [-]; 0 turns it off (the default). It was the earlier answer to
    /// the linear tyre's over-prediction and is kept only for comparisons: it under-predicts the
    /// force (a brush tyre peaks at three times that slip), see docs/theory.md.
    pub friction_limit: f64,
    /// Estimate the axles' peak friction online from the measured lateral acceleration
    /// (`crate::friction`), starting from `mu`; false keeps `mu`.
    pub estimate_friction: bool,
    /// Preview of the driver's steer [s]: the steer rate of the last sample continued over the
    /// horizon, fading with this time constant (0: off — the paper's constant δ).
    pub steer_preview: f64,
    /// The model's RI output: eq. 16 or the suspension's load transfer.
    pub ri_output: RiOutput,
    /// The lateral and roll equations coupled as in a car (`mpc::couple_lateral_roll`); false
    /// (default): the paper's App. B as printed.
    pub roll_coupling: bool,
    /// Gain β of the disturbance estimate (offset-free MPC): each step the mismatch between the
    /// measured state and the model's one-step prediction of it is averaged, d ← (1 − β)·d + β·w,
    /// and d added to the model's offset over the horizon; 0 (default) turns it off.
    pub disturbance_gain: f64,
    // constraint: The RI bound of eq. 20.
    /// What eq. 20 bounds: the whole car's RI (default, the paper's) or each axle's.
    pub ri_constraint: RiConstraint,
    /// Finite upper bound on the slack (docs/theory.md §5: keep every bound finite) [-].
    pub slack_max: f64,
    // actuators: What the torques act through.
    /// The actuator layout the torques act through (default: the paper's in-wheel motors and the
    /// car's hydraulic brakes).
    pub actuators: Actuators,
    /// Share κ of each front wheel's friction μ·F_z the torques may use [-]: a wheel's torque
    /// stays within κ·μ·F_z·R_e of zero (or of the driver's own request), F_z from the static
    /// load shifted by the model's current RI, so a lifted wheel gets nothing; 0 turns the cap
    /// off on that axle (the paper's motor limits only). Front 1: the whole friction (a braked
    /// outer front wheel gives up lateral force, which turns the car less: understeer).
    pub friction_share_front: f64,
    /// The same for the rear wheels. Rear 0.5 keeps √(1 − κ²) = 87 % of the rear tyres' lateral
    /// grip (friction circle): a rear axle that loses it spins the car.
    pub friction_share_rear: f64,
    /// On the brake-led layouts (`brakes`, `rear_tv`, `front_motor`, `rear_motor`): whether the
    /// MPC may take a rear wheel's torque below the driver's (its brake, or its motor braking);
    /// false (default): the rear wheels keep at least the driver's torque (a rear motor may still
    /// drive) and the roll intervention brakes the front, as production roll-stability systems
    /// brake the outer front wheel. A braked rear wheel sheds the side force the rear axle needs,
    /// and its deceleration unloads that axle further; the model sees neither (docs/theory.md
    /// §11, "Actuator layouts and the brakes"). The in-wheel layouts brake at every wheel
    /// whatever it says: without the rear's braking the default takes half the driver's yaw rate.
    pub rear_roll_braking: bool,
    // solver: The QP solver.
    /// QP solver: "active_set" (default; the dense interior point, then clarabel, re-solve a step
    /// it does not finish), "dense" (clarabel re-solves a step it does not finish) or "clarabel".
    pub solver: SolverKind,
    /// Iteration cap of the QP solver (the interior points' iterations, the active set's dual
    /// steps after its hot start).
    pub max_iter: u32,
}

fields!(MpcTuning {
    ts: "table2", "s", "controller sample time T_s";
    n_p: "table2", "", "prediction horizon N_p [steps]";
    n_c: "table2", "", "control window N_c [steps]";
    ri_max: "table2", "", "soft bound on |RI| (eq. 20)";
    r_t: "table2", "", "weight on (T - T_drv)^2 [1/(N.m)^2]";
    r1_eps: "table2", "", "linear slack weight";
    r2_eps: "table2", "", "quadratic slack weight";
    t_t: "table2", "", "weight on (T - T_prev)^2 [1/(N.m)^2]";
    t_eps: "table2", "", "weight on (eps - eps_prev)^2";
    min_speed: "model", "m/s", "below this speed the controller is inactive";
    tyre_model: "model", "", "lateral tyre of the prediction model";
    mu: "model", "", "road peak friction of the brush tyre model";
    friction_limit: "model", "", "optional slip-angle clamp (0: off)";
    estimate_friction: "model", "", "estimate the peak friction online from a_y";
    steer_preview: "model", "s", "fading time of the driver's steer preview (0: off)";
    ri_output: "model", "", "the model's RI output";
    roll_coupling: "model", "", "couple the lateral and roll equations in the model";
    disturbance_gain: "model", "", "gain of the one-step model mismatch's disturbance estimate (0: off)";
    ri_constraint: "constraint", "", "what eq. 20 bounds";
    slack_max: "constraint", "", "upper bound on the slack";
    actuators: "actuators", "", "actuator layout";
    friction_share_front: "actuators", "", "share of a front wheel's friction the torques may use (0: no cap)";
    friction_share_rear: "actuators", "", "share of a rear wheel's friction the torques may use (0: no cap)";
    rear_roll_braking: "actuators", "", "brake-led layouts: take a rear wheel's torque below the driver's";
    solver: "solver", "", "QP solver";
    max_iter: "solver", "", "iteration cap of the QP solver";
});

impl MpcTuning {
    fn paper_common() -> Self {
        Self {
            ts: 0.020,
            n_p: 13,
            n_c: 3,
            ri_max: 0.80,
            r_t: 2e-8,
            r1_eps: 0.4,
            r2_eps: 3.0,
            t_t: 4e-8,
            t_eps: 0.0,
            // Not in the paper: slip-angle rates divide by u (eq. 14); below walking pace
            // roll-over is impossible anyway.
            min_speed: 2.0,
            // Not in the paper: |RI| cannot physically exceed about 1, and states far outside
            // normal driving (|RI| ≤ 3 in the tests) still need a feasible slack.
            slack_max: 100.0,
            // Not in the paper: the interior points converge in 6–12 iterations on this problem,
            // the active set in 0–25 dual steps after its hot start.
            max_iter: 50,
            // Not in the paper: no clamp; the brush tyre saturates by itself.
            friction_limit: 0.0,
            // The paper's. Its over-prediction past the tyre's peak errs toward acting early;
            // the brush tyre's truer force let wheels lift on the independent plant
            // (docs/validation.md).
            tyre_model: TyreModel::Linear,
            // Not in the paper: dry asphalt.
            mu: 1.0,
            // Not in the paper: a driver's steer ramp lasts 0.15–0.5 s (a fishhook's 720°/s to
            // 6.5·SWA_0.3g: 0.24 s on the Equinox, 0.15 s on the CommonRoad cars); 0.1 s lets the
            // preview fade before the shortest ramp ends. 0.1–0.15 s meet every target of the
            // validation matrix, 0.2 s overshoots the Escort's short ramps (docs/theory.md §11).
            steer_preview: 0.1,
            estimate_friction: false,
            // Not in the paper, and off: a car's wheel-slip control (ABS, traction control) keeps
            // each wheel's torque within its friction; the caps (an option) stood in for it on
            // plants without one and cost up to 0.05 in peak RI against the paper's controller
            // (docs/theory.md §11, "Wheel-slip control in the actuator path").
            friction_share_front: 0.0,
            friction_share_rear: 0.0,
            // The paper's. The axle-wise bound (an option) failed 5 cells of the validation
            // matrix against 2 (docs/theory.md "Wheel lift per axle").
            ri_constraint: RiConstraint::Car,
            // Not the paper's output (eq. 16) unless the vehicle says so: the load transfer with
            // the car's own direct share λ (`VehicleParams::ri_direct_share`): the presets and
            // the derived models carry their geometry's (`derived_direct_share`), a model fitted
            // from logs with the true RI its car's; λ = 1 is eq. 16 to the bit
            // (docs/theory.md "Roll-over index").
            ri_output: RiOutput::LoadTransfer,
            // Not the paper's (its controller uses the motors only): the car's hydraulic brakes as
            // well, through an ESC unit. The motors' ±1800 N·m cannot brake a heavily loaded outer
            // front wheel to its friction (≈ 3 kN·m); with the brakes every cell of the four main
            // plants of the validation matrix passes (docs/theory.md §11 "Actuator layouts").
            actuators: Actuators::InWheelAwdBrakes,
            // The paper's (off): the coupling helps the validation matrix but costs the ISO lane
            // change (docs/theory.md §11 "Lateral–roll coupling").
            roll_coupling: false,
            // Not in the paper, and off (docs/theory.md §11, "With the car's own tyre curve").
            disturbance_gain: 0.0,
            // Not in the paper (whose car has a motor at every wheel): on the brake-led layouts
            // braking the rear wheels lifted more wheels on every plant of the matrix
            // (docs/theory.md §11, "Actuator layouts and the brakes").
            rear_roll_braking: false,
            // Not in the paper: the dual active set, hot-started (4–5 times
            // fewer instructions per step than the dense interior point, and exact on its
            // working set); the interior points remain its fallbacks.
            solver: SolverKind::ActiveSet,
        }
    }

    /// Table 2, simulation column.
    pub fn paper_simulation() -> Self {
        Self::paper_common()
    }

    /// Table 2, experiment column, double lane change (RI_max 0.65).
    pub fn paper_double_lane_change() -> Self {
        Self {
            ri_max: 0.65,
            // The paper's eq. 16 whatever the vehicle's λ: in the closed-loop lane change a
            // fitted λ holds the RI 0.06 below RI_max by braking the car into a 6° slide
            // (docs/theory.md "Roll-over index").
            ri_output: RiOutput::Eq16,
            r1_eps: 0.2,
            r2_eps: 5.0,
            t_t: 7e-8,
            ..Self::paper_common()
        }
    }

    /// Table 2, experiment column, flick (RI_max 0.60).
    pub fn paper_flick() -> Self {
        Self {
            ri_max: 0.60,
            ..Self::paper_double_lane_change()
        }
    }

    /// Number of decision variables of the condensed QP, 5·N_c.
    pub fn n_vars(&self) -> usize {
        5 * self.n_c
    }

    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<()> {
        let t = self;
        check_param("ts", t.ts, t.ts > 0.0 && t.ts <= 1.0, "must be in (0, 1] s")?;
        check_param(
            "n_p",
            t.n_p as f64,
            (1..=200).contains(&t.n_p),
            "must be in 1..=200",
        )?;
        check_param(
            "n_c",
            t.n_c as f64,
            t.n_c >= 1 && t.n_c <= t.n_p,
            "must be >= 1 and <= n_p",
        )?;
        // |RI| cannot exceed 1 (eq. 15): a bound above it would never act
        check_param("ri_max", t.ri_max, t.ri_max > 0.0 && t.ri_max <= 1.0, "must be in (0, 1]")?;
        check_param("r_t", t.r_t, t.r_t > 0.0, "must be > 0")?;
        check_param("r1_eps", t.r1_eps, t.r1_eps >= 0.0, "must be >= 0")?;
        check_param("r2_eps", t.r2_eps, t.r2_eps > 0.0, "must be > 0")?;
        check_param("t_t", t.t_t, t.t_t >= 0.0, "must be >= 0")?;
        check_param("t_eps", t.t_eps, t.t_eps >= 0.0, "must be >= 0")?;
        check_param("min_speed", t.min_speed, t.min_speed > 0.0, "must be > 0")?;
        check_param("slack_max", t.slack_max, t.slack_max > 0.0, "must be > 0")?;
        check_param("friction_limit", t.friction_limit, t.friction_limit >= 0.0, "must be >= 0 (0: no clamp)")?;
        check_param("mu", t.mu, t.mu >= 0.1 && t.mu <= 2.0, "must be in [0.1, 2.0]")?;
        for (name, v) in [("friction_share_front", t.friction_share_front), ("friction_share_rear", t.friction_share_rear)] {
            check_param(name, v, (0.0..=1.0).contains(&v), "must be in [0, 1] (0: no cap)")?;
        }
        check_param("disturbance_gain", t.disturbance_gain, (0.0..=1.0).contains(&t.disturbance_gain), "must be in [0, 1] (0: off)")?;
        check_param("steer_preview", t.steer_preview, (0.0..=10.0).contains(&t.steer_preview), "must be in [0, 10] s (0: off)")?;
        check_param(
            "max_iter",
            t.max_iter as f64,
            (1..=10_000).contains(&t.max_iter),
            "must be in 1..=10000",
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schema::{Kind, Value};

    /// Table 1's car: the preset's l_s (1.361066 m, 86 % of the track) is the spacing its own
    /// geometry gives with the unsprung masses at the wheel centres (to the preset's 7 digits);
    /// at the wheel centres a car whose unsprung masses weigh nothing reads l_s from
    /// 2·h_R·(G_φ + 1/g)/(h/g + h_R·G_φ) = the track exactly when h = h_R (roll axis on the
    /// ground); a lower unsprung C.G. lowers h and so lengthens l_s.
    #[test]
    fn derived_spring_spacing_is_the_presets_and_the_track_at_the_limit() {
        let p = VehicleParams::paper_equinox();
        assert!((p.derived_spring_spacing(p.r_e) - p.l_s).abs() < 5e-7, "{}", p.derived_spring_spacing(p.r_e));
        let bare = VehicleParams { m_s: p.m, h_roll_axis: 0.0, ..p };
        let w = 0.5 * (p.w_f + p.w_r);
        assert!((bare.derived_spring_spacing(p.r_e) - w).abs() < 1e-12);
        assert!(p.derived_spring_spacing(0.2) > p.derived_spring_spacing(p.r_e));
    }

    /// `FIELDS` lists each struct's fields in its own order, each once, and reads and sets
    /// them (the C struct and the Python dataclasses are written in that order).
    fn in_struct_order<T: Copy>(fields: &[crate::schema::Field<T>], p: T, size: usize) {
        let offsets: Vec<usize> = fields.iter().map(|f| f.offset).collect();
        assert!(offsets.windows(2).all(|w| w[0] < w[1]), "{offsets:?}");
        assert!(offsets.last().unwrap() < &size);
        let mut q = p;
        for (i, f) in fields.iter().enumerate() {
            let v = match f.kind {
                Kind::Real => Value::Real(i as f64 + 0.5),
                Kind::Int => Value::Int(i as i64 + 2),
                Kind::Bool => Value::Bool(!matches!(f.get(&p), Value::Bool(true))),
                Kind::Choice(names) => Value::Choice(names[names.len() - 1]),
            };
            f.set(&mut q, v).unwrap();
            assert_eq!(f.get(&q), v, "{}", f.name);
            assert!(f.set(&mut q, Value::Choice("none of them")).is_err(), "{}", f.name);
        }
    }

    #[test]
    fn fields_in_order() {
        let want: Vec<usize> = (0..VehicleParams::FIELDS.len()).map(|i| 8 * i).collect();
        assert_eq!(VehicleParams::FIELDS.iter().map(|f| f.offset).collect::<Vec<_>>(), want);
        assert_eq!(std::mem::size_of::<VehicleParams>(), 8 * VehicleParams::FIELDS.len());
        assert!(VehicleParams::FIELDS.iter().all(|f| f.kind == Kind::Real));
        in_struct_order(VehicleParams::FIELDS, VehicleParams::paper_equinox(), std::mem::size_of::<VehicleParams>());
        in_struct_order(MpcTuning::FIELDS, MpcTuning::paper_simulation(), std::mem::size_of::<MpcTuning>());
        let e = crate::estimator::EstimatorTuning::paper_simulation();
        in_struct_order(crate::estimator::EstimatorTuning::FIELDS, e, std::mem::size_of_val(&e));
        assert_eq!(MpcTuning::field("actuators").unwrap().kind, Kind::Choice(Actuators::NAMES));
        assert_eq!(Actuators::parse("rear_tv"), Some(Actuators::RearTv));
        assert_eq!(Actuators::RearTv.as_str(), "rear_tv");
    }

    use crate::error::RollError;

    #[test]
    fn presets_are_valid() {
        VehicleParams::paper_equinox().validate().unwrap();
        VehicleParams::paper_equinox_experiment().validate().unwrap();
        MpcTuning::paper_simulation().validate().unwrap();
        MpcTuning::paper_double_lane_change().validate().unwrap();
        MpcTuning::paper_flick().validate().unwrap();
        assert_eq!(MpcTuning::paper_flick().ri_max, 0.60);
        assert_eq!(MpcTuning::paper_flick().t_t, 7e-8);
    }

    #[test]
    fn bad_fields_are_named() {
        let p = VehicleParams {
            m: -1.0,
            ..VehicleParams::paper_equinox()
        };
        match p.validate() {
            Err(RollError::InvalidParameter { field, .. }) => assert_eq!(field, "m"),
            other => panic!("unexpected {other:?}"),
        }
        let t = MpcTuning {
            n_c: 20,
            ..MpcTuning::paper_simulation()
        };
        match t.validate() {
            Err(RollError::InvalidParameter { field, .. }) => assert_eq!(field, "n_c"),
            other => panic!("unexpected {other:?}"),
        }
        let p = VehicleParams {
            i_xx: f64::NAN,
            ..VehicleParams::paper_equinox()
        };
        assert!(matches!(
            p.validate(),
            Err(RollError::InvalidParameter { field: "i_xx", .. })
        ));
    }
}
