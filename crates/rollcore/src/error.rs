//! The one error type of the core. Every public fallible function returns it; the Python
//! bindings turn it into `ValueError` (bad parameter or input) or `RuntimeError` (solver set-up).

use thiserror::Error;

/// Everything that can go wrong outside the control loop. The loop itself reports solver
/// failures through [`crate::mpc::MpcStatus`], never through this type.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum RollError {
    /// A parameter (vehicle, tuning) is out of its physical or admissible range.
    #[error("invalid parameter {field} = {value:?}: {reason}")]
    InvalidParameter {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// A run-time input (state, torque, time step) is not usable.
    #[error("invalid input {field} = {value:?}: {reason}")]
    InvalidInput {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// An array argument has the wrong number of elements.
    #[error("{field} must have {expected} elements, got {got}")]
    WrongLength {
        field: &'static str,
        expected: usize,
        got: usize,
    },
    /// The QP solver could not be built (should not happen with validated parameters).
    #[error("QP solver set-up failed: {0}")]
    SolverSetup(String),
}

pub type Result<T> = std::result::Result<T, RollError>;

/// Checks that `value` is finite, naming `field` otherwise.
pub(crate) fn finite_input(field: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(RollError::InvalidInput {
            field,
            value,
            reason: "must be finite",
        })
    }
}

/// Checks that a run-time input is finite and within the physically admissible [lo, hi] (a
/// vehicle does not yaw at 1e300 rad/s; such a value is a broken sensor or a bug upstream).
pub(crate) fn input_in(field: &'static str, value: f64, lo: f64, hi: f64) -> Result<f64> {
    finite_input(field, value)?;
    if value < lo || value > hi {
        return Err(RollError::InvalidInput {
            field,
            value,
            reason: "outside the physically admissible range",
        });
    }
    Ok(value)
}

/// Checks a parameter with a predicate; non-finite values always fail.
pub(crate) fn check_param(
    field: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<()> {
    if !value.is_finite() {
        return Err(RollError::InvalidParameter {
            field,
            value,
            reason: "must be finite",
        });
    }
    if ok {
        Ok(())
    } else {
        Err(RollError::InvalidParameter {
            field,
            value,
            reason,
        })
    }
}
