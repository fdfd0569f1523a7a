//! The roll-over MPC step (paper §3, Fig. 3): model at the current operating point,
//! condensed QP, clarabel solve, torque adjustment of eq. 24.

use std::time::Instant;

mod model;
pub use model::{condensed_qp, friction_caps, model_state, model_tyres, preview_steer_rate, ri_output_row, step_model, MAX_STEER_RATE, MIN_FRICTION_CAP};
use model::{preview_decay, preview_rate};

use crate::condense::CondensedQp;
use crate::error::{input_in, Result, RollError};
use crate::model::{slip_limits, torque_yaw_arms, NU};
pub use crate::model::{couple_lateral_roll, lateral_roll_coupling};
use crate::friction::{lateral_accel_from_sensor, FrictionEstimator};
use crate::params::{MpcTuning, SolverKind, VehicleParams};
use crate::qp::{QpFailure, QpStatus, Solvers};
// the QP the solvers are built from lives with the QP (no cycle between mpc and qp)
pub use crate::condense::pattern_qp;

/// Measured/estimated quantities of one controller sample (SI; steer is the front road-wheel
/// angle; torques per wheel fl, fr, rl, rr).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcInput {
    pub u: f64,
    pub v: f64,
    pub yaw_rate: f64,
    pub roll: f64,
    pub roll_rate: f64,
    pub steer: f64,
    pub driver_torque: [f64; 4],
    /// Hydraulic brake torque per wheel, ≤ 0 (shifts the torque bounds, eq. 21).
    pub brake_torque: [f64; 4],
    /// The accelerometer's lateral acceleration as measured (with g·sin φ, as the estimator
    /// takes it) [m/s²]. When given, the brush tyre's friction is estimated online from it
    /// (`crate::friction`); None keeps the tuning's μ, and so does a non-finite value or one
    /// beyond ±`MAX_ACCEL` (that sample is skipped; the step does not fail for it).
    pub lateral_accel: Option<f64>,
    /// The accelerometer's longitudinal acceleration as measured [m/s²]. The
    /// `RiConstraint::AxleMeasured` rows take the longitudinal load transfer from it; None, a
    /// non-finite value or one beyond ±`MAX_ACCEL`: the static axle loads (that sample only;
    /// the step does not fail for it). The other constraints do not use it.
    pub longitudinal_accel: Option<f64>,
}

/// What the step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MpcStatus {
    /// Optimal moves applied.
    Solved,
    /// clarabel's reduced-accuracy solution: applied (clipped to the bounds), because an
    /// accurate-enough intervention beats none in a roll-over.
    AlmostSolved,
    /// The dense solver did not finish within its cap; clarabel solved the same step.
    SolvedByClarabel,
    /// Speed below `min_speed`: the model is not valid; zero adjustment.
    Inactive,
    /// Invalid inputs in `step_tolerant`: the last valid adjustment held for a bounded time.
    Degraded,
    /// Any other solver outcome: zero adjustment (driver torque only).
    Failed(QpFailure),
}

/// How many samples `step_tolerant` holds the last valid adjustment (100 ms at T_s = 20 ms).
pub const HOLD_STEPS: u32 = 5;

impl MpcStatus {
    /// A solution was applied.
    pub fn is_applied(&self) -> bool {
        matches!(self, MpcStatus::Solved | MpcStatus::AlmostSolved | MpcStatus::SolvedByClarabel)
    }

    pub fn as_str(&self) -> &'static str {
        match self {
            MpcStatus::Solved => "solved",
            MpcStatus::AlmostSolved => "almost_solved",
            MpcStatus::SolvedByClarabel => "solved_by_clarabel",
            MpcStatus::Inactive => "inactive",
            MpcStatus::Degraded => "degraded",
            MpcStatus::Failed(s) => s.as_str(),
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct MpcOutput {
    /// δT of eq. 24: applied torque minus driver torque [N·m].
    pub torque_adjustment: [f64; 4],
    /// Total wheel torque to apply [N·m].
    pub torque: [f64; 4],
    /// Slack ε of the first move [-].
    pub slack: f64,
    /// RI predicted over the horizon y_1..y_Np with the applied moves (with the driver's torque
    /// when no solution was applied; zeros when inactive).
    pub ri_predicted: Vec<f64>,
    pub status: MpcStatus,
    /// Iterations of the solvers tried, summed: an interior point's iterations; the active
    /// set's working-set changes after its start (the set a hot or guessed start solves
    /// first is not counted).
    pub iterations: u32,
    /// Wall time of the whole step: model, discretisation, condensing and solve [s].
    pub solve_time_s: f64,
}

pub struct RolloverMpc {
    veh: VehicleParams,
    tune: MpcTuning,
    qp: CondensedQp,
    solvers: Solvers,
    /// Steps the first-choice solver did not finish (a fallback solved them or none did).
    fallbacks: u64,
    /// The applied solution and its multipliers (SI), from whichever solver produced it.
    sol_x: Vec<f64>,
    /// The solver whose multipliers go with `sol_x` (read from it, not copied every step).
    sol_kind: SolverKind,
    prev: Option<[f64; NU]>,
    z_drv: Vec<f64>,
    alpha_lim: (f64, f64),
    x0: nalgebra::Vector6<f64>,
    /// The step's discrete model, rebuilt in place every step.
    model: crate::model::DiscreteModel,
    limits: ([f64; 4], [f64; 4]),
    held: [f64; 4],
    held_steps: u32,
    friction: FrictionEstimator,
    prev_steer: Option<f64>,
    /// `preview_decay` of the tuning.
    preview_decay: f64,
    /// The disturbance estimate d (`MpcTuning::disturbance_gain`) and the model's one-step
    /// prediction of the next state (without d), which the next measured state is compared with.
    dist: nalgebra::Vector6<f64>,
    next_pred: Option<nalgebra::Vector6<f64>>,
    out: MpcOutput,
}

/// Admissible input ranges (SI). Wider than any vehicle reaches; values beyond are errors.
pub const MAX_SPEED: f64 = 100.0; // m/s
pub const MAX_YAW_RATE: f64 = 10.0; // rad/s
pub const MAX_ROLL_RATE: f64 = 20.0; // rad/s
pub const MAX_TORQUE: f64 = 1e5; // N·m
pub const MAX_ACCEL: f64 = 100.0; // m/s²

/// An optional accelerometer sample the step can use: finite and within ±`MAX_ACCEL`, else
/// None (the sample is skipped; it never fails the step).
fn usable_accel(a: Option<f64>) -> Option<f64> {
    a.filter(|a| a.is_finite() && a.abs() <= MAX_ACCEL)
}

pub(crate) fn check_torques(field: &'static str, t: &[f64; 4]) -> Result<()> {
    for &x in t {
        input_in(field, x, -MAX_TORQUE, MAX_TORQUE)?;
    }
    Ok(())
}

impl RolloverMpc {
    pub fn new(veh: VehicleParams, tune: MpcTuning) -> Result<Self> {
        veh.validate()?;
        tune.validate()?;
        let qp = pattern_qp(&veh, &tune)?;
        let solvers = Solvers::new(&tune, &qp)?;
        let n = qp.n_vars();
        Ok(Self {
            veh,
            tune,
            qp,
            solvers,
            fallbacks: 0,
            sol_x: vec![0.0; n],
            sol_kind: tune.solver,
            prev: None,
            z_drv: vec![0.0; n],
            alpha_lim: slip_limits(&veh, tune.friction_limit),
            x0: nalgebra::Vector6::zeros(),
            model: crate::model::DiscreteModel::zeros(),
            limits: ([veh.t_min; 4], [veh.t_max; 4]),
            held: [0.0; 4],
            held_steps: 0,
            friction: FrictionEstimator::new(tune.mu),
            prev_steer: None,
            preview_decay: preview_decay(&tune),
            dist: nalgebra::Vector6::zeros(),
            next_pred: None,
            out: MpcOutput {
                torque_adjustment: [0.0; 4],
                torque: [0.0; 4],
                slack: 0.0,
                ri_predicted: vec![0.0; tune.n_p],
                status: MpcStatus::Inactive,
                iterations: 0,
                solve_time_s: 0.0,
            },
        })
    }

    pub fn vehicle(&self) -> &VehicleParams {
        &self.veh
    }

    pub fn tuning(&self) -> &MpcTuning {
        &self.tune
    }

    /// The QP of the last step (for logging and checks).
    pub fn qp(&self) -> &CondensedQp {
        &self.qp
    }

    /// Decision vector z (SI, clipped to the box) and multipliers of the last solve (formed on
    /// this call: a new vector; the order of `qp::QpSolver::duals`). Meaningful when the last
    /// status was solved or almost_solved.
    pub fn solution(&self) -> (&[f64], Vec<f64>) {
        (&self.sol_x, self.solvers.duals_of(self.sol_kind))
    }

    /// The model state x₀ = [r, v, α_f, α_r, φ̇, φ] of the last step, slip angles limited.
    pub fn last_state(&self) -> [f64; 6] {
        let x = &self.x0;
        [x[0], x[1], x[2], x[3], x[4], x[5]]
    }

    /// The brush tyre's peak friction (front, rear) the model uses now [-]: the tuning's μ until
    /// `lateral_accel` inputs have shown an axle beyond its linear range.
    pub fn friction_estimate(&self) -> (f64, f64) {
        self.friction.mu
    }

    /// What the last step returned (zeros and status `Inactive` before the first).
    pub fn last_output(&self) -> &MpcOutput {
        &self.out
    }

    /// Steps since construction on which the first-choice solver (`MpcTuning::solver`) did not
    /// finish and a fallback was asked (the dense interior point, then clarabel).
    pub fn fallback_count(&self) -> u64 {
        self.fallbacks
    }

    /// Forgets the previous move u_p, any held adjustment, the friction estimate, the
    /// disturbance estimate and the active set's working set.
    pub fn reset(&mut self) {
        self.solvers.active.forget();
        self.friction.reset();
        self.prev_steer = None;
        self.prev = None;
        self.held = [0.0; 4];
        self.held_steps = 0;
        self.dist = nalgebra::Vector6::zeros();
        self.next_pred = None;
    }

    /// Tells the controller the current motor limits per wheel [N·m] (e.g. a dead motor: 0, 0).
    pub fn set_motor_limits(&mut self, t_min: [f64; 4], t_max: [f64; 4]) -> Result<()> {
        for w in 0..4 {
            input_in("t_min", t_min[w], -MAX_TORQUE, MAX_TORQUE)?;
            input_in("t_max", t_max[w], -MAX_TORQUE, MAX_TORQUE)?;
            if t_min[w] > t_max[w] {
                return Err(RollError::InvalidInput { field: "t_min", value: t_min[w], reason: "must be <= t_max" });
            }
        }
        self.qp.motor_limits = Some((t_min, t_max));
        self.limits = (t_min, t_max);
        Ok(())
    }

    /// One controller sample that never fails, for the control loop. Invalid inputs (non-finite
    /// or outside the admissible ranges) give status `Degraded`: the last valid adjustment is held
    /// for at most `HOLD_STEPS` samples, then the adjustment is zero; a non-finite driver torque
    /// is replaced by zero. The applied torque is always finite and within the motor limits.
    pub fn step_tolerant(&mut self, inp: &MpcInput) -> &MpcOutput {
        match self.step(inp) {
            Ok(_) => {
                if self.out.status.is_applied() {
                    self.held = self.out.torque_adjustment;
                    self.held_steps = 0;
                }
            }
            Err(_) => {
                let t0 = Instant::now();
                let out = &mut self.out;
                self.held_steps = self.held_steps.saturating_add(1);
                let adj = if self.held_steps <= HOLD_STEPS { self.held } else { [0.0; 4] };
                for w in 0..4 {
                    let brk = if inp.brake_torque[w].is_finite() { inp.brake_torque[w].min(0.0) } else { 0.0 };
                    let lo = self.limits.0[w] + brk;
                    let hi = self.limits.1[w] + brk;
                    // the driver's request as the motors can deliver it: an absurd request (1e9 N·m)
                    // must not turn into an absurd adjustment
                    let drv = if inp.driver_torque[w].is_finite() { inp.driver_torque[w] } else { 0.0 };
                    let drv = drv.clamp(lo.min(hi), hi.max(lo));
                    let cmd = (drv + adj[w]).clamp(lo.min(hi), hi.max(lo));
                    out.torque[w] = cmd;
                    out.torque_adjustment[w] = cmd - drv;
                }
                out.slack = 0.0;
                out.iterations = 0;
                out.ri_predicted.fill(0.0);
                out.status = MpcStatus::Degraded;
                out.solve_time_s = t0.elapsed().as_secs_f64();
                self.prev = None;
                self.next_pred = None;
            }
        }
        &self.out
    }

    /// One controller sample. Errors only for non-finite inputs or a positive brake torque;
    /// every solver outcome is a status, with the driver's torque when nothing is applied.
    pub fn step(&mut self, inp: &MpcInput) -> Result<&MpcOutput> {
        let t0 = Instant::now();
        input_in("u", inp.u, -MAX_SPEED, MAX_SPEED)?;
        input_in("v", inp.v, -MAX_SPEED, MAX_SPEED)?;
        input_in("yaw_rate", inp.yaw_rate, -MAX_YAW_RATE, MAX_YAW_RATE)?;
        input_in("roll", inp.roll, -std::f64::consts::PI, std::f64::consts::PI)?;
        input_in("roll_rate", inp.roll_rate, -MAX_ROLL_RATE, MAX_ROLL_RATE)?;
        input_in("steer", inp.steer, -std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2)?;
        check_torques("driver_torque", &inp.driver_torque)?;
        check_torques("brake_torque", &inp.brake_torque)?;
        if let Some(&bad) = inp.brake_torque.iter().find(|&&x| x > 0.0) {
            return Err(RollError::InvalidInput {
                field: "brake_torque",
                value: bad,
                reason: "hydraulic brake torque must be <= 0",
            });
        }
        let drv = inp.driver_torque;
        let drv_move = [drv[0], drv[1], drv[2], drv[3], 0.0];
        let out = &mut self.out;
        out.torque = drv;
        out.torque_adjustment = [0.0; 4];
        out.slack = 0.0;
        out.iterations = 0;

        if inp.u < self.tune.min_speed {
            out.status = MpcStatus::Inactive;
            out.ri_predicted.fill(0.0);
            self.prev = Some(drv_move);
            self.next_pred = None;
            out.solve_time_s = t0.elapsed().as_secs_f64();
            return Ok(&self.out);
        }

        let x0 = model_state(&self.veh, &self.tune, self.alpha_lim, inp);
        self.x0 = x0;
        // an optional input for the friction estimate only: a broken sample is skipped, it never
        // fails the step
        let a_ok = usable_accel(inp.lateral_accel);
        if let (Some(a_sensor), true) = (a_ok, self.tune.estimate_friction) {
            // the torques that acted since the last sample: the last applied move
            let t = self.prev.unwrap_or(drv_move);
            let v = &self.veh;
            let m_z: f64 = torque_yaw_arms(v, inp.steer).iter().zip(&t).map(|(k, t)| k * t).sum();
            let a_y = lateral_accel_from_sensor(a_sensor, inp.roll);
            self.friction.update(v, self.tune.ts, inp.yaw_rate, a_y, inp.steer, m_z, x0[2], x0[3]);
        }
        let steer_rate = match self.prev_steer.replace(inp.steer) {
            Some(s0) => preview_rate(&self.tune, self.preview_decay, (inp.steer - s0) / self.tune.ts),
            None => 0.0,
        };
        let prev = self.prev.unwrap_or(drv_move);
        let applied: f64 = prev[..4].iter().sum();
        let a_x = usable_accel(inp.longitudinal_accel);
        // the brush_ax tyre's axle loads: the measured a_x, else the torques' (no drag, no grade)
        let a_tyre = a_x.unwrap_or(applied / (self.veh.m * self.veh.r_e));
        step_model(&self.veh, &self.tune, self.friction.mu, inp.u, inp.steer, &x0, steer_rate, a_tyre, &mut self.model)?;
        let beta = self.tune.disturbance_gain;
        if beta > 0.0 {
            // the mismatch of the last step's one-step prediction, averaged into the offset
            if let Some(pred) = self.next_pred {
                let w = x0 - pred;
                if w.iter().all(|v| v.is_finite()) {
                    self.dist = self.dist * (1.0 - beta) + w * beta;
                }
            }
            self.model.e += self.dist;
        }
        let model = &self.model;
        self.qp.friction_caps = friction_caps(&self.veh, &self.tune, self.friction.mu, model, &x0, applied);
        self.qp.longitudinal_accel = a_x.unwrap_or(0.0);
        self.qp.update(&self.veh, &self.tune, model, &x0, &drv, &prev, &inp.brake_torque);
        // the first choice, then the dense interior point, then clarabel
        let chain: &[SolverKind] = match self.tune.solver {
            SolverKind::ActiveSet => &[SolverKind::ActiveSet, SolverKind::Dense, SolverKind::Clarabel],
            SolverKind::Dense => &[SolverKind::Dense, SolverKind::Clarabel],
            SolverKind::Clarabel => &[SolverKind::Clarabel],
        };
        let mut status = QpStatus::Failed(QpFailure::Unsolved);
        let mut by_clarabel = false;
        for (rank, kind) in chain.iter().enumerate() {
            let solver = self.solvers.get(*kind);
            let (st, it) = solver.solve_qp(&self.qp);
            out.iterations += it;
            let last = rank + 1 == chain.len();
            let done = st == QpStatus::Solved || (last && st == QpStatus::AlmostSolved);
            if done || last {
                status = st;
                self.sol_x.copy_from_slice(solver.x());
                self.sol_kind = *kind;
                by_clarabel = rank > 0 && *kind == SolverKind::Clarabel;
                if rank > 0 {
                    self.fallbacks += 1;
                }
                break;
            }
        }
        let x = &mut self.sol_x;
        let usable = matches!(status, QpStatus::Solved | QpStatus::AlmostSolved)
            && x.iter().all(|v| v.is_finite());
        if usable {
            // Interior-point iterates sit a hair inside or outside the box: clip to it (x is
            // finite here, so max/min is clamp, without clamp's out-of-line call and its panic
            // on a box with lb > ub)
            for (j, xj) in x.iter_mut().enumerate() {
                *xj = xj.max(self.qp.lb[j]).min(self.qp.ub[j]);
            }
            out.status = if status == QpStatus::Solved && by_clarabel {
                MpcStatus::SolvedByClarabel
            } else if status == QpStatus::Solved {
                MpcStatus::Solved
            } else {
                MpcStatus::AlmostSolved
            };
            for w in 0..4 {
                out.torque[w] = x[w];
                out.torque_adjustment[w] = x[w] - drv[w];
            }
            out.slack = x[4];
            self.qp.predict_into(x, &mut out.ri_predicted);
            self.prev = Some([x[0], x[1], x[2], x[3], x[4]]);
        } else {
            // a "solved" answer with non-finite numbers is a numerical failure
            out.status = match status {
                QpStatus::Failed(f) => MpcStatus::Failed(f),
                QpStatus::Solved | QpStatus::AlmostSolved => MpcStatus::Failed(QpFailure::NumericalError),
            };
            for (j, z) in self.z_drv.iter_mut().enumerate() {
                *z = if j % NU < 4 { drv[j % NU] } else { 0.0 };
            }
            self.qp.predict_into(&self.z_drv, &mut out.ri_predicted);
            self.prev = Some(drv_move);
        }
        if beta > 0.0 {
            // the next state as this step's model (without the disturbance) predicts it with the
            // move applied
            let u = self.prev.unwrap_or(drv_move);
            let u = nalgebra::Vector5::new(u[0], u[1], u[2], u[3], u[4]);
            self.next_pred = Some(self.model.a * x0 + self.model.b * u + self.model.e - self.dist);
        }
        out.solve_time_s = t0.elapsed().as_secs_f64();
        Ok(&self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::initial_state;
    use crate::tyre::TyreModel;

    fn input(u: f64, r: f64, roll: f64, steer: f64) -> MpcInput {
        MpcInput {
            u,
            v: -0.3,
            yaw_rate: r,
            roll,
            roll_rate: 0.0,
            steer,
            driver_torque: [100.0; 4],
            brake_torque: [0.0; 4],
            lateral_accel: None,
            longitudinal_accel: None,
        }
    }

    #[test]
    fn hard_left_turn_is_opposed_and_prediction_is_a_rollout() {
        // eq. 16 as the output (λ = 1): the rollout below is of C·x + y0 as printed
        let veh = VehicleParams { ri_direct_share: 1.0, ..VehicleParams::paper_equinox() };
        // the brush tyre: the affine case of the rollout (the linear one has no offsets)
        let tune = MpcTuning { tyre_model: TyreModel::Brush, ..MpcTuning::paper_simulation() };
        let mut mpc = RolloverMpc::new(veh, tune).unwrap();
        let inp = input(22.0, 0.45, 0.12, 0.12);
        let out = mpc.step(&inp).unwrap().clone();
        assert_eq!(out.status, MpcStatus::Solved, "{out:?}");
        assert!(out.ri_predicted.iter().cloned().fold(f64::MIN, f64::max) > 0.0);
        // Yaw moment of the adjustment (B row 0) must oppose r > 0.
        let s = inp.steer;
        let b = [
            (2.0 * veh.l_f * s.sin() - veh.w_f * s.cos()) / (2.0 * veh.r_e),
            (2.0 * veh.l_f * s.sin() + veh.w_f * s.cos()) / (2.0 * veh.r_e),
            -veh.w_r / (2.0 * veh.r_e),
            veh.w_r / (2.0 * veh.r_e),
        ];
        let mz: f64 = (0..4).map(|w| b[w] * out.torque_adjustment[w]).sum();
        assert!(mz < -100.0, "yaw moment {mz} N·m should oppose the left turn");
        // Explicit rollout of the affine model (A_d, B_d, e_d, C, y₀) at the brush tyres' operating
        // point with the held moves reproduces the prediction; no clamp by default.
        let raw = initial_state(&veh, inp.u, inp.v, inp.yaw_rate, inp.roll, inp.roll_rate, inp.steer);
        assert_eq!(mpc.last_state(), [raw[0], raw[1], raw[2], raw[3], raw[4], raw[5]]);
        let tyres = model_tyres(&veh, &tune, (tune.mu, tune.mu), raw[2], raw[3], 0.0);
        assert!(tyres.d_f.abs() > 1.0, "the brush tyre is affine at this slip: {tyres:?}");
        let op = crate::model::OperatingPoint { u: inp.u, v: inp.v, yaw_rate: inp.yaw_rate, steer: inp.steer, steer_rate: 0.0 };
        let mut cm = crate::model::continuous_model_with(&veh, &op, &tyres).unwrap();
        if tune.roll_coupling {
            couple_lateral_roll(&veh, &mut cm);
        }
        let model = cm.discretise(tune.ts).unwrap();
        let mut x = raw;
        let z = mpc.sol_x.clone();
        for k in 0..tune.n_p {
            let blk = k.min(tune.n_c - 1);
            let u = nalgebra::Vector5::from_column_slice(&z[NU * blk..NU * blk + NU]);
            x = model.a * x + model.b * u + model.e;
            let y = (model.c * x)[0] + model.y0;
            assert!((y - out.ri_predicted[k]).abs() < 1e-12, "k={k}: {y} vs {}", out.ri_predicted[k]);
        }
    }

    #[test]
    fn slow_is_inactive_and_bad_input_is_an_error() {
        let mut mpc = RolloverMpc::new(VehicleParams::paper_equinox(), MpcTuning::paper_simulation()).unwrap();
        let out = mpc.step(&input(1.0, 0.4, 0.05, 0.1)).unwrap();
        assert_eq!(out.status.as_str(), "inactive");
        assert_eq!(out.torque_adjustment, [0.0; 4]);
        let mut bad = input(20.0, 0.1, 0.0, 0.0);
        bad.roll = f64::NAN;
        assert!(matches!(mpc.step(&bad), Err(RollError::InvalidInput { field: "roll", .. })));
        let mut bad = input(20.0, 0.1, 0.0, 0.0);
        bad.brake_torque[2] = 10.0;
        assert!(matches!(mpc.step(&bad), Err(RollError::InvalidInput { field: "brake_torque", .. })));
    }

    #[test]
    fn quiet_driving_leaves_the_driver_alone() {
        let mut mpc = RolloverMpc::new(VehicleParams::paper_equinox(), MpcTuning::paper_simulation()).unwrap();
        let mut inp = input(20.0, 0.05, 0.005, 0.01);
        inp.driver_torque = [0.0; 4];
        let out = mpc.step(&inp).unwrap();
        assert_eq!(out.status, MpcStatus::Solved);
        for d in out.torque_adjustment {
            assert!(d.abs() < 1.0, "adjustment {d} N·m with nothing to prevent");
        }
    }
}

#[cfg(test)]
mod fallback_tests {
    use super::*;

    /// A hard left turn beyond RI_max: constraints bind, the solvers have work to do.
    fn hard_turn() -> MpcInput {
        MpcInput {
            u: 22.0,
            v: -0.3,
            yaw_rate: 0.45,
            roll: 0.12,
            roll_rate: 0.0,
            steer: 0.12,
            driver_torque: [0.0; 4],
            brake_torque: [0.0; 4],
            lateral_accel: None,
            longitudinal_accel: None,
        }
    }

    #[test]
    fn a_dense_solver_that_runs_out_of_iterations_hands_the_step_to_clarabel() {
        let veh = VehicleParams::paper_equinox();
        let tune = MpcTuning { solver: SolverKind::Dense, ..MpcTuning::paper_simulation() };
        let inp = hard_turn();
        let mut reference = RolloverMpc::new(veh, tune).unwrap();
        let want = reference.step(&inp).unwrap().clone();
        assert_eq!(want.status, MpcStatus::Solved);
        let mut mpc = RolloverMpc::new(veh, tune).unwrap();
        mpc.solvers.dense = crate::qp::dense::DenseQp::new(&mpc.qp, 2);
        let out = mpc.step(&inp).unwrap();
        assert_eq!(out.status.as_str(), "solved_by_clarabel");
        for w in 0..4 {
            assert!((out.torque[w] - want.torque[w]).abs() < 0.5);
        }
    }

    #[test]
    fn the_active_set_falls_back_to_the_dense_solver_then_clarabel() {
        // eq. 16 as the output (λ = 1): on this turn its bound needs working-set changes
        let veh = VehicleParams { ri_direct_share: 1.0, ..VehicleParams::paper_equinox() };
        let tune = MpcTuning { solver: SolverKind::ActiveSet, ..MpcTuning::paper_simulation() };
        let inp = hard_turn();
        let mut reference = RolloverMpc::new(veh, tune).unwrap();
        let want = reference.step(&inp).unwrap().clone();
        assert_eq!(want.status, MpcStatus::Solved);
        assert_eq!(reference.fallback_count(), 0);
        // an active set that may take no dual step (this turn needs one after its guessed
        // start): the dense solver takes over
        assert!(want.iterations > 0, "the turn's solve needs no working-set change: it cannot show the fallback");
        let mut mpc = RolloverMpc::new(veh, tune).unwrap();
        mpc.solvers.active = crate::qp::active_set::ActiveSetQp::new(&mpc.qp, 0);
        let out = mpc.step(&inp).unwrap().clone();
        assert_eq!(out.status, MpcStatus::Solved);
        assert_eq!(mpc.fallback_count(), 1);
        for w in 0..4 {
            assert!((out.torque[w] - want.torque[w]).abs() < 0.5);
        }
        // and with the dense solver crippled too, clarabel
        mpc.solvers.dense = crate::qp::dense::DenseQp::new(&mpc.qp, 2);
        let out = mpc.step(&inp).unwrap();
        assert_eq!(out.status.as_str(), "solved_by_clarabel");
        assert_eq!(mpc.fallback_count(), 2);
    }
}

#[cfg(test)]
mod tolerant_tests {
    use super::*;
    use crate::tyre::TyreModel;

    #[test]
    fn a_broken_lateral_accel_is_skipped_not_an_error() {
        let veh = VehicleParams::paper_equinox();
        let tune = MpcTuning { estimate_friction: true, tyre_model: TyreModel::Brush, ..MpcTuning::paper_simulation() };
        let mut mpc = RolloverMpc::new(veh, tune).unwrap();
        let mut inp = MpcInput { u: 22.0, v: -0.3, yaw_rate: 0.45, roll: 0.12, roll_rate: 0.0, steer: 0.12, driver_torque: [0.0; 4], brake_torque: [0.0; 4], lateral_accel: Some(f64::NAN), longitudinal_accel: None };
        assert_eq!(mpc.step(&inp).unwrap().status, MpcStatus::Solved);
        inp.lateral_accel = Some(1e9);
        assert_eq!(mpc.step(&inp).unwrap().status, MpcStatus::Solved);
        assert_eq!(mpc.friction_estimate(), (tune.mu, tune.mu));
    }

    /// The measured a_x reaches the axle rows: braking (a_x < 0) unloads the rear, so the plan
    /// differs from the static split's; a broken sample is the static split, never an error.
    #[test]
    fn the_measured_longitudinal_accel_moves_the_axle_rows() {
        let veh = VehicleParams::paper_equinox();
        let tune = MpcTuning { ri_constraint: crate::params::RiConstraint::AxleMeasured, ..MpcTuning::paper_simulation() };
        let plan = |a_x: Option<f64>| {
            let mut mpc = RolloverMpc::new(veh, tune).unwrap();
            let inp = MpcInput { u: 22.0, v: -0.3, yaw_rate: 0.45, roll: 0.12, roll_rate: 0.0, steer: 0.12, driver_torque: [0.0; 4], brake_torque: [0.0; 4], lateral_accel: None, longitudinal_accel: a_x };
            let out = mpc.step(&inp).unwrap();
            assert_eq!(out.status, MpcStatus::Solved);
            out.torque
        };
        let still = plan(None);
        assert_eq!(plan(Some(0.0)), still);
        assert_eq!(plan(Some(f64::NAN)), still);
        assert_eq!(plan(Some(1e9)), still);
        let braking = plan(Some(-6.0));
        assert!(braking.iter().zip(&still).any(|(a, b)| (a - b).abs() > 1.0), "{braking:?} vs {still:?}");
    }

    /// The brush_ax tyre takes its axle loads from the measured a_x (or, without one, from the
    /// torques applied last step: none at the first step, the static loads); the brush tyre's
    /// plan does not move with a_x.
    #[test]
    fn the_brush_ax_tyre_follows_the_measured_longitudinal_accel() {
        let veh = VehicleParams::paper_equinox();
        let plan = |tyre_model: TyreModel, a_x: Option<f64>| {
            let tune = MpcTuning { tyre_model, ..MpcTuning::paper_simulation() };
            let mut mpc = RolloverMpc::new(veh, tune).unwrap();
            let inp = MpcInput { u: 22.0, v: -0.8, yaw_rate: 0.5, roll: 0.1, roll_rate: 0.1, steer: 0.12, driver_torque: [0.0; 4], brake_torque: [0.0; 4], lateral_accel: None, longitudinal_accel: a_x };
            let out = mpc.step(&inp).unwrap();
            assert_eq!(out.status, MpcStatus::Solved);
            (out.torque, out.ri_predicted[tune.n_p - 1])
        };
        let brush = plan(TyreModel::Brush, None);
        assert_eq!(plan(TyreModel::Brush, Some(-6.0)), brush);
        assert_eq!(plan(TyreModel::BrushAx, None), brush);
        assert_eq!(plan(TyreModel::BrushAx, Some(0.0)), brush);
        assert_eq!(plan(TyreModel::BrushAx, Some(f64::NAN)), brush);
        let braking = plan(TyreModel::BrushAx, Some(-6.0));
        assert!((braking.1 - brush.1).abs() > 1e-3, "{braking:?} vs {brush:?}");
    }

    /// The disturbance estimate's bookkeeping: after a step the model's one-step prediction of
    /// the next state is kept; the next step's measured state less it, times β, is the estimate
    /// (1e-12), and the step's model offset carries it; β = 0 keeps neither.
    #[test]
    fn the_disturbance_estimate_averages_the_one_step_mismatch() {
        let veh = VehicleParams::paper_equinox();
        let inp = MpcInput { u: 22.0, v: -0.3, yaw_rate: 0.3, roll: 0.05, roll_rate: 0.0, steer: 0.05, driver_torque: [0.0; 4], brake_torque: [0.0; 4], lateral_accel: None, longitudinal_accel: None };
        let off = MpcTuning::paper_simulation();
        let on = MpcTuning { disturbance_gain: 0.3, ..off };
        let mut plain = RolloverMpc::new(veh, off).unwrap();
        let mut mpc = RolloverMpc::new(veh, on).unwrap();
        plain.step(&inp).unwrap();
        mpc.step(&inp).unwrap();
        assert!(plain.next_pred.is_none() && mpc.dist == nalgebra::Vector6::zeros());
        let pred = mpc.next_pred.unwrap();
        // the car yaws and rolls faster than the model said
        let next = MpcInput { yaw_rate: pred[0] + 0.02, roll_rate: pred[4] + 0.05, v: pred[1], roll: pred[5], ..inp };
        plain.step(&next).unwrap();
        mpc.step(&next).unwrap();
        let want = (mpc.x0 - pred) * 0.3;
        assert!((mpc.dist - want).abs().max() < 1e-12, "{:?} vs {want:?}", mpc.dist);
        assert!((mpc.dist[0] - 0.006).abs() < 1e-12 && (mpc.dist[4] - 0.015).abs() < 1e-12);
        assert!((mpc.model.e - plain.model.e - mpc.dist).abs().max() < 1e-12);
        assert_eq!(plain.dist, nalgebra::Vector6::zeros());
        // a faster car than modelled: a higher predicted RI
        assert!(mpc.last_output().ri_predicted[off.n_p - 1] > plain.last_output().ri_predicted[off.n_p - 1]);
        mpc.reset();
        assert!(mpc.next_pred.is_none() && mpc.dist == nalgebra::Vector6::zeros());
    }

    #[test]
    fn motor_limits_bound_the_solution() {
        let veh = VehicleParams::paper_equinox();
        let motors_only = MpcTuning { actuators: crate::params::Actuators::InWheelAwd, ..MpcTuning::paper_simulation() };
        let mut mpc = RolloverMpc::new(veh, motors_only).unwrap();
        mpc.set_motor_limits([0.0, -1800.0, -1800.0, -1800.0], [0.0, 1800.0, 1800.0, 1800.0]).unwrap();
        let inp = MpcInput { u: 22.0, v: -0.3, yaw_rate: 0.45, roll: 0.12, roll_rate: 0.0, steer: 0.12, driver_torque: [0.0; 4], brake_torque: [0.0; 4], lateral_accel: None, longitudinal_accel: None };
        let out = mpc.step(&inp).unwrap();
        assert_eq!(out.status, MpcStatus::Solved);
        assert_eq!(out.torque[0], 0.0);
        assert!(mpc.set_motor_limits([1.0; 4], [0.0; 4]).is_err());
        // with the brakes (the default) a dead motor's wheel can still be braked, never driven
        let mut mpc = RolloverMpc::new(veh, MpcTuning::paper_simulation()).unwrap();
        mpc.set_motor_limits([0.0, -1800.0, -1800.0, -1800.0], [0.0, 1800.0, 1800.0, 1800.0]).unwrap();
        let out = mpc.step(&inp).unwrap();
        assert!(out.torque[0] <= 1e-6 && out.torque[0] >= -veh.brake_max - 1e-6, "{:?}", out.torque);
    }
}
