//! pyo3 bindings of rollcore. Conversions only: Python objects in, Rust structs through the
//! core, numpy arrays out. Long calls run detached from the interpreter (GIL released); the
//! active set's MPC step, a few µs, holds it (see `mpc::PyRolloverMpc::step`). Here: the module,
//! the presets, the model functions and the FMU's files; `convert` the conversions and the
//! errors, `mpc` and `estimator` the classes.

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use rollcore::{EstimatorTuning, MpcTuning, RollError, VehicleParams};

mod convert;
mod estimator;
mod mpc;

use convert::*;
use estimator::PyRollEstimator;
use mpc::{PyMpcOutput, PyQpRunner, PyRolloverMpc};

/// Preset vehicle parameters by name, as a dict of SI values ("paper_equinox",
/// "paper_equinox_experiment").
#[pyfunction]
fn vehicle_preset<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    match name {
        "paper_equinox" => vehicle_dict(py, &VehicleParams::paper_equinox()),
        "paper_equinox_experiment" => vehicle_dict(py, &VehicleParams::paper_equinox_experiment()),
        _ => Err(PyValueError::new_err(format!("unknown vehicle preset {name:?}"))),
    }
}

/// The direct share λ of the load transfer that the vehicle's own geometry gives
/// (`VehicleParams::derived_direct_share`, docs/theory.md "Roll-over index").
#[pyfunction]
fn derived_direct_share(vehicle: &Bound<'_, PyAny>) -> PyResult<f64> {
    Ok(vehicle_from(vehicle)?.derived_direct_share())
}

/// The spring spacing l_s [m] at which eq. 16 reads the car's quasi-static RI, its unsprung
/// masses' C.G. at `h_unsprung` [m] (`VehicleParams::derived_spring_spacing`, docs/theory.md
/// "Roll-over index").
#[pyfunction]
fn derived_spring_spacing(vehicle: &Bound<'_, PyAny>, h_unsprung: f64) -> PyResult<f64> {
    Ok(vehicle_from(vehicle)?.derived_spring_spacing(h_unsprung))
}

/// The schema of "vehicle" (`VehicleParams::FIELDS`), "mpc" (`MpcTuning::FIELDS`) or "estimator"
/// (`EstimatorTuning::FIELDS`): (name, kind, unit, group, description) per field, in order.
#[pyfunction]
fn fields<'py>(py: Python<'py>, which: &str) -> PyResult<Vec<Bound<'py, pyo3::types::PyTuple>>> {
    match which {
        "vehicle" => schema(py, VehicleParams::FIELDS),
        "mpc" => schema(py, MpcTuning::FIELDS),
        "estimator" => schema(py, EstimatorTuning::FIELDS),
        _ => Err(PyValueError::new_err(format!("unknown parameter set {which:?}: must be \"vehicle\", \"mpc\" or \"estimator\""))),
    }
}

/// What an actuator layout (`MpcTuning.actuators`, one of `rollcore::Actuators::NAMES`) commands:
/// per wheel (fl, fr, rl, rr) whether it has a controllable motor, the wheels an open differential
/// couples (or None), and whether its roll intervention is brake-led (no motor at every wheel).
/// The Python actuator path (`rollmpc.loop.actuators`) reads the layouts from here, so that the
/// QP's box and the torque split share one definition.
#[pyfunction]
fn actuator_layout(name: &str) -> PyResult<([bool; 4], Option<(usize, usize)>, bool)> {
    let a = rollcore::Actuators::parse(name).ok_or_else(|| {
        PyValueError::new_err(format!("actuators must be one of {}, got {name:?}", rollcore::Actuators::NAMES.join(", ")))
    })?;
    Ok(([0, 1, 2, 3].map(|w| a.has_motor(w)), a.differential().map(|[l, r]| (l, r)), a.brake_led()))
}

/// Preset MPC tuning by name ("paper_simulation", "paper_double_lane_change", "paper_flick").
#[pyfunction]
fn mpc_tuning_preset<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let t = match name {
        "paper_simulation" => MpcTuning::paper_simulation(),
        "paper_double_lane_change" => MpcTuning::paper_double_lane_change(),
        "paper_flick" => MpcTuning::paper_flick(),
        _ => return Err(PyValueError::new_err(format!("unknown MPC tuning preset {name:?}"))),
    };
    tuning_dict(py, &t)
}

/// Preset estimator tuning by name ("paper_simulation", "paper_experiment").
#[pyfunction]
fn estimator_tuning_preset<'py>(py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyDict>> {
    let t = match name {
        "paper_simulation" => EstimatorTuning::paper_simulation(),
        "paper_experiment" => EstimatorTuning::paper_experiment(),
        _ => return Err(PyValueError::new_err(format!("unknown estimator tuning preset {name:?}"))),
    };
    to_dict(py, EstimatorTuning::FIELDS, &t)
}

#[pyfunction]
fn validate_estimator_tuning(tuning: &Bound<'_, PyAny>) -> PyResult<()> {
    estimator_tuning_from(tuning).map(|_| ())
}

/// Discrete linear part of the estimator for one dt, (Phi, Gamma0, Gamma1):
/// x⁺ = Phi·x + Gamma0·w_prev + Gamma1·(w_now − w_prev), x = [φ̄_s, φ̂, φ̄̂], w = [φ_s, φ̇_m].
#[pyfunction]
fn estimator_transition<'py>(py: Python<'py>, tuning: &Bound<'py, PyAny>, dt: f64) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>)> {
    let t = estimator_tuning_from(tuning)?;
    if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
        return Err(CoreError(RollError::InvalidInput { field: "dt", value: dt, reason: "must be in (0, 1] s" }).into());
    }
    let tr = rollcore::estimator::estimator_transition(&t, dt);
    Ok((mat(py, &tr.phi), mat(py, &tr.gamma0), mat(py, &tr.gamma1)))
}

/// Raises ParameterError (a ValueError) naming the first bad field.
#[pyfunction]
fn validate_vehicle(vehicle: &Bound<'_, PyAny>) -> PyResult<()> {
    vehicle_from(vehicle).map(|_| ())
}

#[pyfunction]
fn validate_mpc_tuning(tuning: &Bound<'_, PyAny>) -> PyResult<()> {
    tuning_from(tuning).map(|_| ())
}

/// Continuous model E·ẋ = A·x + B·u, y = C·x at (u, v, yaw_rate, steer), docs/theory.md §4.
/// Returns (E, A, B, C) with shapes (6,6), (6,6), (6,5), (1,6).
#[pyfunction]
fn continuous_model<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    u: f64,
    v: f64,
    yaw_rate: f64,
    steer: f64,
) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>, Arr2<'py>)> {
    let p = vehicle_from(vehicle)?;
    let cm = rollcore::continuous_model(&p, u, v, yaw_rate, steer).py()?;
    Ok((mat(py, &cm.e), mat(py, &cm.a), mat(py, &cm.b), mat(py, &cm.c)))
}

/// The model the MPC step uses (docs/theory.md): the tuning's tyre model linearised at the slip
/// angles (alpha_f, alpha_r) [rad] with friction mu = (front, rear) (default: the tuning's mu),
/// the steer moving at steer_rate [rad/s] over the horizon, the tuning's RI output; the "brush_ax"
/// tyre at the axle loads of longitudinal acceleration a_x [m/s²]. Returns the discrete
/// (A_d, B_d, C, e_d, y0) of x_{k+1} = A_d·x_k + B_d·u_k + e_d, y_k = C·x_k + y0.
#[pyfunction]
#[pyo3(signature = (vehicle, tuning, u, v, yaw_rate, steer, alpha_f, alpha_r, steer_rate=0.0, mu=None, a_x=0.0))]
#[allow(clippy::too_many_arguments)]
fn affine_prediction_model<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    tuning: &Bound<'py, PyAny>,
    u: f64,
    v: f64,
    yaw_rate: f64,
    steer: f64,
    alpha_f: f64,
    alpha_r: f64,
    steer_rate: f64,
    mu: Option<(f64, f64)>,
    a_x: f64,
) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>, Vec1<'py>, f64)> {
    let (p, t) = vehicle_and_tuning(vehicle, tuning)?;
    let tyres = rollcore::mpc::model_tyres(&p, &t, mu.unwrap_or((t.mu, t.mu)), alpha_f, alpha_r, a_x);
    let op = rollcore::OperatingPoint { u, v, yaw_rate, steer, steer_rate };
    let mut dm = rollcore::continuous_model_with(&p, &op, &tyres)
        .and_then(|m| m.discretise(t.ts))
        .py()?;
    rollcore::mpc::ri_output_row(&p, &t, &mut dm);
    Ok((mat(py, &dm.a), mat(py, &dm.b), mat(py, &dm.c), vec1(py, dm.e.as_slice()), dm.y0))
}

/// The steer rate [rad/s] the MPC's model continues over the horizon for the driver's last steer
/// rate [rad/s] (the tuning's steer_preview; docs/theory.md §11 "Preview of the driver's steer").
#[pyfunction]
fn preview_steer_rate(tuning: &Bound<'_, PyAny>, rate: f64) -> PyResult<f64> {
    Ok(rollcore::mpc::preview_steer_rate(&tuning_from(tuning)?, rate))
}

/// Discrete prediction model (eq. 17, B.6) at (u, v, yaw_rate, steer) for sample time ts.
/// Returns (A_d, B_d, C) with shapes (6,6), (6,5), (1,6).
#[pyfunction]
fn prediction_model<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    u: f64,
    v: f64,
    yaw_rate: f64,
    steer: f64,
    ts: f64,
) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>)> {
    let p = vehicle_from(vehicle)?;
    let dm = rollcore::prediction_model(&p, u, v, yaw_rate, steer, ts).py()?;
    Ok((mat(py, &dm.a), mat(py, &dm.b), mat(py, &dm.c)))
}

/// Model state x₀ = [r, v, α_f, α_r, φ̇, φ] from measured quantities (docs/theory.md §4).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn initial_state<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    u: f64,
    v: f64,
    yaw_rate: f64,
    roll: f64,
    roll_rate: f64,
    steer: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = vehicle_from(vehicle)?;
    let x = rollcore::model::initial_state(&p, u, v, yaw_rate, roll, roll_rate, steer);
    Ok(vec1(py, x.as_slice()))
}

/// The condensed QP (docs/theory.md §5) in SI units:
/// min ½ zᵀHz + gᵀz  s.t.  A z ≤ b, lb ≤ z ≤ ub, z = [u_0 … u_{N_c−1}], u_i = [T_fl, T_fr, T_rl, T_rr, ε].
/// Returns (H, g, A, b, lb, ub).
#[pyfunction]
#[pyo3(signature = (vehicle, tuning, u, x0, steer, driver_torque, previous_move, brake_torque=None))]
#[allow(clippy::too_many_arguments)]
fn condensed_qp<'py>(
    py: Python<'py>,
    vehicle: &Bound<'py, PyAny>,
    tuning: &Bound<'py, PyAny>,
    u: f64,
    x0: &Bound<'py, PyAny>,
    steer: f64,
    driver_torque: &Bound<'py, PyAny>,
    previous_move: &Bound<'py, PyAny>,
    brake_torque: Option<&Bound<'py, PyAny>>,
) -> PyResult<QpTuple<'py>> {
    let (p, t) = vehicle_and_tuning(vehicle, tuning)?;
    let x0: [f64; 6] = vector(x0, "x0")?;
    let drv: [f64; 4] = vector(driver_torque, "driver_torque")?;
    let prev: [f64; 5] = vector(previous_move, "previous_move")?;
    let brake: [f64; 4] = match brake_torque {
        Some(b) if !b.is_none() => vector(b, "brake_torque")?,
        _ => [0.0; 4],
    };
    let qp = rollcore::condensed_qp(&p, &t, u, &x0, steer, &drv, &prev, &brake).py()?;
    Ok(qp_tuple(py, &qp))
}

/// The FMU's binary for this platform (rollmpc-ffi's cdylib, built with this extension).
static FMU_BINARY: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/rollmpc_fmu.so"));

/// The FMU's binary (bytes of binaries/linux64/rollmpc.so).
#[pyfunction]
fn fmu_binary(py: Python<'_>) -> Bound<'_, pyo3::types::PyBytes> {
    pyo3::types::PyBytes::new(py, FMU_BINARY)
}

/// (guid, modelDescription.xml, resources/rollmpc_parameters.txt) of an FMU with these start
/// values; the parameters are validated first (ValueError naming the field).
#[pyfunction]
fn fmu_files(vehicle: &Bound<'_, PyAny>, tuning: &Bound<'_, PyAny>, estimator: &Bound<'_, PyAny>) -> PyResult<(String, String, String)> {
    let p = rollmpc::Params { vehicle: vehicle_from(vehicle)?, mpc: tuning_from(tuning)?, estimator: estimator_tuning_from(estimator)? };
    let guid = rollmpc::guid_of(&rollmpc::resource_text(&p, ""));
    let text = rollmpc::resource_text(&p, &guid);
    Ok((guid.clone(), rollmpc::model_description(&p, &guid, env!("CARGO_PKG_VERSION")), text))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // the one version of the package, the crates and the FMU: the workspace's (Cargo.toml)
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SolverSetupError", py.get_type::<SolverSetupError>())?;
    m.add("GRAVITY", rollcore::G)?;
    m.add_function(wrap_pyfunction!(vehicle_preset, m)?)?;
    m.add_function(wrap_pyfunction!(fields, m)?)?;
    m.add_function(wrap_pyfunction!(derived_direct_share, m)?)?;
    m.add_function(wrap_pyfunction!(derived_spring_spacing, m)?)?;
    m.add_function(wrap_pyfunction!(mpc_tuning_preset, m)?)?;
    m.add_function(wrap_pyfunction!(validate_vehicle, m)?)?;
    m.add_function(wrap_pyfunction!(validate_mpc_tuning, m)?)?;
    m.add_function(wrap_pyfunction!(continuous_model, m)?)?;
    m.add_function(wrap_pyfunction!(prediction_model, m)?)?;
    m.add_function(wrap_pyfunction!(affine_prediction_model, m)?)?;
    m.add_function(wrap_pyfunction!(preview_steer_rate, m)?)?;
    m.add_function(wrap_pyfunction!(actuator_layout, m)?)?;
    m.add_function(wrap_pyfunction!(initial_state, m)?)?;
    m.add_function(wrap_pyfunction!(condensed_qp, m)?)?;
    m.add_class::<PyMpcOutput>()?;
    m.add_class::<PyRolloverMpc>()?;
    m.add_class::<PyRollEstimator>()?;
    m.add_class::<PyQpRunner>()?;
    m.add_function(wrap_pyfunction!(estimator_tuning_preset, m)?)?;
    m.add_function(wrap_pyfunction!(validate_estimator_tuning, m)?)?;
    m.add_function(wrap_pyfunction!(estimator_transition, m)?)?;
    m.add_function(wrap_pyfunction!(fmu_binary, m)?)?;
    m.add_function(wrap_pyfunction!(fmu_files, m)?)?;
    Ok(())
}
