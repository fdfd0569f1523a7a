//! The C API (include/rollmpc.h, docs/integration.md). Opaque handles, plain structs in SI units,
//! every function returns a `ROLLMPC_*` code and leaves a message for `rollmpc_last_error`.
//! No panic crosses the boundary (each body runs under `catch_unwind`), every pointer is checked.

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use rollcore::{EstimatorInput, EstimatorTuning, MpcInput, MpcTuning, RollError, RollEstimator, RolloverMpc, VehicleParams};

use rollcore::{MpcOutput, MpcStatus};

/// Success.
pub const ROLLMPC_OK: i32 = 0;
/// A pointer argument was NULL.
pub const ROLLMPC_ERR_NULL_POINTER: i32 = 1;
/// A parameter (vehicle, tuning) is out of range; the message names it.
pub const ROLLMPC_ERR_INVALID_PARAMETER: i32 = 2;
/// A run-time input is unusable (strict calls only); the message names it.
pub const ROLLMPC_ERR_INVALID_INPUT: i32 = 3;
/// The QP solver could not be built.
pub const ROLLMPC_ERR_SOLVER_SETUP: i32 = 4;
/// A bug inside the library was caught before it crossed the boundary; the handle may be
/// inconsistent: free it.
pub const ROLLMPC_ERR_PANIC: i32 = 5;
/// A caller's buffer is too small.
pub const ROLLMPC_ERR_BUFFER_TOO_SMALL: i32 = 6;

/// `RollmpcMpcOutput.status`: optimal moves applied.
pub const ROLLMPC_STATUS_SOLVED: i32 = 0;
/// The solver's reduced-accuracy solution, applied.
pub const ROLLMPC_STATUS_ALMOST_SOLVED: i32 = 1;
/// The dense solver hit its cap; clarabel solved the step.
pub const ROLLMPC_STATUS_SOLVED_BY_CLARABEL: i32 = 2;
/// Speed below `min_speed`: no adjustment.
pub const ROLLMPC_STATUS_INACTIVE: i32 = 3;
/// Unusable inputs (non-strict step): the last adjustment held for at most 5 samples.
pub const ROLLMPC_STATUS_DEGRADED: i32 = 4;
/// The solver failed: the driver's torque is applied.
pub const ROLLMPC_STATUS_FAILED: i32 = 5;

/// The `ROLLMPC_STATUS_*` code of a step's status (the FMU's `status` output too).
pub fn status_code(s: &MpcStatus) -> i32 {
    match s {
        MpcStatus::Solved => ROLLMPC_STATUS_SOLVED,
        MpcStatus::AlmostSolved => ROLLMPC_STATUS_ALMOST_SOLVED,
        MpcStatus::SolvedByClarabel => ROLLMPC_STATUS_SOLVED_BY_CLARABEL,
        MpcStatus::Inactive => ROLLMPC_STATUS_INACTIVE,
        MpcStatus::Degraded => ROLLMPC_STATUS_DEGRADED,
        MpcStatus::Failed(_) => ROLLMPC_STATUS_FAILED,
    }
}

/// (y₁, largest |y_k|) of a step's predicted RI, as the C API and the FMU report it.
pub fn ri_summary(out: &MpcOutput) -> (f64, f64) {
    let first = out.ri_predicted.first().copied().unwrap_or(0.0);
    (first, out.ri_predicted.iter().fold(0.0f64, |a, x| a.max(x.abs())))
}


/// Vehicle parameters of the prediction model: rollcore's `VehicleParams` itself (`#[repr(C)]`,
/// every field an f64 in its order; `RollmpcVehicleParams` in the header, cbindgen.toml renames
/// it), so the C struct has no mirror to keep in step.
pub use rollcore::VehicleParams as RollmpcVehicleParams;

/// MPC tuning and estimator tuning: rollcore's structs themselves (`#[repr(C)]`, in their
/// schema's order; `RollmpcMpcTuning`, `RollmpcEstimatorTuning` in the header), the choices as
/// `ROLLMPC_SOLVER_*`, `ROLLMPC_TYRE_*`, `ROLLMPC_RI_*`, `ROLLMPC_ACTUATORS_*` codes (int32_t,
/// the index of the choice's name in `rollmpc.MpcTuning`'s list) and the booleans as C `bool`.
/// A caller's codes and booleans are checked (`rollcore::schema::check_raw`) before the struct
/// is read: a value outside them is `ROLLMPC_ERR_INVALID_PARAMETER` naming the field.
pub use rollcore::{EstimatorTuning as RollmpcEstimatorTuning, MpcTuning as RollmpcMpcTuning};

/// One estimator sample (SI): dt [s], rates [rad/s], accelerations [m/s²], speeds [m/s],
/// road bank [rad]; rollcore's own input struct (`#[repr(C)]`).
pub use rollcore::EstimatorInput as RollmpcEstimatorInput;

/// One MPC sample (SI), as `RolloverMpc.step`: wheel order fl, fr, rl, rr; brake_torque ≤ 0;
/// `lateral_accel` (measured a_y) is used only when `has_lateral_accel` is 1,
/// `longitudinal_accel` (measured a_x, for `ROLLMPC_RI_CONSTRAINT_AXLE_MEASURED`) only when
/// `has_longitudinal_accel` is 1.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct RollmpcMpcInput {
    pub u: f64,
    pub v: f64,
    pub yaw_rate: f64,
    pub roll: f64,
    pub roll_rate: f64,
    pub steer: f64,
    pub driver_torque: [f64; 4],
    pub brake_torque: [f64; 4],
    pub lateral_accel: f64,
    pub has_lateral_accel: i32,
    pub longitudinal_accel: f64,
    pub has_longitudinal_accel: i32,
}

/// What one MPC sample did; the whole predicted RI via `rollmpc_mpc_ri_predicted`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct RollmpcMpcOutput {
    pub torque_adjustment: [f64; 4],
    pub torque: [f64; 4],
    pub slack: f64,
    /// RI predicted one sample ahead, y_1.
    pub ri_predicted_first: f64,
    /// Largest |RI| predicted over the horizon.
    pub ri_predicted_peak: f64,
    /// A `ROLLMPC_STATUS_*` code.
    pub status: i32,
    pub iterations: u32,
    pub solve_time_s: f64,
}

/// The MPC (opaque).
pub struct RollmpcMpc {
    inner: RolloverMpc,
}

/// The roll-angle estimator (opaque).
pub struct RollmpcEstimator {
    inner: RollEstimator,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_error(msg: &str) {
    let c = CString::new(msg.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

fn code_of(e: &RollError) -> i32 {
    match e {
        RollError::InvalidParameter { .. } => ROLLMPC_ERR_INVALID_PARAMETER,
        RollError::InvalidInput { .. } | RollError::WrongLength { .. } => ROLLMPC_ERR_INVALID_INPUT,
        RollError::SolverSetup(_) => ROLLMPC_ERR_SOLVER_SETUP,
    }
}

/// An error to report: code and message.
struct Fail(i32, String);

impl From<RollError> for Fail {
    fn from(e: RollError) -> Self {
        Fail(code_of(&e), e.to_string())
    }
}

fn null(name: &str) -> Fail {
    Fail(ROLLMPC_ERR_NULL_POINTER, format!("{name} is NULL"))
}

/// Runs `f` so that neither a panic nor an error escapes: returns the code, sets the message.
fn guard(f: impl FnOnce() -> Result<(), Fail>) -> i32 {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => {
            set_error("");
            ROLLMPC_OK
        }
        Ok(Err(Fail(code, msg))) => {
            set_error(&msg);
            code
        }
        Err(p) => {
            let what = p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_default();
            set_error(&format!("internal error (please report): {what}"));
            ROLLMPC_ERR_PANIC
        }
    }
}

unsafe fn r<'a, T>(p: *const T, name: &str) -> Result<&'a T, Fail> {
    p.as_ref().ok_or_else(|| null(name))
}

unsafe fn w<'a, T>(p: *mut T, name: &str) -> Result<&'a mut T, Fail> {
    p.as_mut().ok_or_else(|| null(name))
}

fn flag(field: &'static str, v: i32) -> Result<bool, Fail> {
    match v {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(Fail(ROLLMPC_ERR_INVALID_PARAMETER, format!("invalid parameter {field} = {v}: must be 0 or 1"))),
    }
}

/// A caller's parameter set, its Bool and Choice fields checked before it is read.
///
/// # Safety
/// `p` is NULL or points at a readable `T`.
unsafe fn checked<T: Copy>(p: *const T, fields: &[rollcore::Field<T>], name: &str) -> Result<T, Fail> {
    if p.is_null() {
        return Err(null(name));
    }
    rollcore::schema::check_raw(p, fields)?;
    Ok(p.read())
}

/// The library's version, e.g. "0.1.0" (static string).
#[no_mangle]
pub extern "C" fn rollmpc_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// The message of the last call on this thread that failed ("" after a success). Valid until
/// the next rollmpc call on this thread; never NULL.
#[no_mangle]
pub extern "C" fn rollmpc_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Name of a `ROLLMPC_STATUS_*` code ("solved", ...; "unknown" otherwise; static string).
#[no_mangle]
pub extern "C" fn rollmpc_status_name(status: i32) -> *const c_char {
    let s: &'static [u8] = match status {
        ROLLMPC_STATUS_SOLVED => b"solved\0",
        ROLLMPC_STATUS_ALMOST_SOLVED => b"almost_solved\0",
        ROLLMPC_STATUS_SOLVED_BY_CLARABEL => b"solved_by_clarabel\0",
        ROLLMPC_STATUS_INACTIVE => b"inactive\0",
        ROLLMPC_STATUS_DEGRADED => b"degraded\0",
        ROLLMPC_STATUS_FAILED => b"failed\0",
        _ => b"unknown\0",
    };
    s.as_ptr().cast()
}

/// Fills `out` with the paper's 2010 Chevrolet Equinox EV (Table 1, C.G. at 0.747 m).
///
/// # Safety
/// `out` must be NULL or point to writable memory for one struct.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_vehicle_params_paper_equinox(out: *mut VehicleParams) -> i32 {
    guard(|| {
        *w(out, "out")? = VehicleParams::paper_equinox();
        Ok(())
    })
}

/// Fills `out` with a Table 2 preset: `which` 0 simulation, 1 double lane change, 2 flick.
///
/// # Safety
/// `out` must be NULL or point to writable memory for one struct.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_mpc_tuning_paper(which: i32, out: *mut MpcTuning) -> i32 {
    guard(|| {
        let t = match which {
            0 => MpcTuning::paper_simulation(),
            1 => MpcTuning::paper_double_lane_change(),
            2 => MpcTuning::paper_flick(),
            _ => return Err(Fail(ROLLMPC_ERR_INVALID_PARAMETER, format!("invalid parameter which = {which}: must be 0, 1 or 2"))),
        };
        *w(out, "out")? = t;
        Ok(())
    })
}

/// Fills `out` with a Table 2 estimator preset: `which` 0 simulation, 1 experiment.
///
/// # Safety
/// `out` must be NULL or point to writable memory for one struct.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_estimator_tuning_paper(which: i32, out: *mut EstimatorTuning) -> i32 {
    guard(|| {
        let t = match which {
            0 => EstimatorTuning::paper_simulation(),
            1 => EstimatorTuning::paper_experiment(),
            _ => return Err(Fail(ROLLMPC_ERR_INVALID_PARAMETER, format!("invalid parameter which = {which}: must be 0 or 1"))),
        };
        *w(out, "out")? = t;
        Ok(())
    })
}

/// Creates an MPC; `*out` is the handle (NULL on failure). Every field is checked: the message
/// names the first one out of range.
///
/// # Safety
/// Pointers must be NULL or valid for the struct they name.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_mpc_new(vehicle: *const VehicleParams, tuning: *const MpcTuning, out: *mut *mut RollmpcMpc) -> i32 {
    guard(|| {
        let out = w(out, "out")?;
        *out = std::ptr::null_mut();
        let veh = *r(vehicle, "vehicle")?;
        let tune = checked(tuning, MpcTuning::FIELDS, "tuning")?;
        let inner = RolloverMpc::new(veh, tune)?;
        *out = Box::into_raw(Box::new(RollmpcMpc { inner }));
        Ok(())
    })
}

/// One controller sample. strict = 1: an unusable input is an error (ROLLMPC_ERR_INVALID_INPUT,
/// the output untouched, the controller unchanged). strict = 0 (the control loop): never an
/// error for values; status DEGRADED, the last valid adjustment held for at most 5 samples.
///
/// # Safety
/// `mpc` must come from `rollmpc_mpc_new` and not be freed; the others NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_mpc_step(mpc: *mut RollmpcMpc, input: *const RollmpcMpcInput, strict: i32, out: *mut RollmpcMpcOutput) -> i32 {
    guard(|| {
        let m = w(mpc, "mpc")?;
        let i = r(input, "input")?;
        let o = w(out, "out")?;
        let inp = MpcInput {
            u: i.u,
            v: i.v,
            yaw_rate: i.yaw_rate,
            roll: i.roll,
            roll_rate: i.roll_rate,
            steer: i.steer,
            driver_torque: i.driver_torque,
            brake_torque: i.brake_torque,
            lateral_accel: if flag("has_lateral_accel", i.has_lateral_accel)? { Some(i.lateral_accel) } else { None },
            longitudinal_accel: if flag("has_longitudinal_accel", i.has_longitudinal_accel)? {
                Some(i.longitudinal_accel)
            } else {
                None
            },
        };
        let res = if strict != 0 { m.inner.step(&inp)? } else { m.inner.step_tolerant(&inp) };
        let (ri_predicted_first, ri_predicted_peak) = ri_summary(res);
        *o = RollmpcMpcOutput {
            torque_adjustment: res.torque_adjustment,
            torque: res.torque,
            slack: res.slack,
            ri_predicted_first,
            ri_predicted_peak,
            status: status_code(&res.status),
            iterations: res.iterations,
            solve_time_s: res.solve_time_s,
        };
        Ok(())
    })
}

/// Copies the RI predicted by the last step, y_1..y_Np, into `buf` (`len` ≥ N_p); `*n` = N_p.
///
/// # Safety
/// `mpc` from `rollmpc_mpc_new`; `buf` valid for `len` doubles; `n` NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_mpc_ri_predicted(mpc: *const RollmpcMpc, buf: *mut f64, len: usize, n: *mut usize) -> i32 {
    guard(|| {
        let m = r(mpc, "mpc")?;
        let ri = m.inner.last_output().ri_predicted.as_slice();
        if let Some(n) = n.as_mut() {
            *n = ri.len();
        }
        if buf.is_null() {
            return Err(null("buf"));
        }
        if len < ri.len() {
            return Err(Fail(ROLLMPC_ERR_BUFFER_TOO_SMALL, format!("buf holds {len} values, the horizon has {}", ri.len())));
        }
        std::slice::from_raw_parts_mut(buf, ri.len()).copy_from_slice(ri);
        Ok(())
    })
}

/// The motor limits per wheel [N·m] (fl, fr, rl, rr), e.g. a failed motor: 0 and 0.
///
/// # Safety
/// `mpc` from `rollmpc_mpc_new`; `t_min`, `t_max` NULL or valid for 4 doubles.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_mpc_set_motor_limits(mpc: *mut RollmpcMpc, t_min: *const f64, t_max: *const f64) -> i32 {
    guard(|| {
        let m = w(mpc, "mpc")?;
        let lo = *r(t_min.cast::<[f64; 4]>(), "t_min")?;
        let hi = *r(t_max.cast::<[f64; 4]>(), "t_max")?;
        m.inner.set_motor_limits(lo, hi)?;
        Ok(())
    })
}

/// Forgets the previous move, any held adjustment and the friction estimate (a new run).
///
/// # Safety
/// `mpc` NULL or from `rollmpc_mpc_new`.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_mpc_reset(mpc: *mut RollmpcMpc) -> i32 {
    guard(|| {
        w(mpc, "mpc")?.inner.reset();
        Ok(())
    })
}

/// Frees an MPC (NULL: nothing).
///
/// # Safety
/// `mpc` NULL or from `rollmpc_mpc_new`, not freed before; not used after.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_mpc_free(mpc: *mut RollmpcMpc) {
    if !mpc.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(mpc))));
    }
}

/// Creates a roll-angle estimator; `*out` is the handle (NULL on failure).
///
/// # Safety
/// Pointers must be NULL or valid for the struct they name.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_estimator_new(vehicle: *const VehicleParams, tuning: *const EstimatorTuning, out: *mut *mut RollmpcEstimator) -> i32 {
    guard(|| {
        let out = w(out, "out")?;
        *out = std::ptr::null_mut();
        let veh = *r(vehicle, "vehicle")?;
        let tune = checked(tuning, EstimatorTuning::FIELDS, "tuning")?;
        let inner = RollEstimator::new(&veh, tune)?;
        *out = Box::into_raw(Box::new(RollmpcEstimator { inner }));
        Ok(())
    })
}

/// One estimator sample; `*roll` = the roll estimate [rad]. strict = 1: an unusable signal is
/// an error and changes nothing; strict = 0: never an error for values, bad signals replaced
/// and flagged (`rollmpc_estimator_degraded`).
///
/// # Safety
/// `est` from `rollmpc_estimator_new`; the others NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_estimator_update(est: *mut RollmpcEstimator, input: *const EstimatorInput, strict: i32, roll: *mut f64) -> i32 {
    guard(|| {
        let e = w(est, "est")?;
        let i = r(input, "input")?;
        let roll = w(roll, "roll")?;
        *roll = if strict != 0 { e.inner.update(i)? } else { e.inner.update_tolerant(i) };
        Ok(())
    })
}

/// `*v_hat` = the lateral velocity observed between the GPS/INS samples [m/s] (the IMU's
/// v̇ = a_y − r·u − g·sin φ̂ bridging the GPS's samples and latency, docs/theory.md "Roll estimate
/// on a car unlike its model"): the MPC's `v` where the GPS/INS velocity is late (a 10 Hz GNSS).
///
/// # Safety
/// `est` from `rollmpc_estimator_new`; `v_hat` NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_estimator_v_hat(est: *const RollmpcEstimator, v_hat: *mut f64) -> i32 {
    guard(|| {
        *w(v_hat, "v_hat")? = r(est, "est")?.inner.v_hat();
        Ok(())
    })
}

/// Bits of the signals the last update replaced: 1 dt, 2 GPS, 4 yaw rate, 8 a_y, 16 roll rate,
/// 32 low speed (0: healthy).
///
/// # Safety
/// `est` from `rollmpc_estimator_new`; `flags` NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_estimator_degraded(est: *const RollmpcEstimator, flags: *mut u32) -> i32 {
    guard(|| {
        *w(flags, "flags")? = r(est, "est")?.inner.degraded as u32;
        Ok(())
    })
}

/// Back to the state before the first sample.
///
/// # Safety
/// `est` NULL or from `rollmpc_estimator_new`.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_estimator_reset(est: *mut RollmpcEstimator) -> i32 {
    guard(|| {
        w(est, "est")?.inner.reset();
        Ok(())
    })
}

/// Frees an estimator (NULL: nothing).
///
/// # Safety
/// `est` NULL or from `rollmpc_estimator_new`, not freed before; not used after.
#[no_mangle]
pub unsafe extern "C" fn rollmpc_estimator_free(est: *mut RollmpcEstimator) {
    if !est.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(est))));
    }
}

/// For tests of the boundary: the message as Rust sees it.
pub fn last_error() -> String {
    unsafe { CStr::from_ptr(rollmpc_last_error()) }.to_string_lossy().into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rollcore::Actuators;

    fn defaults() -> (RollmpcVehicleParams, RollmpcMpcTuning, RollmpcEstimatorTuning) {
        let mut v = std::mem::MaybeUninit::uninit();
        let mut t = std::mem::MaybeUninit::uninit();
        let mut e = std::mem::MaybeUninit::uninit();
        unsafe {
            assert_eq!(rollmpc_vehicle_params_paper_equinox(v.as_mut_ptr()), ROLLMPC_OK);
            assert_eq!(rollmpc_mpc_tuning_paper(0, t.as_mut_ptr()), ROLLMPC_OK);
            assert_eq!(rollmpc_estimator_tuning_paper(0, e.as_mut_ptr()), ROLLMPC_OK);
            (v.assume_init(), t.assume_init(), e.assume_init())
        }
    }

    /// v̂ through the C API: a steady turn with the GPS/INS's v = 0.5 m/s (a_y = r·u, no roll)
    /// brings the lateral-velocity observer to it (within 0.01 m/s after 5 s at K_V 2 1/s); a
    /// NULL pointer is an error code, not a crash.
    #[test]
    fn the_lateral_velocity_observer_is_read_through_the_c_api() {
        let (v, _, e) = defaults();
        let mut est = std::ptr::null_mut();
        unsafe {
            assert_eq!(rollmpc_estimator_new(&v, &e, &mut est), ROLLMPC_OK);
            let inp = RollmpcEstimatorInput { dt: 0.01, roll_rate: 0.0, a_y: 0.1 * 20.0, yaw_rate: 0.1, u: 20.0, v: 0.5, u_dot: 0.0, v_dot: 0.0, road_bank: 0.0 };
            let mut roll = 0.0;
            for _ in 0..500 {
                assert_eq!(rollmpc_estimator_update(est, &inp, 1, &mut roll), ROLLMPC_OK);
            }
            let mut v_hat = f64::NAN;
            assert_eq!(rollmpc_estimator_v_hat(est, &mut v_hat), ROLLMPC_OK);
            assert!((v_hat - 0.5).abs() < 0.01, "v_hat {v_hat}");
            assert_ne!(rollmpc_estimator_v_hat(est, std::ptr::null_mut()), ROLLMPC_OK);
            rollmpc_estimator_free(est);
        }
    }

    #[test]
    fn presets_round_trip_through_the_c_structs() {
        let (v, t, e) = defaults();
        assert_eq!(v, VehicleParams::paper_equinox());
        assert_eq!(t, MpcTuning::paper_simulation());
        assert_eq!(e, EstimatorTuning::paper_simulation());
    }

    #[test]
    fn errors_are_codes_with_named_messages() {
        let (mut v, mut t, _) = defaults();
        let mut h: *mut RollmpcMpc = std::ptr::null_mut();
        unsafe {
            assert_eq!(rollmpc_mpc_new(std::ptr::null(), &t, &mut h), ROLLMPC_ERR_NULL_POINTER);
            assert!(last_error().contains("vehicle"));
            v.h_cg = f64::NAN;
            assert_eq!(rollmpc_mpc_new(&v, &t, &mut h), ROLLMPC_ERR_INVALID_PARAMETER);
            assert!(last_error().contains("h_cg"), "{}", last_error());
            assert!(h.is_null());
            v.h_cg = VehicleParams::paper_equinox().h_cg;
            // a C caller's code outside the choices (written as the bytes a C compiler stores)
            let mut bytes = t;
            let at = MpcTuning::field("actuators").unwrap().offset;
            std::ptr::from_mut(&mut bytes).cast::<u8>().add(at).cast::<i32>().write_unaligned(9);
            assert_eq!(rollmpc_mpc_new(&v, std::ptr::from_ref(&bytes).cast(), &mut h), ROLLMPC_ERR_INVALID_PARAMETER);
            assert!(last_error().contains("actuators = 9"), "{}", last_error());
            let at = MpcTuning::field("roll_coupling").unwrap().offset;
            let mut bytes = t;
            std::ptr::from_mut(&mut bytes).cast::<u8>().add(at).write(2);
            assert_eq!(rollmpc_mpc_new(&v, std::ptr::from_ref(&bytes).cast(), &mut h), ROLLMPC_ERR_INVALID_PARAMETER);
            assert!(last_error().contains("roll_coupling = 2"), "{}", last_error());
            t.actuators = Actuators::Brakes;
            assert_eq!(rollmpc_mpc_new(&v, &t, &mut h), ROLLMPC_OK);
            assert_eq!(last_error(), "");
            let mut inp = RollmpcMpcInput { u: 20.0, v: 0.0, yaw_rate: 0.3, roll: 0.05, roll_rate: 0.1, steer: 0.05, driver_torque: [0.0; 4], brake_torque: [0.0; 4], lateral_accel: 0.0, has_lateral_accel: 0, longitudinal_accel: 0.0, has_longitudinal_accel: 0 };
            let mut out = std::mem::zeroed::<RollmpcMpcOutput>();
            assert_eq!(rollmpc_mpc_step(h, &inp, 1, &mut out), ROLLMPC_OK);
            assert_eq!(out.status, ROLLMPC_STATUS_SOLVED);
            inp.u = f64::NAN;
            assert_eq!(rollmpc_mpc_step(h, &inp, 1, &mut out), ROLLMPC_ERR_INVALID_INPUT);
            assert!(last_error().contains("u = NaN"), "{}", last_error());
            assert_eq!(rollmpc_mpc_step(h, &inp, 0, &mut out), ROLLMPC_OK);
            assert_eq!(out.status, ROLLMPC_STATUS_DEGRADED);
            assert!(out.torque.iter().all(|x| x.is_finite()));
            let mut buf = [0.0; 4];
            let mut n = 0usize;
            assert_eq!(rollmpc_mpc_ri_predicted(h, buf.as_mut_ptr(), buf.len(), &mut n), ROLLMPC_ERR_BUFFER_TOO_SMALL);
            assert_eq!(n, 13);
            assert_eq!(rollmpc_mpc_step(std::ptr::null_mut(), &inp, 0, &mut out), ROLLMPC_ERR_NULL_POINTER);
            assert_eq!(rollmpc_mpc_set_motor_limits(h, [1.0; 4].as_ptr(), [0.0; 4].as_ptr()), ROLLMPC_ERR_INVALID_INPUT);
            rollmpc_mpc_free(h);
            rollmpc_mpc_free(std::ptr::null_mut());
        }
    }
}
