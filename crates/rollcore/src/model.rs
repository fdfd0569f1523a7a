//! Integrated yaw/lateral/roll prediction model (paper §3.1, Appendix B; docs/theory.md §4) and its
//! step-invariant discretisation (eq. B.6).

use nalgebra::{Matrix6, Matrix6x5, RowVector6, Vector6};

use crate::error::{finite_input, Result, RollError};
use crate::params::{VehicleParams, G};
use crate::tyre::AxleTyres;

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
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
pub fn initial_slip_angles(p: &VehicleParams, u0: f64, v0: f64, r0: f64, steer: f64) -> (f64, f64) {
    let af = steer - ((v0 + p.l_f * r0) / u0).atan();
    let ar = -((v0 - p.l_r * r0) / u0).atan();
    (af, ar)
}

/// The model state x₀ = [r, v, α_f, α_r, φ̇, φ] built from measured/estimated quantities.
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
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
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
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
    continuous_model_with(p, u0, v0, r0, steer, &AxleTyres::linear(p), 0.0)
}

/// [`continuous_model`] with the axle forces F_i = c_i·α_i + d_i of `tyres` in place of C_αi·α_i
/// (eq. 9–12): the slopes replace C_αf, C_αr in A and C, the offsets enter d and y₀; and with
/// the driver's steer moving at `steer_rate` [rad/s] over the horizon instead of held (it adds
/// directly to α̇_f, since α_f = δ − atan((v + L_f·r)/u)).
pub fn continuous_model_with(
    p: &VehicleParams,
    u0: f64,
    v0: f64,
    r0: f64,
    steer: f64,
    tyres: &AxleTyres,
    steer_rate: f64,
) -> Result<ContinuousModel> {
    let mut cm = ContinuousModel::zeros();
    let parts = (&mut cm.a, &mut cm.b, &mut cm.c, &mut cm.d, &mut cm.y0);
    continuous_parts(p, u0, v0, r0, steer, tyres, steer_rate, parts)?.write(&mut cm.e);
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
    #[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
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
#[allow(clippy::too_many_arguments)]
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
fn continuous_parts(
    p: &VehicleParams,
    u0: f64,
    v0: f64,
    r0: f64,
    steer: f64,
    tyres: &AxleTyres,
    steer_rate: f64,
    (a, b, c_out, d_out, y0): (
        &mut Matrix6<f64>,
        &mut Matrix6x5<f64>,
        &mut RowVector6<f64>,
        &mut Vector6<f64>,
        &mut f64,
    ),
) -> Result<SparseE> {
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

/// The discrete model at an operating point written into `out` with no continuous model on the
/// way (the MPC step's path: A, B, d are built in Φ's, Γ's and e's storage, E⁻¹ and the ZOH
/// applied there). `couple` adjusts E as `mpc::couple_lateral_roll` does. The same numbers as
/// `continuous_model_with(…)` → `discretise_into`, bit for bit (tested).
#[allow(clippy::too_many_arguments)]
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
pub fn discrete_model_into(
    p: &VehicleParams,
    u0: f64,
    v0: f64,
    r0: f64,
    steer: f64,
    tyres: &AxleTyres,
    steer_rate: f64,
    couple: Option<(f64, f64)>,
    ts: f64,
    out: &mut DiscreteModel,
) -> Result<()> {
    check_ts(ts)?;
    let parts = (&mut out.a, &mut out.b, &mut out.c, &mut out.e, &mut out.y0);
    let mut es = continuous_parts(p, u0, v0, r0, steer, tyres, steer_rate, parts)?;
    if let Some((e14, e44)) = couple {
        (es.e14, es.e44) = (e14, e44);
    }
    if !es.solve_in_place(&mut out.a, &mut out.b, &mut out.e) {
        return Err(RollError::SolverSetup("E is singular".into()));
    }
    zoh_checked(ts, out)
}

#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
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
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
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
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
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
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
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

/// Degree of the truncated Taylor series of the zero-order-hold blocks.
const ZOH_DEGREE: usize = 16;
/// 1-norm of the balanced, scaled augmented matrix below which the series is used: the
/// truncation error is below θ^(q+1)/(q+1)! ≈ 9.6e-17 relative for θ = 0.82, q = 16. The
/// step's models have a 1-norm of 4.6–5.4 at T_s = 20 ms, but a spectral radius of 0.18–0.85:
/// their entries span 2⁸ (rad/s against m/s and rad). Balanced (`balance`) the norm is 0.3–1.2
/// over 4–40 m/s, so nearly every step needs no squaring: 8 products of 6×6 matrices, against
/// 13 with degree 20, θ = 3/2 and two squarings unbalanced.
const ZOH_THETA: f64 = 0.82;
/// `balance`'s exponent for a row or column with no off-diagonal entries: the variable feeds
/// nothing (or nothing feeds it), so scaling its row down (or its column) only lowers the
/// other columns' norms; 2⁸ took the step's models as far as an unbounded search did.
const BALANCE_DECOUPLED_EXP: i32 = 8;
/// `balance`'s largest exponent either way: entries stay far from the subnormal range, where a
/// scaling by a power of two would round.
const BALANCE_MAX_EXP: i32 = 16;
/// 1/k! for k = 0..=ZOH_DEGREE.
const INV_FACT: [f64; ZOH_DEGREE + 1] = {
    let mut f = [1.0f64; ZOH_DEGREE + 1];
    let mut k = 1;
    while k <= ZOH_DEGREE {
        f[k] = f[k - 1] / k as f64;
        k += 1;
    }
    f
};

/// (Φ, Γ) = the top blocks of exp([[A, B], [0, 0]]) for A = A_c·T_s, B = B_c·T_s (eq. B.6).
///
/// Scaling and squaring on the 6×6 and 6×5 blocks instead of the 11×11 exponential: the bottom
/// rows of the augmented matrix are zero, so its k-th power is [[Aᵏ, Aᵏ⁻¹B], [0, 0]] and
/// exp = [[I + A·Ψ, Ψ·B], [0, I]] with Ψ = Σₖ Aᵏ/(k+1)!. With h = 2⁻ˢ, the blocks double by
/// Φ(2h) = Φ(h)², Γ(2h) = (Φ(h) + I)·Γ(h). A test keeps it equal to nalgebra's Padé `exp` of the
/// 11×11 matrix to 1e-14.
/// The constant input d = d_c·T_s is one more column of B: its block e comes out the same way.
pub fn zoh(a: &Matrix6<f64>, b: &Matrix6x5<f64>, d: &Vector6<f64>) -> (Matrix6<f64>, Matrix6x5<f64>, Vector6<f64>) {
    let (mut phi, mut gam, mut off) = (*a, *b, *d);
    zoh_in_place(1.0, &mut phi, &mut gam, &mut off);
    (phi, gam, off)
}

/// A 6×6 matrix, column-major: A, and [B | d] (five input columns and the offset).
type M6 = [f64; 36];

/// out = x·y for column-major 6×6 matrices: one small loop every product of `zoh` shares
/// (nalgebra's operators gave each product its own copy of the code and its own temporary).
/// On x86-64 with AVX (every x86-64 CPU since 2011 but a few low-power ones; detected at run
/// time, as the wheel is built for the x86-64 baseline) the VEX-encoded kernel: the same products
/// and sums in the same order, so the same bits, in 350 instructions a call instead of 450.
#[inline(never)]
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
fn mul6(x: &M6, y: &M6, out: &mut M6) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just now
        return unsafe { mul6_avx(x, y, out) };
    }
    mul6_portable(x, y, out)
}

/// `mul6` for any target: column j of the product is Σ_k x_k·y_kj, summed from k = 0 up
/// (the order the AVX kernel keeps). Out of line: the dispatcher stays a test and a jump.
#[inline(never)]
fn mul6_portable(x: &M6, y: &M6, out: &mut M6) {
    for j in 0..6 {
        let mut col = [0.0; 6];
        for k in 0..6 {
            let ykj = y[6 * j + k];
            let xk = &x[6 * k..6 * k + 6];
            for i in 0..6 {
                col[i] += xk[i] * ykj;
            }
        }
        out[6 * j..6 * j + 6].copy_from_slice(&col);
    }
}

/// `mul6` with AVX's encoding in 128-bit registers: each column of the product is three
/// accumulators of two rows, six broadcasts of y_kj, multiplies (x read from memory, unaligned,
/// which only the VEX encoding allows as an operand) and adds. (The baseline code LLVM makes of
/// `mul6_portable` pairs columns, not rows, and spills: 450 instructions a call, this 350.)
/// Separate multiply and add, no FMA: a fused multiply-add rounds once and would change the
/// bits, and with them the bit-for-bit replay of a run on a CPU without FMA. Not 256-bit: that
/// kernel took ~240 instructions, but the calls after other work had the slower tail in four of
/// five interleaved A/B runs (`tools/ab/run.sh`; a 256-bit multiply is a "heavy" instruction for
/// which a core may change its power license first).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
unsafe fn mul6_avx(x: &M6, y: &M6, out: &mut M6) {
    use std::arch::x86_64::*;
    let (xp, op) = (x.as_ptr(), out.as_mut_ptr());
    for j in 0..6 {
        let mut acc = [_mm_setzero_pd(); 3];
        for k in 0..6 {
            let b = _mm_set1_pd(y[6 * j + k]);
            for (r, a) in acc.iter_mut().enumerate() {
                // SAFETY: 6k + 2r + 1 ≤ 35, inside x's 36 entries; unaligned load
                *a = _mm_add_pd(*a, _mm_mul_pd(unsafe { _mm_loadu_pd(xp.add(6 * k + 2 * r)) }, b));
            }
        }
        for (r, a) in acc.iter().enumerate() {
            // SAFETY: 6j + 2r + 1 ≤ 35, inside out's 36 entries; out is borrowed mutably, so it
            // overlaps neither x nor y
            unsafe { _mm_storeu_pd(op.add(6 * j + 2 * r), *a) };
        }
    }
}

/// f = 2ᵏ for an exponent |k| ≤ 1022, built from its bits (`powi` is a call into compiler-rt).
#[inline(always)]
fn pow2(k: i32) -> f64 {
    f64::from_bits(((1023 + k) as u64) << 52)
}

/// The diagonal F = diag(f) of powers of two that balances a column-major 6×6 A, one
/// Gauss–Seidel sweep of Osborne's iteration (Parlett and Reinsch, 1969): each f_i about
/// equalises the off-diagonal 1-norms of row i and column i of F⁻¹AF (from the exponents of the
/// two sums), f and 1/f into `f`, `finv`. A scaling by a power of two does not round (entries
/// away from the subnormal range, `BALANCE_MAX_EXP`), and every sum in a product of such
/// matrices has all its terms scaled by the same power, so the series of F⁻¹AF is F⁻¹·(the
/// series of A)·F bit for bit: balancing changes only the norm, and with it how many squarings
/// `zoh` needs.
#[inline(never)]
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
fn balance(a: &M6, f: &mut [f64; 6], finv: &mut [f64; 6]) {
    let exponent = |x: f64| ((x.to_bits() >> 52) & 0x7ff) as i32;
    *f = [1.0; 6];
    *finv = [1.0; 6];
    for i in 0..6 {
        // off-diagonal sums of F⁻¹AF's column i and row i, Σ_j |a_ji|/f_j and Σ_j |a_ij|·f_j
        // (f_i is not set yet: 0 for now, so the diagonal, which the similarity leaves, drops)
        (f[i], finv[i]) = (0.0, 0.0);
        let (mut c, mut r) = (0.0f64, 0.0f64);
        for j in 0..6 {
            c += a[6 * i + j].abs() * finv[j];
            r += a[6 * j + i].abs() * f[j];
        }
        let k = if !(c > 0.0) && !(r > 0.0) {
            0
        } else if !(c > 0.0) {
            BALANCE_DECOUPLED_EXP
        } else if !(r > 0.0) {
            -BALANCE_DECOUPLED_EXP
        } else {
            // f_i ≈ √(r/c): half the exponents' difference, rounded
            ((exponent(r) - exponent(c) + 1) >> 1).clamp(-BALANCE_MAX_EXP, BALANCE_MAX_EXP)
        };
        (f[i], finv[i]) = (pow2(k), pow2(-k));
    }
}

/// m_ij ← m_ij·(r_i·c_j) for a column-major 6×6 m: the ZOH's passes into and out of the
/// balanced coordinates, one copy of the loop for all four.
#[inline(never)]
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
fn scale6(m: &mut M6, r: &[f64; 6], c: &[f64; 6]) {
    for (col, cj) in m.chunks_exact_mut(6).zip(c) {
        for (x, ri) in col.iter_mut().zip(r) {
            *x *= ri * cj;
        }
    }
}

/// `zoh` of (A·t, B·t, d·t) in place: A becomes Φ, B Γ and d the offset's block. The
/// constant input d is one more column of B, so [B | d] is 6×6 and every product one `mul6`.
/// The series runs on the balanced A' = F⁻¹AF and [B' | d'] = F⁻¹[B | d] (`balance`), and
/// Φ = F·Φ'·F⁻¹, [Γ | e] = F·[Γ' | e'] (exact: F is powers of two).
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
pub fn zoh_in_place(t: f64, a: &mut Matrix6<f64>, b: &mut Matrix6x5<f64>, d: &mut Vector6<f64>) {
    // A balanced and scaled where it is (its lines are the output's: no seventh buffer)
    let ah: &mut M6 = a
        .as_mut_slice()
        .try_into()
        .expect("a 6×6 matrix has 36 entries");
    let (mut f, mut finv) = ([1.0; 6], [1.0; 6]);
    balance(ah, &mut f, &mut finv);
    let mut bd: M6 = [0.0; 36];
    bd[..30].copy_from_slice(b.as_slice());
    bd[30..].copy_from_slice(d.as_slice());
    // 1-norm (largest column sum) of the balanced augmented matrix [[A', B'], [0, 0]]·t:
    // column j of A' is f_j·Σ_i |a_ij|/f_i, of [B' | d'] Σ_i |bd_ij|/f_i
    let mut norm = 0.0f64;
    for (j, (ca, cb)) in ah.chunks_exact(6).zip(bd.chunks_exact(6)).enumerate() {
        let (mut sa, mut sb) = (0.0, 0.0);
        for ((x, y), g) in ca.iter().zip(cb).zip(&finv) {
            sa += x.abs() * g;
            sb += y.abs() * g;
        }
        norm = norm.max(sa * f[j]).max(sb);
    }
    let norm = norm * t;
    // h = 2⁻ˢ by halving (exact)
    let (mut squarings, mut h) = (0u32, 1.0f64);
    while norm * h > ZOH_THETA && squarings < 64 {
        squarings += 1;
        h *= 0.5;
    }
    // A' and [B' | d'] times t/2ˢ: scale·2⁻ᵏ is exact, so this rounds as scaling by t/2ˢ alone
    let scale = t * h;
    let rows = finv.map(|g| g * scale);
    scale6(ah, &rows, &f);
    scale6(&mut bd, &rows, &[1.0; 6]);
    // Ψ = Σ_{k=0}^{q−1} c_k·Aᵏ, c_k = 1/(k+1)!, by Paterson–Stockmeyer in A⁴: with the blocks
    // P_i = c_{4i}·I + c_{4i+1}·A + c_{4i+2}·A² + c_{4i+3}·A³,
    // Ψ = P₀ + A⁴(P₁ + A⁴(P₂ + A⁴·P₃)) — six 6×6 products (A², A³, A⁴ and three in the nest)
    // instead of Horner's fifteen. The buffers change roles by swapping references, not by
    // copying (each copy was a call of memcpy).
    const _: () = assert!(ZOH_DEGREE == 16);
    let (mut a2, mut a3, mut a4, mut b1, mut b2): (M6, M6, M6, M6, M6) = ([0.0; 36], [0.0; 36], [0.0; 36], [0.0; 36], [0.0; 36]);
    mul6(ah, ah, &mut a2);
    mul6(&a2, ah, &mut a3);
    mul6(&a2, &a2, &mut a4);
    let (mut psi, mut tmp) = (&mut b1, &mut b2);
    // tmp is zero: P₃ itself
    ps_block(3, ah, &a2, &a3, tmp);
    mul6(tmp, &a4, psi);
    ps_block(2, ah, &a2, &a3, psi);
    for i in [1, 0] {
        mul6(&a4, psi, tmp);
        ps_block(i, ah, &a2, &a3, tmp);
        std::mem::swap(&mut psi, &mut tmp);
    }
    // Φ = I + A·Ψ, [Γ | e] = Ψ·[B | d]; then Φ(2h) = Φ(h)², Γ(2h) = (Φ(h) + I)·Γ(h). A², A³, A⁴
    // are done with: Φ starts in a2, [Γ | e] in a3, Φ + I in ah
    let (mut phi, mut gd, pe, mut spare) = (&mut a2, &mut a3, ah, tmp);
    mul6(pe, psi, phi);
    for k in 0..6 {
        phi[7 * k] += 1.0;
    }
    mul6(psi, &bd, gd);
    for _ in 0..squarings {
        for (p, f) in pe.iter_mut().zip(phi.iter()) {
            *p = *f;
        }
        for k in 0..6 {
            pe[7 * k] += 1.0;
        }
        mul6(pe, gd, spare);
        std::mem::swap(&mut gd, &mut spare);
        mul6(phi, phi, spare);
        std::mem::swap(&mut phi, &mut spare);
    }
    // back from the balanced coordinates: Φ_ij·f_i/f_j, row i of [Γ | e] by f_i
    scale6(phi, &f, &finv);
    scale6(gd, &f, &[1.0; 6]);
    pe.copy_from_slice(&phi[..]);
    b.as_mut_slice().copy_from_slice(&gd[..30]);
    d.as_mut_slice().copy_from_slice(&gd[30..]);
}

/// out += P_i = c_{4i}·I + c_{4i+1}·A + c_{4i+2}·A² + c_{4i+3}·A³ (c_k = 1/(k+1)!), the
/// blocks of `zoh`'s Paterson–Stockmeyer nest: one copy of the loop for its four uses.
#[inline(never)]
#[cfg_attr(target_os = "linux", link_section = ".text.rollcore_step")]
fn ps_block(i: usize, a: &M6, a2: &M6, a3: &M6, out: &mut M6) {
    let c = |k: usize| INV_FACT[k + 1];
    let (c0, c1, c2, c3) = (c(4 * i), c(4 * i + 1), c(4 * i + 2), c(4 * i + 3));
    for (((o, x), x2), x3) in out.iter_mut().zip(a.iter()).zip(a2).zip(a3) {
        *o = *o + c1 * x + c2 * x2 + c3 * x3;
    }
    for k in 0..6 {
        out[7 * k] += c0;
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
                crate::mpc::couple_lateral_roll(&p, &mut cm);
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
                let mut cm = continuous_model_with(&p, u0, v0, r0, steer, &tyres, rate).unwrap();
                if coupled {
                    crate::mpc::couple_lateral_roll(&p, &mut cm);
                }
                let want = cm.discretise(0.02).unwrap();
                let couple = coupled.then(|| (cm.e[(1, 4)], cm.e[(4, 4)]));
                let mut got = DiscreteModel::zeros();
                discrete_model_into(&p, u0, v0, r0, steer, &tyres, rate, couple, 0.02, &mut got)
                    .unwrap();
                assert_eq!(got, want, "u {u0}, coupled {coupled}");
            }
        }
        // and its errors are the same
        let mut got = DiscreteModel::zeros();
        assert!(
            discrete_model_into(&p, 0.001, 0.0, 0.0, 0.0, &tyres, 0.0, None, 0.02, &mut got)
                .is_err()
        );
        assert!(
            discrete_model_into(&p, 20.0, 0.0, 0.0, 0.0, &tyres, 0.0, None, -1.0, &mut got)
                .is_err()
        );
    }

    #[test]
    fn zoh_matches_the_augmented_matrix_exponential() {
        let p = VehicleParams::paper_equinox();
        let mut worst: f64 = 0.0;
        for &u0 in &[0.3, 1.0, 2.0, 5.0, 12.0, 22.0, 35.0, 60.0] {
            for &(v0, r0, steer) in &[(0.0, 0.0, 0.0), (0.4, 0.3, 0.05), (-1.5, -0.6, -0.2)] {
                for &ts in &[0.001, 0.02, 0.05] {
                    let (ac, bc) = continuous_model(&p, u0, v0, r0, steer).unwrap().explicit().unwrap();
                    let mut m = nalgebra::SMatrix::<f64, 11, 11>::zeros();
                    m.fixed_view_mut::<6, 6>(0, 0).copy_from(&(ac * ts));
                    m.fixed_view_mut::<6, 5>(0, 6).copy_from(&(bc * ts));
                    let em = m.exp();
                    let (phi, gam, _) = zoh(&(ac * ts), &(bc * ts), &Vector6::zeros());
                    let ea = (phi - em.fixed_view::<6, 6>(0, 0)).abs().max() / em.fixed_view::<6, 6>(0, 0).abs().max();
                    let eb = (gam - em.fixed_view::<6, 5>(0, 6)).abs().max() / em.fixed_view::<6, 5>(0, 6).abs().max();
                    worst = worst.max(ea).max(eb);
                }
            }
        }
        // 2.2e-15 balanced, degree 16, no squaring at T_s = 20 ms (2.1e-15 unbalanced with
        // degree 20 and two squarings; 2.1e-14 with degree 12 and five)
        assert!(worst < 1e-14, "largest relative difference {worst:e}");
    }

    /// The tests' xorshift generator: each call the new state and a uniform number in [−½, ½).
    fn xorshift(mut seed: u64) -> impl FnMut() -> (u64, f64) {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed, (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        }
    }

    /// `balance` is an exact similarity (F⁻¹AF times f_i/f_j gives A's bits back, zeros and
    /// both signs among the entries, decoupled rows and columns too), and it does what the ZOH
    /// needs of it: the step's models, 1-norm 4.6–5.4 at T_s = 20 ms, come out at most 1.25.
    #[test]
    fn balance_is_exact_and_shrinks_the_norm() {
        let mut rng = xorshift(0x2545_f491_4f6c_dd1d);
        let mut next = || {
            let (seed, m) = rng();
            if seed % 5 == 0 { 0.0 } else { m * 10f64.powi((seed % 13) as i32 - 6) }
        };
        for _ in 0..300 {
            let a: M6 = std::array::from_fn(|_| next());
            let (mut f, mut finv) = ([0.0; 6], [0.0; 6]);
            balance(&a, &mut f, &mut finv);
            let mut b = a;
            scale6(&mut b, &finv, &f);
            let mut back = b;
            scale6(&mut back, &f, &finv);
            for (e, ((x, y), z)) in a.iter().zip(&b).zip(&back).enumerate() {
                let (i, j) = (e % 6, e / 6);
                assert_eq!(x.to_bits(), (y * (f[i] / f[j])).to_bits(), "({i}, {j})");
                assert_eq!(x.to_bits(), z.to_bits(), "({i}, {j})");
            }
            assert!(f.iter().zip(&finv).all(|(x, g)| x.log2().fract() == 0.0 && x.log2().abs() <= BALANCE_MAX_EXP as f64 && x * g == 1.0));
        }
        let p = VehicleParams::paper_equinox();
        let norm = |m: &M6| m.chunks_exact(6).map(|c| c.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0f64, f64::max);
        for &u0 in &[4.0, 8.0, 12.0, 22.0, 35.0] {
            for &(v0, r0, steer) in &[(0.0, 0.0, 0.0), (0.4, 0.3, 0.05), (-1.5, -0.6, -0.2)] {
                let (ac, _) = continuous_model(&p, u0, v0, r0, steer).unwrap().explicit().unwrap();
                let mut a: M6 = (ac * 0.02).as_slice().try_into().unwrap();
                let before = norm(&a);
                let (mut f, mut finv) = ([0.0; 6], [0.0; 6]);
                balance(&a, &mut f, &mut finv);
                scale6(&mut a, &finv, &f);
                let after = norm(&a);
                assert!(before > 4.5 && after <= 1.25, "u = {u0}: 1-norm {before} → {after}");
            }
        }
    }

    /// The AVX kernel gives the portable loop's bits (same products, same order of sums), on
    /// entries spanning 40 decades and both signs, zeros and subnormals among them; and both
    /// are the product (a sum of six terms differs from nalgebra's by a few ulps at most).
    #[test]
    fn mul6_kernels_agree_bit_for_bit() {
        let mut rng = xorshift(0x9e37_79b9_7f4a_7c15);
        let mut next = || {
            let (seed, m) = rng();
            match seed % 11 {
                0 => 0.0,
                1 => f64::MIN_POSITIVE * m,
                _ => m * 10f64.powi((seed % 41) as i32 - 20),
            }
        };
        let mut checked_avx = false;
        for _ in 0..500 {
            let (x, y): (M6, M6) = (std::array::from_fn(|_| next()), std::array::from_fn(|_| next()));
            let mut portable = [0.0; 36];
            mul6_portable(&x, &y, &mut portable);
            let mut dispatched = [0.0; 36];
            mul6(&x, &y, &mut dispatched);
            assert_eq!(portable.map(f64::to_bits), dispatched.map(f64::to_bits));
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx") {
                let mut avx = [0.0; 36];
                // SAFETY: AVX detected
                unsafe { mul6_avx(&x, &y, &mut avx) };
                assert_eq!(portable.map(f64::to_bits), avx.map(f64::to_bits));
                checked_avx = true;
            }
            // against nalgebra's product: two dot products of six terms, each within
            // γ₆·Σ|x_ik·y_kj| of the exact one (γ₆ = 6ε/(1 − 6ε) ≤ 7ε)
            let want = nalgebra::Matrix6::from_column_slice(&x) * nalgebra::Matrix6::from_column_slice(&y);
            for (e, (g, w)) in portable.iter().zip(want.as_slice()).enumerate() {
                let (i, j) = (e % 6, e / 6);
                let mag: f64 = (0..6).map(|k| (x[6 * k + i] * y[6 * j + k]).abs()).sum();
                assert!((g - w).abs() <= 14.0 * f64::EPSILON * mag, "({i}, {j}): {g} vs {w}");
            }
        }
        #[cfg(target_arch = "x86_64")]
        assert_eq!(checked_avx, std::arch::is_x86_feature_detected!("avx"));
        let _ = checked_avx;
    }

    #[test]
    fn rejects_bad_operating_points() {
        let p = VehicleParams::paper_equinox();
        assert!(matches!(continuous_model(&p, 0.0, 0.0, 0.0, 0.0), Err(RollError::InvalidInput { field: "u", .. })));
        assert!(matches!(continuous_model(&p, 10.0, f64::NAN, 0.0, 0.0), Err(RollError::InvalidInput { field: "v", .. })));
        assert!(matches!(prediction_model(&p, 10.0, 0.0, 0.0, 0.0, -1.0), Err(RollError::InvalidInput { field: "ts", .. })));
    }
}
