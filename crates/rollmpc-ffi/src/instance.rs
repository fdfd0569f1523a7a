//! One FMU instance: the state machine of FMI 2.0 co-simulation and the step semantics of
//! docs/integration.md, in plain Rust (the `fmi2*` functions only convert and guard).
//!
//! Each `do_step(t, h)` updates the estimator with dt = h from the inputs at t, then runs the MPC
//! at t = 0 and every `ts` (a sample is due when t ≥ k·ts − h/2) with the estimated roll; outputs
//! hold between MPC samples. Bad signals never fail a step: they take the control loop's tolerant
//! path (`update_tolerant`, `step_tolerant`) and the `status` output says `degraded`.

use rollcore::estimator::DEGRADED_LOW_SPEED;
use rollcore::{EstimatorInput, MpcInput, RollEstimator, RolloverMpc, Value};

use crate::capi::{ri_summary, status_code, ROLLMPC_STATUS_DEGRADED, ROLLMPC_STATUS_INACTIVE};
use crate::table::*;

/// FMI 2.0's states for co-simulation (spec. 4.2.4), those this FMU distinguishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    Instantiated,
    Initialization,
    StepComplete,
    Terminated,
}

pub struct Instance {
    pub state: State,
    /// Start values (from the resource file), restored by `reset`.
    start: Params,
    pub params: Params,
    inputs: [f64; 12],
    real_out: [f64; 14],
    int_out: [i32; 3],
    est: Option<RollEstimator>,
    mpc: Option<RolloverMpc>,
    /// Index of the next MPC sample: due when t ≥ next_sample·ts − h/2.
    next_sample: u64,
    /// The MPC status of the last sample (before an estimator degradation is folded in).
    mpc_status: i32,
}

impl Instance {
    pub fn new(start: Params) -> Self {
        Self {
            state: State::Instantiated,
            start,
            params: start,
            inputs: [0.0; 12],
            real_out: [0.0; 14],
            int_out: [ROLLMPC_STATUS_INACTIVE, 0, 0],
            est: None,
            mpc: None,
            next_sample: 0,
            mpc_status: ROLLMPC_STATUS_INACTIVE,
        }
    }

    /// fmi2Reset: back to the state after instantiation, start values restored.
    pub fn reset(&mut self) {
        *self = Self::new(self.start);
    }

    fn settable(&self, var: Var) -> Result<(), String> {
        match var {
            Var::Input(_) if self.state != State::Terminated => Ok(()),
            Var::RealParam(_) | Var::IntParam(_) | Var::BoolParam(_) | Var::StrParam(_)
                if matches!(self.state, State::Instantiated | State::Initialization) =>
            {
                Ok(())
            }
            Var::RealOutput(_) | Var::IntOutput(_) => Err("an output cannot be set".into()),
            Var::Input(_) => Err("inputs cannot be set after fmi2Terminate".into()),
            _ => Err("parameters are fixed after fmi2ExitInitializationMode".into()),
        }
    }

    fn var(vr: u32) -> Result<Var, String> {
        Var::from_vr(vr).ok_or_else(|| format!("unknown value reference {vr}"))
    }

    fn name(var: Var) -> &'static str {
        match var {
            Var::Input(i) => INPUTS[i].0,
            Var::RealOutput(i) => REAL_OUTPUTS[i].0,
            Var::IntOutput(i) => INT_OUTPUTS[i].0,
            Var::RealParam(i) => real_params()[i].name,
            Var::IntParam(i) => int_params()[i].name,
            Var::BoolParam(i) => bool_params()[i].name,
            Var::StrParam(i) => str_params()[i].name,
        }
    }

    fn wrong_type(var: Var, ty: &str) -> String {
        format!("value reference of {} is not a {ty} variable", Self::name(var))
    }

    pub fn get_real(&self, vr: u32) -> Result<f64, String> {
        match Self::var(vr)? {
            Var::Input(i) => Ok(self.inputs[i]),
            Var::RealOutput(i) => Ok(self.real_out[i]),
            Var::RealParam(i) => Ok(real_params()[i].real(&self.params)),
            v => Err(Self::wrong_type(v, "Real")),
        }
    }

    /// Inputs take any value (NaN included: the step's tolerant path handles it); a parameter
    /// must be finite (its range is checked at fmi2ExitInitializationMode, where a set of
    /// parameters is complete).
    pub fn set_real(&mut self, vr: u32, x: f64) -> Result<(), String> {
        let var = Self::var(vr)?;
        self.settable(var)?;
        match var {
            Var::Input(i) => self.inputs[i] = x,
            Var::RealParam(i) => {
                if !x.is_finite() {
                    return Err(format!("parameter {} = {x}: must be finite", real_params()[i].name));
                }
                real_params()[i].set(&mut self.params, Value::Real(x))?
            }
            v => return Err(Self::wrong_type(v, "Real")),
        }
        Ok(())
    }

    pub fn get_integer(&self, vr: u32) -> Result<i32, String> {
        match Self::var(vr)? {
            Var::IntOutput(i) => Ok(self.int_out[i]),
            Var::IntParam(i) => Ok(int_params()[i].int(&self.params) as i32),
            v => Err(Self::wrong_type(v, "Integer")),
        }
    }

    pub fn set_integer(&mut self, vr: u32, x: i32) -> Result<(), String> {
        let var = Self::var(vr)?;
        self.settable(var)?;
        match var {
            Var::IntParam(i) => {
                let n = u32::try_from(x).map_err(|_| format!("parameter {} = {x}: must be >= 0", int_params()[i].name))?;
                int_params()[i].set(&mut self.params, Value::Int(n as i64))
            }
            v => Err(Self::wrong_type(v, "Integer")),
        }
    }

    pub fn get_boolean(&self, vr: u32) -> Result<bool, String> {
        match Self::var(vr)? {
            Var::BoolParam(i) => Ok(bool_params()[i].boolean(&self.params)),
            v => Err(Self::wrong_type(v, "Boolean")),
        }
    }

    pub fn set_boolean(&mut self, vr: u32, x: bool) -> Result<(), String> {
        let var = Self::var(vr)?;
        self.settable(var)?;
        match var {
            Var::BoolParam(i) => {
                bool_params()[i].set(&mut self.params, Value::Bool(x))
            }
            v => Err(Self::wrong_type(v, "Boolean")),
        }
    }

    pub fn get_string(&self, vr: u32) -> Result<&'static str, String> {
        match Self::var(vr)? {
            Var::StrParam(i) => Ok(str_params()[i].choice(&self.params)),
            v => Err(Self::wrong_type(v, "String")),
        }
    }

    pub fn set_string(&mut self, vr: u32, s: &str) -> Result<(), String> {
        let var = Self::var(vr)?;
        self.settable(var)?;
        match var {
            Var::StrParam(i) => {
                str_params()[i].set(&mut self.params, Value::Choice(s))
            }
            v => Err(Self::wrong_type(v, "String")),
        }
    }

    pub fn enter_initialization(&mut self) -> Result<(), String> {
        if self.state != State::Instantiated {
            return Err(format!("fmi2EnterInitializationMode in state {:?}", self.state));
        }
        self.state = State::Initialization;
        Ok(())
    }

    /// Builds the estimator and the MPC: out-of-range parameters fail here, named (the
    /// `vehicle.`/`mpc.`/`estimator.` prefix tells which struct).
    pub fn exit_initialization(&mut self) -> Result<(), String> {
        if self.state != State::Initialization {
            return Err(format!("fmi2ExitInitializationMode in state {:?}", self.state));
        }
        let p = &self.params;
        let named = |group: &str, e: rollcore::RollError| match e {
            rollcore::RollError::InvalidParameter { field, value, reason } => format!("invalid parameter {group}.{field} = {value:?}: {reason}"),
            other => other.to_string(),
        };
        p.vehicle.validate().map_err(|e| named("vehicle", e))?;
        p.mpc.validate().map_err(|e| named("mpc", e))?;
        p.estimator.validate().map_err(|e| named("estimator", e))?;
        let est = RollEstimator::new(&p.vehicle, p.estimator).map_err(|e| named("estimator", e))?;
        let mpc = RolloverMpc::new(p.vehicle, p.mpc).map_err(|e| named("mpc", e))?;
        self.est = Some(est);
        self.mpc = Some(mpc);
        self.next_sample = 0;
        self.state = State::StepComplete;
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), String> {
        if !matches!(self.state, State::StepComplete | State::Initialization) {
            return Err(format!("fmi2Terminate in state {:?}", self.state));
        }
        self.state = State::Terminated;
        Ok(())
    }

    /// One communication step from `t` of length `h` [s]. An unusable h or a call in the wrong
    /// state is an error; unusable signals are not (see the module doc).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        if self.state != State::StepComplete {
            return Err(format!("fmi2DoStep in state {:?} (call fmi2ExitInitializationMode first)", self.state));
        }
        if !(h.is_finite() && h > 0.0 && h <= 1.0) {
            return Err(format!("communication step size {h}: must be in (0, 1] s"));
        }
        if !t.is_finite() {
            return Err(format!("currentCommunicationPoint {t}: must be finite"));
        }
        let (est, mpc) = match (self.est.as_mut(), self.mpc.as_mut()) {
            (Some(e), Some(m)) => (e, m),
            _ => return Err("not initialised".into()),
        };
        let x = &self.inputs;
        let roll = est.update_tolerant(&EstimatorInput {
            dt: h,
            roll_rate: x[IN_ROLL_RATE],
            a_y: x[IN_A_Y],
            yaw_rate: x[IN_YAW_RATE],
            u: x[IN_U],
            v: x[IN_V],
            u_dot: x[IN_U_DOT],
            v_dot: x[IN_V_DOT],
            road_bank: 0.0,
        });
        self.real_out[OUT_ROLL] = roll;
        self.real_out[OUT_V_HAT] = est.v_hat();
        let ts = self.params.mpc.ts;
        if t >= self.next_sample as f64 * ts - 0.5 * h {
            // a sample per call at most: with h > ts the controller runs once per step
            self.next_sample = ((t + 0.5 * h) / ts).floor() as u64 + 1;
            let out = mpc.step_tolerant(&MpcInput {
                u: x[IN_U],
                v: x[IN_V],
                yaw_rate: x[IN_YAW_RATE],
                roll,
                roll_rate: x[IN_ROLL_RATE],
                steer: x[IN_STEER],
                driver_torque: [x[IN_DRIVER_TORQUE], x[IN_DRIVER_TORQUE + 1], x[IN_DRIVER_TORQUE + 2], x[IN_DRIVER_TORQUE + 3]],
                brake_torque: [0.0; 4],
                lateral_accel: if self.params.mpc.estimate_friction { Some(x[IN_A_Y]) } else { None },
                // the FMU has no accelerometer a_x input: the INS's u̇ less the kinematic v·r
                longitudinal_accel: Some(x[IN_U_DOT] - x[IN_V] * x[IN_YAW_RATE]),
            });
            for w in 0..4 {
                self.real_out[OUT_TORQUE + w] = out.torque[w];
                self.real_out[OUT_ADJUSTMENT + w] = out.torque_adjustment[w];
            }
            (self.real_out[OUT_RI], self.real_out[OUT_RI_PEAK]) = ri_summary(out);
            self.real_out[OUT_SLACK] = out.slack;
            self.real_out[OUT_SOLVE_TIME] = out.solve_time_s;
            self.int_out[OUT_ITERATIONS] = out.iterations as i32;
            self.mpc_status = status_code(&out.status);
        }
        let flags = est.degraded;
        self.int_out[OUT_EST_DEGRADED] = flags as i32;
        // low speed is a regime, not a broken signal: the MPC's own status ("inactive") says it
        self.int_out[OUT_STATUS] = if flags & !DEGRADED_LOW_SPEED != 0 { ROLLMPC_STATUS_DEGRADED } else { self.mpc_status };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vr_in(name: &str) -> u32 {
        VR_INPUT + INPUTS.iter().position(|r| r.0 == name).unwrap() as u32
    }
    fn vr_param(name: &str) -> u32 {
        VR_REAL_PARAM + real_params().iter().position(|r| r.name == name).unwrap() as u32
    }

    fn running() -> Instance {
        let mut f = Instance::new(Params::default());
        f.enter_initialization().unwrap();
        f.exit_initialization().unwrap();
        f
    }

    #[test]
    fn wrong_state_calls_are_errors() {
        let mut f = Instance::new(Params::default());
        assert!(f.do_step(0.0, 0.01).unwrap_err().contains("Instantiated"));
        assert!(f.exit_initialization().is_err());
        f.enter_initialization().unwrap();
        assert!(f.enter_initialization().is_err());
        f.exit_initialization().unwrap();
        assert!(f.set_real(vr_param("vehicle.m"), 2000.0).unwrap_err().contains("fixed"));
        assert!(f.do_step(0.0, 0.0).unwrap_err().contains("step size"));
        assert!(f.do_step(0.0, f64::NAN).is_err());
        f.terminate().unwrap();
        assert!(f.do_step(0.01, 0.01).is_err());
        f.reset();
        assert_eq!(f.state, State::Instantiated);
    }

    #[test]
    fn out_of_range_parameter_is_named_at_initialisation() {
        let mut f = Instance::new(Params::default());
        f.set_real(vr_param("vehicle.h_cg"), -1.0).unwrap();
        f.enter_initialization().unwrap();
        let e = f.exit_initialization().unwrap_err();
        assert!(e.contains("vehicle.h_cg") && e.contains("-1"), "{e}");
        assert!(f.set_real(vr_param("vehicle.m"), f64::INFINITY).unwrap_err().contains("vehicle.m"));
        let mut g = Instance::new(Params::default());
        g.set_real(vr_param("estimator.min_speed"), -3.0).unwrap();
        g.enter_initialization().unwrap();
        assert!(g.exit_initialization().unwrap_err().contains("estimator.min_speed"));
        let solver = VR_STR_PARAM + str_params().iter().position(|r| r.name == "mpc.solver").unwrap() as u32;
        let e = g.set_string(solver, "simplex").unwrap_err();
        assert!(e.contains("mpc.solver = \"simplex\"") && e.contains("active_set"), "{e}");
        assert!(g.set_integer(VR_INT_PARAM, -1).unwrap_err().contains("mpc.n_p"));
        assert!(g.set_real(VR_REAL_OUTPUT, 1.0).unwrap_err().contains("output"));
        assert!(g.get_integer(VR_INPUT).unwrap_err().contains("not a Integer") || g.get_integer(VR_INPUT).is_err());
    }

    #[test]
    fn nan_input_degrades_and_the_step_succeeds() {
        let mut f = running();
        f.set_real(vr_in("u"), 20.0).unwrap();
        f.do_step(0.0, 0.01).unwrap();
        assert_eq!(f.get_integer(VR_INT_OUTPUT).unwrap(), 0, "solved at t = 0");
        f.set_real(vr_in("a_y"), f64::NAN).unwrap();
        f.do_step(0.01, 0.01).unwrap();
        assert_eq!(f.get_integer(VR_INT_OUTPUT).unwrap(), ROLLMPC_STATUS_DEGRADED);
        assert_eq!(f.get_integer(VR_INT_OUTPUT + 1).unwrap() & 8, 8, "a_y flagged");
        for i in 0..REAL_OUTPUTS.len() {
            assert!(f.get_real(VR_REAL_OUTPUT + i as u32).unwrap().is_finite());
        }
        f.set_real(vr_in("a_y"), 0.0).unwrap();
        f.do_step(0.02, 0.01).unwrap();
        assert_eq!(f.get_integer(VR_INT_OUTPUT).unwrap(), 0);
    }

    #[test]
    fn mpc_runs_every_ts() {
        let mut f = running();
        f.set_real(vr_in("u"), 20.0).unwrap();
        let mut samples = 0;
        let h = 0.005;
        for k in 0..40 {
            let before = f.next_sample;
            f.do_step(k as f64 * h, h).unwrap();
            samples += (f.next_sample != before) as u32;
        }
        // 0.2 s at ts = 0.02: samples at t = 0, 0.02, ..., 0.18
        assert_eq!(samples, 10);
    }
}
