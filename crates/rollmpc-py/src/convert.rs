//! Python objects to rollcore's structs and back: the errors (one `From<CoreError> for PyErr`),
//! the parameter sets by their schema (`from_py`, `to_dict`), vectors read in place from numpy,
//! and the arrays returned.

use numpy::ndarray::{Array1, Array2};
use numpy::npyffi::NPY_TYPES;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use rollcore::{EstimatorTuning, Field, Kind, MpcTuning, RollError, Value, VehicleParams};

create_exception!(_core, ParameterError, PyValueError, "A vehicle or tuning parameter is out of range.");
create_exception!(_core, InputError, PyValueError, "A run-time input (state, torque, time step) is not usable.");
create_exception!(_core, SolverSetupError, PyRuntimeError, "The QP solver could not be built.");

/// Carrier of the core's error across the boundary (orphan rule: neither type is ours).
pub(crate) struct CoreError(pub(crate) RollError);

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

pub(crate) trait IntoPyResult<T> {
    fn py(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, RollError> {
    fn py(self) -> PyResult<T> {
        self.map_err(|e| CoreError(e).into())
    }
}

pub(crate) fn field<'py>(obj: &Bound<'py, PyAny>, name: &'static str) -> PyResult<Bound<'py, PyAny>> {
    obj.getattr(name).map_err(|_| {
        PyTypeError::new_err(format!(
            "expected a parameter object with field '{name}', got {}",
            obj.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    })
}

pub(crate) fn f64_field(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<f64> {
    let v = field(obj, name)?;
    // True/False would pass as 1.0/0.0 and give a confusing error on another field, or none
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!("field {name} must be a real number, got {}", repr(&v))));
    }
    v.extract::<f64>()
        .map_err(|_| PyTypeError::new_err(format!("field {name} must be a real number, got {}", repr(&v))))
}

pub(crate) fn str_field(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<String> {
    let v = field(obj, name)?;
    v.extract::<String>()
        .map_err(|_| PyTypeError::new_err(format!("field {name} must be a str, got {}", repr(&v))))
}

/// `value` as one of a few choices, or the ParameterError naming the field and the choices.
pub(crate) fn choice<T>(name: &str, value: &str, parse: fn(&str) -> Option<T>, names: &[&str]) -> PyResult<T> {
    parse(value).ok_or_else(|| ParameterError::new_err(format!("invalid parameter {name} = {value:?}: must be {}", one_of(names))))
}

/// `"a", "b" or "c"`.
pub(crate) fn one_of(names: &[&str]) -> String {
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
pub(crate) fn from_py<T: Copy>(obj: &Bound<'_, PyAny>, fields: &'static [Field<T>], base: T) -> PyResult<T> {
    let mut p = base;
    for f in fields {
        let text; // a choice's name, which its Value borrows
        let v = match f.kind {
            Kind::Real => Value::Real(f64_field(obj, f.name)?),
            Kind::Int => Value::Int(int_field::<i64>(obj, f.name)?),
            Kind::Bool => {
                let v = field(obj, f.name)?;
                Value::Bool(v.extract::<bool>().map_err(|_| PyTypeError::new_err(format!("field {} must be a bool, got {}", f.name, repr(&v))))?)
            }
            Kind::Choice(_) => {
                text = str_field(obj, f.name)?;
                Value::Choice(&text)
            }
        };
        // the schema's own check (a negative count, an unknown choice); a choice's message lists them
        f.set(&mut p, v).map_err(|e| match (f.kind, v) {
            (Kind::Choice(names), Value::Choice(c)) => ParameterError::new_err(format!("invalid parameter {} = {c:?}: must be {}", f.name, one_of(names))),
            _ => CoreError(e).into(),
        })?;
    }
    Ok(p)
}

/// A parameter set as a dict, one entry per field of its schema.
pub(crate) fn to_dict<'py, T>(py: Python<'py>, fields: &'static [Field<T>], p: &T) -> PyResult<Bound<'py, PyDict>> {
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
pub(crate) fn schema<'py, T>(py: Python<'py>, fields: &'static [Field<T>]) -> PyResult<Vec<Bound<'py, pyo3::types::PyTuple>>> {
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

pub(crate) fn int_field<T: TryFrom<i64>>(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<T> {
    let v = field(obj, name)?;
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!("field {name} must be an integer, got {}", repr(&v))));
    }
    let i = v
        .extract::<i64>()
        .map_err(|_| PyTypeError::new_err(format!("field {name} must be an integer, got {}", repr(&v))))?;
    T::try_from(i).map_err(|_| ParameterError::new_err(format!("invalid parameter {name} = {i}: out of range")))
}

pub(crate) fn repr(v: &Bound<'_, PyAny>) -> String {
    v.repr().map(|r| r.to_string()).unwrap_or_else(|_| "?".into())
}

pub(crate) fn vehicle_from(obj: &Bound<'_, PyAny>) -> PyResult<VehicleParams> {
    let p = from_py(obj, VehicleParams::FIELDS, VehicleParams::paper_equinox())?;
    p.validate().py()?;
    Ok(p)
}

pub(crate) fn tuning_from(obj: &Bound<'_, PyAny>) -> PyResult<MpcTuning> {
    let t = from_py(obj, MpcTuning::FIELDS, MpcTuning::paper_simulation())?;
    t.validate().py()?;
    Ok(t)
}

/// The vehicle and the MPC tuning a constructor or a model function takes, both checked.
pub(crate) fn vehicle_and_tuning(vehicle: &Bound<'_, PyAny>, tuning: &Bound<'_, PyAny>) -> PyResult<(VehicleParams, MpcTuning)> {
    Ok((vehicle_from(vehicle)?, tuning_from(tuning)?))
}

pub(crate) fn estimator_tuning_from(obj: &Bound<'_, PyAny>) -> PyResult<EstimatorTuning> {
    let t = from_py(obj, EstimatorTuning::FIELDS, EstimatorTuning::paper_simulation())?;
    t.validate().py()?;
    Ok(t)
}

pub(crate) fn vector<const N: usize>(obj: &Bound<'_, PyAny>, name: &'static str) -> PyResult<[f64; N]> {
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
pub(crate) fn float64_vector<'a, 'py>(obj: &'a Bound<'py, PyAny>) -> Option<&'a Bound<'py, PyArray1<f64>>> {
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

pub(crate) fn wrong_length(field: &'static str, expected: usize, got: usize) -> PyErr {
    CoreError(RollError::WrongLength { field, expected, got }).into()
}

pub(crate) fn array_entries<const N: usize>(a: &Bound<'_, PyArray1<f64>>, name: &'static str) -> PyResult<[f64; N]> {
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

pub(crate) fn vehicle_dict<'py>(py: Python<'py>, p: &VehicleParams) -> PyResult<Bound<'py, PyDict>> {
    to_dict(py, VehicleParams::FIELDS, p)
}

pub(crate) fn tuning_dict<'py>(py: Python<'py>, t: &MpcTuning) -> PyResult<Bound<'py, PyDict>> {
    to_dict(py, MpcTuning::FIELDS, t)
}

pub(crate) fn mat<'py, const R: usize, const C: usize, S>(
    py: Python<'py>,
    m: &nalgebra::Matrix<f64, nalgebra::Const<R>, nalgebra::Const<C>, S>,
) -> Bound<'py, PyArray2<f64>>
where
    S: nalgebra::RawStorage<f64, nalgebra::Const<R>, nalgebra::Const<C>>,
{
    Array2::from_shape_fn((R, C), |(i, j)| m[(i, j)]).into_pyarray(py)
}

pub(crate) fn dmat<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn(m.shape(), |(i, j)| m[(i, j)]).into_pyarray(py)
}

pub(crate) fn vec1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

pub(crate) type Arr2<'py> = Bound<'py, PyArray2<f64>>;
pub(crate) type Vec1<'py> = Bound<'py, PyArray1<f64>>;
pub(crate) type QpTuple<'py> = (Arr2<'py>, Vec1<'py>, Arr2<'py>, Vec1<'py>, Vec1<'py>, Vec1<'py>);

pub(crate) fn qp_tuple<'py>(py: Python<'py>, qp: &rollcore::CondensedQp) -> QpTuple<'py> {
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

