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
//! friction μ.

use crate::params::{VehicleParams, G};

/// Which lateral tyre the prediction model uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum TyreModel {
    /// The paper's eq. 12, F = C_α·α, as printed.
    Linear,
    /// An axle brush tyre linearised at the current slip angle (affine, see the module doc).
    Brush,
}

crate::schema::choices!(TyreModel {
    Linear = "linear",
    Brush = "brush",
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
    /// friction `mu` = (front, rear) [-]; static axle loads.
    pub fn brush(p: &VehicleParams, mu: (f64, f64), af0: f64, ar0: f64) -> Self {
        let (fzf, fzr) = static_axle_loads(p);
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
            let t = AxleTyres::brush(&p, (1.0, 1.0), af, ar);
            let (fzf, fzr) = static_axle_loads(&p);
            assert!((t.c_f * af + t.d_f - brush(p.c_alpha_f, fzf, af).0).abs() < 1e-9);
            assert!((t.c_r * ar + t.d_r - brush(p.c_alpha_r, fzr, ar).0).abs() < 1e-9);
        }
        assert_eq!(AxleTyres::brush(&p, (1.0, 1.0), 0.0, 0.0), AxleTyres::linear(&p));
    }
}
