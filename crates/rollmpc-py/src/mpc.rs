//! The MPC's classes: `MpcOutput`, `RolloverMpc` (the step, GIL policy), `QpRunner` (the
//! solvers on a fixed QP, for the benches).

use numpy::PyArray1;
use pyo3::prelude::*;

use rollcore::{MpcInput, SolverKind};

use crate::convert::*;

/// Result of one MPC step. Torques in N·m, wheel order fl, fr, rl, rr.
#[pyclass(module = "rollmpc._core", name = "MpcOutput", frozen)]
pub(crate) struct PyMpcOutput {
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
pub(crate) struct PyRolloverMpc {
    inner: rollcore::RolloverMpc,
    vehicle: Py<PyAny>,
    tuning: Py<PyAny>,
}

#[pymethods]
impl PyRolloverMpc {
    #[new]
    fn new(vehicle: &Bound<'_, PyAny>, tuning: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (p, t) = vehicle_and_tuning(vehicle, tuning)?;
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
    /// longitudinal_accel: the accelerometer's a_x as measured [m/s²]; with
    /// ri_constraint="axle" the axle rows take the longitudinal load transfer the applied
    /// torques do not explain from it (docs/theory.md §11, "Roll-over index").
    /// In a control loop pass every argument by position: keywords are matched by name as
    /// strings, which costs about as much as the binding's own conversions
    /// (`python benches/python_step.py --call-forms` compares the two in one run).
    #[pyo3(signature = (u, v, yaw_rate, roll, roll_rate, steer, driver_torque, brake_torque=None, strict=true, lateral_accel=None, longitudinal_accel=None))]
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
        longitudinal_accel: Option<f64>,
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
            longitudinal_accel,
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
pub(crate) struct PyQpRunner {
    inner: rollcore::qp::QpRunner,
    n_p: usize,
    n_c: usize,
}

#[pymethods]
impl PyQpRunner {
    #[new]
    fn new(vehicle: &Bound<'_, PyAny>, tuning: &Bound<'_, PyAny>) -> PyResult<Self> {
        let (v, t) = vehicle_and_tuning(vehicle, tuning)?;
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

