//! Online estimate of the axles' peak friction for the brush tyre of the prediction model
//! (docs/theory.md, "Friction from the measured axle forces").
//!
//! The lateral axle forces follow from two measured quantities: the lateral acceleration and the
//! yaw acceleration, less the motors' yaw moment (eq. 9–10 solved for the forces),
//!
//! ```text
//! L·F_f·cos δ = L_r·m·a_y + I_z·ṙ − M_z,    L·F_r = L_f·m·a_y − I_z·ṙ + M_z.
//! ```
//!
//! Beside the kinematic slip angle of the same axle, a force visibly below the linear tyre
//! (ρ = F/(C_α·α) < `RHO_INFORMATIVE`) fixes μ through the brush curve in closed form: with
//! q = C_α·|α|/(3·F_z) and y = |α|/α_sl = q/μ, 1 − y + y²/3 = ρ gives
//! y = 3/2·(1 − √(1 − 4(1 − ρ)/3)); a sliding axle (ρ ≤ 1/3) gives μ = |F|/F_z directly. Near
//! the linear range the force says nothing about μ, and the estimate keeps its value.
//!
//! The estimate never goes below the prior (the tuning's μ, dry asphalt): for roll-over the
//! dangerous error is a model with *less* lateral force than the road gives (it under-predicts
//! the RI), and a road with less friction than the prior cannot roll a passenger car over anyway
//! (its lateral acceleration stays below μ·g); there the prior over-predicts the force, which
//! errs toward intervening. On our plant an estimate allowed to fall converged in the fishhook's
//! hold to the axles' effective 0.9 and let the transient RI peak higher (docs/theory.md).

use crate::params::{VehicleParams, G};
use crate::tyre::static_axle_loads;

/// Time constant of the estimate [s]: slower than the tyres' relaxation (≈ 25 ms at 50 mph),
/// faster than a fishhook's first steer (≈ 0.25 s).
pub const TAU: f64 = 0.1;
/// Force ratio F/(C_α·α) below which an axle is past its linear range enough to tell μ.
pub const RHO_INFORMATIVE: f64 = 0.8;
/// Smallest slip angle that is read [rad] (1°): below, the ratio is the sensors' noise.
pub const MIN_SLIP: f64 = 0.0175;
/// Largest slip-angle rate at which an axle is read [rad/s] (6°/s): faster, the force still lags
/// the kinematic slip by the tyre's relaxation and would read as too little friction.
pub const MAX_SLIP_RATE: f64 = 0.1;
/// Range of the estimate [-]: ice to a racing surface.
pub const MU_RANGE: (f64, f64) = (0.2, 1.6);

/// Per-axle friction estimate, allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionEstimator {
    prior: f64,
    /// Current estimate (front, rear) [-].
    pub mu: (f64, f64),
    prev_yaw_rate: Option<f64>,
    prev_slip: (f64, f64),
}

/// μ that puts the brush curve of an axle (stiffness `c` [N/rad], load `fz` [N]) through the
/// force `f` [N] at slip `alpha` [rad]; None where the pair says nothing about μ.
pub fn mu_from_force(c: f64, fz: f64, alpha: f64, f: f64) -> Option<f64> {
    if alpha.abs() < MIN_SLIP || f * alpha <= 0.0 || !(fz > 0.0) {
        return None;
    }
    let rho = f.abs() / (c * alpha.abs());
    if rho >= RHO_INFORMATIVE {
        return None;
    }
    if rho <= 1.0 / 3.0 {
        return Some(f.abs() / fz);
    }
    let y = 1.5 * (1.0 - (1.0 - 4.0 * (1.0 - rho) / 3.0).sqrt());
    let q = c * alpha.abs() / (3.0 * fz);
    Some(q / y)
}

impl FrictionEstimator {
    pub fn new(prior: f64) -> Self {
        Self { prior, mu: (prior, prior), prev_yaw_rate: None, prev_slip: (0.0, 0.0) }
    }

    /// Back to the prior (a new run, another road).
    pub fn reset(&mut self) {
        self.mu = (self.prior, self.prior);
        self.prev_yaw_rate = None;
    }

    /// One sample `dt` [s] after the previous one: yaw rate [rad/s], lateral acceleration of the
    /// vehicle (without gravity) [m/s²], steer [rad], the motors' yaw moment [N·m] and the axles'
    /// kinematic slip angles [rad].
    #[allow(clippy::too_many_arguments)]
    pub fn update(&mut self, p: &VehicleParams, dt: f64, yaw_rate: f64, a_y: f64, steer: f64, m_z: f64, af: f64, ar: f64) {
        let prev = self.prev_yaw_rate.replace(yaw_rate);
        let (af_prev, ar_prev) = std::mem::replace(&mut self.prev_slip, (af, ar));
        let Some(r_prev) = prev else { return };
        if !(dt > 0.0 && a_y.is_finite()) {
            return;
        }
        let r_dot = (yaw_rate - r_prev) / dt;
        let l = p.wheelbase();
        let ff = (p.l_r * p.m * a_y + p.i_z * r_dot - m_z) / (l * steer.cos().max(0.5));
        let fr = (p.l_f * p.m * a_y - p.i_z * r_dot + m_z) / l;
        let (fzf, fzr) = static_axle_loads(p);
        let k = (dt / TAU).min(1.0);
        let (lo, hi) = (MU_RANGE.0.max(self.prior), MU_RANGE.1.max(self.prior));
        let steady = |a: f64, a_prev: f64| (a - a_prev).abs() <= MAX_SLIP_RATE * dt;
        if let (Some(m), true) = (mu_from_force(p.c_alpha_f, fzf, af, ff), steady(af, af_prev)) {
            self.mu.0 = (self.mu.0 + k * (m.clamp(lo, hi) - self.mu.0)).clamp(lo, hi);
        }
        if let (Some(m), true) = (mu_from_force(p.c_alpha_r, fzr, ar, fr), steady(ar, ar_prev)) {
            self.mu.1 = (self.mu.1 + k * (m.clamp(lo, hi) - self.mu.1)).clamp(lo, hi);
        }
    }
}

/// The accelerometer's a_y (which carries g·sin φ, docs/theory.md §3) less gravity: the vehicle's lateral
/// acceleration [m/s²].
pub fn lateral_accel_from_sensor(a_y_sensor: f64, roll: f64) -> f64 {
    (a_y_sensor - G * roll.sin()) / roll.cos().max(0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tyre::brush;

    #[test]
    fn inverts_the_brush_curve() {
        let (c, fz) = (1.1e5, 11_000.0);
        for &mu in &[0.4, 0.8, 1.0, 1.3] {
            let a_sl = 3.0 * mu * fz / c;
            for &x in &[0.5, 0.7, 0.9, 1.5] {
                let a = x * a_sl;
                let f = brush(c, mu * fz, a).0;
                let got = mu_from_force(c, fz, a, f).expect("informative");
                assert!((got - mu).abs() < 1e-9, "mu {mu} x {x}: {got}");
                let got = mu_from_force(c, fz, -a, -f).expect("informative");
                assert!((got - mu).abs() < 1e-9);
            }
            // the linear range and a force against the slip say nothing
            assert_eq!(mu_from_force(c, fz, 0.1 * a_sl, brush(c, mu * fz, 0.1 * a_sl).0), None);
            assert_eq!(mu_from_force(c, fz, 0.05, -100.0), None);
        }
    }

    #[test]
    fn converges_on_a_steady_turn_at_the_limit() {
        // a car on μ = 0.7 turning steadily with the front axle sliding
        let p = VehicleParams::paper_equinox();
        let (fzf, fzr) = static_axle_loads(&p);
        let mu = 0.7;
        let af = 2.0 * 3.0 * mu * fzf / p.c_alpha_f;
        let ff = mu * fzf;
        // steady: no yaw acceleration, so L_f·F_f = L_r·F_r and m·a_y = F_f + F_r
        let fr = p.l_f * ff / p.l_r;
        let a_y = (ff + fr) / p.m;
        let ar = 0.9 * 3.0 * mu * fzr / p.c_alpha_r;
        let mut est = FrictionEstimator::new(0.5);
        for _ in 0..100 {
            est.update(&p, 0.02, 0.4, a_y, 0.0, 0.0, af, ar);
        }
        assert!((est.mu.0 - mu).abs() < 1e-3, "front {}", est.mu.0);
        est.reset();
        assert_eq!(est.mu, (0.5, 0.5));
        // below the prior the estimate stays at the prior
        let mut est = FrictionEstimator::new(1.0);
        for _ in 0..100 {
            est.update(&p, 0.02, 0.4, a_y, 0.0, 0.0, af, ar);
        }
        assert_eq!(est.mu.0, 1.0);
    }
}
