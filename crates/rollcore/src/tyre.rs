//! Axle tyre curves of the prediction model (docs/theory.md, "Tyre model of the prediction").
//!
//! The paper's model (eq. 12) uses a linear tyre F_y = C_α·α. It predicts the force well below
//! the tyre's peak and far too much beyond it: at 10° front slip about twice what the road gives.
//! The `Brush` model keeps the model linear in its states but linearises an axle brush tyre
//! (Fiala, parabolic pressure) at the current kinematic slip angle α₀ of each axle:
//!
//! ```text
//! F(α)  = C·α·(1 − |α|/α_sl + α²/(3·α_sl²))   for |α| < α_sl = 3·μ·F_z/C,  μ·F_z·sign(α) beyond
//! F'(α) = C·(1 − |α|/α_sl)²                    (0 beyond α_sl)
//! F(α) ≈ F'(α₀)·α + (F(α₀) − F'(α₀)·α₀)        (the affine line the model uses)
//! ```
//!
//! Only numbers the controller already has enter it: the axle's cornering stiffness C (the
//! slope at zero slip, as in eq. 12), its static load F_z from m, L_f, L_r, and the road's peak
//! friction μ. `BrushAx` takes F_z from the static load shifted by the longitudinal load transfer
//! m·a_x·h/L (braking loads the front axle and unloads the rear; C stays, the peak μ·F_z moves):
//! a car braked in a turn has a front axle that gives more than μ times its static load and a
//! rear axle that gives less (docs/theory.md, "The brush tyre option").

use crate::params::{VehicleParams, G};

/// Which lateral tyre the prediction model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum TyreModel {
    /// The paper's eq. 12, F = C_α·α, as printed.
    Linear,
    /// An axle brush tyre linearised at the current slip angle (affine, see the module doc).
    Brush,
    /// The brush tyre at the axle loads of the longitudinal load transfer (the measured a_x,
    /// else the torques applied last step).
    BrushAx,
}

crate::schema::choices!(TyreModel {
    Linear = "linear",
    Brush = "brush",
    BrushAx = "brush_ax",
});

/// The affine axle forces F_i ≈ c_i·α_i + d_i the model uses, per axle (front, rear).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxleTyres {
    /// Slope of the front and rear axle force in α [N/rad].
    pub c_f: f64,
    pub c_r: f64,
    /// Offset of the affine line at α = 0 [N].
    pub d_f: f64,
    pub d_r: f64,
}

impl AxleTyres {
    /// The paper's linear tyres: slopes C_αf, C_αr, no offset.
    pub fn linear(p: &VehicleParams) -> Self {
        Self { c_f: p.c_alpha_f, c_r: p.c_alpha_r, d_f: 0.0, d_r: 0.0 }
    }

    /// The brush tyres linearised at the axle slip angles (af0, ar0) [rad] for the axles' peak
    /// friction `mu` = (front, rear) [-] at the axle loads `fz` = (front, rear) [N]
    /// (`static_axle_loads`, `axle_loads`).
    pub fn brush(p: &VehicleParams, mu: (f64, f64), fz: (f64, f64), af0: f64, ar0: f64) -> Self {
        let (fzf, fzr) = fz;
        let (ff, sf) = brush(p.c_alpha_f, mu.0 * fzf, af0);
        let (fr, sr) = brush(p.c_alpha_r, mu.1 * fzr, ar0);
        Self { c_f: sf, c_r: sr, d_f: ff - sf * af0, d_r: fr - sr * ar0 }
    }
}

/// Static axle loads (front, rear) [N].
pub fn static_axle_loads(p: &VehicleParams) -> (f64, f64) {
    let l = p.wheelbase();
    (p.m * G * p.l_r / l, p.m * G * p.l_f / l)
}

/// Axle loads (front, rear) [N] at longitudinal acceleration `a_x` [m/s²]: the static loads,
/// m·a_x·h/L moved from the front to the rear (h the whole car's C.G. height), each within
/// [0, m·g]; a non-finite `a_x` counts as 0.
pub fn axle_loads(p: &VehicleParams, a_x: f64) -> (f64, f64) {
    let (fzf, fzr) = static_axle_loads(p);
    if !a_x.is_finite() {
        return (fzf, fzr);
    }
    let shift = p.m * a_x * p.h_cg / p.wheelbase();
    let total = fzf + fzr;
    ((fzf - shift).max(0.0).min(total), (fzr + shift).max(0.0).min(total))
}

/// Brush tyre force [N] and slope [N/rad] at slip angle `alpha` [rad], for cornering stiffness
/// `c` [N/rad] and peak force `f_max` = μ·F_z [N].
pub fn brush(c: f64, f_max: f64, alpha: f64) -> (f64, f64) {
    if !(f_max > 0.0) {
        return (0.0, 0.0);
    }
    let a_sl = 3.0 * f_max / c;
    let x = alpha.abs() / a_sl;
    if x >= 1.0 {
        return (f_max * alpha.signum(), 0.0);
    }
    let force = c * alpha * (1.0 - x + x * x / 3.0);
    let slope = c * (1.0 - x) * (1.0 - x);
    (force, slope)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brush_slope_is_the_derivative_and_the_peak_is_mu_fz() {
        let (c, fm) = (1.2e5, 9000.0);
        let a_sl = 3.0 * fm / c;
        // slope against a central difference over the whole curve, both signs (rel. 1e-6)
        for i in -50..=50 {
            let a = 1.2 * a_sl * i as f64 / 50.0;
            let h = 1e-7;
            let fd = (brush(c, fm, a + h).0 - brush(c, fm, a - h).0) / (2.0 * h);
            let s = brush(c, fm, a).1;
            assert!((fd - s).abs() <= 1e-6 * c, "alpha {a}: slope {s} vs {fd}");
        }
        // continuity at the sliding limit and odd symmetry
        assert!((brush(c, fm, a_sl * (1.0 - 1e-12)).0 - fm).abs() < 1e-6);
        assert_eq!(brush(c, fm, 2.0 * a_sl).0, fm);
        assert_eq!(brush(c, fm, -0.03).0, -brush(c, fm, 0.03).0);
        // small slip: the linear tyre
        assert!((brush(c, fm, 1e-6).0 - c * 1e-6).abs() < 1e-9 * c);
    }

    #[test]
    fn affine_line_touches_the_curve_at_the_operating_slip() {
        let p = VehicleParams::paper_equinox();
        for &(af, ar) in &[(0.0, 0.0), (0.05, 0.02), (-0.12, -0.06), (0.3, 0.2)] {
            let t = AxleTyres::brush(&p, (1.0, 1.0), static_axle_loads(&p), af, ar);
            let (fzf, fzr) = static_axle_loads(&p);
            assert!((t.c_f * af + t.d_f - brush(p.c_alpha_f, fzf, af).0).abs() < 1e-9);
            assert!((t.c_r * ar + t.d_r - brush(p.c_alpha_r, fzr, ar).0).abs() < 1e-9);
        }
        assert_eq!(AxleTyres::brush(&p, (1.0, 1.0), static_axle_loads(&p), 0.0, 0.0), AxleTyres::linear(&p));
    }

    /// Braking at a_x moves m·a_x·h/L of load to the front, the total kept (1e-9 relative);
    /// a front axle so loaded gives more force at a large slip, the rear less.
    #[test]
    fn axle_loads_follow_the_longitudinal_load_transfer() {
        let p = VehicleParams::paper_equinox();
        let (f0, r0) = static_axle_loads(&p);
        let (f, r) = axle_loads(&p, -5.0);
        let shift = p.m * 5.0 * p.h_cg / p.wheelbase();
        assert!((f - (f0 + shift)).abs() < 1e-9 * f0 && (r - (r0 - shift)).abs() < 1e-9 * r0);
        assert!(((f + r) - (f0 + r0)).abs() < 1e-9 * (f0 + r0));
        assert_eq!(axle_loads(&p, 0.0), (f0, r0));
        assert_eq!(axle_loads(&p, f64::NAN), (f0, r0));
        // no axle carries less than nothing or more than the car
        assert_eq!(axle_loads(&p, -1e3), (f0 + r0, 0.0));
        let (a, b) = (0.15, 0.10);
        let braked = AxleTyres::brush(&p, (1.0, 1.0), (f, r), a, b);
        let still = AxleTyres::brush(&p, (1.0, 1.0), (f0, r0), a, b);
        assert!(braked.c_f * a + braked.d_f > still.c_f * a + still.d_f);
        assert!(braked.c_r * b + braked.d_r < still.c_r * b + still.d_r);
    }
}
