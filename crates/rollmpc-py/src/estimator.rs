//! The roll-angle estimator's class, `RollEstimator`.

use pyo3::prelude::*;

use rollcore::EstimatorInput;

use crate::convert::*;

/// Roll-angle estimator of paper §2 (docs/theory.md §3). Call `update` at the IMU rate.
#[pyclass(module = "rollmpc._core", name = "RollEstimator")]
pub(crate) struct PyRollEstimator {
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

