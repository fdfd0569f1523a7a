//! pyo3 bindings of rollcore. Conversions only: Python objects in, Rust structs through the
//! core, numpy arrays out. Long calls run detached from the interpreter (GIL released); the
//! active set's MPC step, a few µs, holds it (see `PyRolloverMpc::step`).

use numpy::ndarray::{Array1, Array2};
use numpy::npyffi::NPY_TYPES;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use rollcore::{EstimatorInput, EstimatorTuning, Field, Kind, MpcInput, MpcTuning, RollError, SolverKind, Value, VehicleParams};

create_exception!(_core, ParameterError, PyValueError, "A vehicle or tuning parameter is out of range.");
create_exception!(_core, InputError, PyValueError, "A run-time input (state, torque, time step) is not usable.");
create_exception!(_core, SolverSetupError, PyRuntimeError, "The QP solver could not be built.");

/// Carrier of the core's error across the boundary (orphan rule: neither type is ours).
struct CoreError(RollError);

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        let msg = e.0.to_string();
        match e.0 {
            RollError::InvalidParameter { .. } => ParameterError::new_err(msg),
            RollError::InvalidInput { .. } | RollError::WrongLength { .. } => InputError::new_err(msg),
            RollError::SolverSetup(_) => SolverSetupError::new_err(msg),
        }
    }
}

trait IntoPyResult<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, RollError> {
    fn py(self) -> PyResult<T> {
        self.map_err(|e| CoreError(e).into())
    }
}

fn field<'py>(obj: &Bound<'py, PyAny>, name: &'static str) -> PyResult<Bound<'py, PyAny>> {
    obj.getattr(name).map_err(|_| {
        PyTypeError::new_err(format!(
            "expected a parameter object with field '{name}', got {}",
            obj.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    })
}

fn f64_field(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<f64> {
    let v = field(obj, name)?;
    // True/False would pass as 1.0/0.0 and give a confusing error on another field, or none
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!("field {name} must be a real number, got {}", repr(&v))));
    }
    v.extract::<f64>()
        .map_err(|_| PyTypeError::new_err(format!("field {name} must be a real number, got {}", repr(&v))))
}

fn str_field(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<String> {
    let v = field(obj, name)?;
    v.extract::<String>()
        .map_err(|_| PyTypeError::new_err(format!("field {name} must be a str, got {}", repr(&v))))
}

/// `value` as one of a few choices, or the ParameterError naming the field and the choices.
fn choice<T>(name: &str, value: &str, parse: fn(&str) -> Option<T>, names: &[&str]) -> PyResult<T> {
    parse(value).ok_or_else(|| ParameterError::new_err(format!("invalid parameter {name} = {value:?}: must be {}", one_of(names))))
}

/// `"a", "b" or "c"`.
fn one_of(names: &[&str]) -> String {
    let q: Vec<String> = names.iter().map(|n| format!("{n:?}")).collect();
    match q.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// A parameter set from a Python object with an attribute per field of its schema
/// (`T::FIELDS`), each converted by its kind; `base` only gives the struct its shape (every field
/// is set). A value of the wrong type is a TypeError naming the field, an unknown choice a
/// ParameterError listing the choices.
fn from_py<T: Copy>(obj: &Bound<'_, PyAny>, fields: &'static [Field<T>], base: T) -> PyResult<T> {
    let mut p = base;
    for f in fields {
        let v = match f.kind {
            Kind::Real => Value::Real(f64_field(obj, f.name)?),
            Kind::Int => Value::Int(int_field::<i64>(obj, f.name)?),
            Kind::Bool => {
                let v = field(obj, f.name)?;
                Value::Bool(v.extract::<bool>().map_err(|_| PyTypeError::new_err(format!("field {} must be a bool, got {}", f.name, repr(&v))))?)
            }
            Kind::Choice(names) => {
                let s = str_field(obj, f.name)?;
                if !names.contains(&s.as_str()) {
                    return Err(ParameterError::new_err(format!("invalid parameter {} = {s:?}: must be {}", f.name, one_of(names))));
                }
                f.set(&mut p, Value::Choice(&s)).py()?;
                continue;
            }
        };
        if let Value::Int(i) = v {
            if i < 0 {
                return Err(ParameterError::new_err(format!("invalid parameter {} = {i}: out of range", f.name)));
            }
        }
        f.set(&mut p, v).py()?;
    }
    Ok(p)
}

/// A parameter set as a dict, one entry per field of its schema.
fn to_dict<'py, T>(py: Python<'py>, fields: &'static [Field<T>], p: &T) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for f in fields {
        match f.get(p) {
            Value::Real(x) => d.set_item(f.name, x)?,
            Value::Int(i) => d.set_item(f.name, i)?,
            Value::Bool(b) => d.set_item(f.name, b)?,
            Value::Choice(c) => d.set_item(f.name, c)?,
        }
    }
    Ok(d)
}

/// A schema as (name, kind, unit, group, description) per field, in order; kind is "real",
/// "int", "bool" or the tuple of the choices.
fn schema<'py, T>(py: Python<'py>, fields: &'static [Field<T>]) -> PyResult<Vec<Bound<'py, pyo3::types::PyTuple>>> {
    fields
        .iter()
        .map(|f| {
            let kind = match f.kind {
                Kind::Real => "real".into_pyobject(py)?.into_any(),
                Kind::Int => "int".into_pyobject(py)?.into_any(),
                Kind::Bool => "bool".into_pyobject(py)?.into_any(),
                Kind::Choice(names) => pyo3::types::PyTuple::new(py, names)?.into_any(),
            };
            pyo3::types::PyTuple::new(py, [f.name.into_pyobject(py)?.into_any(), kind, f.unit.into_pyobject(py)?.into_any(), f.group.into_pyobject(py)?.into_any(), f.description.into_pyobject(py)?.into_any()])
        })
        .collect()
}

fn int_field<T: TryFrom<i64>>(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<T> {
    let v = field(obj, name)?;
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!("field {name} must be an integer, got {}", repr(&v))));
    }
    let i = v
        .extract::<i64>()
        .map_err(|_| PyTypeError::new_err(format!("field {name} must be an integer, got {}", repr(&v))))?;
    T::try_from(i).map_err(|_| ParameterError::new_err(format!("invalid parameter {name} = {i}: out of range")))
}

fn repr(v: &Bound<'_, PyAny>) -> String {
    v.repr().map(|r| r.to_string()).unwrap_or_else(|_| "?".into())
}

fn vehicle_from(obj: &Bound<'_, PyAny>) -> PyResult<VehicleParams> {
    let p = from_py(obj, VehicleParams::FIELDS, VehicleParams::paper_equinox())?;
    p.validate().py()?;
    Ok(p)
}

fn tuning_from(obj: &Bound<'_, PyAny>) -> PyResult<MpcTuning> {
    let t = from_py(obj, MpcTuning::FIELDS, MpcTuning::paper_simulation())?;
    t.validate().py()?;
    Ok(t)
}

fn estimator_tuning_from(obj: &Bound<'_, PyAny>) -> PyResult<EstimatorTuning> {
    let t = from_py(obj, EstimatorTuning::FIELDS, EstimatorTuning::paper_simulation())?;
    t.validate().py()?;
    Ok(t)
}

fn vector<const N: usize>(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<[f64; N]> {
    // A 1-D float64 array, what the control loop passes each step, is read in place. Through the
    // sequence protocol each entry became a numpy scalar object and the iteration ended on an
    // IndexError that numpy formats with sprintf: 7 200 instructions for four numbers, a fifth of
    // the whole call.
    if let Some(a) = float64_vector(obj) {
        return array_entries(a, name);
    }
    if obj.is_instance_of::<pyo3::types::PyString>() {
        return Err(PyTypeError::new_err(format!("{name} must be a sequence of {N} numbers, got a str")));
    }
    let v: Vec<f64> = obj
        .extract()
        .map_err(|_| PyTypeError::new_err(format!("{name} must be a sequence of {N} numbers, got {}", repr(obj))))?;
    v.as_slice().try_into().map_err(|_| wrong_length(name, N, v.len()))
}

/// `obj` as a 1-D array of native float64, or None. The dtype is told by its type number and
/// byte order, read from the array's own descriptor: `cast::<PyArray1<f64>>` asked numpy for the
/// float64 descriptor first (`PyArray_DescrFromType`, a call onto a page of numpy's code on every
/// step) to compare the two.
fn float64_vector<'a, 'py>(obj: &'a Bound<'py, PyAny>) -> Option<&'a Bound<'py, PyArray1<f64>>> {
    let a = obj.cast::<PyUntypedArray>().ok()?;
    let dt = a.dtype();
    let native_f64 = dt.num() == NPY_TYPES::NPY_DOUBLE as std::os::raw::c_int && dt.is_native_byteorder() != Some(false);
    if a.ndim() != 1 || !native_f64 {
        return None;
    }
    // SAFETY: an ndarray of one dimension whose elements are native-endian float64, which is
    // what PyArray1<f64> is (the checks of `cast::<PyArray1<f64>>`, made on the descriptor)
    Some(unsafe { a.cast_unchecked::<PyArray1<f64>>() })
}

fn wrong_length(field: &'static str, expected: usize, got: usize) -> PyErr {
    CoreError(RollError::WrongLength { field, expected, got }).into()
}

fn array_entries<const N: usize>(a: &Bound<'_, PyArray1<f64>>, name: &'static str) -> PyResult<[f64; N]> {
    if a.len() != N {
        return Err(wrong_length(name, N, a.len()));
    }
    let mut out = [0.0; N];
    for (i, o) in out.iter_mut().enumerate() {
        // get_owned copies one entry under the GIL, whatever the strides; no borrow to track. It
        // cannot miss after the length check; a NaN would be refused by the step, not a panic.
        *o = a.get_owned(i).unwrap_or(f64::NAN);
    }
    Ok(out)
}

fn vehicle_dict<'py>(py: Python<'py>, p: &VehicleParams) -> PyResult<Bound<'py, PyDict>> {
    to_dict(py, VehicleParams::FIELDS, p)
}

fn tuning_dict<'py>(py: Python<'py>, t: &MpcTuning) -> PyResult<Bound<'py, PyDict>> {
    to_dict(py, MpcTuning::FIELDS, t)
}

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

fn mat<'py, const R: usize, const C: usize, S>(
    py: Python<'py>,
    m: &nalgebra::Matrix<f64, nalgebra::Const<R>, nalgebra::Const<C>, S>,
) -> Bound<'py, PyArray2<f64>>
where
    S: nalgebra::RawStorage<f64, nalgebra::Const<R>, nalgebra::Const<C>>,
{
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn dmat<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]).into_pyarray(py)
}

fn vec1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

type Arr2<'py> = Bound<'py, PyArray2<f64>>;
type Vec1<'py> = Bound<'py, PyArray1<f64>>;
type QpTuple<'py> = (Arr2<'py>, Vec1<'py>, Arr2<'py>, Vec1<'py>, Vec1<'py>, Vec1<'py>);

fn qp_tuple<'py>(py: Python<'py>, qp: &rollcore::CondensedQp) -> QpTuple<'py> {
    let h = Array2::from_diag(&Array1::from_iter(qp.h_diag.iter().copied()));
    (
        h.into_pyarray(py),
        vec1(py, qp.g.as_slice()),
        dmat(py, &qp.soft_rows()),
        vec1(py, qp.b.as_slice()),
        vec1(py, qp.lb.as_slice()),
        vec1(py, qp.ub.as_slice()),
    )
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
/// the steer moving at steer_rate [rad/s] over the horizon. Returns the discrete
/// (A_d, B_d, C, e_d, y0) of x_{k+1} = A_d·x_k + B_d·u_k + e_d, y_k = C·x_k + y0.
#[pyfunction]
#[pyo3(signature = (vehicle, tuning, u, v, yaw_rate, steer, alpha_f, alpha_r, steer_rate=0.0, mu=None))]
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
) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr2<'py>, Vec1<'py>, f64)> {
    let p = vehicle_from(vehicle)?;
    let t = tuning_from(tuning)?;
    let tyres = rollcore::mpc::model_tyres(&p, &t, mu.unwrap_or((t.mu, t.mu)), alpha_f, alpha_r);
    let dm = rollcore::continuous_model_with(&p, u, v, yaw_rate, steer, &tyres, steer_rate)
        .and_then(|m| m.discretise(t.ts))
        .py()?;
    Ok((mat(py, &dm.a), mat(py, &dm.b), mat(py, &dm.c), vec1(py, dm.e.as_slice()), dm.y0))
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
    let p = vehicle_from(vehicle)?;
    let t = tuning_from(tuning)?;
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

/// Result of one MPC step. Torques in N·m, wheel order fl, fr, rl, rr.
#[pyclass(module = "rollmpc._core", name = "MpcOutput", frozen)]
struct PyMpcOutput {
    inner: rollcore::MpcOutput,
}

#[pymethods]
impl PyMpcOutput {
    /// δT = applied − driver torque (eq. 24) [N·m], shape (4,).
    #[getter]
    fn torque_adjustment<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec1(py, &self.inner.torque_adjustment)
    }
    /// Total wheel torque to apply [N·m], shape (4,).
    #[getter]
    fn torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec1(py, &self.inner.torque)
    }
    /// Slack ε of the first move [-].
    #[getter]
    fn slack(&self) -> f64 {
        self.inner.slack
    }
    /// Predicted RI y_1..y_Np with the applied moves, shape (N_p,).
    #[getter]
    fn ri_predicted<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vec1(py, &self.inner.ri_predicted)
    }
    /// "solved", "almost_solved", "inactive" or the solver's failure name.
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.as_str()
    }
    /// Iterations of the solvers tried, summed: an interior point's iterations; the active
    /// set's working-set changes after its start (the set a hot or guessed start solves first
    /// is not counted).
    #[getter]
    fn iterations(&self) -> u32 {
        self.inner.iterations
    }
    /// Wall time of the whole step (model, discretisation, condensing, solve) [s].
    #[getter]
    fn solve_time_s(&self) -> f64 {
        self.inner.solve_time_s
    }
    fn __repr__(&self) -> String {
        let o = &self.inner;
        format!(
            "MpcOutput(status={:?}, torque_adjustment={:?}, slack={:.4}, iterations={}, solve_time_s={:.2e})",
            o.status.as_str(),
            o.torque_adjustment,
            o.slack,
            o.iterations,
            o.solve_time_s
        )
    }
}

/// The roll-over MPC of paper §3 (docs/theory.md §5). Build once; call `step` every T_s.
#[pyclass(module = "rollmpc._core", name = "RolloverMpc")]
struct PyRolloverMpc {
    inner: rollcore::RolloverMpc,
    vehicle: Py<PyAny>,
    tuning: Py<PyAny>,
}

#[pymethods]
impl PyRolloverMpc {
    #[new]
    fn new(vehicle: &Bound<'_, PyAny>, tuning: &Bound<'_, PyAny>) -> PyResult<Self> {
        let p = vehicle_from(vehicle)?;
        let t = tuning_from(tuning)?;
        let inner = rollcore::RolloverMpc::new(p, t).py()?;
        Ok(Self {
            inner,
            vehicle: vehicle.clone().unbind(),
            tuning: tuning.clone().unbind(),
        })
    }

    /// One controller sample. Inputs SI: u, v [m/s], yaw_rate [rad/s], roll [rad],
    /// roll_rate [rad/s], steer = front road-wheel angle [rad], driver_torque and
    /// brake_torque (≤ 0, default zeros) per wheel [N·m].
    /// strict=True: bad values raise ValueError. strict=False (the control loop): never raises
    /// for bad values; status "degraded", the last valid adjustment held for 5 samples, then
    /// none (arrays of the wrong length or type still raise: they are programming errors).
    /// lateral_accel: the accelerometer's a_y as measured (with g·sin φ) [m/s²]; when given,
    /// the brush tyre's peak friction is estimated online (see `friction_estimate`).
    /// In a control loop pass every argument by position: keywords are matched by name as
    /// strings, which costs about as much as the binding's own conversions
    /// (`python benches/python_step.py --call-forms` compares the two in one run).
    #[pyo3(signature = (u, v, yaw_rate, roll, roll_rate, steer, driver_torque, brake_torque=None, strict=true, lateral_accel=None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        u: f64,
        v: f64,
        yaw_rate: f64,
        roll: f64,
        roll_rate: f64,
        steer: f64,
        driver_torque: &Bound<'_, PyAny>,
        brake_torque: Option<&Bound<'_, PyAny>>,
        strict: bool,
        lateral_accel: Option<f64>,
    ) -> PyResult<PyMpcOutput> {
        let inp = MpcInput {
            u,
            v,
            yaw_rate,
            roll,
            roll_rate,
            steer,
            driver_torque: vector(driver_torque, "driver_torque")?,
            brake_torque: match brake_torque {
                Some(b) if !b.is_none() => vector(b, "brake_torque")?,
                _ => [0.0; 4],
            },
            lateral_accel,
        };
        let inner = &mut self.inner;
        // The GIL is released when the step is long: the interior point or clarabel as the first
        // choice (tens to hundreds of µs). The active set's step takes a few µs (its rare fallback
        // included, well inside Python's 5 ms switch interval), and the release itself costs
        // ~700 instructions on eight code pages of libpython and libc: held, a call after our
        // plant's steps was 4-6 % faster in interleaved runs (`tools/ab/python_ab.py`). numpy
        // holds it for small arrays the same way.
        let long = inner.tuning().solver != SolverKind::ActiveSet;
        let mut run = || {
            if strict {
                inner.step(&inp).cloned()
            } else {
                Ok(inner.step_tolerant(&inp).clone())
            }
        };
        let out = if long { py.detach(run) } else { run() };
        Ok(PyMpcOutput { inner: out.py()? })
    }

    /// Steps on which the first-choice solver did not finish and a fallback was asked.
    #[getter]
    fn fallback_count(&self) -> u64 {
        self.inner.fallback_count()
    }

    /// The brush tyre's peak friction (front, rear) the model uses now [-].
    #[getter]
    fn friction_estimate(&self) -> (f64, f64) {
        self.inner.friction_estimate()
    }

    /// Tells the controller the motor limits per wheel [N·m], e.g. a dead motor: 0 and 0.
    fn set_motor_limits(&mut self, t_min: &Bound<'_, PyAny>, t_max: &Bound<'_, PyAny>) -> PyResult<()> {
        let lo: [f64; 4] = vector(t_min, "t_min")?;
        let hi: [f64; 4] = vector(t_max, "t_max")?;
        self.inner.set_motor_limits(lo, hi).py()
    }

    /// The QP of the last step, (H, g, A, b, lb, ub) in SI units as `condensed_qp` returns it.
    fn last_qp<'py>(&self, py: Python<'py>) -> QpTuple<'py> {
        qp_tuple(py, self.inner.qp())
    }

    /// Solution of the last solve: (z, lam, mu_lb, mu_ub) in SI, with
    /// H z + g + Aᵀ lam + mu_ub − mu_lb = 0 at optimality.
    fn last_solution<'py>(&self, py: Python<'py>) -> (Vec1<'py>, Vec1<'py>, Vec1<'py>, Vec1<'py>) {
        let (z, d) = self.inner.solution();
        let (n, ni) = (z.len(), d.len() - 2 * z.len());
        (vec1(py, z), vec1(py, &d[..ni]), vec1(py, &d[ni + n..]), vec1(py, &d[ni..ni + n]))
    }

    /// Model state x₀ = [r, v, α_f, α_r, φ̇, φ] the last step used (slip angles limited to the
    /// linear tyre range, see MpcTuning.friction_limit).
    fn last_state<'py>(&self, py: Python<'py>) -> Vec1<'py> {
        vec1(py, &self.inner.last_state())
    }

    /// Forgets the previous move u_p (start of a new run).
    fn reset(&mut self) {
        self.inner.reset();
    }

    #[getter]
    fn vehicle(&self, py: Python<'_>) -> Py<PyAny> {
        self.vehicle.clone_ref(py)
    }

    #[getter]
    fn tuning(&self, py: Python<'_>) -> Py<PyAny> {
        self.tuning.clone_ref(py)
    }

    fn __repr__(&self) -> String {
        let t = self.inner.tuning();
        format!("RolloverMpc(ts={}, n_p={}, n_c={}, ri_max={})", t.ts, t.n_p, t.n_c, t.ri_max)
    }
}

/// Re-solves the QP an MPC built with one of the solvers, timed in Rust (benches/compare.py).
#[pyclass(module = "rollmpc._core", name = "QpRunner")]
struct PyQpRunner {
    inner: rollcore::qp::QpRunner,
    n_p: usize,
    n_c: usize,
}

#[pymethods]
impl PyQpRunner {
    #[new]
    fn new(vehicle: &Bound<'_, PyAny>, tuning: &Bound<'_, PyAny>) -> PyResult<Self> {
        let v = vehicle_from(vehicle)?;
        let t = tuning_from(tuning)?;
        Ok(Self { inner: rollcore::qp::QpRunner::new(&v, &t).py()?, n_p: t.n_p, n_c: t.n_c })
    }

    /// Solves `mpc`'s last QP with `solver` ("active_set", "dense", "clarabel"): (status, iterations,
    /// seconds, z). The active set is hot from this runner's previous call.
    fn solve<'py>(&mut self, py: Python<'py>, mpc: PyRef<'_, PyRolloverMpc>, solver: &str) -> PyResult<(&'static str, u32, f64, Vec1<'py>)> {
        let kind = choice("solver", solver, SolverKind::parse, SolverKind::NAMES)?;
        let t = mpc.inner.tuning();
        if (t.n_p, t.n_c) != (self.n_p, self.n_c) {
            return Err(ParameterError::new_err("mpc: its tuning's n_p, n_c differ from this runner's"));
        }
        let (st, it, dt, x) = self.inner.solve(mpc.inner.qp(), kind);
        let name = match st {
            rollcore::qp::QpStatus::Solved => "solved",
            rollcore::qp::QpStatus::AlmostSolved => "almost_solved",
            rollcore::qp::QpStatus::Failed(f) => f.as_str(),
        };
        Ok((name, it, dt, vec1(py, x)))
    }

    /// The active set's next solve starts cold.
    fn forget(&mut self) {
        self.inner.forget();
    }
}

/// Roll-angle estimator of paper §2 (docs/theory.md §3). Call `update` at the IMU rate.
#[pyclass(module = "rollmpc._core", name = "RollEstimator")]
struct PyRollEstimator {
    inner: rollcore::RollEstimator,
}

#[pymethods]
impl PyRollEstimator {
    #[new]
    fn new(vehicle: &Bound<'_, PyAny>, tuning: &Bound<'_, PyAny>) -> PyResult<Self> {
        let p = vehicle_from(vehicle)?;
        let t = estimator_tuning_from(tuning)?;
        Ok(Self { inner: rollcore::RollEstimator::new(&p, t).py()? })
    }

    /// One sample; returns the roll estimate φ̂ [rad]. dt [s] since the previous sample,
    /// roll_rate [rad/s], a_y [m/s²] (accelerometer, with gravity), yaw_rate [rad/s],
    /// u, v [m/s], u_dot, v_dot [m/s²], road_bank [rad]. Bad input raises ValueError and
    /// changes nothing.
    /// strict=False (the control loop): never raises; bad signals are replaced and listed in
    /// `degraded` (see rollcore's `update_tolerant`).
    #[pyo3(signature = (dt, roll_rate, a_y, yaw_rate, u, v, u_dot, v_dot, road_bank=0.0, strict=true))]
    #[allow(clippy::too_many_arguments)]
    fn update(&mut self, dt: f64, roll_rate: f64, a_y: f64, yaw_rate: f64, u: f64, v: f64, u_dot: f64, v_dot: f64, road_bank: f64, strict: bool) -> PyResult<f64> {
        let inp = EstimatorInput { dt, roll_rate, a_y, yaw_rate, u, v, u_dot, v_dot, road_bank };
        if strict {
            self.inner.update(&inp).py()
        } else {
            Ok(self.inner.update_tolerant(&inp))
        }
    }

    /// Signals replaced on the last tolerant update ("dt", "gps", "yaw_rate", "a_y", "roll_rate").
    #[getter]
    fn degraded(&self) -> Vec<&'static str> {
        rollcore::estimator::degraded_names(self.inner.degraded).collect()
    }

    /// How long the estimate has been degraded without a break [s].
    #[getter]
    fn degraded_time(&self) -> f64 {
        self.inner.degraded_time
    }

    /// Back to the state before the first sample.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// Roll estimate φ̂ [rad].
    #[getter]
    fn roll(&self) -> f64 {
        self.inner.roll()
    }
    /// Kinematic stationary roll φ_s1 of the last sample (eq. 1) [rad].
    #[getter]
    fn phi_s1(&self) -> f64 {
        self.inner.phi_s1
    }
    /// The lateral velocity v̂ [m/s]: the GPS/INS v with the IMU's acceleration bridging its
    /// samples and latency (rollcore's `K_V`).
    #[getter]
    fn v_hat(&self) -> f64 {
        self.inner.v_hat()
    }
    /// The observer gain η₂ of the last sample [1/s]: the tuning's, or higher where the gate
    /// opened (a gyro that disagrees with the stationary value, or none).
    #[getter]
    fn eta2_now(&self) -> f64 {
        self.inner.eta2_now
    }
    /// Roll-dynamics stationary roll φ_s2 of the last sample (eq. 3) [rad].
    #[getter]
    fn phi_s2(&self) -> f64 {
        self.inner.phi_s2
    }
    /// Blended stationary roll φ_s (eq. 4) [rad].
    #[getter]
    fn phi_s(&self) -> f64 {
        self.inner.phi_s
    }
    /// Weight Γ₂ of φ_s2 in the blend [-].
    #[getter]
    fn gamma2(&self) -> f64 {
        self.inner.gamma2
    }
    /// Filtered stationary roll φ̄_s [rad].
    #[getter]
    fn phi_bar_s(&self) -> f64 {
        self.inner.states()[0]
    }
    /// Filtered estimate φ̄̂ [rad].
    #[getter]
    fn phi_bar_hat(&self) -> f64 {
        self.inner.states()[2]
    }
    /// The asin argument of eq. 1 was clipped to ±1 on the last sample.
    #[getter]
    fn clipped(&self) -> bool {
        self.inner.clipped
    }
    #[getter]
    fn clip_count(&self) -> u64 {
        self.inner.clip_count
    }
    #[getter]
    fn n_updates(&self) -> u64 {
        self.inner.n_updates
    }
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
    m.add_function(wrap_pyfunction!(mpc_tuning_preset, m)?)?;
    m.add_function(wrap_pyfunction!(validate_vehicle, m)?)?;
    m.add_function(wrap_pyfunction!(validate_mpc_tuning, m)?)?;
    m.add_function(wrap_pyfunction!(continuous_model, m)?)?;
    m.add_function(wrap_pyfunction!(prediction_model, m)?)?;
    m.add_function(wrap_pyfunction!(affine_prediction_model, m)?)?;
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
