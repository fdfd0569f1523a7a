//! Roll-angle estimator of paper §2 and Appendix A (docs/theory.md §3).
//!
//! Stationary roll from kinematics (eq. 1) and from the roll dynamics (eq. 3), blended by an
//! excitation-dependent weight (eq. 4), filtered, and fused with the integrated roll rate by the
//! observer of eq. 5–6. The linear part
//!
//! ```text
//! d/dt [φ̄_s, φ̂, φ̄̂] = F·[φ̄_s, φ̂, φ̄̂] + G·[φ_s, φ̇_m]
//! F = [[−f₁, 0, 0], [η₂, 0, −η₂], [η₁, f₂, −(f₁ + η₁)]],  G = [[f₂, 0], [0, 1], [0, 0]]
//! ```
//!
//! is discretised exactly for the dt of each call with a first-order (triangle) hold of the
//! inputs between samples: stable for any dt (F is Hurwitz, so is exp(F·dt)), and with no half-
//! sample delay, so the estimate at 100 Hz and at 1 kHz agree to O(dt²). The paper's gains are
//! fast (f₁·T_s = 3.7 at 20 ms): explicit Euler would diverge.

use nalgebra::{Matrix3, Matrix3x2, SMatrix, Vector2, Vector3};

use crate::error::{check_param, finite_input, input_in, Result, RollError};
use crate::params::{VehicleParams, G};

/// Default `min_speed` [m/s] (11 km/h): below walking-to-parking speeds r·u and v̇ are the GPS's
/// noise; roll-over needs far more speed.
pub const MIN_SPEED: f64 = 3.0;
/// Time constant of the filtered derivatives of the roll and yaw rates that compensate the
/// accelerometer's lever arms [s]: 30 ms passes a fishhook's roll acceleration (1–2 Hz) and
/// keeps the differentiated gyro noise (0.1°/s at 100 Hz: 14°/s² raw) below 1°/s².
pub const LEVER_ARM_TAU: f64 = 0.03;
/// The observer's fast gain η₂ [1/s] (the paper's simulation tuning, Table 2): what the gate
/// below raises a slower η₂ to, and what a lost roll-rate signal runs with.
pub const ETA2_FAST: f64 = 38.5;
/// The gate on the observer's gain. A slow η₂ (`EstimatorTuning::for_sensors` sets it from the
/// gyro's error budget) trusts the integrated roll rate over the stationary value in a
/// maneuver's band; a gyro that is wrong (a bias step) then shows as a persistent disagreement
/// d = φ̄_s − φ̄̂ between the filtered stationary value and the observer's own. Its signed
/// low-pass over `GATE_TAU` moves η₂ linearly to `ETA2_FAST` between two thresholds, which depend
/// on its direction: more roll than the stationary value, on its side (φ̂ beyond φ_s), is what a
/// car softer than its model or a car on two wheels shows — eq. 3 cannot explain that roll, the
/// gyro measures it — so it opens only between `GATE_EXCESS_LO` and `GATE_EXCESS_HI`; less roll,
/// or roll against the turn, has no such cause: `GATE_LO` to `GATE_HI`. A roll model's transient
/// error on a car unlike the model (1–2.5° in a fishhook's reversal, alternating in sign) averages
/// below them; a symmetric gate at 0.7° put 5° of error into the Ford Escort's lifted fishhook. A
/// stuck gyro is caught sooner, by its signal (`STUCK_SAMPLES`). docs/theory.md, "Roll estimate
/// on a car unlike its model".
pub const GATE_TAU: f64 = 0.5;
/// [rad] 0.7°.
pub const GATE_LO: f64 = 0.7 * std::f64::consts::PI / 180.0;
/// [rad] 1.5°.
pub const GATE_HI: f64 = 1.5 * std::f64::consts::PI / 180.0;
/// [rad] 3°.
pub const GATE_EXCESS_LO: f64 = 3.0 * std::f64::consts::PI / 180.0;
/// [rad] 6°.
pub const GATE_EXCESS_HI: f64 = 6.0 * std::f64::consts::PI / 180.0;
/// A roll rate that repeats bit for bit this many samples while the lateral acceleration moves by
/// more than `STUCK_A_Y` is a stuck gyro (a real one's noise and the roll the a_y change brings
/// move it): the tolerant update then treats it as lost (`DEGRADED_ROLL_RATE`).
pub const STUCK_SAMPLES: u32 = 10;
/// [m/s²]
pub const STUCK_A_Y: f64 = 0.5;
/// Gain of the lateral-velocity observer [1/s] (`v_hat`): v̂ integrates the lateral acceleration
/// the IMU gives, v̇ = a_y,c − r·u − g·sin φ̂, and is pulled toward the GPS/INS velocity at this
/// rate. Its errors: an accelerometer bias b leaves b/K_V (a consumer IMU's 0.08 m/s²: 0.04 m/s),
/// and of a GNSS velocity late by L (a 10 Hz one: L plus half a sample) the pull passes about
/// K_V·L of its lag — a 10 Hz velocity 0.1 s late reaches the MPC with half its error or less
/// (docs/theory.md, "Roll estimate on a car unlike its model").
pub const K_V: f64 = 2.0;

/// Estimator gains (Table 2) and the adaptive-blend constants the paper leaves open.
/// `#[repr(C)]`: the C API passes this struct itself (`RollmpcEstimatorTuning` in `rollmpc.h`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct EstimatorTuning {
    /// Filter coefficient f₁ [1/s].
    pub f1: f64,
    /// Filter coefficient f₂ [1/s].
    pub f2: f64,
    /// Observer gain η₁ [1/s].
    pub eta1: f64,
    /// Observer gain η₂ [1/s].
    pub eta2: f64,
    /// Upper bound Γ_u of the roll-dynamics weight Γ₂ (hard maneuvers) [-].
    pub gamma_u: f64,
    /// Lower bound Γ_l of Γ₂ (quiet driving) [-].
    pub gamma_l: f64,
    /// Transition rate ξ of Γ₂ with the variance of |a_y| [s⁴/m²].
    pub xi: f64,
    /// Window of the moving variance of |a_y| [samples].
    pub n_a: usize,
    /// Accelerometer height above the roll axis [m] (0: on the axis). The accelerometer then
    /// reads −h·φ̈ more; it is added back from a filtered derivative of the measured roll rate.
    pub imu_height: f64,
    /// Accelerometer distance ahead of the C.G. [m]: it reads x·ṙ more, removed the same way
    /// from the derivative of the measured yaw rate.
    pub imu_x: f64,
    /// Below this forward speed eq. 1 (which needs r·u and v̇) is not trusted: Γ₂ = 1 (eq. 3
    /// alone) and the estimate reports itself degraded (`DEGRADED_LOW_SPEED`) [m/s].
    pub min_speed: f64,
}

crate::schema::fields!(EstimatorTuning {
    f1: "table2", "1/s", "filter coefficient f1";
    f2: "table2", "1/s", "filter coefficient f2";
    eta1: "table2", "1/s", "observer gain eta1";
    eta2: "table2", "1/s", "observer gain eta2";
    gamma_u: "blend", "", "upper bound of the roll-dynamics weight";
    gamma_l: "blend", "", "lower bound of the roll-dynamics weight";
    xi: "blend", "", "transition rate of the weight with the variance of |a_y| [s4/m2]";
    n_a: "blend", "", "window of the moving variance of |a_y| [samples]";
    imu_height: "mounting", "m", "accelerometer height above the roll axis";
    imu_x: "mounting", "m", "accelerometer distance ahead of the C.G.";
    min_speed: "limits", "m/s", "below this speed the estimator uses eq. 3 alone";
});

impl EstimatorTuning {
    /// Not in the paper, shared by both presets. Γ₂ between Γ_l = 0.05 (quiet driving: eq. 1,
    /// exact up to the noise of v̇ and r) and Γ_u = 0.9 (transients: eq. 3, which needs no v̇, so
    /// a late or differentiated GPS velocity and an accelerometer bias hardly reach it: 0.08
    /// m/s² of bias is 0.04° through eq. 3 and 0.47° through eq. 1). With τ = 1/(√(2π)·(Γ_u − Γ_l))
    /// Γ₂ is half-way when ξ·σ/(2τ²) = ln 2, so ξ = 2τ²·ln 2/σ_mid; σ_mid = 0.1 (m/s²)², the
    /// variance over 0.5 s of a lateral acceleration ramping by 1 m/s² (a fishhook's reaches
    /// 5–10 within its first steer; an ESC-grade accelerometer's noise is 0.001, a rough road's
    /// vibration about 0.01). σ also counts the variance of v̇ (`window_variance`). N_a = 50 samples is a 0.5 s window at a 100 Hz IMU (scale it with the
    /// rate). (The first wave's ξ = 0.3 with Γ_u = 0.3 put the mid-point at 11.8 (m/s²)², so Γ₂
    /// never passed 0.13 in the controlled fishhook.)
    fn blend() -> (f64, f64, f64, usize) {
        let (gamma_u, gamma_l) = (0.9, 0.05);
        let tau = 1.0 / ((2.0 * std::f64::consts::PI).sqrt() * (gamma_u - gamma_l));
        let sigma_mid = 0.1;
        (gamma_u, gamma_l, 2.0 * tau * tau * std::f64::consts::LN_2 / sigma_mid, 50)
    }

    /// Table 2, simulation: f₁ 183, f₂ 152, η₁ 9.4, η₂ 38.5.
    pub fn paper_simulation() -> Self {
        let (gamma_u, gamma_l, xi, n_a) = Self::blend();
        Self { f1: 183.0, f2: 152.0, eta1: 9.4, eta2: ETA2_FAST, gamma_u, gamma_l, xi, n_a, imu_height: 0.0, imu_x: 0.0, min_speed: MIN_SPEED }
    }

    /// Table 2, experiment: f₁ 218, f₂ 165, η₁ 10.6, η₂ 52.
    pub fn paper_experiment() -> Self {
        let (gamma_u, gamma_l, xi, n_a) = Self::blend();
        Self { f1: 218.0, f2: 165.0, eta1: 10.6, eta2: 52.0, gamma_u, gamma_l, xi, n_a, imu_height: 0.0, imu_x: 0.0, min_speed: MIN_SPEED }
    }

    pub fn validate(&self) -> Result<()> {
        let t = self;
        // gains above 1e5 1/s (a 10 µs time constant) are no filter an IMU can feed
        let gain = |v: f64| v > 0.0 && v <= 1e5;
        check_param("f1", t.f1, gain(t.f1), "must be in (0, 1e5] 1/s")?;
        check_param("f2", t.f2, gain(t.f2), "must be in (0, 1e5] 1/s")?;
        check_param("eta1", t.eta1, gain(t.eta1), "must be in (0, 1e5] 1/s")?;
        check_param("eta2", t.eta2, gain(t.eta2), "must be in (0, 1e5] 1/s")?;
        check_param("gamma_l", t.gamma_l, (0.0..1.0).contains(&t.gamma_l), "must be in [0, 1)")?;
        check_param(
            "gamma_u",
            t.gamma_u,
            t.gamma_u > t.gamma_l && t.gamma_u <= 1.0,
            "must be in (gamma_l, 1]",
        )?;
        check_param("xi", t.xi, t.xi >= 0.0, "must be >= 0")?;
        check_param("n_a", t.n_a as f64, (2..=100_000).contains(&t.n_a), "must be in 2..=100000")?;
        check_param("imu_height", t.imu_height, (-3.0..=3.0).contains(&t.imu_height), "must be in [-3, 3] m")?;
        check_param("imu_x", t.imu_x, (-5.0..=5.0).contains(&t.imu_x), "must be in [-5, 5] m")?;
        check_param("min_speed", t.min_speed, (0.0..=30.0).contains(&t.min_speed), "must be in [0, 30] m/s")?;
        Ok(())
    }
}

/// One sample of the estimator's inputs (SI). `#[repr(C)]`: the C API passes it as it is
/// (`RollmpcEstimatorInput`). `Default` is all zeros (level road, steady speed).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimatorInput {
    /// Time since the previous sample [s].
    pub dt: f64,
    /// Measured roll rate φ̇_m [rad/s].
    pub roll_rate: f64,
    /// Accelerometer lateral acceleration, including g·sin(φ + φ_r) [m/s²].
    pub a_y: f64,
    /// Yaw rate r [rad/s].
    pub yaw_rate: f64,
    /// Longitudinal velocity u [m/s].
    pub u: f64,
    /// Lateral velocity v [m/s].
    pub v: f64,
    /// du/dt [m/s²].
    pub u_dot: f64,
    /// dv/dt [m/s²].
    pub v_dot: f64,
    /// Road bank angle φ_r [rad] (0 unless known).
    pub road_bank: f64,
}

/// The discrete linear part for one dt: x⁺ = Φ·x + Γ₀·w_prev + Γ₁·(w_now − w_prev).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorTransition {
    pub phi: Matrix3<f64>,
    pub gamma0: Matrix3x2<f64>,
    pub gamma1: Matrix3x2<f64>,
}

/// Continuous matrices F, G of the linear part (see the module doc).
pub fn estimator_matrices(t: &EstimatorTuning) -> (Matrix3<f64>, Matrix3x2<f64>) {
    let f = Matrix3::new(
        -t.f1, 0.0, 0.0, //
        t.eta2, 0.0, -t.eta2, //
        t.eta1, t.f2, -(t.f1 + t.eta1),
    );
    let g = Matrix3x2::new(t.f2, 0.0, 0.0, 1.0, 0.0, 0.0);
    (f, g)
}

/// Exact first-order-hold discretisation: the blocks of exp([[F·dt, G·dt, 0], [0, 0, I], [0, 0, 0]]).
/// For validated gains (≤ 1e5 1/s) and dt in (0, 1] s, as `update` ensures.
pub fn estimator_transition(t: &EstimatorTuning, dt: f64) -> EstimatorTransition {
    let (f, g) = estimator_matrices(t);
    let mut m = SMatrix::<f64, 7, 7>::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&(f * dt));
    m.fixed_view_mut::<3, 2>(0, 3).copy_from(&(g * dt));
    m.fixed_view_mut::<2, 2>(3, 5).fill_with_identity();
    let e = m.exp();
    let gamma0: Matrix3x2<f64> = e.fixed_view::<3, 2>(0, 3).into_owned();
    let gamma1: Matrix3x2<f64> = e.fixed_view::<3, 2>(0, 5).into_owned();
    EstimatorTransition {
        phi: e.fixed_view::<3, 3>(0, 0).into_owned(),
        gamma0,
        gamma1,
    }
}

/// The roll-angle estimator. Allocates its variance window once; `update` allocates nothing.
#[derive(Debug, Clone)]
pub struct RollEstimator {
    tune: EstimatorTuning,
    /// m_s·h_R / k_φ: eq. 3 with the roll-corrected a_y eliminated (see `update`).
    k_s2: f64,
    /// b_φ / k_φ [s] and (I_xx + m_s·h_R²) / k_φ [s²]: the roll model's rate and inertia terms.
    k_b: f64,
    k_i: f64,
    window: Vec<f64>,
    /// The v̇ inputs over the same window.
    window_vd: Vec<f64>,
    head: usize,
    count: usize,
    /// Filter states [φ̄_s, φ̂, φ̄̂]; None before the first sample.
    x: Option<Vector3<f64>>,
    w_prev: Vector2<f64>,
    cached: Option<(f64, EstimatorTransition)>,
    /// Diagnostics of the last update.
    pub phi_s1: f64,
    pub phi_s2: f64,
    pub phi_s: f64,
    pub gamma2: f64,
    /// |argument of asin| in eq. 1 exceeded 1 on the last update and was clipped.
    pub clipped: bool,
    /// How many updates were clipped since the last reset.
    pub clip_count: u64,
    pub n_updates: u64,
    /// Signals replaced on the last `update_tolerant` (bits `DEGRADED_*`; 0: healthy).
    pub degraded: u8,
    /// Time the estimate has been degraded without a break [s].
    pub degraded_time: f64,
    /// The gate's low-passed φ̄_s − φ̄̂ [rad] and the observer gain η₂ it gave last [1/s].
    pub gate: f64,
    pub eta2_now: f64,
    /// The last roll rate, how many samples it has repeated and the a_y when it began.
    stuck: (f64, u32, f64),
    /// The lateral-velocity observer's v̂ [m/s] (see `K_V`); None before the first sample.
    v_hat: Option<f64>,
    /// Previous (roll rate, yaw rate) and their filtered derivatives (φ̈, ṙ) for the lever arms.
    prev_rates: Option<(f64, f64)>,
    pub rate_derivatives: (f64, f64),
    /// The lateral acceleration eq. 1 and eq. 3 used last, lever arms removed [m/s²].
    pub a_y_compensated: f64,
}

pub const DEGRADED_DT: u8 = 1;
pub const DEGRADED_GPS: u8 = 2;
pub const DEGRADED_YAW_RATE: u8 = 4;
pub const DEGRADED_A_Y: u8 = 8;
pub const DEGRADED_ROLL_RATE: u8 = 16;
/// Forward speed below `min_speed`: eq. 3 alone.
pub const DEGRADED_LOW_SPEED: u8 = 32;

/// Names of the `degraded` bits, for status strings.
pub fn degraded_names(flags: u8) -> impl Iterator<Item = &'static str> {
    [
        (DEGRADED_DT, "dt"),
        (DEGRADED_GPS, "gps"),
        (DEGRADED_YAW_RATE, "yaw_rate"),
        (DEGRADED_A_Y, "a_y"),
        (DEGRADED_ROLL_RATE, "roll_rate"),
        (DEGRADED_LOW_SPEED, "low_speed"),
    ]
        .into_iter()
        .filter(move |(b, _)| flags & b != 0)
        .map(|(_, n)| n)
}

impl RollEstimator {
    pub fn new(veh: &VehicleParams, tune: EstimatorTuning) -> Result<Self> {
        veh.validate()?;
        tune.validate()?;
        Ok(Self {
            tune,
            k_s2: veh.m_s * veh.h_r() / veh.k_phi,
            k_b: veh.b_phi / veh.k_phi,
            k_i: (veh.i_xx + veh.m_s * veh.h_r() * veh.h_r()) / veh.k_phi,
            window: vec![0.0; tune.n_a],
            window_vd: vec![0.0; tune.n_a],
            head: 0,
            count: 0,
            x: None,
            w_prev: Vector2::zeros(),
            cached: None,
            phi_s1: 0.0,
            phi_s2: 0.0,
            phi_s: 0.0,
            gamma2: tune.gamma_l,
            clipped: false,
            clip_count: 0,
            n_updates: 0,
            degraded: 0,
            degraded_time: 0.0,
            gate: 0.0,
            eta2_now: tune.eta2,
            stuck: (f64::NAN, 0, 0.0),
            v_hat: None,
            prev_rates: None,
            rate_derivatives: (0.0, 0.0),
            a_y_compensated: 0.0,
        })
    }

    pub fn tuning(&self) -> &EstimatorTuning {
        &self.tune
    }

    /// Back to the state before the first sample.
    pub fn reset(&mut self) {
        self.head = 0;
        self.count = 0;
        self.x = None;
        self.w_prev = Vector2::zeros();
        self.phi_s1 = 0.0;
        self.phi_s2 = 0.0;
        self.phi_s = 0.0;
        self.gamma2 = self.tune.gamma_l;
        self.clipped = false;
        self.clip_count = 0;
        self.n_updates = 0;
        self.degraded = 0;
        self.degraded_time = 0.0;
        self.gate = 0.0;
        self.eta2_now = self.tune.eta2;
        self.stuck = (f64::NAN, 0, 0.0);
        self.v_hat = None;
        self.prev_rates = None;
        self.rate_derivatives = (0.0, 0.0);
        self.a_y_compensated = 0.0;
    }

    /// Filter states [φ̄_s, φ̂, φ̄̂] [rad] (zeros before the first sample).
    pub fn states(&self) -> [f64; 3] {
        self.x.map(|x| [x[0], x[1], x[2]]).unwrap_or([0.0; 3])
    }

    /// The current roll estimate φ̂ [rad].
    pub fn roll(&self) -> f64 {
        self.states()[1]
    }

    /// The lateral velocity v̂ [m/s] of the observer `K_V` describes: the GPS/INS velocity with
    /// the IMU's acceleration bridging its samples and its latency (0 before the first sample).
    pub fn v_hat(&self) -> f64 {
        self.v_hat.unwrap_or(0.0)
    }

    /// v̂ over dt: the IMU's v̇ and the pull of the measured v. Uses the roll estimate of the
    /// previous sample. Without the GPS/INS (`gps` false: no u for r·u either) v̂ is held.
    fn advance_v(&mut self, dt: f64, a_y: f64, yaw_rate: f64, u: f64, v: f64, gps: bool) {
        if !gps {
            return;
        }
        let next = match self.v_hat {
            None => v,
            Some(vh) => vh + dt * (a_y - yaw_rate * u - G * self.roll().sin() + K_V * (v - vh)),
        };
        self.v_hat = Some(if next.is_finite() && next.abs() <= 100.0 { next } else { v });
    }

    /// σ of eq. 4: the variance of |a_y| over the window (population variance of what it
    /// holds), plus that of the v̇ input. Eq. 1 is only as good as v̇, which a GPS gives late and
    /// differentiated: when v̇ moves (a controller modulating the torques in a held turn moves
    /// it while |a_y| stays put), eq. 3 takes the weight too. With exact v̇ the second term only
    /// adds where |a_y| moves anyway.
    fn window_variance(&self) -> f64 {
        let n = self.count.min(self.window.len());
        if n < 2 {
            return 0.0;
        }
        let var = |s: &[f64]| {
            let mean = s.iter().sum::<f64>() / n as f64;
            s.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64
        };
        var(&self.window[..n]) + var(&self.window_vd[..n])
    }

    /// Γ₂ = Γ_u − (Γ_u − Γ_l)·exp(−ξ·σ/(2τ²)), τ = 1/(√(2π)·(Γ_u − Γ_l)) (after eq. 4).
    pub fn blend_weight(&self, sigma: f64) -> f64 {
        let t = &self.tune;
        let span = t.gamma_u - t.gamma_l;
        let tau = 1.0 / ((2.0 * std::f64::consts::PI).sqrt() * span);
        t.gamma_u - span * (-t.xi * sigma / (2.0 * tau * tau)).exp()
    }

    /// One sample for the control loop: never fails. Invalid signals (non-finite or outside the
    /// admissible ranges) are replaced, each in the way that keeps the estimate meaningful, and
    /// flagged in `degraded` (bits `DEGRADED_*`): without GPS velocities or yaw rate the blend
    /// uses eq. 3 alone (Γ₂ = 1); without a_y the stationary value is held; without roll rate the
    /// observer integrates zero; a bad dt is replaced by the last good one. `degraded_time`
    /// counts how long the estimate has been degraded without a break [s].
    pub fn update_tolerant(&mut self, inp: &EstimatorInput) -> f64 {
        let ok = |v: f64, lim: f64| v.is_finite() && v.abs() <= lim;
        let mut flags = 0u8;
        let mut x = *inp;
        if !(inp.dt.is_finite() && inp.dt > 0.0 && inp.dt <= 1.0) {
            flags |= DEGRADED_DT;
            x.dt = self.cached.map(|(d, _)| d).unwrap_or(0.01);
        }
        if !(ok(inp.u, 100.0) && ok(inp.v, 100.0) && ok(inp.u_dot, 200.0) && ok(inp.v_dot, 200.0)) {
            flags |= DEGRADED_GPS;
            (x.u, x.v, x.u_dot, x.v_dot) = (0.0, 0.0, 0.0, 0.0);
        }
        if !ok(inp.yaw_rate, 10.0) {
            flags |= DEGRADED_YAW_RATE;
            x.yaw_rate = 0.0;
        }
        if !ok(inp.a_y, 200.0) {
            flags |= DEGRADED_A_Y;
            x.a_y = 0.0;
        }
        if !ok(inp.roll_rate, 20.0) || self.gyro_stuck(inp.roll_rate, x.a_y) {
            flags |= DEGRADED_ROLL_RATE;
            x.roll_rate = 0.0;
        }
        if !ok(inp.road_bank, 1.0) {
            x.road_bank = 0.0;
        }
        // a lost GPS already means eq. 3 alone; its replaced u = 0 says nothing about the speed
        if flags & DEGRADED_GPS == 0 && x.u < self.tune.min_speed {
            flags |= DEGRADED_LOW_SPEED;
        }
        let gamma = if flags & (DEGRADED_GPS | DEGRADED_YAW_RATE | DEGRADED_LOW_SPEED) != 0 { Some(1.0) } else { None };
        let hold = flags & DEGRADED_A_Y != 0;
        let phi = self.advance(&x, gamma, hold, flags & DEGRADED_ROLL_RATE != 0, flags & DEGRADED_GPS == 0);
        self.degraded = flags;
        self.degraded_time = if flags != 0 { self.degraded_time + x.dt } else { 0.0 };
        phi
    }

    /// Counts the samples the roll rate has repeated bit for bit (see `STUCK_SAMPLES`); true while
    /// it is stuck with the lateral acceleration moving.
    fn gyro_stuck(&mut self, roll_rate: f64, a_y: f64) -> bool {
        let (last, n, a0) = self.stuck;
        self.stuck = if roll_rate.to_bits() == last.to_bits() { (last, n.saturating_add(1), a0) } else { (roll_rate, 0, a_y) };
        let (_, n, a0) = self.stuck;
        n >= STUCK_SAMPLES && (a_y - a0).abs() > STUCK_A_Y
    }

    /// One sample; returns φ̂ [rad]. Non-finite inputs or dt ≤ 0 are an error and leave the
    /// estimator exactly as it was.
    pub fn update(&mut self, inp: &EstimatorInput) -> Result<f64> {
        let dt = finite_input("dt", inp.dt)?;
        if dt <= 0.0 || dt > 1.0 {
            return Err(RollError::InvalidInput { field: "dt", value: dt, reason: "must be in (0, 1] s" });
        }
        // admissible ranges, far beyond any vehicle: a value past them is a broken signal
        input_in("roll_rate", inp.roll_rate, -20.0, 20.0)?;
        input_in("a_y", inp.a_y, -200.0, 200.0)?;
        input_in("yaw_rate", inp.yaw_rate, -10.0, 10.0)?;
        input_in("u", inp.u, -100.0, 100.0)?;
        input_in("v", inp.v, -100.0, 100.0)?;
        input_in("u_dot", inp.u_dot, -200.0, 200.0)?;
        input_in("v_dot", inp.v_dot, -200.0, 200.0)?;
        input_in("road_bank", inp.road_bank, -1.0, 1.0)?;
        let slow = inp.u < self.tune.min_speed;
        self.degraded = if slow { DEGRADED_LOW_SPEED } else { 0 };
        self.degraded_time = if slow { self.degraded_time + dt } else { 0.0 };
        Ok(self.advance(inp, if slow { Some(1.0) } else { None }, false, false, true))
    }

    /// The estimator proper on checked inputs; `gamma2` overrides the blend weight, `hold_phi_s`
    /// keeps the last stationary value (and leaves the variance window alone); `no_gyro`: the
    /// roll rate was replaced by zero, so the observer follows φ_s with the fast gain; `gps`: u, v
    /// are usable (the lateral-velocity observer's input).
    fn advance(&mut self, inp: &EstimatorInput, gamma2: Option<f64>, hold_phi_s: bool, no_gyro: bool, gps: bool) -> f64 {
        let dt = inp.dt;
        // lever arms: the accelerometer reads a_y + x·ṙ − h·φ̈ (sensors at a mounting point)
        if let Some((p0, r0)) = self.prev_rates {
            // x' = x + dt/(τ + dt)·(Δ/dt − x), written without dividing by dt (any dt > 0)
            let den = LEVER_ARM_TAU + dt;
            let (pd, rd) = self.rate_derivatives;
            let next = (pd + (inp.roll_rate - p0 - pd * dt) / den, rd + (inp.yaw_rate - r0 - rd * dt) / den);
            self.rate_derivatives = if next.0.is_finite() && next.1.is_finite() { next } else { (0.0, 0.0) };
        }
        self.prev_rates = Some((inp.roll_rate, inp.yaw_rate));
        let a_y = inp.a_y + self.tune.imu_height * self.rate_derivatives.0 - self.tune.imu_x * self.rate_derivatives.1;
        self.a_y_compensated = a_y;
        // a replaced a_y (hold_phi_s) would integrate as 0: v̂ is held then, as without the GPS
        self.advance_v(dt, a_y, inp.yaw_rate, inp.u, inp.v, gps && !hold_phi_s);
        if hold_phi_s && self.x.is_some() {
            return self.filter(dt, self.phi_s, inp.roll_rate, no_gyro);
        }

        // Eq. 1: a_y = v̇ + r·u + g·sin(φ + φ_r).
        let arg = (a_y - inp.v_dot - inp.yaw_rate * inp.u) / G;
        self.clipped = arg.abs() > 1.0;
        if self.clipped {
            self.clip_count += 1;
        }
        self.phi_s1 = arg.clamp(-1.0, 1.0).asin() - inp.road_bank;
        // Eq. 3 holds for the roll-corrected lateral acceleration a_y − g·sin φ (eq. 2 carries
        // gravity in its m_s·g·h_R·φ term). Eliminating it with sin φ ≈ φ gives the stationary
        // roll straight from the accelerometer, with no v̇ noise and no feedback of φ̂:
        // m_s·h_R·(a_y − g·φ)/(k_φ − m_s·g·h_R) = φ  ⇔  φ = m_s·h_R·a_y/k_φ.
        // The roll model's own damping and inertia terms, from the measured roll rate and its
        // filtered derivative, make eq. 3 hold in transients too (the quasi-static value misses
        // this lightly damped mode's overshoot): k_φ·φ = m_s·h_R·a_y − b_φ·φ̇ − I·φ̈.
        self.phi_s2 = self.k_s2 * (a_y - G * inp.road_bank.sin())
            - self.k_b * inp.roll_rate
            - self.k_i * self.rate_derivatives.0;

        let n = self.window.len();
        self.window[self.head] = a_y.abs();
        self.window_vd[self.head] = inp.v_dot;
        self.head = (self.head + 1) % n;
        self.count = (self.count + 1).min(n);
        self.gamma2 = gamma2.unwrap_or_else(|| self.blend_weight(self.window_variance()));
        self.phi_s = (1.0 - self.gamma2) * self.phi_s1 + self.gamma2 * self.phi_s2;
        self.filter(dt, self.phi_s, inp.roll_rate, no_gyro)
    }

    /// The observer gain for this sample: the tuning's η₂, raised toward `ETA2_FAST` by the
    /// gate (see `GATE_TAU`) or fully without a gyro. Updates the gate's low-pass from the states.
    fn gated_eta2(&mut self, x: &Vector3<f64>, dt: f64, no_gyro: bool) -> f64 {
        let eta = self.tune.eta2;
        let fast = eta.max(ETA2_FAST);
        // the low-pass written without dividing by dt (any dt > 0), as the lever arms' derivative
        let d = x[0] - x[2];
        self.gate += (d - self.gate) * dt / (GATE_TAU + dt);
        if !self.gate.is_finite() {
            self.gate = 0.0;
        }
        // φ̄̂ beyond φ̄_s on its side: more roll than the model explains
        let (lo, hi) = if self.gate * x[0] < 0.0 { (GATE_EXCESS_LO, GATE_EXCESS_HI) } else { (GATE_LO, GATE_HI) };
        let share = if no_gyro { 1.0 } else { ((self.gate.abs() - lo) / (hi - lo)).clamp(0.0, 1.0) };
        eta + (fast - eta) * share
    }

    /// Advances the linear part (module doc) by dt with inputs φ_s and φ̇_m; returns φ̂.
    fn filter(&mut self, dt: f64, phi_s: f64, roll_rate: f64, no_gyro: bool) -> f64 {
        let w = Vector2::new(phi_s, roll_rate);
        let x = match self.x {
            // First sample: start at the stationary solution of the current inputs.
            None => {
                let r = self.tune.f2 / self.tune.f1;
                Vector3::new(r * self.phi_s, self.phi_s, r * self.phi_s)
            }
            Some(x) => {
                let eta2 = self.gated_eta2(&x, dt, no_gyro);
                self.eta2_now = eta2;
                let fresh;
                let tr = if eta2 == self.tune.eta2 {
                    if self.cached.map(|(d, _)| d != dt).unwrap_or(true) {
                        self.cached = Some((dt, estimator_transition(&self.tune, dt)));
                    }
                    &self.cached.as_ref().expect("set above").1
                } else {
                    // the gate is open: this sample's gain, discretised for this sample only
                    fresh = estimator_transition(&EstimatorTuning { eta2, ..self.tune }, dt);
                    &fresh
                };
                tr.phi * x + tr.gamma0 * self.w_prev + tr.gamma1 * (w - self.w_prev)
            }
        };
        self.x = Some(x);
        self.w_prev = w;
        self.n_updates += 1;
        x[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(dt: f64, a_y: f64) -> EstimatorInput {
        EstimatorInput { dt, roll_rate: 0.0, a_y, yaw_rate: 0.0, u: 20.0, v: 0.0, u_dot: 0.0, v_dot: 0.0, road_bank: 0.0 }
    }

    #[test]
    fn converges_to_the_stationary_value() {
        let veh = VehicleParams::paper_equinox();
        let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
        est.update(&input(0.01, 0.0)).unwrap();
        let mut phi = 0.0;
        for _ in 0..500 {
            phi = est.update(&input(0.01, 4.0)).unwrap();
        }
        assert!((phi - est.phi_s).abs() < 1e-9, "{phi} vs {}", est.phi_s);
    }

    #[test]
    fn bad_input_leaves_state_unchanged() {
        let veh = VehicleParams::paper_equinox();
        let mut est = RollEstimator::new(&veh, EstimatorTuning::paper_simulation()).unwrap();
        est.update(&input(0.01, 2.0)).unwrap();
        let before = (est.states(), est.n_updates, est.window.clone(), est.head);
        assert!(est.update(&input(0.0, 2.0)).is_err());
        assert!(est.update(&input(0.01, f64::NAN)).is_err());
        assert_eq!(before, (est.states(), est.n_updates, est.window.clone(), est.head));
    }

    #[test]
    fn v_hat_bridges_a_late_slow_velocity() {
        // v swings by 0.5 m/s over 1 s (a lane change's sideslip build-up, v̇ up to 1.6 m/s²) at
        // u = 20 m/s, r = 0, the body rolling as eq. 3 says: the accelerometer reads v̇ + g·sin φ
        // with the roll rate to match; the GPS/INS gives v (and v̇) at 10 Hz, 0.1 s late. v̂'s
        // worst error is under half the late GPS's (0.070 against 0.147 m/s: the pull toward the
        // late velocity still passes K_V·L of its lag).
        // the estimator as `for_sensors` tunes it for such a GNSS: eq. 3 weighted, a slow η₂
        let veh = VehicleParams::paper_equinox();
        let tune = EstimatorTuning { gamma_l: 0.98, gamma_u: 1.0, eta2: 2.5, ..EstimatorTuning::paper_simulation() };
        let mut est = RollEstimator::new(&veh, tune).unwrap();
        let gain = veh.m_s * veh.h_r() / (veh.k_phi - veh.m_s * G * veh.h_r());
        let v_of = |t: f64| 0.25 * (1.0 - (std::f64::consts::PI * (t - 1.0).clamp(0.0, 1.0)).cos());
        let vdot_of = |t: f64| if (1.0..2.0).contains(&t) { 0.25 * std::f64::consts::PI * (std::f64::consts::PI * (t - 1.0)).sin() } else { 0.0 };
        let (mut worst_gps, mut worst_hat) = (0.0f64, 0.0f64);
        for k in 0..400 {
            let t = k as f64 * 0.01;
            let phi = gain * vdot_of(t);
            let roll_rate = (gain * vdot_of(t + 0.005) - gain * vdot_of(t - 0.005)) / 0.01;
            let late = ((t - 0.1).max(0.0) * 10.0).floor() / 10.0;
            let v_gps = v_of(late);
            let inp = EstimatorInput { v: v_gps, v_dot: vdot_of(late), roll_rate, a_y: vdot_of(t) + G * phi.sin(), ..input(0.01, 0.0) };
            est.update(&inp).unwrap();
            worst_gps = worst_gps.max((v_gps - v_of(t)).abs());
            worst_hat = worst_hat.max((est.v_hat() - v_of(t)).abs());
        }
        assert!(worst_hat < 0.5 * worst_gps, "v_hat {worst_hat} against the GPS's {worst_gps}");
    }

    #[test]
    fn transition_is_stable_for_all_rates() {
        for t in [EstimatorTuning::paper_simulation(), EstimatorTuning::paper_experiment()] {
            for dt in [5e-4, 1e-3, 5e-3, 0.02, 0.05] {
                let tr = estimator_transition(&t, dt);
                let rho = tr.phi.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max);
                assert!(rho < 1.0, "spectral radius {rho} at dt {dt}");
            }
        }
    }
}
