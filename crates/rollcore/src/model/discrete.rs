//! The discrete prediction model (eq. 17): the step's direct path from an operating point
//! (`discrete_model_into`), `ContinuousModel::discretise` (eq. B.6), and the range and
//! finiteness checks around the zero-order hold.

use nalgebra::{Matrix6, Matrix6x5, RowVector6, Vector6};

use super::zoh::zoh_in_place;
use super::{continuous_model, continuous_parts, ContinuousModel, DiscreteModel, OperatingPoint};
use crate::error::{Result, RollError};
use crate::params::VehicleParams;
use crate::tyre::AxleTyres;

/// The discrete model at an operating point written into `out` with no continuous model on the
/// way (the MPC step's path: A, B, d are built in Φ's, Γ's and e's storage, E⁻¹ and the ZOH
/// applied there). `couple` adjusts E as `mpc::couple_lateral_roll` does. The same numbers as
/// `continuous_model_with(…)` → `discretise_into`, bit for bit (tested).
pub fn discrete_model_into(
    p: &VehicleParams,
    op: &OperatingPoint,
    tyres: &AxleTyres,
    couple: Option<(f64, f64)>,
    ts: f64,
    out: &mut DiscreteModel,
) -> Result<()> {
    check_ts(ts)?;
    let parts = (&mut out.a, &mut out.b, &mut out.c, &mut out.e, &mut out.y0);
    let mut es = continuous_parts(p, op, tyres, parts)?;
    if let Some((e14, e44)) = couple {
        (es.e14, es.e44) = (e14, e44);
    }
    if !es.solve_in_place(&mut out.a, &mut out.b, &mut out.e) {
        return Err(RollError::SolverSetup("E is singular".into()));
    }
    zoh_checked(ts, out)
}

fn check_ts(ts: f64) -> Result<()> {
    if !(ts.is_finite() && ts > 0.0) {
        return Err(RollError::InvalidInput {
            field: "ts",
            value: ts,
            reason: "must be finite and > 0",
        });
    }
    Ok(())
}

/// The ZOH of `out`'s continuous (E⁻¹A, E⁻¹B, E⁻¹d) over `ts`, in place, with the range and
/// finiteness checks.
fn zoh_checked(ts: f64, out: &mut DiscreteModel) -> Result<()> {
    // e^‖M‖ must not overflow. At T_s = 20 ms, max|A_c·T_s| is about 2 at 2 m/s (the
    // controller's min_speed) and 13 at 0.3 m/s; beyond 100 the model is far outside its
    // validity anyway.
    let norm = ts * abs_max([out.a.as_slice(), out.b.as_slice()]);
    if !(norm.is_finite() && norm < 100.0) {
        return Err(RollError::InvalidInput {
            field: "operating point",
            value: norm,
            reason: "the model's matrices are not finite or beyond the discretisation's range",
        });
    }
    zoh_in_place(ts, &mut out.a, &mut out.b, &mut out.e);
    if !all_finite([out.a.as_slice(), out.b.as_slice(), out.e.as_slice()]) {
        return Err(RollError::InvalidInput {
            field: "operating point",
            value: norm,
            reason: "the discretised model is not finite",
        });
    }
    Ok(())
}

/// Whether every entry is finite: a value is not when its exponent bits are all ones, and an
/// OR over the bits needs no early exit, so it runs as a vector loop. (nalgebra's element
/// iterator and `all`'s short circuit made these checks 2.4 k instructions of a
/// 33 k-instruction step.) Out of line with one loop for the parts: inlined,
/// each part's length unrolled its own copy (17 code lines more on the step's path).
#[inline(never)]
fn all_finite(parts: [&[f64]; 3]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    // (bits & EXP) + 2⁵² carries into the sign bit exactly when the exponent is all ones (inf,
    // NaN): an AND, an ADD and an OR an entry, which the baseline's 128-bit integer ops
    // vectorise (a 64-bit compare per entry does not exist before SSE4.1 and stayed scalar)
    let mut bad = 0u64;
    for p in parts {
        bad = p.iter().fold(bad, |acc, v| acc | ((v.to_bits() & EXP) + (1 << 52)));
    }
    bad >> 63 == 0
}

/// max |v| over the parts (NaN ignored, as `f64::max` does; the finiteness check after the ZOH
/// catches it). Out of line for the reason `all_finite` is.
#[inline(never)]
fn abs_max(parts: [&[f64]; 2]) -> f64 {
    // four running maxima, one vector register: a maximum is exact and ignores NaN in any
    // order, so the lanes give one running maximum's value to the bit
    let mut m = [0.0f64; 4];
    for p in parts {
        let mut quads = p.chunks_exact(4);
        for q in &mut quads {
            for l in 0..4 {
                m[l] = m[l].max(q[l].abs());
            }
        }
        for (l, v) in quads.remainder().iter().enumerate() {
            m[l] = m[l].max(v.abs());
        }
    }
    m[0].max(m[1]).max(m[2].max(m[3]))
}

impl ContinuousModel {
    /// Step-invariant (zero-order hold) discretisation, eq. B.6: the top blocks of
    /// exp([[A_c, B_c], [0, 0]]·T_s).
    pub fn discretise(&self, ts: f64) -> Result<DiscreteModel> {
        let mut out = DiscreteModel::zeros();
        self.discretise_into(ts, &mut out)?;
        Ok(out)
    }

    /// `discretise` written into `out` (the step's path: no model is copied on the way).
    pub fn discretise_into(&self, ts: f64, out: &mut DiscreteModel) -> Result<()> {
        check_ts(ts)?;
        // E⁻¹A, E⁻¹B, E⁻¹d straight into the output's blocks; the ZOH maps them in place
        self.explicit_into(&mut out.a, &mut out.b, &mut out.e)?;
        zoh_checked(ts, out)?;
        (out.c, out.y0) = (self.c, self.y0);
        Ok(())
    }
}

impl DiscreteModel {
    /// All zero (a buffer for `ContinuousModel::discretise_into`).
    pub fn zeros() -> Self {
        Self { a: Matrix6::zeros(), b: Matrix6x5::zeros(), c: RowVector6::zeros(), e: Vector6::zeros(), y0: 0.0 }
    }
}

/// The discrete prediction model at an operating point (docs/theory.md §10 `prediction_model`).
pub fn prediction_model(
    p: &VehicleParams,
    u0: f64,
    v0: f64,
    r0: f64,
    steer: f64,
    ts: f64,
) -> Result<DiscreteModel> {
    continuous_model(p, u0, v0, r0, steer)?.discretise(ts)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bit test against `f64::is_finite` on the values at its edges, in each of the parts.
    #[test]
    fn all_finite_is_is_finite() {
        let edge = [0.0, -0.0, 1.0, f64::MAX, f64::MIN, f64::MIN_POSITIVE, 5e-324, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        for v in edge {
            for part in 0..3 {
                // A, B and d's lengths, the value at the last entry of one of them
                let mut bufs = [vec![1.0; 36], vec![1.0; 30], vec![1.0; 6]];
                *bufs[part].last_mut().unwrap() = v;
                assert_eq!(all_finite([&bufs[0], &bufs[1], &bufs[2]]), v.is_finite(), "{v} in part {part}");
            }
        }
    }

    /// The four-lane maximum is the one running maximum of `f64::max`, to the bit, with NaNs,
    /// zeros of both signs and infinities among the entries, at every length of the parts.
    #[test]
    fn abs_max_is_the_running_maximum() {
        let vals = [0.0, -0.0, 1.5, -7.25, f64::NAN, 3e300, -f64::INFINITY, 5e-324, -2.0, 0.5];
        for len_a in 0..12 {
            for shift in 0..vals.len() {
                let a: Vec<f64> = (0..len_a).map(|i| vals[(i * 7 + shift) % vals.len()]).collect();
                let b: Vec<f64> = (0..(11 - len_a)).map(|i| vals[(i * 3 + shift + 1) % vals.len()]).collect();
                let want = a.iter().chain(&b).fold(0.0f64, |m, v| m.max(v.abs()));
                assert_eq!(abs_max([&a, &b]).to_bits(), want.to_bits(), "{a:?} {b:?}");
            }
        }
    }
}
