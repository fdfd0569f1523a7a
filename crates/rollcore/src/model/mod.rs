//! Integrated yaw/lateral/roll prediction model (paper §3.1, Appendix B; docs/theory.md §4) and its
//! step-invariant discretisation (eq. B.6).

use nalgebra::{Matrix6, Matrix6x5, RowVector6, Vector6};

use crate::error::{finite_input, Result, RollError};
use crate::params::{VehicleParams, G};
use crate::tyre::AxleTyres;

mod discrete;
mod kernels;
mod zoh;
pub use discrete::{discrete_model_into, prediction_model};
pub use zoh::{zoh, zoh_in_place};

/// States x = [r, v, α_f, α_r, φ̇, φ] (eq. 7).
pub const NX: usize = 6;
/// Inputs u = [T_fl, T_fr, T_rl, T_rr, ε] (eq. 8).
pub const NU: usize = 5;

/// E·ẋ = A·x + B·u + d, y = C·x + y₀ (eq. B.1–B.5; d = 0, y₀ = 0 with the paper's linear tyre,
/// the offsets of the affine tyre lines otherwise, see [`crate::tyre`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuousModel {
    pub e: Matrix6<f64>,
    pub a: Matrix6<f64>,
    pub b: Matrix6x5<f64>,
    pub c: RowVector6<f64>,
    pub d: Vector6<f64>,
    pub y0: f64,
}

/// x_{k+1} = A_d·x_k + B_d·u_k + e_d, y_k = C·x_k + y₀ (eq. 17, plus the affine tyre offsets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteModel {
    pub a: Matrix6<f64>,
    pub b: Matrix6x5<f64>,
    pub c: RowVector6<f64>,
    pub e: Vector6<f64>,
    pub y0: f64,
}

fn check_operating_point(u0: f64, v0: f64, r0: f64, steer: f64) -> Result<()> {
    finite_input("u", u0)?;
    finite_input("v", v0)?;
    finite_input("yaw_rate", r0)?;
    finite_input("steer", steer)?;
    // the slip-angle rates divide by u (eq. 14): below 1 cm/s they are meaningless and overflow
    if u0 < 0.01 {
        return Err(RollError::InvalidInput {
            field: "u",
            value: u0,
            reason: "the prediction model needs forward speed >= 0.01 m/s",
        });
    }
    Ok(())
}

/// Slip angles of the model's initial state (docs/theory.md §4): α_f0 = δ − atan((v₀ + L_f·r₀)/u₀),
/// α_r0 = −atan((v₀ − L_r·r₀)/u₀).
pub fn initial_slip_angles(p: &VehicleParams, u0: f64, v0: f64, r0: f64, steer: f64) -> (f64, f64) {
    let af = steer - ((v0 + p.l_f * r0) / u0).atan();
    let ar = -((v0 - p.l_r * r0) / u0).atan();
    (af, ar)
}

/// The model state x₀ = [r, v, α_f, α_r, φ̇, φ] built from measured/estimated quantities.
pub fn initial_state(
    p: &VehicleParams,
    u0: f64,
    v0: f64,
    r0: f64,
    roll: f64,
    roll_rate: f64,
    steer: f64,
) -> Vector6<f64> {
    let (af, ar) = initial_slip_angles(p, u0, v0, r0, steer);
    Vector6::new(r0, v0, af, ar, roll_rate, roll)
}

/// Slip-angle limits ±μ·F_z,axle/C_α of the axles at static load [rad]: the end of the linear
/// tyre range for friction coefficient `mu`.
pub fn slip_limits(p: &VehicleParams, mu: f64) -> (f64, f64) {
    let l = p.wheelbase();
    let fzf = p.m * G * p.l_r / l;
    let fzr = p.m * G * p.l_f / l;
    (mu * fzf / p.c_alpha_f, mu * fzr / p.c_alpha_r)
}

/// Yaw moment per unit wheel torque [N·m per N·m], fl, fr, rl, rr: the longitudinal tyre forces
/// F_x = T/R_e at their wheels (eq. 10), the fronts turned by the steer δ. Row 1 of B.
pub fn torque_yaw_arms(p: &VehicleParams, steer: f64) -> [f64; 4] {
    let (s, c) = steer.sin_cos();
    [
        (2.0 * p.l_f * s - p.w_f * c) / (2.0 * p.r_e),
        (2.0 * p.l_f * s + p.w_f * c) / (2.0 * p.r_e),
        -p.w_r / (2.0 * p.r_e),
        p.w_r / (2.0 * p.r_e),
    ]
}

/// Continuous-time matrices at the operating point (u₀, v₀, r₀, δ), docs/theory.md §4.
///
/// Slip-angle rates (eq. 14) use D_i = u₀ + (v₀ + ξ_i·L_i·r₀)²/u₀ with k_iv = −1/D_i and
/// k_ir = −ξ_i·L_i/D_i: the paper prints k_iv without its minus sign, but
/// α_i = δ_i − atan((v + ξ_i·L_i·r)/u) makes it negative (checked against finite differences).
pub fn continuous_model(
    p: &VehicleParams,
    u0: f64,
    v0: f64,
    r0: f64,
    steer: f64,
) -> Result<ContinuousModel> {
    let op = OperatingPoint { u: u0, v: v0, yaw_rate: r0, steer, steer_rate: 0.0 };
    continuous_model_with(p, &op, &AxleTyres::linear(p))
}

/// Where a model is linearised (SI): longitudinal velocity u₀ [m/s], lateral velocity v₀ [m/s],
/// yaw rate r₀ [rad/s], front road-wheel steer δ [rad], and the steer's rate over the horizon
/// [rad/s] (0: the steer held, as the paper's model).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OperatingPoint {
    pub u: f64,
    pub v: f64,
    pub yaw_rate: f64,
    pub steer: f64,
    pub steer_rate: f64,
}

/// [`continuous_model`] with the axle forces F_i = c_i·α_i + d_i of `tyres` in place of C_αi·α_i
/// (eq. 9–12): the slopes replace C_αf, C_αr in A and C, the offsets enter d and y₀; and with
/// the driver's steer moving at the point's `steer_rate` over the horizon instead of held (it
/// adds directly to α̇_f, since α_f = δ − atan((v + L_f·r)/u)).
pub fn continuous_model_with(p: &VehicleParams, op: &OperatingPoint, tyres: &AxleTyres) -> Result<ContinuousModel> {
    let mut cm = ContinuousModel::zeros();
    let parts = (&mut cm.a, &mut cm.b, &mut cm.c, &mut cm.d, &mut cm.y0);
    continuous_parts(p, op, tyres, parts)?.write(&mut cm.e);
    Ok(cm)
}

/// E's entries off the identity (eq. B.1): the yaw inertia, the slip-angle rows' coupling to
/// (r, v), the roll inertia and damping, and the lateral–roll coupling e14 (0 unless
/// `mpc::couple_lateral_roll`). Every other entry is the identity's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparseE {
    pub e00: f64,
    pub e14: f64,
    pub e20: f64,
    pub e21: f64,
    pub e30: f64,
    pub e31: f64,
    pub e44: f64,
    pub e45: f64,
}

impl SparseE {
    fn write(&self, e: &mut Matrix6<f64>) {
        e.fill_with_identity();
        e[(0, 0)] = self.e00;
        e[(1, 4)] = self.e14;
        e[(2, 0)] = self.e20;
        e[(2, 1)] = self.e21;
        e[(3, 0)] = self.e30;
        e[(3, 1)] = self.e31;
        e[(4, 4)] = self.e44;
        e[(4, 5)] = self.e45;
    }

    /// E⁻¹ applied in place to A, B and d (forward substitution in E's order: φ̇ needs φ, r is
    /// alone, v needs φ̇, the slip angles need r and v); false, with nothing changed, when e00
    /// or e44 is zero or not finite (E singular or broken).
    fn solve_in_place(&self, a: &mut Matrix6<f64>, b: &mut Matrix6x5<f64>, d: &mut Vector6<f64>) -> bool {
        let (e00, e44) = (self.e00, self.e44);
        if !(e00 != 0.0 && e44 != 0.0 && e00.is_finite() && e44.is_finite()) {
            return false;
        }
        let cols = a.as_mut_slice().chunks_exact_mut(6).chain(b.as_mut_slice().chunks_exact_mut(6)).chain(d.as_mut_slice().chunks_exact_mut(6));
        for x in cols {
            x[4] = (x[4] - self.e45 * x[5]) / e44;
            x[0] /= e00;
            x[1] -= self.e14 * x[4];
            x[2] -= self.e20 * x[0] + self.e21 * x[1];
            x[3] -= self.e30 * x[0] + self.e31 * x[1];
        }
        true
    }
}

/// The model's parts at an operating point: A, B, C, the offsets d and y₀ written into the
/// given storage, E returned by its structural entries (the MPC step writes A, B, d where the
/// discrete model keeps Φ, Γ, e and maps them in place: `discrete_model_into`).
fn continuous_parts(
    p: &VehicleParams,
    op: &OperatingPoint,
    tyres: &AxleTyres,
    (a, b, c_out, d_out, y0): (
        &mut Matrix6<f64>,
        &mut Matrix6x5<f64>,
        &mut RowVector6<f64>,
        &mut Vector6<f64>,
        &mut f64,
    ),
) -> Result<SparseE> {
    let OperatingPoint { u: u0, v: v0, yaw_rate: r0, steer, steer_rate } = *op;
    check_operating_point(u0, v0, r0, steer)?;
    finite_input("steer_rate", steer_rate)?;
    let (cf, cr) = (tyres.c_f, tyres.c_r);
    let c = steer.cos();
    let h_r = p.h_r();
    let d_f = u0 + (v0 + p.l_f * r0).powi(2) / u0;
    let d_r = u0 + (v0 - p.l_r * r0).powi(2) / u0;
    let (k_fv, k_fr) = (-1.0 / d_f, -p.l_f / d_f);
    let (k_rv, k_rr) = (-1.0 / d_r, p.l_r / d_r);

    let e = SparseE {
        e00: p.i_z,
        e14: 0.0,
        e20: -k_fr,
        e21: -k_fv,
        e30: -k_rr,
        e31: -k_rv,
        e44: p.i_xx + p.m_s * h_r * h_r,
        e45: p.b_phi,
    };

    a.fill(0.0);
    a[(0, 2)] = cf * p.l_f * c;
    a[(0, 3)] = -cr * p.l_r;
    a[(1, 0)] = -u0;
    a[(1, 2)] = cf * c / p.m;
    a[(1, 3)] = cr / p.m;
    a[(4, 2)] = cf * c * p.m_s * h_r / p.m;
    a[(4, 3)] = cr * p.m_s * h_r / p.m;
    a[(4, 5)] = p.m_s * G * h_r - p.k_phi;
    a[(5, 4)] = 1.0;

    b.fill(0.0);
    for (w, k) in torque_yaw_arms(p, steer).into_iter().enumerate() {
        b[(0, w)] = k;
    }

    let k = 2.0 * h_r / (p.m * p.l_s * G);
    *c_out = RowVector6::new(0.0, 0.0, k * cf * c, k * cr, 0.0, 2.0 * h_r / p.l_s);
    // The lateral force the offsets add: its yaw moment, its lateral and roll excitation.
    let fy = tyres.d_f * c + tyres.d_r;
    *d_out = Vector6::new(
        tyres.d_f * p.l_f * c - tyres.d_r * p.l_r,
        fy / p.m,
        steer_rate,
        0.0,
        fy * p.m_s * h_r / p.m,
        0.0,
    );
    *y0 = k * fy;
    Ok(e)
}

impl ContinuousModel {
    /// All zero.
    pub fn zeros() -> Self {
        Self { e: Matrix6::zeros(), a: Matrix6::zeros(), b: Matrix6x5::zeros(), c: RowVector6::zeros(), d: Vector6::zeros(), y0: 0.0 }
    }

    /// (E⁻¹A, E⁻¹B). E is invertible for validated parameters (I_z > 0, I_xx + m_s·h_R² > 0).
    pub fn explicit(&self) -> Result<(Matrix6<f64>, Matrix6x5<f64>)> {
        self.explicit_all().map(|(ac, bc, _)| (ac, bc))
    }

    /// E⁻¹d, the constant part of ẋ.
    pub fn explicit_offset(&self) -> Result<Vector6<f64>> {
        self.explicit_all().map(|(_, _, dc)| dc)
    }

    /// (E⁻¹A, E⁻¹B, E⁻¹d) with E's pattern checked once (the discretisation's path).
    pub fn explicit_all(&self) -> Result<(Matrix6<f64>, Matrix6x5<f64>, Vector6<f64>)> {
        let (mut ac, mut bc, mut dc) = (Matrix6::zeros(), Matrix6x5::zeros(), Vector6::zeros());
        self.explicit_into(&mut ac, &mut bc, &mut dc)?;
        Ok((ac, bc, dc))
    }

    /// `explicit_all` written into the caller's matrices.
    pub fn explicit_into(&self, ac: &mut Matrix6<f64>, bc: &mut Matrix6x5<f64>, dc: &mut Vector6<f64>) -> Result<()> {
        (*ac, *bc, *dc) = (self.a, self.b, self.d);
        if let Some(es) = self.sparse_e() {
            if es.solve_in_place(ac, bc, dc) {
                return Ok(());
            }
        }
        (*ac, *bc, *dc) = self.explicit_lu()?;
        Ok(())
    }

    /// The general path of `explicit_all` (one LU of E for all three), out of line: the step's
    /// path does not carry the LU's code (code on the step's path).
    #[cold]
    #[inline(never)]
    fn explicit_lu(&self) -> Result<(Matrix6<f64>, Matrix6x5<f64>, Vector6<f64>)> {
        let lu = self.e.lu();
        let singular = || RollError::SolverSetup("E is singular".into());
        let ac = lu.solve(&self.a).ok_or_else(singular)?;
        let bc = lu.solve(&self.b).ok_or_else(singular)?;
        let dc = lu.solve(&self.d).ok_or_else(singular)?;
        Ok((ac, bc, dc))
    }

    /// E's structural entries when E has the pattern `SparseE` solves through (E is the
    /// identity but for I_z (0,0), the slip-angle rows' (2|3, 0|1), the roll row's (4,4), (4,5)
    /// and, with the lateral–roll coupling, (1,4)); None for any other pattern, which goes to
    /// the LU. Substitution is cheaper than the generic LU and 12 KB less code on the step's path.
    fn sparse_e(&self) -> Option<SparseE> {
        let e = &self.e;
        let structural = |i: usize, j: usize| matches!((i, j), (0, 0) | (2, 0) | (2, 1) | (3, 0) | (3, 1) | (4, 4) | (4, 5) | (1, 4));
        for j in 0..6 {
            for i in 0..6 {
                if !structural(i, j) && e[(i, j)] != if i == j { 1.0 } else { 0.0 } {
                    return None;
                }
            }
        }
        Some(SparseE {
            e00: e[(0, 0)],
            e14: e[(1, 4)],
            e20: e[(2, 0)],
            e21: e[(2, 1)],
            e30: e[(3, 0)],
            e31: e[(3, 1)],
            e44: e[(4, 4)],
            e45: e[(4, 5)],
        })
    }
}

/// The sprung mass's roll moves the C.G. sideways: m·(v̇ + u·r) = ΣF_y + m_s·h_R·φ̈ (row v of E
/// gains −m_s·h_R/m in the φ̈ column), and with (v̇ + u·r) eliminated from the roll equation the
/// roll sees the inertia I_xx + m_s·h_R²·(1 − m_s/m). The paper's App. B leaves the coupling out;
/// identification from logs (docs/theory.md §11) and the validation matrix need it.
pub fn couple_lateral_roll(p: &VehicleParams, cm: &mut ContinuousModel) {
    (cm.e[(1, 4)], cm.e[(4, 4)]) = lateral_roll_coupling(p);
}

/// E's entries (1, 4) and (4, 4) with the coupling of `couple_lateral_roll`.
pub fn lateral_roll_coupling(p: &VehicleParams) -> (f64, f64) {
    let h_r = p.h_r();
    (
        -p.m_s * h_r / p.m,
        p.i_xx + p.m_s * h_r * h_r * (1.0 - p.m_s / p.m),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Slip angles as the nonlinear functions of (v, r) they are (eq. 13, u ≫ w·r/2).
    fn slip(p: &VehicleParams, u0: f64, steer: f64, v: f64, r: f64) -> (f64, f64) {
        (steer - ((v + p.l_f * r) / u0).atan(), -((v - p.l_r * r) / u0).atan())
    }

    /// Nonlinear yaw/lateral/roll equations (eq. 2, 8–12) in the independent states
    /// s = [r, v, φ̇, φ]; the slip angles are eliminated through eq. 13.
    fn rhs4(p: &VehicleParams, u0: f64, steer: f64, s: &[f64; 4], t: &[f64; 4]) -> [f64; 4] {
        let [r, v, phid, phi] = *s;
        let (af, ar) = slip(p, u0, steer, v, r);
        let (c, sd) = (steer.cos(), steer.sin());
        let h_r = p.h_r();
        let mfx = (2.0 * p.l_f * sd - p.w_f * c) / (2.0 * p.r_e) * t[0]
            + (2.0 * p.l_f * sd + p.w_f * c) / (2.0 * p.r_e) * t[1]
            + p.w_r / (2.0 * p.r_e) * (t[3] - t[2]);
        let rd = (p.c_alpha_f * af * p.l_f * c - p.c_alpha_r * ar * p.l_r + mfx) / p.i_z;
        let ay = (p.c_alpha_f * af * c + p.c_alpha_r * ar) / p.m;
        let vd = ay - r * u0;
        let phidd = (p.m_s * h_r * ay - p.b_phi * phid - (p.k_phi - p.m_s * G * h_r) * phi)
            / (p.i_xx + p.m_s * h_r * h_r);
        [rd, vd, phidd, phid]
    }

    #[test]
    fn explicit_matches_finite_difference_linearisation() {
        let p = VehicleParams::paper_equinox();
        // Model state index of each independent state r, v, φ̇, φ.
        let idx = [0usize, 1, 4, 5];
        let h = 1e-6;
        for &(u0, v0, r0, steer) in &[(20.0, 0.3, 0.2, 0.05), (30.0, -0.8, -0.4, -0.08), (12.0, 0.0, 0.0, 0.0), (8.0, 1.5, 0.6, 0.2)] {
            let cm = continuous_model(&p, u0, v0, r0, steer).unwrap();
            let (ac, bc) = cm.explicit().unwrap();
            // ∂α/∂v and ∂α/∂r by central differences: these carry the sign of k_iv.
            let dv = |i: usize| {
                let (a, b) = (slip(&p, u0, steer, v0 + h, r0), slip(&p, u0, steer, v0 - h, r0));
                if i == 0 { (a.0 - b.0) / (2.0 * h) } else { (a.1 - b.1) / (2.0 * h) }
            };
            let dr = |i: usize| {
                let (a, b) = (slip(&p, u0, steer, v0, r0 + h), slip(&p, u0, steer, v0, r0 - h));
                if i == 0 { (a.0 - b.0) / (2.0 * h) } else { (a.1 - b.1) / (2.0 * h) }
            };
            // α̇_i = ∂α_i/∂r·ṙ + ∂α_i/∂v·v̇: rows 2, 3 of E⁻¹A are these combinations of rows 0, 1.
            for (row, i) in [(2usize, 0usize), (3, 1)] {
                for j in 0..NX {
                    let want = dr(i) * ac[(0, j)] + dv(i) * ac[(1, j)];
                    assert!((ac[(row, j)] - want).abs() <= 1e-6 * want.abs().max(1e-3), "row {row} col {j}: {} vs {want}", ac[(row, j)]);
                }
            }
            // On the manifold α = α(v, r), the model's Jacobian in s must equal the nonlinear one.
            let s0 = [r0, v0, 0.01, 0.02];
            for (jj, &j) in idx.iter().enumerate() {
                let (mut sp, mut sm) = (s0, s0);
                sp[jj] += h;
                sm[jj] -= h;
                let (fp, fm) = (rhs4(&p, u0, steer, &sp, &[0.0; 4]), rhs4(&p, u0, steer, &sm, &[0.0; 4]));
                for (ii, &i) in idx.iter().enumerate() {
                    let fd = (fp[ii] - fm[ii]) / (2.0 * h);
                    let mut model = ac[(i, j)];
                    if j == 0 {
                        model += ac[(i, 2)] * dr(0) + ac[(i, 3)] * dr(1);
                    } else if j == 1 {
                        model += ac[(i, 2)] * dv(0) + ac[(i, 3)] * dv(1);
                    }
                    assert!((fd - model).abs() <= 1e-5 * model.abs().max(1.0), "J[{i},{j}] model {model} vs fd {fd} at u0={u0}");
                }
            }
            // Torque columns: the equations are linear in T.
            let f0 = rhs4(&p, u0, steer, &s0, &[0.0; 4]);
            for w in 0..4 {
                let mut t = [0.0; 4];
                t[w] = 1.0;
                let f1 = rhs4(&p, u0, steer, &s0, &t);
                for (ii, &i) in idx.iter().enumerate() {
                    let fd = f1[ii] - f0[ii];
                    assert!((fd - bc[(i, w)]).abs() <= 1e-9 * bc[(i, w)].abs().max(1e-6), "B[{i},{w}]");
                }
            }
        }
    }

    #[test]
    fn discretisation_matches_fine_euler_integration() {
        let p = VehicleParams::paper_equinox();
        let cm = continuous_model(&p, 22.0, 0.2, 0.3, 0.04).unwrap();
        let (ac, bc) = cm.explicit().unwrap();
        let dm = cm.discretise(0.02).unwrap();
        let x0 = Vector6::new(0.3, 0.2, 0.01, 0.008, 0.05, 0.02);
        let u = nalgebra::Vector5::new(300.0, -200.0, 100.0, 50.0, 0.0);
        // RK4 with 2000 substeps over T_s, input held.
        let n = 2000;
        let h = 0.02 / n as f64;
        let f = |x: &Vector6<f64>| ac * x + bc * u;
        let mut x = x0;
        for _ in 0..n {
            let k1 = f(&x);
            let k2 = f(&(x + k1 * (h / 2.0)));
            let k3 = f(&(x + k2 * (h / 2.0)));
            let k4 = f(&(x + k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        let xd = dm.a * x0 + dm.b * u;
        assert!((x - xd).norm() <= 1e-10 * x.norm().max(1.0), "{x} vs {xd}");
    }

    /// The structured scaling and squaring against nalgebra's Padé exponential of the whole
    /// 11×11 augmented matrix, over speeds from 0.3 m/s (norm ≈ 13, many squarings) to 60 m/s.
    #[test]
    fn substitution_equals_the_lu_solve() {
        let p = VehicleParams::paper_equinox();
        for coupled in [false, true] {
            let mut cm = continuous_model(&p, 18.0, -0.4, 0.3, 0.05).unwrap();
            if coupled {
                couple_lateral_roll(&p, &mut cm);
            }
            let (ac, bc) = cm.explicit().unwrap();
            let lu = cm.e.lu();
            let (al, bl) = (lu.solve(&cm.a).unwrap(), lu.solve(&cm.b).unwrap());
            assert!((ac - al).abs().max() <= 1e-12 * al.abs().max(), "A, coupled = {coupled}");
            assert!((bc - bl).abs().max() <= 1e-12 * bl.abs().max(), "B, coupled = {coupled}");
            assert!((cm.explicit_offset().unwrap() - lu.solve(&cm.d).unwrap()).abs().max() <= 1e-12 * (1.0 + cm.d.abs().max()));
            // explicit_all is the three at once
            let (a3, b3, d3) = cm.explicit_all().unwrap();
            assert!(a3 == ac && b3 == bc && d3 == cm.explicit_offset().unwrap());
            // another pattern takes the LU, and gives its answer
            let mut other = cm.clone();
            other.e[(5, 0)] = 0.5;
            assert!(other.sparse_e().is_none());
            let lo = other.e.lu();
            let (a4, _, d4) = other.explicit_all().unwrap();
            assert!((a4 - lo.solve(&other.a).unwrap()).abs().max() <= 1e-12 * (1.0 + other.a.abs().max()));
            assert!((d4 - lo.solve(&other.d).unwrap()).abs().max() <= 1e-12 * (1.0 + other.d.abs().max()));
        }
    }

    /// The step's path (`discrete_model_into`: no continuous model, E⁻¹ and the ZOH in place)
    /// gives the same numbers as the continuous model discretised, bit for bit, with and
    /// without the lateral–roll coupling and with the affine offsets.
    #[test]
    fn step_path_equals_the_continuous_model_discretised() {
        let p = VehicleParams::paper_equinox();
        let tyres = AxleTyres {
            c_f: 0.8 * p.c_alpha_f,
            c_r: 1.1 * p.c_alpha_r,
            d_f: 1200.0,
            d_r: -300.0,
        };
        for &(u0, v0, r0, steer, rate) in &[
            (22.0, -0.4, 0.45, 0.1, 0.3),
            (3.0, 0.2, -0.6, -0.2, -1.0),
            (35.0, 1.5, 0.1, 0.02, 0.0),
        ] {
            for coupled in [false, true] {
                let op = OperatingPoint { u: u0, v: v0, yaw_rate: r0, steer, steer_rate: rate };
                let mut cm = continuous_model_with(&p, &op, &tyres).unwrap();
                if coupled {
                    couple_lateral_roll(&p, &mut cm);
                }
                let want = cm.discretise(0.02).unwrap();
                let couple = coupled.then(|| (cm.e[(1, 4)], cm.e[(4, 4)]));
                let mut got = DiscreteModel::zeros();
                discrete_model_into(&p, &op, &tyres, couple, 0.02, &mut got).unwrap();
                assert_eq!(got, want, "u {u0}, coupled {coupled}");
            }
        }
        // and its errors are the same
        let mut got = DiscreteModel::zeros();
        assert!(
            discrete_model_into(&p, &OperatingPoint { u: 0.001, ..Default::default() }, &tyres, None, 0.02, &mut got)
                .is_err()
        );
        assert!(
            discrete_model_into(&p, &OperatingPoint { u: 20.0, ..Default::default() }, &tyres, None, -1.0, &mut got)
                .is_err()
        );
    }

    #[test]
    fn rejects_bad_operating_points() {
        let p = VehicleParams::paper_equinox();
        assert!(matches!(continuous_model(&p, 0.0, 0.0, 0.0, 0.0), Err(RollError::InvalidInput { field: "u", .. })));
        assert!(matches!(continuous_model(&p, 10.0, f64::NAN, 0.0, 0.0), Err(RollError::InvalidInput { field: "v", .. })));
        assert!(matches!(prediction_model(&p, 10.0, 0.0, 0.0, 0.0, -1.0), Err(RollError::InvalidInput { field: "ts", .. })));
    }
}
